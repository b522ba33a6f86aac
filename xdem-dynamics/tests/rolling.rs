//! Rolling resistance: a sphere rolling without slip on a floor decelerates at
//! a = (5/7) μ_r g under a resisting torque μ_r R* |F_n| with R* = r and F_n = m g
//! (m a = −τ r/(I + m r²)·m, I = 2/5 m r²), for both the constant-directional-torque and the
//! elastic–plastic spring–dashpot laws (the spring is at its plastic limit while rolling).

use xdem_core::{Real, SolidMaterial, Vec3};
use xdem_dynamics::MaterialId;
use xdem_dynamics::{
    ConstantDirectionalTorque, ContactModel, DemParams, DemWorld, ElasticPlasticRolling,
    HertzMindlin, MaterialTable, SphereSpec, Wall, WithRolling,
};

const RADIUS: Real = 0.01;
const G: Real = 9.81;
const ROLLING_FRICTION: Real = 0.05;

/// Time for a sphere rolling at `v0` to stop.
fn stopping_time<M: ContactModel>(model: M, v0: Real) -> Real {
    let mut m = SolidMaterial::coke_table1();
    m.youngs_modulus = 5e7;
    m.density = 1000.0;
    m.restitution = 0.3;
    m.friction = 0.8;
    m.rolling_friction = ROLLING_FRICTION;
    let dt = 1e-5;
    let params = DemParams {
        dt,
        gravity: Vec3::new(0.0, 0.0, -G),
        skin: 0.001,
        ..Default::default()
    };
    let mut w = DemWorld::new(model, MaterialTable::single(m).unwrap(), params).unwrap();
    w.walls
        .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
    w.particles
        .add_sphere(SphereSpec {
            position: Vec3::new(0.0, 0.0, RADIUS),
            radius: RADIUS,
            density: 1000.0,
            ..Default::default()
        })
        .unwrap();
    // Come to rest on the floor first.
    w.run(5000).unwrap();
    let arm = w.particles.positions()[0].z;
    w.particles.velocities_mut()[0] = Vec3::new(v0, 0.0, 0.0);
    w.particles.angular_velocities_mut()[0] = Vec3::new(0.0, v0 / arm, 0.0);
    for step in 1..1_000_000 {
        w.step().unwrap();
        if w.particles.velocities()[0].x <= 0.0 {
            return step as Real * dt;
        }
    }
    panic!("did not stop");
}

fn check(label: &str, measured: Real, v0: Real) {
    let expected = v0 / (5.0 / 7.0 * ROLLING_FRICTION * G);
    let error = (measured - expected).abs() / expected;
    println!("{label}: stopped after {measured:.5} s, expected {expected:.5} s, error {error:.2e}");
    assert!(error < 1e-2, "{label}: {measured} vs {expected}");
}

#[test]
fn constant_directional_torque_decelerates_at_five_sevenths_mu_r_g() {
    let model = WithRolling {
        model: HertzMindlin::default(),
        rolling: ConstantDirectionalTorque,
    };
    check("CDT", stopping_time(model, 0.05), 0.05);
}

#[test]
fn elastic_plastic_rolling_decelerates_at_five_sevenths_mu_r_g() {
    let model = WithRolling {
        model: HertzMindlin::default(),
        rolling: ElasticPlasticRolling::new(0.3).unwrap(),
    };
    check("EPSD", stopping_time(model, 0.05), 0.05);
}

#[test]
fn without_rolling_resistance_the_sphere_keeps_rolling() {
    let model = HertzMindlin::default();
    let mut m = SolidMaterial::coke_table1();
    m.youngs_modulus = 5e7;
    m.density = 1000.0;
    m.friction = 0.8;
    let params = DemParams {
        gravity: Vec3::new(0.0, 0.0, -G),
        skin: 0.001,
        ..Default::default()
    };
    let mut w = DemWorld::new(model, MaterialTable::single(m).unwrap(), params).unwrap();
    w.walls
        .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
    w.particles
        .add_sphere(SphereSpec {
            position: Vec3::new(0.0, 0.0, RADIUS),
            radius: RADIUS,
            density: 1000.0,
            ..Default::default()
        })
        .unwrap();
    w.run(5000).unwrap();
    let arm = w.particles.positions()[0].z;
    w.particles.velocities_mut()[0] = Vec3::new(0.05, 0.0, 0.0);
    w.particles.angular_velocities_mut()[0] = Vec3::new(0.0, 0.05 / arm, 0.0);
    w.run(10_000).unwrap();
    assert!(
        (w.particles.velocities()[0].x - 0.05).abs() < 1e-3 * 0.05,
        "{}",
        w.particles.velocities()[0].x
    );
}

#[test]
fn contact_history_survives_a_restart_through_keyed_histories() {
    // Two runs of a sphere rolling against EPSD resistance: one straight through, one stopped
    // half way, its sets rebuilt from the particle state plus the keyed histories and a fresh
    // pipeline. Both must end on the same bits.
    use xdem_dynamics::{ContactSet, DemPipeline};
    let model = WithRolling {
        model: HertzMindlin::default(),
        rolling: ElasticPlasticRolling::new(0.3).unwrap(),
    };
    let mut m = SolidMaterial::coke_table1();
    m.youngs_modulus = 5e7;
    m.density = 1000.0;
    m.friction = 0.8;
    m.rolling_friction = ROLLING_FRICTION;
    let params = DemParams {
        gravity: Vec3::new(0.0, 0.0, -G),
        skin: 0.001,
        ..Default::default()
    };
    let make = || {
        let mut w =
            DemWorld::new(model, MaterialTable::single(m.clone()).unwrap(), params).unwrap();
        w.walls
            .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
        w.particles
            .add_sphere(SphereSpec {
                position: Vec3::new(0.0, 0.0, RADIUS),
                velocity: Vec3::new(0.05, 0.0, 0.0),
                radius: RADIUS,
                density: 1000.0,
                ..Default::default()
            })
            .unwrap();
        w
    };
    let mut straight = make();
    straight.run(4000).unwrap();
    let mut restarted = make();
    restarted.run(2000).unwrap();
    let ids = restarted.particles.ids().to_vec();
    let saved = (
        restarted.contacts.keyed_pair_history(&ids),
        restarted.contacts.keyed_wall_history(&ids),
    );
    assert!(
        !saved.1.is_empty(),
        "the wall contact has a history to carry"
    );
    restarted.contacts = ContactSet::restore(saved.0, saved.1);
    restarted.pipeline = DemPipeline::resuming();
    restarted.run(2000).unwrap();
    assert_eq!(
        straight.particles.positions(),
        restarted.particles.positions()
    );
    assert_eq!(
        straight.particles.angular_velocities(),
        restarted.particles.angular_velocities()
    );
}
