//! Worlds shared by the tests of the storage order and of the decomposed runs: beds with
//! walls, periodic and cyclic boundaries, and spheres with non-spherical bodies, all moving
//! enough to cross cell and sub-domain boundaries many times.
#![allow(dead_code)] // each test file uses some of them

use xdem_core::checkpoint::Checkpoint;
use xdem_core::{Real, SolidMaterial, UnitQuat, Vec3};
use xdem_dynamics::MaterialId;
use xdem_dynamics::{
    BodySpec, Boundaries, ContactModel, CyclicSector, CylinderSide, DemParams, DemWorld,
    ElasticPlasticRolling, HertzMindlin, LinearSpringDashpot, MaterialTable, ParticleSet, Rng,
    Shape, SphereSpec, Wall, WithRolling,
};

pub fn material() -> SolidMaterial {
    let mut m = SolidMaterial::coke_table1();
    m.youngs_modulus = 1e7;
    m.poisson_ratio = 0.3;
    m.density = 1000.0;
    m.restitution = 0.5;
    m.friction = 0.5;
    m.rolling_friction = 0.2;
    m
}

/// Polydisperse spheres on a jittered lattice with random velocities, `nx × ny × nz` sites of
/// pitch `pitch` starting at `origin`.
pub fn spheres(origin: Vec3, counts: [usize; 3], pitch: Real, seed: u64) -> Vec<SphereSpec> {
    let mut rng = Rng::seed_from_u64(seed);
    let mut specs = Vec::new();
    for k in 0..counts[2] {
        for j in 0..counts[1] {
            for i in 0..counts[0] {
                let jitter = Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 0.0);
                specs.push(SphereSpec {
                    position: origin
                        + Vec3::new(i as Real, j as Real, k as Real) * pitch
                        + jitter * 2e-4,
                    radius: 0.004 + rng.range(0.0, 1e-3),
                    density: 1000.0,
                    velocity: Vec3::new(
                        rng.range(-0.3, 0.3),
                        rng.range(-0.3, 0.3),
                        rng.range(-0.3, 0.3),
                    ),
                    ..Default::default()
                });
            }
        }
    }
    specs
}

/// The contact law of [`periodic_bed`].
pub type PeriodicBedModel = WithRolling<HertzMindlin, ElasticPlasticRolling>;

/// A bed periodic in x and y on a floor, Hertz–Mindlin with rolling resistance.
pub fn periodic_bed() -> DemWorld<PeriodicBedModel> {
    let params = DemParams {
        dt: 2e-5,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        skin: 0.001,
        boundaries: Boundaries {
            periodic: [Some((0.0, 0.1)), Some((0.0, 0.08)), None],
            cyclic: None,
        },
        ..Default::default()
    };
    let model = WithRolling {
        model: HertzMindlin::default(),
        rolling: ElasticPlasticRolling::new(0.3).unwrap(),
    };
    let mut w = DemWorld::new(model, MaterialTable::single(material()).unwrap(), params).unwrap();
    w.walls = vec![Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap()];
    w.particles
        .add_spheres(&spheres(Vec3::repeat(0.005), [9, 7, 5], 0.011, 7))
        .unwrap();
    w
}

/// A quarter-cylinder sector with cyclic sides and a floor (the paper's geometry), linear
/// spring–dashpot, particles swirling across the seams.
pub fn cyclic_sector() -> DemWorld<LinearSpringDashpot> {
    let params = DemParams {
        dt: 2e-5,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        skin: 0.001,
        boundaries: Boundaries {
            periodic: [None, None, None],
            cyclic: Some(CyclicSector {
                angle: std::f64::consts::FRAC_PI_2,
            }),
        },
        ..Default::default()
    };
    let model = LinearSpringDashpot::new(2e3).unwrap();
    let mut w = DemWorld::new(model, MaterialTable::single(material()).unwrap(), params).unwrap();
    w.walls = vec![
        Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap(),
        Wall::cylinder(
            Vec3::zeros(),
            Vec3::z(),
            0.08,
            CylinderSide::Inside,
            None,
            MaterialId::new(0),
        )
        .unwrap(),
    ];
    let mut specs = spheres(Vec3::repeat(0.006), [6, 6, 5], 0.0105, 11);
    specs.retain(|s| s.position.xy().norm() < 0.07);
    for s in &mut specs {
        // Swirl about the axis so particles cross the seams.
        s.velocity += Vec3::new(-s.position.y, s.position.x, 0.0) * 8.0;
    }
    w.particles.add_spheres(&specs).unwrap();
    w
}

/// Spheres, ellipsoids and cubes falling into a box of five planes (the narrow phase's pairs).
pub fn mixed_box() -> DemWorld<HertzMindlin> {
    let params = DemParams {
        dt: 2e-5,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        skin: 0.002,
        ..Default::default()
    };
    let mut w = DemWorld::new(
        HertzMindlin::default(),
        MaterialTable::single(material()).unwrap(),
        params,
    )
    .unwrap();
    w.walls = open_box(0.12);
    let h = 0.008;
    let corners: Vec<Vec3> = (0..8)
        .map(|c| {
            Vec3::new(h, h, h).component_mul(&Vec3::new(
                if c & 1 == 0 { -1.0 } else { 1.0 },
                if c & 2 == 0 { -1.0 } else { 1.0 },
                if c & 4 == 0 { -1.0 } else { 1.0 },
            ))
        })
        .collect();
    let shapes = [
        w.particles
            .add_shape(&Shape::convex_hull(&corners).unwrap())
            .unwrap(),
        w.particles
            .add_shape(&Shape::ellipsoid(0.01, 0.007, 0.005).unwrap())
            .unwrap(),
    ];
    let mut rng = Rng::seed_from_u64(5);
    for (k, mut s) in spheres(Vec3::new(-0.042, -0.042, 0.015), [4, 4, 3], 0.028, 5)
        .into_iter()
        .enumerate()
    {
        if k % 3 == 2 {
            s.radius = 0.007;
            w.particles.add_sphere(s).unwrap();
        } else {
            w.particles
                .add_body(BodySpec {
                    shape: shapes[k % 3],
                    position: s.position,
                    orientation: UnitQuat::from_euler_angles(
                        rng.range(0.0, 3.0),
                        rng.range(0.0, 3.0),
                        rng.range(0.0, 3.0),
                    ),
                    density: 1000.0,
                    velocity: s.velocity,
                    ..Default::default()
                })
                .unwrap();
        }
    }
    w
}

/// The state of every particle by id, as bits.
pub fn state_by_id<M: ContactModel>(w: &DemWorld<M>, skip: Option<u64>) -> Vec<(u64, Vec<u64>)> {
    state_bits(&w.particles, skip)
}

/// Position, velocity, angular velocity and orientation of every particle of `p` but `skip`,
/// as bits, in ascending id.
pub fn state_bits(p: &ParticleSet, skip: Option<u64>) -> Vec<(u64, Vec<u64>)> {
    let mut out: Vec<(u64, Vec<u64>)> = (0..p.len())
        .filter(|&k| Some(p.ids()[k]) != skip)
        .map(|k| {
            let q = p.orientations()[k].quaternion().coords;
            let bits = p.positions()[k]
                .iter()
                .chain(p.velocities()[k].iter())
                .chain(p.angular_velocities()[k].iter())
                .chain(q.iter())
                .map(|v| v.to_bits())
                .collect();
            (p.ids()[k], bits)
        })
        .collect();
    out.sort_by_key(|(id, _)| *id);
    out
}

/// A floor at z = 0 and four side planes of a square box of side `l` (m) centred on the z axis.
fn open_box(l: Real) -> Vec<Wall> {
    [
        (Vec3::zeros(), Vec3::z()),
        (Vec3::new(-l / 2.0, 0.0, 0.0), Vec3::x()),
        (Vec3::new(l / 2.0, 0.0, 0.0), -Vec3::x()),
        (Vec3::new(0.0, -l / 2.0, 0.0), Vec3::y()),
        (Vec3::new(0.0, l / 2.0, 0.0), -Vec3::y()),
    ]
    .into_iter()
    .map(|(point, normal)| Wall::plane(point, normal, MaterialId::new(0)).unwrap())
    .collect()
}

/// Spheres poured into a box of five planes (side 0.12 m, open at the top), Hertz–Mindlin:
/// they fall, collide and settle on the floor.
pub fn sphere_box() -> DemWorld<HertzMindlin> {
    let params = DemParams {
        dt: 2e-5,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        skin: 0.001,
        ..Default::default()
    };
    let mut w = DemWorld::new(
        HertzMindlin::default(),
        MaterialTable::single(material()).unwrap(),
        params,
    )
    .unwrap();
    w.walls = open_box(0.12);
    w.particles
        .add_spheres(&spheres(
            Vec3::new(-0.05, -0.05, 0.006),
            [10, 10, 4],
            0.011,
            3,
        ))
        .unwrap();
    w
}

/// `world` written to a checkpoint's bytes and read back.
pub fn through_checkpoint<M>(world: &DemWorld<M>) -> DemWorld<M>
where
    M: ContactModel + serde::Serialize + serde::de::DeserializeOwned,
    M::History: serde::Serialize + serde::de::DeserializeOwned,
{
    let mut checkpoint = Checkpoint::new();
    world.save_checkpoint(&mut checkpoint).unwrap();
    let bytes = checkpoint.to_bytes().unwrap();
    DemWorld::from_checkpoint(&Checkpoint::from_bytes(&bytes).unwrap()).unwrap()
}

/// Spheres, cubes, two-sphere clumps and ellipsoids poured into the STL hopper of
/// `data/hopper.stl` (a funnel of triangles, outlet at z = 0.1 m) above a floor: they slide
/// down the triangles and out through the outlet. Hertz–Mindlin.
pub fn mixed_hopper() -> DemWorld<HertzMindlin> {
    let mut material = material();
    material.youngs_modulus = 5e6;
    let params = DemParams {
        dt: 2e-5,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        skin: 0.002,
        ..Default::default()
    };
    let mut w = DemWorld::new(
        HertzMindlin::default(),
        MaterialTable::single(material).unwrap(),
        params,
    )
    .unwrap();
    let stl = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/hopper.stl");
    let hopper = xdem_dynamics::TriangleMesh::read_stl(stl, 1e-3).unwrap();
    w.walls.extend(hopper.walls(0, MaterialId::new(0)).unwrap());
    w.walls
        .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
    let half = 0.005;
    let cube: Vec<Vec3> = (0..8)
        .map(|c| {
            Vec3::new(
                if c & 1 == 0 { -half } else { half },
                if c & 2 == 0 { -half } else { half },
                if c & 4 == 0 { -half } else { half },
            )
        })
        .collect();
    let shapes = [
        w.particles
            .add_shape(&Shape::convex_hull(&cube).unwrap())
            .unwrap(),
        w.particles
            .add_shape(
                &Shape::clump(&[
                    (Vec3::new(-0.0035, 0.0, 0.0), 0.005),
                    (Vec3::new(0.0035, 0.0, 0.0), 0.005),
                ])
                .unwrap(),
            )
            .unwrap(),
        w.particles
            .add_shape(&Shape::ellipsoid(0.008, 0.006, 0.0045).unwrap())
            .unwrap(),
    ];
    // Inside the funnel, whose half-width is 0.058 m at z = 0.16 m.
    let region = xdem_dynamics::InsertionRegion::Box {
        min: Vec3::new(-0.045, -0.045, 0.16),
        max: Vec3::new(0.045, 0.045, 0.24),
    };
    let mut rng = Rng::seed_from_u64(2026);
    xdem_dynamics::insert_random(
        &mut w.particles,
        &region,
        xdem_dynamics::InsertionTarget::Count(40),
        &xdem_dynamics::InsertionSpec {
            radius_min: 0.006,
            radius_max: 0.006,
            density: 1000.0,
            ..Default::default()
        },
        &mut rng,
    )
    .unwrap();
    xdem_dynamics::insert_random_bodies(
        &mut w.particles,
        &region,
        xdem_dynamics::InsertionTarget::Count(60),
        &xdem_dynamics::BodyInsertionSpec {
            templates: shapes.iter().map(|&s| (s, 1.0)).collect(),
            density: 1000.0,
            material: MaterialId::new(0),
            velocity: Vec3::zeros(),
            max_attempts: 1_000_000,
        },
        &mut rng,
    )
    .unwrap();
    w
}
