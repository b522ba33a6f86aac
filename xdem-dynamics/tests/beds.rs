//! Many-particle validation: energy conservation, momentum in periodic boxes, packing fraction
//! of a poured bed, rotational cyclic boundaries, thread-count independence, Newton's third law.

use approx::assert_relative_eq;
use proptest::prelude::*;
use xdem_core::{Real, SolidMaterial, Vec3};
use xdem_dynamics::MaterialId;
use xdem_dynamics::{
    Boundaries, ContactModel, CyclicSector, DemParams, DemWorld, ElasticPlasticRolling,
    HertzMindlin, InsertionRegion, InsertionSpec, InsertionTarget, MaterialTable, Rng, SphereSpec,
    Wall, WithRolling, insert_random,
};

fn material(
    youngs_modulus: Real,
    restitution: Real,
    friction: Real,
    rolling: Real,
) -> SolidMaterial {
    let mut m = SolidMaterial::coke_table1();
    m.youngs_modulus = youngs_modulus;
    m.poisson_ratio = 0.3;
    m.density = 1000.0;
    m.restitution = restitution;
    m.friction = friction;
    m.rolling_friction = rolling;
    m
}

fn new_world<M: ContactModel>(model: M, material: SolidMaterial, params: DemParams) -> DemWorld<M> {
    DemWorld::new(model, MaterialTable::single(material).unwrap(), params).unwrap()
}

fn box_walls(size: Vec3) -> Vec<Wall> {
    vec![
        Wall::plane(Vec3::zeros(), Vec3::x(), MaterialId::new(0)).unwrap(),
        Wall::plane(Vec3::new(size.x, 0.0, 0.0), -Vec3::x(), MaterialId::new(0)).unwrap(),
        Wall::plane(Vec3::zeros(), Vec3::y(), MaterialId::new(0)).unwrap(),
        Wall::plane(Vec3::new(0.0, size.y, 0.0), -Vec3::y(), MaterialId::new(0)).unwrap(),
        Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap(),
        Wall::plane(Vec3::new(0.0, 0.0, size.z), -Vec3::z(), MaterialId::new(0)).unwrap(),
    ]
}

/// Spheres of radius `r` on a cubic lattice of `spacing` starting at `origin`, random
/// velocities of scale `speed`.
fn lattice(
    counts: [usize; 3],
    origin: Vec3,
    spacing: Real,
    r: Real,
    speed: Real,
    rng: &mut Rng,
) -> Vec<SphereSpec> {
    let mut out = Vec::new();
    for k in 0..counts[2] {
        for j in 0..counts[1] {
            for i in 0..counts[0] {
                out.push(SphereSpec {
                    position: origin + Vec3::new(i as Real, j as Real, k as Real) * spacing,
                    radius: r,
                    density: 1000.0,
                    velocity: Vec3::new(rng.normal(), rng.normal(), rng.normal()) * speed,
                    angular_velocity: Vec3::new(rng.normal(), rng.normal(), rng.normal())
                        * (speed / r),
                    ..Default::default()
                });
            }
        }
    }
    out
}

#[test]
fn energy_is_conserved_in_a_dense_shaken_packing_without_damping_or_friction() {
    // 64 spheres at solid fraction 0.39 in a closed box, shaken (random velocities), e = 1,
    // μ = 0: kinetic + elastic energy must stay constant; velocity Verlet keeps the error
    // bounded at O(dt²) with ~240 steps per Hertz contact.
    let r = 0.01;
    let params = DemParams {
        dt: 1e-5,
        gravity: Vec3::zeros(),
        skin: 0.002,
        ..Default::default()
    };
    let mut w = new_world(
        HertzMindlin::default(),
        material(1e6, 1.0, 0.0, 0.0),
        params,
    );
    let size = Vec3::repeat(0.088);
    w.walls = box_walls(size);
    let mut rng = Rng::seed_from_u64(11);
    w.particles
        .add_spheres(&lattice(
            [4, 4, 4],
            Vec3::repeat(0.011),
            0.022,
            r,
            0.3,
            &mut rng,
        ))
        .unwrap();
    let e0 = w.energy().total();
    let mut worst: Real = 0.0;
    let mut peak_elastic: Real = 0.0;
    for step in 0..100_000 {
        w.step().unwrap();
        if step % 10 == 0 {
            let e = w.energy();
            peak_elastic = peak_elastic.max(e.elastic);
            worst = worst.max((e.total() - e0).abs() / e0);
        }
    }
    println!(
        "energy: worst relative drift {worst:.3e}, peak elastic {peak_elastic:.3e} J of {e0:.3e} J"
    );
    assert!(peak_elastic > 1e-3 * e0, "the particles must collide");
    assert!(worst < 1e-4, "relative energy drift {worst}");
    assert_eq!(w.energy().dissipated, 0.0);
}

#[test]
fn momentum_is_conserved_in_a_periodic_box_without_gravity() {
    let r = 0.005;
    let l = 0.06;
    let params = DemParams {
        dt: 2e-5,
        gravity: Vec3::zeros(),
        skin: 0.001,
        boundaries: Boundaries {
            periodic: [Some((0.0, l)); 3],
            cyclic: None,
        },
        ..Default::default()
    };
    let model = WithRolling {
        model: HertzMindlin::default(),
        rolling: ElasticPlasticRolling::new(0.3).unwrap(),
    };
    let mut w = new_world(model, material(1e7, 0.5, 0.5, 0.1), params);
    let mut rng = Rng::seed_from_u64(5);
    w.particles
        .add_spheres(&lattice(
            [5, 5, 5],
            Vec3::repeat(0.006),
            0.0118,
            r,
            0.5,
            &mut rng,
        ))
        .unwrap();
    let p0 = w.particles.momentum();
    let scale: Real = (0..w.particles.len())
        .map(|k| w.particles.masses()[k] * w.particles.velocities()[k].norm())
        .sum();
    w.run(3000).unwrap();
    let drift = (w.particles.momentum() - p0).norm() / scale;
    println!(
        "momentum drift {drift:.3e}, dissipated {:.3e} J",
        w.energy().dissipated
    );
    assert!(w.energy().dissipated > 0.0, "the particles must collide");
    assert!(drift < 1e-13, "momentum drift {drift}");
    // Everything was wrapped back into the box at the last rebuild (within the half skin since).
    for x in w.particles.positions() {
        assert!(x.iter().all(|c| *c > -0.001 && *c < l + 0.001), "{x}");
    }
}

/// Solid fraction of the spheres inside the slab z0 ≤ z ≤ z1 of a box of cross-section `area`
/// (exact sphere–slab intersection volumes).
fn slab_solid_fraction(w: &DemWorld<HertzMindlin>, z0: Real, z1: Real, area: Real) -> Real {
    // Volume of a sphere of radius r below height h above its bottom: π h² (3r − h)/3.
    let below = |r: Real, h: Real| {
        let h = h.clamp(0.0, 2.0 * r);
        std::f64::consts::PI * h * h * (3.0 * r - h) / 3.0
    };
    let p = &w.particles;
    let volume: Real = (0..p.len())
        .map(|k| {
            let (z, r) = (p.positions()[k].z, p.radii()[k]);
            below(r, z1 - (z - r)) - below(r, z0 - (z - r))
        })
        .sum();
    volume / (area * (z1 - z0))
}

#[test]
fn poured_monodisperse_bed_packs_to_random_packing_fraction() {
    // 1000 spheres (d = 10 mm) inserted at random (fraction 0.3) above a floor in a box
    // periodic in x and y (no side-wall effects), poured under gravity and settled. The solid
    // fraction away from the floor and the free surface must be that of a poured random
    // packing, 0.58–0.64.
    let r = 0.005;
    let l = 0.1;
    let params = DemParams {
        dt: 2.5e-5,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        skin: 0.001,
        boundaries: Boundaries {
            periodic: [Some((0.0, l)), Some((0.0, l)), None],
            cyclic: None,
        },
        ..Default::default()
    };
    // Friction 0.3: the poured packing fraction falls with μ (Silbert, Phys. Rev. E 2010:
    // about 0.64 frictionless, 0.59–0.60 at μ = 0.5, 0.55 as μ → ∞).
    let mut w = new_world(
        HertzMindlin::default(),
        material(1e7, 0.3, 0.3, 0.0),
        params,
    );
    w.walls
        .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
    let region = InsertionRegion::Box {
        min: Vec3::zeros(),
        max: Vec3::new(l, l, 0.175),
    };
    let spec = InsertionSpec {
        radius_min: r,
        radius_max: r,
        density: 1000.0,
        ..Default::default()
    };
    let n = insert_random(
        &mut w.particles,
        &region,
        InsertionTarget::Count(1000),
        &spec,
        &mut Rng::seed_from_u64(3),
    )
    .unwrap();
    assert_eq!(n, 1000);
    let threshold = 1e-9 * n as Real;
    let steps = w.settle(threshold, 4000, 60_000, 200).unwrap();
    let top = w
        .particles
        .positions()
        .iter()
        .map(|x| x.z)
        .fold(0.0, Real::max);
    let fraction = slab_solid_fraction(&w, 4.0 * r, top - 6.0 * r, l * l);
    println!("settled after {steps} steps, bed top {top:.4} m, solid fraction {fraction:.4}");
    assert!(
        (0.58..=0.64).contains(&fraction),
        "solid fraction {fraction}"
    );
}

#[test]
fn cyclic_crossing_keeps_speed_and_distance_from_axis() {
    let angle = std::f64::consts::FRAC_PI_2;
    let params = DemParams {
        dt: 1e-5,
        gravity: Vec3::zeros(),
        skin: 0.002,
        boundaries: Boundaries {
            periodic: [None; 3],
            cyclic: Some(CyclicSector { angle }),
        },
        ..Default::default()
    };
    let mut w = new_world(
        HertzMindlin::default(),
        material(1e7, 0.5, 0.5, 0.0),
        params,
    );
    // Just inside the seam φ = π/2, moving out through it (−x) and along the axis.
    let x0 = Vec3::new(0.004, 0.1, 0.02);
    let v0 = Vec3::new(-1.0, 0.2, 0.3);
    let omega0 = Vec3::new(3.0, -1.0, 2.0);
    w.particles
        .add_sphere(SphereSpec {
            position: x0,
            velocity: v0,
            angular_velocity: omega0,
            radius: 0.005,
            density: 1000.0,
            ..Default::default()
        })
        .unwrap();
    let steps = 2000;
    w.run(steps).unwrap();
    let t = steps as Real * 1e-5;
    let free = x0 + v0 * t;
    assert!(free.x < 0.0, "the free path crosses the seam");
    // Re-entered through φ = 0: the state is the free one rotated by −π/2 about z.
    let rotation = xdem_core::UnitQuat::from_axis_angle(&Vec3::z_axis(), -angle);
    let p = &w.particles;
    assert!(
        (p.positions()[0] - rotation * free).norm() < 1e-12,
        "{} vs {}",
        p.positions()[0],
        rotation * free
    );
    assert!((p.velocities()[0] - rotation * v0).norm() < 1e-12);
    assert!((p.angular_velocities()[0] - rotation * omega0).norm() < 1e-12);
    let radius = |x: &Vec3| x.x.hypot(x.y);
    assert!((radius(&p.positions()[0]) - radius(&free)).abs() < 1e-12);
    assert!((p.velocities()[0].norm() - v0.norm()).abs() < 1e-12);
    let expected_q = rotation * xdem_core::UnitQuat::from_scaled_axis(omega0 * t);
    assert!(p.orientations()[0].angle_to(&expected_q) < 1e-9);
}

#[test]
fn contacts_are_found_across_the_cyclic_seam() {
    // A sphere next to φ = 0 and one next to φ = π/2 at the same radius touch through the seam
    // and bounce off each other elastically.
    let angle = std::f64::consts::FRAC_PI_2;
    let params = DemParams {
        dt: 1e-6,
        gravity: Vec3::zeros(),
        skin: 0.001,
        boundaries: Boundaries {
            periodic: [None; 3],
            cyclic: Some(CyclicSector { angle }),
        },
        ..Default::default()
    };
    let mut w = new_world(
        HertzMindlin::default(),
        material(1e7, 1.0, 0.0, 0.0),
        params,
    );
    let (r, v) = (0.005, 0.2);
    w.particles
        .add_spheres(&[
            SphereSpec {
                position: Vec3::new(0.1, r + 2e-4, 0.0),
                velocity: Vec3::new(0.0, -v, 0.0),
                radius: r,
                density: 1000.0,
                ..Default::default()
            },
            SphereSpec {
                position: Vec3::new(r + 2e-4, 0.1, 0.0),
                velocity: Vec3::new(-v, 0.0, 0.0),
                radius: r,
                density: 1000.0,
                ..Default::default()
            },
        ])
        .unwrap();
    let mut touched = false;
    for _ in 0..20_000 {
        w.step().unwrap();
        touched |= !w.particle_contacts().is_empty();
    }
    assert!(touched);
    let a = w.particles.index_of(0).unwrap();
    let b = w.particles.index_of(1).unwrap();
    // Equal masses, head-on, e = 1: the velocities are exchanged across the seam, so each
    // sphere moves back away from it.
    assert!(
        (w.particles.velocities()[a] - Vec3::new(0.0, v, 0.0)).norm() < 1e-3 * v,
        "{}",
        w.particles.velocities()[a]
    );
    assert!(
        (w.particles.velocities()[b] - Vec3::new(v, 0.0, 0.0)).norm() < 1e-3 * v,
        "{}",
        w.particles.velocities()[b]
    );
}

/// The final state of [`dense_box`]: ids, positions, velocities, angular velocities,
/// orientations, dissipated energy and the DEM clock's time.
type BoxState = (
    Vec<u64>,
    Vec<Vec3>,
    Vec<Vec3>,
    Vec<Vec3>,
    Vec<xdem_core::UnitQuat>,
    Real,
    Real,
);

/// A dense, frictional, rolling-resistant box with a periodic axis, one fixed sphere and a
/// moving lid, advanced `steps` steps in a pool of `threads` threads, either by one
/// `DemWorld::run` (`one_run`) or by single steps; returns the final state.
fn dense_box(threads: usize, steps: u64, one_run: bool) -> BoxState {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let r = 0.005;
        let params = DemParams {
            dt: 2e-5,
            gravity: Vec3::new(0.0, 0.0, -9.81),
            skin: 0.001,
            boundaries: Boundaries {
                periodic: [Some((0.0, 0.2)), None, None],
                cyclic: None,
            },
            ..Default::default()
        };
        let model = WithRolling {
            model: HertzMindlin::default(),
            rolling: ElasticPlasticRolling::new(0.3).unwrap(),
        };
        let mut w = new_world(model, material(1e7, 0.5, 0.5, 0.2), params);
        w.walls = box_walls(Vec3::new(0.2, 0.2, 0.4)).split_off(2);
        // A lid coming down fast enough to trigger rebuilds by itself.
        let lid = w.walls.pop().unwrap().moving(Vec3::new(0.0, 0.0, -0.5));
        w.walls.push(lid);
        let mut rng = Rng::seed_from_u64(99);
        w.particles
            .add_spheres(&lattice(
                [20, 20, 8],
                Vec3::repeat(0.00505),
                0.00995,
                r,
                0.2,
                &mut rng,
            ))
            .unwrap_err();
        w.particles.overlap_tolerance = 1e-4;
        let mut specs = lattice(
            [20, 20, 8],
            Vec3::repeat(0.00505),
            0.00995,
            r,
            0.2,
            &mut rng,
        );
        specs[1234].fixed = true;
        let fixed_position = specs[1234].position;
        w.particles.add_spheres(&specs).unwrap();
        assert!(w.contacts.pair_count() == 0);
        if one_run {
            let report = w.run(steps).unwrap();
            assert_eq!(report.steps, steps);
            assert!(report.rebuilds > 2, "rebuilds: {}", report.rebuilds);
        } else {
            for _ in 0..steps {
                w.step().unwrap();
            }
        }
        assert!(
            w.contacts.pair_count() > 4 * 1024,
            "enough pairs for several parallel chunks"
        );
        let p = &w.particles;
        let fixed = p.flags().iter().position(|f| f.is_fixed()).unwrap();
        assert_eq!(p.positions()[fixed], fixed_position);
        (
            p.ids().to_vec(),
            p.positions().to_vec(),
            p.velocities().to_vec(),
            p.angular_velocities().to_vec(),
            p.orientations().to_vec(),
            w.energy().dissipated,
            w.clock.time(),
        )
    })
}

fn assert_same_bits(a: &BoxState, b: &BoxState) {
    assert_eq!(a.0, b.0);
    assert_eq!(a.1, b.1);
    assert_eq!(a.2, b.2);
    assert_eq!(a.3, b.3);
    assert_eq!(a.4, b.4);
    assert_eq!(a.5.to_bits(), b.5.to_bits());
    assert_eq!(a.6.to_bits(), b.6.to_bits());
}

#[test]
fn one_and_two_threads_give_identical_bits() {
    let one = dense_box(1, 300, true);
    let two = dense_box(2, 300, true);
    assert!(one.5 > 0.0);
    assert_same_bits(&one, &two);
}

/// `DemWorld::run` fuses each step's drift into the previous step's force gather; it must not
/// change a bit against stepping one at a time (rebuilds by particles and by the moving lid, a
/// fixed sphere, periodic images, rolling resistance, orientations).
#[test]
fn a_run_of_many_steps_gives_the_bits_of_single_steps() {
    let single = dense_box(2, 300, false);
    let run = dense_box(2, 300, true);
    assert!(single.5 > 0.0);
    assert_relative_eq!(single.6, 300.0 * 2e-5, max_relative = 1e-12);
    assert_same_bits(&single, &run);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Every contact acts equally and oppositely on its two bodies: the forces sum to zero
    /// exactly and the torques balance the moment of the pair force.
    #[test]
    fn newtons_third_law_per_contact(
        separation in 0.0190..0.01999f64,
        theta in 0.0..std::f64::consts::PI,
        phi in 0.0..std::f64::consts::TAU,
        v in prop::array::uniform3(-1.0..1.0f64),
        omega in prop::array::uniform3(-50.0..50.0f64),
        radius_ratio in 0.7..1.3f64,
        friction in 0.0..1.0f64,
        rolling in 0.0..0.3f64,
        restitution in 0.2..1.0f64,
    ) {
        let params = DemParams { dt: 1e-6, gravity: Vec3::zeros(), skin: 0.001, ..Default::default() };
        let model = WithRolling { model: HertzMindlin::default(), rolling: ElasticPlasticRolling::new(0.3).unwrap() };
        let mut w = new_world(model, material(1e7, restitution, friction, rolling), params);
        w.particles.overlap_tolerance = 1.0;
        let direction = Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
        let (r0, r1) = (0.01, 0.01 * radius_ratio);
        let spec = |position, velocity: Vec3, angular: Vec3, radius| SphereSpec {
            position, velocity, angular_velocity: angular, radius, density: 1000.0, ..Default::default()
        };
        w.particles.add_spheres(&[
            spec(Vec3::zeros(), Vec3::from(v), Vec3::from(omega), r0),
            spec(direction * separation * (r0 + r1) / 0.02, -Vec3::from(v), Vec3::from(omega) * 0.5, r1),
        ]).unwrap();
        for _ in 0..5 {
            w.step().unwrap();
            let p = &w.particles;
            prop_assert_eq!(p.forces()[0] + p.forces()[1], Vec3::zeros());
            let moment = (p.positions()[0] - p.positions()[1]).cross(&p.forces()[0]) + p.torques()[0] + p.torques()[1];
            let scale = p.forces()[0].norm() * 0.02 + p.torques()[0].norm() + 1e-30;
            prop_assert!(moment.norm() <= 1e-12 * scale, "moment {} scale {}", moment, scale);
        }
    }
}

#[test]
fn non_finite_state_is_an_error_naming_the_particle() {
    let params = DemParams {
        gravity: Vec3::zeros(),
        ..Default::default()
    };
    let mut w = new_world(
        HertzMindlin::default(),
        material(1e7, 0.5, 0.5, 0.0),
        params,
    );
    let mut rng = Rng::seed_from_u64(1);
    w.particles
        .add_spheres(&lattice(
            [3, 1, 1],
            Vec3::zeros(),
            0.03,
            0.01,
            0.1,
            &mut rng,
        ))
        .unwrap();
    w.run(3).unwrap();
    let k = w.particles.index_of(1).unwrap();
    w.particles.external_forces_mut()[k] = Vec3::new(0.0, Real::NAN, 0.0);
    let err = w.step().unwrap_err();
    assert!(
        matches!(
            &err,
            xdem_dynamics::DemError::Core(xdem_core::CoreError::NonFinite {
                location: xdem_core::Location::Particle(1),
                ..
            })
        ),
        "{err}"
    );
}

#[test]
fn contact_history_is_carried_across_rebuilds_and_resorts() {
    // The same frictional, rolling-resistant packing with a tiny skin (rebuilds and re-sorts
    // every few steps) and a large one (hardly any): if the tangential and rolling springs were
    // lost at rebuilds, the trajectories would part by far more than rounding.
    let run = |skin: Real| {
        let params = DemParams {
            dt: 2e-5,
            gravity: Vec3::new(0.0, 0.0, -9.81),
            skin,
            ..Default::default()
        };
        let model = WithRolling {
            model: HertzMindlin::default(),
            rolling: ElasticPlasticRolling::new(0.3).unwrap(),
        };
        let mut w = new_world(model, material(1e7, 0.5, 0.8, 0.2), params);
        w.walls = box_walls(Vec3::new(0.05, 0.05, 0.2));
        let mut rng = Rng::seed_from_u64(8);
        w.particles
            .add_spheres(&lattice(
                [4, 4, 4],
                Vec3::repeat(0.006),
                0.0101,
                0.005,
                0.3,
                &mut rng,
            ))
            .unwrap();
        w.run(3000).unwrap();
        let mut state: Vec<(u64, Vec3, Vec3)> = (0..w.particles.len())
            .map(|k| {
                (
                    w.particles.ids()[k],
                    w.particles.positions()[k],
                    w.particles.angular_velocities()[k],
                )
            })
            .collect();
        state.sort_by_key(|s| s.0);
        (
            state,
            w.pipeline.stats.rebuilds,
            w.particles.layout_version(),
        )
    };
    let (fine, fine_rebuilds, fine_layouts) = run(1e-5);
    let (coarse, coarse_rebuilds, _) = run(4e-3);
    println!("rebuilds: {fine_rebuilds} (layout changes {fine_layouts}) vs {coarse_rebuilds}");
    assert!(fine_rebuilds > 50 && fine_layouts > 5 && coarse_rebuilds < fine_rebuilds / 5);
    let worst = fine
        .iter()
        .zip(&coarse)
        .map(|(a, b)| (a.1 - b.1).norm())
        .fold(0.0, Real::max);
    let worst_spin = fine
        .iter()
        .zip(&coarse)
        .map(|(a, b)| (a.2 - b.2).norm())
        .fold(0.0, Real::max);
    println!("largest position difference {worst:.3e} m, spin difference {worst_spin:.3e} rad/s");
    assert!(
        worst < 1e-9 && worst_spin < 1e-5,
        "{worst} m, {worst_spin} rad/s"
    );
}
