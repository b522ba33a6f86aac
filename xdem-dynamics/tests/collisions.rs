//! Binary collisions and wall impacts against validation-data §6a–6e: restitution, contact
//! duration, oblique impacts (sticking and sliding), energy bookkeeping.

use xdem_core::{Real, SolidMaterial, Vec3};
use xdem_dynamics::MaterialId;
use xdem_dynamics::timestep::hertz_max_overlap;
use xdem_dynamics::{
    ContactModel, DemParams, DemWorld, HertzMindlin, LinearSpringDashpot, MaterialTable,
    SphereSpec, TimeStepLimits, Wall,
};

const RADIUS: Real = 0.01;
const DENSITY: Real = 1050.0;

fn material(restitution: Real, friction: Real) -> SolidMaterial {
    material_with_modulus(restitution, friction, 5e7)
}

fn material_with_modulus(restitution: Real, friction: Real, youngs_modulus: Real) -> SolidMaterial {
    let mut m = SolidMaterial::coke_table1();
    m.youngs_modulus = youngs_modulus;
    m.poisson_ratio = 0.3;
    m.density = DENSITY;
    m.restitution = restitution;
    m.friction = friction;
    m
}

fn world<M: ContactModel>(model: M, restitution: Real, friction: Real, dt: Real) -> DemWorld<M> {
    world_with(model, material(restitution, friction), dt)
}

fn world_with<M: ContactModel>(model: M, material: SolidMaterial, dt: Real) -> DemWorld<M> {
    let params = DemParams {
        dt,
        gravity: Vec3::zeros(),
        skin: 0.002,
        time_step_limits: TimeStepLimits::default(),
        ..Default::default()
    };
    DemWorld::new(model, MaterialTable::single(material).unwrap(), params).unwrap()
}

fn sphere(position: Vec3, velocity: Vec3) -> SphereSpec {
    SphereSpec {
        position,
        velocity,
        radius: RADIUS,
        density: DENSITY,
        ..Default::default()
    }
}

/// Head-on collision of two equal spheres at closing speed `2 v`; returns (e, contact time).
fn binary_collision<M: ContactModel>(model: M, restitution: Real, dt: Real) -> (Real, Real) {
    let v = 0.5;
    let mut w = world(model, restitution, 0.0, dt);
    w.particles
        .add_spheres(&[
            sphere(Vec3::new(-RADIUS - 1e-4, 0.0, 0.0), Vec3::new(v, 0.0, 0.0)),
            sphere(Vec3::new(RADIUS + 1e-4, 0.0, 0.0), Vec3::new(-v, 0.0, 0.0)),
        ])
        .unwrap();
    let mut steps_in_contact = 0;
    let mut touched = false;
    for _ in 0..200_000 {
        w.step().unwrap();
        let gap = (w.particles.positions()[1] - w.particles.positions()[0]).norm() - 2.0 * RADIUS;
        if gap < 0.0 {
            touched = true;
            steps_in_contact += 1;
        } else if touched {
            break;
        }
    }
    assert!(touched);
    let i0 = w.particles.index_of(0).unwrap();
    let i1 = w.particles.index_of(1).unwrap();
    let separation = (w.particles.velocities()[i1] - w.particles.velocities()[i0]).x;
    (separation / (2.0 * v), steps_in_contact as Real * dt)
}

/// Normal impact on a plane wall at `v`; returns (e, contact time).
fn wall_impact<M: ContactModel>(model: M, restitution: Real, dt: Real) -> (Real, Real) {
    let v = 0.8;
    let mut w = world(model, restitution, 0.0, dt);
    w.walls
        .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
    w.particles
        .add_sphere(sphere(
            Vec3::new(0.0, 0.0, RADIUS + 1e-4),
            Vec3::new(0.0, 0.0, -v),
        ))
        .unwrap();
    let mut steps_in_contact = 0;
    let mut touched = false;
    for _ in 0..200_000 {
        w.step().unwrap();
        if w.particles.positions()[0].z < RADIUS {
            touched = true;
            steps_in_contact += 1;
        } else if touched {
            break;
        }
    }
    (
        w.particles.velocities()[0].z / v,
        steps_in_contact as Real * dt,
    )
}

fn assert_within(label: &str, measured: Real, expected: Real, tolerance: Real) {
    let error = (measured - expected).abs() / expected;
    println!(
        "{label}: measured {measured:.6}, expected {expected:.6}, error {:.3e}",
        error
    );
    assert!(
        error < tolerance,
        "{label}: measured {measured}, expected {expected}, error {error}"
    );
}

fn linear() -> LinearSpringDashpot {
    LinearSpringDashpot::new(2.0e4).unwrap()
}

#[test]
fn restitution_of_binary_collisions_and_wall_impacts() {
    for e in [0.3, 0.5, 0.9] {
        let (measured, _) = binary_collision(HertzMindlin::default(), e, 2e-6);
        assert_within(&format!("Hertz binary e={e}"), measured, e, 5e-3);
        let (measured, _) = wall_impact(HertzMindlin::default(), e, 2e-6);
        assert_within(&format!("Hertz wall e={e}"), measured, e, 5e-3);
        let (measured, _) = binary_collision(linear(), e, 2e-6);
        assert_within(&format!("linear binary e={e}"), measured, e, 5e-3);
        let (measured, _) = wall_impact(linear(), e, 2e-6);
        assert_within(&format!("linear wall e={e}"), measured, e, 5e-3);
    }
}

#[test]
fn hertz_contact_duration_matches_analytic() {
    // §6e: t_c = 2.94328 δ_max / v for an elastic impact.
    let dt = 1e-6;
    let (_, duration) = binary_collision(HertzMindlin::default(), 1.0, dt);
    let m = DENSITY * 4.0 / 3.0 * std::f64::consts::PI * RADIUS.powi(3);
    let pair = MaterialTable::single(material(1.0, 0.0)).unwrap();
    let y = pair
        .pair(MaterialId::new(0), MaterialId::new(0))
        .effective_youngs_modulus;
    let v = 1.0; // closing speed
    let expected = 2.94328 * hertz_max_overlap(0.5 * m, 0.5 * RADIUS, y, v) / v;
    assert_within("Hertz contact duration", duration, expected, 1e-2);
}

#[test]
fn linear_contact_duration_is_pi_over_damped_frequency() {
    // §6a: t_c = π/ω_d, ω_d = √(k/m* − (c/2m*)²).
    for e in [0.5, 0.9] {
        let dt = 1e-6;
        let model = linear();
        let (_, duration) = binary_collision(model, e, dt);
        let m = DENSITY * 4.0 / 3.0 * std::f64::consts::PI * RADIUS.powi(3);
        let m_eff = 0.5 * m;
        let k = model.normal_stiffness;
        let ln_e: Real = e.ln();
        let c =
            -2.0 * ln_e * (m_eff * k).sqrt() / (ln_e * ln_e + std::f64::consts::PI.powi(2)).sqrt();
        let omega_d = (k / m_eff - (c / (2.0 * m_eff)).powi(2)).sqrt();
        assert_within(
            &format!("linear contact duration e={e}"),
            duration,
            std::f64::consts::PI / omega_d,
            5e-3,
        );
    }
}

/// Oblique impact of a non-spinning sphere on a wall: incoming normal speed `vn`, tangential
/// speed `vt` along x. The material is stiff (E = 5 GPa, δ_max/R ≈ 0.2 %) so that the lever arm
/// R − δ of the friction force is R to 0.2 %, as rigid-body impact theory assumes.
/// Returns (vx', ωy', vz', compressive normal impulse per unit mass).
fn oblique_impact(
    vn: Real,
    vt: Real,
    friction: Real,
    restitution: Real,
) -> (Real, Real, Real, Real) {
    let dt = 1e-7;
    let model = HertzMindlin {
        tangential_damping_factor: if restitution < 1.0 { 1.0 } else { 0.0 },
    };
    let mut w = world_with(model, material_with_modulus(restitution, friction, 5e9), dt);
    w.walls
        .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
    w.particles
        .add_sphere(sphere(
            Vec3::new(0.0, 0.0, RADIUS + 1e-5),
            Vec3::new(vt, 0.0, -vn),
        ))
        .unwrap();
    let mut touched = false;
    let mut compressive_impulse = 0.0;
    for _ in 0..1_000_000 {
        w.step().unwrap();
        compressive_impulse += w.particles.forces()[0].z.max(0.0) * dt;
        if w.particles.positions()[0].z < RADIUS {
            touched = true;
        } else if touched {
            break;
        }
    }
    let p = &w.particles;
    (
        p.velocities()[0].x,
        p.angular_velocities()[0].y,
        p.velocities()[0].z,
        compressive_impulse / p.masses()[0],
    )
}

#[test]
fn oblique_impact_sliding_regime_follows_coulomb() {
    // Gross sliding (vt/vn > 7/2 μ (1+e)): the tangential impulse is μ times the compressive
    // normal impulse J_n⁺ = ∫max(F_n, 0) dt, Δv_t = −μ J_n⁺/m and ω' = 5/2 μ J_n⁺/(m R)
    // (rigid-body impact theory with Coulomb friction). Tsuji damping makes F_n slightly
    // attractive at the very end, which carries no friction; there Δv_n < J_n⁺/m.
    let (mu, vn, vt) = (0.3, 0.5, 2.0);
    let (vx, wy, vz, jn) = oblique_impact(vn, vt, mu, 0.5);
    let dvn = vz + vn;
    assert!(vt / vn > 3.5 * mu * 2.0);
    assert!(jn >= dvn && jn < 1.1 * dvn);
    assert_within("sliding tangential velocity change", vt - vx, mu * jn, 1e-2);
    assert_within("sliding spin", wy, 2.5 * mu * jn / RADIUS, 1e-2);
    // The contact point still slides forwards at the end.
    assert!(vx - wy * RADIUS > 0.0);
}

#[test]
fn oblique_impact_sticking_regime_conserves_energy_and_angular_momentum() {
    // Small incidence (vt/vn = 0.2 ≪ 7/2 μ (1+e) = 3.5): the contact sticks (apart from
    // micro-slip while F_n is small). With e = 1 and no tangential damping the tangential
    // spring returns its energy: the tangential kinetic energy ½vx² + ½(I/m)ω² is nearly
    // conserved, while the same impact with low friction slides and loses most of it. In both,
    // the angular momentum about the contact point, m R vx + I ω, is conserved (the contact
    // force acts at that point); the sphere leaves spinning forwards (ω_y > 0).
    let (mu, vn, vt) = (0.5, 0.5, 0.1);
    let tangential_energy =
        |vx: Real, wy: Real| 0.5 * vx * vx + 0.5 * 0.4 * RADIUS * RADIUS * wy * wy;
    let (vx, wy, _, jn) = oblique_impact(vn, vt, mu, 1.0);
    let stick_loss = 1.0 - tangential_energy(vx, wy) / tangential_energy(vt, 0.0);
    println!(
        "sticking: vx' = {vx:.6}, ω' = {wy:.4}, e_t = {:.4}, tangential energy lost {stick_loss:.4}",
        (vx - wy * RADIUS) / vt
    );
    assert!(vt - vx > 0.0 && vt - vx < 0.5 * mu * jn);
    assert!(wy > 0.0);
    assert_within(
        "angular momentum about contact (stick)",
        vx + 0.4 * RADIUS * wy,
        vt,
        1e-3,
    );
    let (vx, wy, _, jn) = oblique_impact(vn, vt, 0.01, 1.0);
    let slide_loss = 1.0 - tangential_energy(vx, wy) / tangential_energy(vt, 0.0);
    println!("sliding (μ = 0.01): tangential energy lost {slide_loss:.4}");
    assert_within("sliding impulse (μ = 0.01)", vt - vx, 0.01 * jn, 1e-2);
    assert_within(
        "angular momentum about contact (slide)",
        vx + 0.4 * RADIUS * wy,
        vt,
        1e-3,
    );
    assert!(stick_loss < 0.05 && slide_loss > 2.0 * stick_loss);
}

/// Largest |E(t) + dissipated(t) − E(0)| / E(0) over an oblique collision with friction.
fn energy_balance_error(dt: Real) -> Real {
    let v = 0.5;
    let mut w = world(HertzMindlin::default(), 0.5, 0.5, dt);
    w.particles
        .add_spheres(&[
            sphere(Vec3::new(-RADIUS - 1e-4, 0.0, 0.0), Vec3::new(v, 0.1, 0.0)),
            sphere(
                Vec3::new(RADIUS + 1e-4, 0.003, 0.0),
                Vec3::new(-v, -0.1, 0.0),
            ),
        ])
        .unwrap();
    let e0 = w.energy();
    let mut worst: Real = 0.0;
    for _ in 0..(3e-3 / dt) as usize {
        w.step().unwrap();
        let e = w.energy();
        worst = worst.max((e.total() + e.dissipated - e0.total()).abs());
    }
    let e = w.energy();
    assert!(e.dissipated > 0.5 * e0.total());
    worst / e0.total()
}

#[test]
fn dissipation_closes_the_energy_balance_of_a_collision() {
    // The dissipation is accumulated from the half-step velocities of velocity Verlet, so the
    // balance closes to first order in dt: halving dt halves the mismatch.
    let coarse = energy_balance_error(1e-6);
    let fine = energy_balance_error(5e-7);
    println!("energy balance mismatch: {coarse:.3e} (dt 1e-6), {fine:.3e} (dt 5e-7)");
    assert!(coarse < 2e-3);
    assert!(fine < 0.6 * coarse);
}

#[test]
fn moving_wall_launches_a_resting_sphere_at_one_plus_e_times_its_speed() {
    // A massive wall moving at u hits a free sphere at rest: in the wall frame it is a normal
    // impact at u, so the sphere leaves at (1 + e) u.
    let (u, e) = (0.3, 0.5);
    let mut w = world(HertzMindlin::default(), e, 0.0, 2e-6);
    w.walls.push(
        Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0))
            .unwrap()
            .moving(Vec3::new(0.0, 0.0, u)),
    );
    w.particles
        .add_sphere(sphere(Vec3::new(0.0, 0.0, RADIUS + 1e-4), Vec3::zeros()))
        .unwrap();
    let mut touched = false;
    for _ in 0..100_000 {
        w.step().unwrap();
        let gap = w.particles.positions()[0].z - RADIUS - w.walls[0].origin().z;
        if gap < 0.0 {
            touched = true;
        } else if touched {
            break;
        }
    }
    assert!(touched);
    assert_within(
        "moving wall launch speed",
        w.particles.velocities()[0].z,
        (1.0 + e) * u,
        5e-3,
    );
}

#[test]
fn cylinder_walls_reflect_with_the_set_restitution() {
    use xdem_dynamics::CylinderSide;
    let e = 0.5;
    for (side, start, velocity) in [
        (
            CylinderSide::Inside,
            Vec3::new(0.1 - RADIUS - 1e-4, 0.0, 0.0),
            Vec3::new(0.6, 0.0, 0.0),
        ),
        (
            CylinderSide::Outside,
            Vec3::new(0.0, 0.1 + RADIUS + 1e-4, 0.0),
            Vec3::new(0.0, -0.6, 0.0),
        ),
    ] {
        let mut w = world(HertzMindlin::default(), e, 0.0, 2e-6);
        w.walls.push(
            Wall::cylinder(
                Vec3::zeros(),
                Vec3::z(),
                0.1,
                side,
                Some((-1.0, 1.0)),
                MaterialId::new(0),
            )
            .unwrap(),
        );
        w.particles.add_sphere(sphere(start, velocity)).unwrap();
        for _ in 0..4000 {
            w.step().unwrap();
        }
        assert!(w.wall_contacts().is_empty());
        assert_within(
            &format!("{side:?} cylinder restitution"),
            -w.particles.velocities()[0].dot(&velocity) / velocity.norm_squared(),
            e,
            5e-3,
        );
    }
}
