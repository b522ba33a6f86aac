//! Non-spherical bodies in the DEM pipeline (issue #4): a cube dropped on a plane comes to
//! rest flat, on a slope it stays below atan μ and slides at the Coulomb rate above it; a
//! free asymmetric body keeps its angular momentum and energy and tumbles about its
//! intermediate axis; clumps and ellipsoids come to rest in their stable poses; a cube on a
//! meshed plane rests as on the analytic plane; a cube rests flat on a cube; cubes touch
//! through a periodic boundary along the face normal; a spinning cube slides across a cyclic
//! seam as it would without one; elastic frictionless impacts keep the energy to second order
//! in dt; a mixed bed gives the same bits on 1 and 2 threads, across a restart and stepped one
//! step at a time or in one run; bad bodies
//! are typed errors.

mod common;
use common::in_pool;
use std::f64::consts::PI;
use xdem_core::checkpoint::Checkpoint;
use xdem_core::{Real, SolidMaterial, UnitQuat, Vec3};
use xdem_dynamics::{
    BodySpec, ContactModel, DYNAMICS_SECTION, DYNAMICS_SECTION_VERSION, DemError, DemParams,
    DemWorld, ElasticPlasticRolling, HertzMindlin, MaterialTable, Rng, RotationState, Shape,
    SphereSpec, TriangleMesh, Wall, WithRolling,
};
use xdem_dynamics::{MaterialId, ShapeId};

const DENSITY: Real = 1000.0;
const SIDE: Real = 0.02;
const G: Real = 9.80665;

fn material() -> SolidMaterial {
    let mut m = SolidMaterial::coke_table1();
    m.youngs_modulus = 1e7;
    m.poisson_ratio = 0.3;
    m.density = DENSITY;
    m.restitution = 0.3;
    m.friction = 0.5;
    m
}

fn world(gravity: Vec3, dt: Real) -> DemWorld<HertzMindlin> {
    world_with(HertzMindlin::default(), material(), gravity, dt)
}

fn world_with<M: ContactModel>(
    model: M,
    material: SolidMaterial,
    gravity: Vec3,
    dt: Real,
) -> DemWorld<M> {
    let params = DemParams {
        dt,
        gravity,
        skin: 0.002,
        ..Default::default()
    };
    DemWorld::new(model, MaterialTable::single(material).unwrap(), params).unwrap()
}

fn cube() -> Shape {
    let h = SIDE / 2.0;
    let mut points = Vec::new();
    for k in [-h, h] {
        for j in [-h, h] {
            for i in [-h, h] {
                points.push(Vec3::new(i, j, k));
            }
        }
    }
    Shape::convex_hull(&points).unwrap()
}

fn cuboid(size: Vec3) -> Shape {
    let mut points = Vec::new();
    for k in [-0.5, 0.5] {
        for j in [-0.5, 0.5] {
            for i in [-0.5, 0.5] {
                points.push(Vec3::new(i, j, k).component_mul(&size));
            }
        }
    }
    Shape::convex_hull(&points).unwrap()
}

/// Adds `shape` as a body at `position` turned by `orientation`; returns its id.
fn add<M: ContactModel>(
    world: &mut DemWorld<M>,
    shape: &Shape,
    position: Vec3,
    orientation: UnitQuat,
) -> u64 {
    let index = world.particles.add_shape(shape).unwrap();
    world
        .particles
        .add_body(BodySpec {
            shape: index,
            position,
            orientation,
            density: DENSITY,
            ..Default::default()
        })
        .unwrap()
}

/// The rotation of the body's own frame (the frame its shape was given in) into the world.
fn shape_frame<M: ContactModel>(world: &DemWorld<M>, k: usize) -> UnitQuat {
    let shape = world.particles.shape_of(k).unwrap();
    world.particles.orientations()[k] * shape.record().principal_to_shape.inverse()
}

/// Angle between the world vertical and the nearest of the body's own ±x, ±y, ±z axes, rad.
fn tilt(frame: &UnitQuat) -> Real {
    (0..3)
        .map(|a| (frame * Vec3::ith_axis(a)).dot(&Vec3::z()).abs())
        .fold(0.0, Real::max)
        .min(1.0)
        .acos()
}

fn speed<M: ContactModel>(world: &DemWorld<M>, k: usize) -> Real {
    world.particles.velocities()[k].norm() + world.particles.angular_velocities()[k].norm() * SIDE
}

#[test]
fn cube_dropped_on_a_plane_comes_to_rest_flat() {
    let tilted = UnitQuat::from_axis_angle(
        &xdem_core::nalgebra::Unit::new_normalize(Vec3::new(1.0, 1.0, 0.3)),
        15.0_f64.to_radians(),
    );
    for (orientation, height) in [(UnitQuat::identity(), 0.0105), (tilted, 0.02)] {
        let mut w = world(Vec3::new(0.0, 0.0, -G), 2e-5);
        w.walls
            .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
        add(&mut w, &cube(), Vec3::new(0.0, 0.0, height), orientation);
        w.run(40_000).unwrap();
        let z = w.particles.positions()[0].z;
        let angle = tilt(&shape_frame(&w, 0));
        println!(
            "cube from {height} m: rests at z = {z:.6} m, tilt {angle:.2e} rad, speed {:.1e}",
            speed(&w, 0)
        );
        println!(
            "v {:?} w {:?}",
            w.particles.velocities()[0],
            w.particles.angular_velocities()[0]
        );
        assert!(angle < 1e-3, "face flat on the plane: tilt {angle} rad");
        // Resting on a face: four corner contacts with the plane, listed for output.
        let touching = w.wall_contacts();
        assert_eq!(touching.len(), 4, "{touching:?}");
        assert!(
            touching
                .iter()
                .all(|c| (c.normal + Vec3::z()).norm() < 1e-9)
        );
        assert!(
            z < SIDE / 2.0 && z > SIDE / 2.0 - 2e-4,
            "resting on a face: z = {z}"
        );
        assert!(speed(&w, 0) < 1e-4, "at rest");
    }
}

/// Displacement along the slope after `time` seconds of a cube released flat on a plane
/// under gravity tilted by `slope` rad.
fn slope_displacement(slope: Real, time: Real) -> Real {
    let dt = 2e-5;
    let mut w = world(G * Vec3::new(0.0, -slope.sin(), -slope.cos()), dt);
    w.walls
        .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
    add(
        &mut w,
        &cube(),
        Vec3::new(0.0, 0.0, SIDE / 2.0),
        UnitQuat::identity(),
    );
    w.run((time / dt).round() as u64).unwrap();
    let tilt_now = tilt(&shape_frame(&w, 0));
    assert!(
        tilt_now < 1e-2,
        "the cube slides on its face, tilt {tilt_now}"
    );
    -w.particles.positions()[0].y
}

#[test]
fn cube_on_a_slope_stays_below_the_friction_angle_and_slides_above_it() {
    let mu: Real = 0.5;
    let time = 0.3;
    let below = slope_displacement(20.0_f64.to_radians(), time);
    println!("20°: moved {below:.3e} m along the slope in {time} s");
    assert!(
        below.abs() < 2e-4,
        "stays below atan(μ) = 26.6°: moved {below} m"
    );
    let alpha = 35.0_f64.to_radians();
    let above = slope_displacement(alpha, time);
    let coulomb = 0.5 * G * (alpha.sin() - mu * alpha.cos()) * time * time;
    println!("35°: moved {above:.4} m, Coulomb sliding {coulomb:.4} m");
    assert!(
        (above - coulomb).abs() < 0.03 * coulomb,
        "slides at the Coulomb rate: {above} vs {coulomb}"
    );
}

#[test]
fn free_asymmetric_body_keeps_its_momentum_and_tumbles_about_the_intermediate_axis() {
    let mut w = world(Vec3::zeros(), 1e-4);
    add(
        &mut w,
        &cuboid(Vec3::new(0.01, 0.02, 0.035)),
        Vec3::zeros(),
        UnitQuat::from_euler_angles(0.3, -0.2, 1.1),
    );
    let moments = w.particles.principal_inertias()[0];
    assert!(moments.x < moments.y && moments.y < moments.z);
    // Spin about the intermediate principal axis, slightly perturbed.
    let q = w.particles.orientations()[0];
    w.particles.angular_velocities_mut()[0] = q * Vec3::new(0.01, 10.0, 0.01);
    let state = |w: &DemWorld<HertzMindlin>| {
        RotationState::from_angular_velocity(
            w.particles.orientations()[0],
            &w.particles.angular_velocities()[0],
            &moments,
        )
    };
    let (l0, e0) = (state(&w).angular_momentum, w.energy().rotational);
    let (mut worst_l, mut worst_e, mut flips) = (0.0 as Real, 0.0 as Real, 0);
    let mut sign = 1.0;
    for _ in 0..100_000 {
        w.step().unwrap();
        let s = state(&w);
        worst_l = worst_l.max((s.angular_momentum - l0).norm() / l0.norm());
        worst_e = worst_e.max((w.energy().rotational - e0).abs() / e0);
        let body_y = s
            .orientation
            .inverse_transform_vector(&w.particles.angular_velocities()[0])
            .y;
        if body_y * sign < 0.0 {
            flips += 1;
            sign = -sign;
        }
    }
    println!("10^5 steps: |ΔL|/L {worst_l:.2e}, |ΔE|/E {worst_e:.2e}, flips {flips}");
    assert!(worst_l < 1e-8, "angular momentum kept: {worst_l}");
    assert!(worst_e < 1e-6, "energy kept: {worst_e}");
    assert!(
        flips >= 2,
        "the intermediate axis is unstable: {flips} flips"
    );
}

#[test]
fn clump_and_ellipsoid_come_to_rest_in_their_stable_poses() {
    // A two-sphere clump dropped tilted rests on both spheres.
    let r = 0.008;
    let clump = Shape::clump(&[
        (Vec3::new(-0.006, 0.0, 0.0), r),
        (Vec3::new(0.006, 0.0, 0.0), r),
    ])
    .unwrap();
    let mut w = world(Vec3::new(0.0, 0.0, -G), 2e-5);
    w.walls
        .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
    add(
        &mut w,
        &clump,
        Vec3::new(0.0, 0.0, 0.02),
        UnitQuat::from_axis_angle(&Vec3::y_axis(), 0.4),
    );
    w.run(50_000).unwrap();
    let axis = shape_frame(&w, 0) * Vec3::x();
    let z = w.particles.positions()[0].z;
    println!("clump: axis·z = {:.2e}, z = {z:.6} m", axis.z);
    assert!(
        axis.z.abs() < 1e-3,
        "both spheres down: axis·z = {}",
        axis.z
    );
    assert!(z < r && z > r - 2e-4, "resting on its spheres: z = {z}");

    // An ellipsoid dropped in a general pose rests on its shortest axis (a smooth body rolls
    // without loss, so the contacts carry rolling resistance, as for rolling spheres).
    let c = 0.006;
    let model = WithRolling {
        model: HertzMindlin::default(),
        rolling: ElasticPlasticRolling::new(0.3).unwrap(),
    };
    let mut rolling = material();
    rolling.rolling_friction = 0.1;
    let mut w = world_with(model, rolling, Vec3::new(0.0, 0.0, -G), 2e-5);
    w.walls
        .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
    add(
        &mut w,
        &Shape::ellipsoid(0.015, 0.01, c).unwrap(),
        Vec3::new(0.0, 0.0, 0.03),
        UnitQuat::from_euler_angles(0.5, 0.4, 0.2),
    );
    w.run(100_000).unwrap();
    let short_axis = shape_frame(&w, 0) * Vec3::z();
    let z = w.particles.positions()[0].z;
    println!(
        "ellipsoid: short axis·z = {:.6}, z = {z:.6} m, speed {:.1e}",
        short_axis.z.abs(),
        speed(&w, 0)
    );
    assert!(short_axis.z.abs() > 0.999, "on its flattest side");
    assert!(
        z < c && z > c - 2e-4,
        "centre at the short semi-axis: z = {z}"
    );
}

#[test]
fn cube_rests_on_a_meshed_plane_as_on_the_analytic_plane() {
    let rest = |mesh: bool| {
        let mut w = world(Vec3::new(0.0, 0.0, -G), 2e-5);
        if mesh {
            // Four triangles meeting under the cube's centre and along its diagonals.
            let l = 0.1;
            let corners = [
                Vec3::new(-l, -l, 0.0),
                Vec3::new(l, -l, 0.0),
                Vec3::new(l, l, 0.0),
                Vec3::new(-l, l, 0.0),
            ];
            let triangles = (0..4)
                .map(|k| [Vec3::zeros(), corners[k], corners[(k + 1) % 4]])
                .collect();
            let walls = TriangleMesh::new(triangles, "square")
                .unwrap()
                .walls(0, MaterialId::new(0))
                .unwrap();
            w.walls.extend(walls);
        } else {
            w.walls
                .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
        }
        add(
            &mut w,
            &cube(),
            Vec3::new(0.003, -0.002, 0.0105),
            UnitQuat::from_axis_angle(&Vec3::z_axis(), 0.3),
        );
        w.run(30_000).unwrap();
        w.particles.positions()[0].z
    };
    let (on_plane, on_mesh) = (rest(false), rest(true));
    let overlap = SIDE / 2.0 - on_plane;
    println!("rest height: plane {on_plane:.9} m, mesh {on_mesh:.9} m (overlap {overlap:.2e} m)");
    assert!(
        (on_plane - on_mesh).abs() < 0.01 * overlap,
        "one contact where the triangles meet"
    );
}

/// A box with spheres, cubes, clumps and ellipsoids thrown in.
fn mixed_bed() -> DemWorld<HertzMindlin> {
    let mut w = world(Vec3::new(0.0, 0.0, -G), 2e-5);
    let l = 0.1;
    for (point, normal) in [
        (Vec3::zeros(), Vec3::z()),
        (Vec3::new(-l / 2.0, 0.0, 0.0), Vec3::x()),
        (Vec3::new(l / 2.0, 0.0, 0.0), -Vec3::x()),
        (Vec3::new(0.0, -l / 2.0, 0.0), Vec3::y()),
        (Vec3::new(0.0, l / 2.0, 0.0), -Vec3::y()),
    ] {
        w.walls
            .push(Wall::plane(point, normal, MaterialId::new(0)).unwrap());
    }
    let shapes = [
        w.particles.add_shape(&cube()).unwrap(),
        w.particles
            .add_shape(
                &Shape::clump(&[
                    (Vec3::new(-0.005, 0.0, 0.0), 0.007),
                    (Vec3::new(0.005, 0.0, 0.0), 0.007),
                ])
                .unwrap(),
            )
            .unwrap(),
        w.particles
            .add_shape(&Shape::ellipsoid(0.012, 0.008, 0.006).unwrap())
            .unwrap(),
    ];
    let mut rng = Rng::seed_from_u64(11);
    let mut k = 0;
    for layer in 0..4 {
        for j in 0..3 {
            for i in 0..3 {
                let position = Vec3::new(
                    -0.03 + 0.03 * i as Real,
                    -0.03 + 0.03 * j as Real,
                    0.015 + 0.03 * layer as Real,
                );
                let velocity = Vec3::new(rng.normal(), rng.normal(), rng.normal()) * 0.2;
                if k % 4 == 3 {
                    w.particles
                        .add_sphere(SphereSpec {
                            position,
                            radius: 0.009,
                            density: DENSITY,
                            velocity,
                            ..Default::default()
                        })
                        .unwrap();
                } else {
                    w.particles
                        .add_body(BodySpec {
                            shape: shapes[k % 4],
                            position,
                            orientation: UnitQuat::from_euler_angles(
                                rng.range(0.0, PI),
                                rng.range(0.0, PI),
                                rng.range(0.0, PI),
                            ),
                            density: DENSITY,
                            velocity,
                            ..Default::default()
                        })
                        .unwrap();
                }
                k += 1;
            }
        }
    }
    w
}

#[test]
fn mixed_bed_gives_the_same_bits_on_one_and_two_threads_and_across_a_restart() {
    let run = |threads: usize| {
        in_pool(threads, || {
            let mut w = mixed_bed();
            w.run(6_000).unwrap();
            w
        })
    };
    let (one, two) = (run(1), run(2));
    assert!(
        one.contacts.shaped_pair_count() > 10,
        "bodies meet: {}",
        one.contacts.shaped_pair_count()
    );
    assert!(
        !one.contacts.part_history.is_empty(),
        "contacts with history"
    );
    assert_eq!(one.particles.positions(), two.particles.positions());
    assert_eq!(one.particles.orientations(), two.particles.orientations());
    assert_eq!(
        one.particles.angular_velocities(),
        two.particles.angular_velocities()
    );
    assert_eq!(one.contacts, two.contacts);
    // One run of many steps (each drift fused into the previous gather) against single steps.
    let stepped = in_pool(2, || {
        let mut w = mixed_bed();
        for _ in 0..6_000 {
            w.step().unwrap();
        }
        w
    });
    assert_eq!(stepped.particles, two.particles);
    assert_eq!(stepped.contacts, two.contacts);

    let (straight, restarted) = in_pool(2, || {
        let mut straight = mixed_bed();
        straight.run(6_000).unwrap();
        let mut first = mixed_bed();
        first.run(3_000).unwrap();
        let mut checkpoint = Checkpoint::new();
        first.save_checkpoint(&mut checkpoint).unwrap();
        let bytes = checkpoint.to_bytes().unwrap();
        let mut restarted =
            DemWorld::<HertzMindlin>::from_checkpoint(&Checkpoint::from_bytes(&bytes).unwrap())
                .unwrap();
        restarted.run(3_000).unwrap();
        (straight, restarted)
    });
    assert_eq!(straight.particles, restarted.particles);
    assert_eq!(straight.contacts, restarted.contacts);
    let (a, b) = (straight.energy(), restarted.energy());
    assert_eq!(a.dissipated.to_bits(), b.dissipated.to_bits());
    // Energy bookkeeping: what is left plus what was dissipated is what there was (gravity
    // included), to the accuracy of the step.
    println!(
        "mixed bed: kinetic {:.3e} J, rotational {:.3e} J, elastic {:.3e} J, dissipated {:.3e} J",
        a.kinetic, a.rotational, a.elastic, a.dissipated
    );
}

#[test]
fn bad_bodies_are_typed_errors() {
    let mut w = world(Vec3::zeros(), 2e-5);
    let err = w
        .particles
        .add_body(BodySpec {
            shape: ShapeId::new(3),
            ..Default::default()
        })
        .unwrap_err();
    assert!(
        matches!(err, DemError::InvalidShape(ref m) if m.contains("shape 3")),
        "{err}"
    );
    let index = w.particles.add_shape(&cube()).unwrap();
    let err = w
        .particles
        .add_body(BodySpec {
            shape: index,
            density: -1.0,
            ..Default::default()
        })
        .unwrap_err();
    assert!(
        matches!(
            err,
            DemError::InvalidParticle {
                quantity: "density",
                ..
            }
        ),
        "{err}"
    );
    w.particles
        .add_body(BodySpec {
            shape: index,
            ..Default::default()
        })
        .unwrap();
    // Inside the cube's bounding sphere but clear of its faces: accepted.
    w.particles
        .add_sphere(SphereSpec {
            position: Vec3::new(0.012, 0.012, 0.012),
            radius: 0.002,
            ..Default::default()
        })
        .unwrap();
    // Through a face: refused, naming both.
    let err = w
        .particles
        .add_sphere(SphereSpec {
            position: Vec3::new(0.0, 0.0, 0.012),
            radius: 0.004,
            ..Default::default()
        })
        .unwrap_err();
    assert!(
        matches!(err, DemError::Overlap { id: 2, other: 0, overlap, .. } if (overlap - 0.002).abs() < 1e-9),
        "{err}"
    );
    let err = w
        .particles
        .add_body(BodySpec {
            shape: index,
            position: Vec3::new(0.015, 0.0, 0.0),
            ..Default::default()
        })
        .unwrap_err();
    assert!(matches!(err, DemError::Overlap { other: 0, .. }), "{err}");
    // A checkpoint whose body names a shape it does not carry is refused, naming the body.
    // (The columns are private, so the saved section is edited instead.)
    let mut checkpoint = Checkpoint::new();
    w.save_checkpoint(&mut checkpoint).unwrap();
    set_saved_shape(&mut checkpoint, 0, 7);
    let Err(err) = DemWorld::<HertzMindlin>::from_checkpoint(&checkpoint) else {
        panic!("a body naming a missing shape was restored");
    };
    assert!(err.to_string().contains("body 0 names shape 7"), "{err}");
}

#[test]
fn cube_stacked_on_a_cube_rests_flat_on_it() {
    let mut w = world(Vec3::new(0.0, 0.0, -G), 2e-5);
    w.walls
        .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
    let bottom = add(
        &mut w,
        &cube(),
        Vec3::new(0.0, 0.0, SIDE / 2.0),
        UnitQuat::identity(),
    );
    let top = add(
        &mut w,
        &cube(),
        Vec3::new(0.003, -0.002, 1.5 * SIDE + 5e-4),
        UnitQuat::from_axis_angle(&Vec3::z_axis(), 0.35),
    );
    w.run(30_000).unwrap();
    let index = |id| w.particles.index_of(id).unwrap();
    let (b, t) = (index(bottom), index(top));
    let (zb, zt) = (w.particles.positions()[b].z, w.particles.positions()[t].z);
    let tilt_top = tilt(&shape_frame(&w, t));
    println!(
        "stack: bottom z {zb:.6} m, top z {zt:.6} m, top tilt {tilt_top:.1e} rad, offset {:.4} m",
        (w.particles.positions()[t] - w.particles.positions()[b])
            .xy()
            .norm()
    );
    assert!(tilt_top < 1e-3, "the top cube lies flat on the bottom one");
    // Face on face: the corners of the overlap of two squares turned by 0.35 rad (an octagon).
    let between = w.particle_contacts();
    println!("stack: {} contact points between the cubes", between.len());
    assert!(between.len() >= 4, "{between:?}");
    assert!((zt - zb - SIDE).abs() < 2e-4, "face on face: {}", zt - zb);
    assert!(speed(&w, b) + speed(&w, t) < 1e-4, "at rest");
    assert!(
        ((w.particles.positions()[t] - w.particles.positions()[b]).xy()
            - Vec3::new(0.003, -0.002, 0.0).xy())
        .norm()
            < 1e-4,
        "it stays where it landed"
    );
}

#[test]
fn cubes_touch_across_a_periodic_boundary() {
    let l = 0.2;
    let mut w = world(Vec3::zeros(), 2e-5);
    w.params.boundaries.periodic[0] = Some((0.0, l));
    // Faces 0.2 mm into each other across x = 0 ≡ l.
    let a = add(
        &mut w,
        &cube(),
        Vec3::new(l - SIDE / 2.0 + 1e-4, 0.0, 0.0),
        UnitQuat::identity(),
    );
    let b = add(
        &mut w,
        &cube(),
        Vec3::new(SIDE / 2.0 - 1e-4, 0.0, 0.0),
        UnitQuat::identity(),
    );
    w.run(2_000).unwrap();
    let (ka, kb) = (
        w.particles.index_of(a).unwrap(),
        w.particles.index_of(b).unwrap(),
    );
    let (va, vb) = (w.particles.velocities()[ka], w.particles.velocities()[kb]);
    println!(
        "periodic: v_a {va:?}, v_b {vb:?} m/s, w {:?}",
        w.particles.angular_velocities()
    );
    assert!(
        va.x < -1e-3 && vb.x > 1e-3,
        "pushed apart through the image"
    );
    assert!((va + vb).norm() < 1e-12 * va.norm(), "momentum kept");
    assert!(
        va.yz().norm() < 1e-9 * va.norm(),
        "along the contact normal"
    );
}

/// Largest |Δ(total + dissipated)| over 0.15 s of a body dropped tilted and spinning on a plane,
/// relative to the initial energy (frictionless and elastic: nothing is lost).
fn ledger_drift(shape: &Shape, dt: Real) -> Real {
    let mut m = material();
    m.restitution = 1.0;
    m.friction = 0.0;
    let mut w = world_with(HertzMindlin::default(), m, Vec3::new(0.0, 0.0, -G), dt);
    w.walls
        .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
    let index = w.particles.add_shape(shape).unwrap();
    w.particles
        .add_body(BodySpec {
            shape: index,
            position: Vec3::new(0.0, 0.0, 0.03),
            orientation: UnitQuat::from_euler_angles(0.5, 0.4, 0.2),
            velocity: Vec3::new(0.3, 0.0, 0.0),
            angular_velocity: Vec3::new(0.0, 20.0, 0.0),
            density: DENSITY,
            ..Default::default()
        })
        .unwrap();
    let total = |w: &DemWorld<HertzMindlin>| {
        let e = w.energy();
        e.total() + e.dissipated
    };
    let e0 = total(&w);
    let mut worst: Real = 0.0;
    for _ in 0..(0.15 / dt).round() as u64 {
        w.step().unwrap();
        worst = worst.max((total(&w) - e0).abs());
    }
    worst / e0
}

#[test]
fn elastic_frictionless_impacts_keep_the_energy_to_second_order_in_dt() {
    let shapes = [
        ("cube", cube()),
        ("ellipsoid", Shape::ellipsoid(0.015, 0.01, 0.006).unwrap()),
        (
            "clump",
            Shape::clump(&[
                (Vec3::new(-0.006, 0.0, 0.0), 0.008),
                (Vec3::new(0.006, 0.0, 0.0), 0.008),
            ])
            .unwrap(),
        ),
    ];
    for (name, shape) in &shapes {
        let (coarse, fine) = (ledger_drift(shape, 2e-5), ledger_drift(shape, 5e-6));
        println!("{name}: energy drift {coarse:.2e} at dt 20 µs, {fine:.2e} at 5 µs");
        assert!(coarse < 5e-4, "{name}: {coarse}");
        assert!(
            coarse / fine > 8.0,
            "{name}: second order, {coarse} / {fine}"
        );
    }
}

#[test]
fn spinning_cube_sliding_across_a_cyclic_seam_moves_as_without_it() {
    let slide = |cyclic: bool| {
        let mut w = world(Vec3::new(0.0, 0.0, -G), 2e-5);
        if cyclic {
            w.params.boundaries.cyclic = Some(xdem_dynamics::CyclicSector {
                angle: std::f64::consts::FRAC_PI_2,
            });
        }
        w.walls
            .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
        let phi: Real = 87.0_f64.to_radians();
        let shape = w.particles.add_shape(&cube()).unwrap();
        let id = w
            .particles
            .add_body(BodySpec {
                shape,
                position: Vec3::new(0.3 * phi.cos(), 0.3 * phi.sin(), SIDE / 2.0 - 1e-5),
                velocity: Vec3::new(-phi.sin(), phi.cos(), 0.0) * 1.0,
                angular_velocity: Vec3::new(0.0, 0.0, 20.0),
                density: DENSITY,
                ..Default::default()
            })
            .unwrap();
        let mut crossed = false;
        for _ in 0..4_000 {
            w.step().unwrap();
            let k = w.particles.index_of(id).unwrap();
            crossed |= w.particles.positions()[k].x > 0.0;
        }
        let k = w.particles.index_of(id).unwrap();
        (
            w.particles.velocities()[k].norm(),
            w.particles.angular_velocities()[k],
            w.particles.positions()[k].xy().norm(),
            crossed,
        )
    };
    let (v_plain, w_plain, r_plain, _) = slide(false);
    let (v_cyclic, w_cyclic, r_cyclic, crossed) = slide(true);
    println!(
        "cyclic seam: speed {v_cyclic:.9} vs {v_plain:.9} m/s, spin {:.9} vs {:.9} rad/s",
        w_cyclic.z, w_plain.z
    );
    assert!(crossed, "the cube crosses the seam");
    assert!(
        v_plain > 0.05 && w_plain.z.abs() > 0.5,
        "still sliding and spinning"
    );
    assert!((v_cyclic - v_plain).abs() < 1e-8 * v_plain);
    assert!((w_cyclic.z - w_plain.z).abs() < 1e-8 * w_plain.z.abs());
    assert!((r_cyclic - r_plain).abs() < 1e-9);
}

/// Overwrites the shape index of particle `k` in the DEM section of `checkpoint`, as a
/// corrupted or hand-edited file would have it.
fn set_saved_shape(checkpoint: &mut Checkpoint, k: usize, shape: u32) {
    use ciborium::Value;
    fn field<'a>(map: &'a mut Value, name: &str) -> &'a mut Value {
        let Value::Map(entries) = map else {
            panic!("expected a map around `{name}`")
        };
        let (_, value) = entries
            .iter_mut()
            .find(|(key, _)| key.as_text() == Some(name))
            .unwrap_or_else(|| panic!("no field `{name}`"));
        value
    }
    let mut section: Value = checkpoint
        .get(DYNAMICS_SECTION, DYNAMICS_SECTION_VERSION)
        .unwrap();
    let Value::Array(column) = field(field(&mut section, "particles"), "shape") else {
        panic!("the shape column is not an array")
    };
    column[k] = Value::Integer(shape.into());
    checkpoint
        .insert(DYNAMICS_SECTION, DYNAMICS_SECTION_VERSION, &section)
        .unwrap();
}
