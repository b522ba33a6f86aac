//! The product's promise: a physics law written in the user's own crate plugs into xdem without
//! forking. This test is such a crate: it defines its own contact law and its own drag law, runs
//! them through xdem's machinery (via the umbrella re-exports) and checks the physics against
//! the analytic answers.

use std::f64::consts::PI;
use xdem::core::{Mat3, Real, SolidMaterial, Vec3};
use xdem::coupling::drag::{DragInput, DragLaw};
use xdem::coupling::settling::{SettlingSphere, terminal_velocity};
use xdem::dynamics::{
    ContactForce, ContactGeometry, ContactHistory, ContactModel, DemParams, DemWorld,
    MaterialTable, PairParameters, SphereSpec,
};

/// A purely elastic linear spring with no friction, written outside xdem.
struct ElasticSpring {
    stiffness: Real,
}

/// A history type of the user's own (counts the steps in contact).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct StepsInContact(u64);

impl ContactHistory for StepsInContact {
    fn rotate(&mut self, _rotation: &Mat3) {}
}

impl ContactModel for ElasticSpring {
    type History = StepsInContact;

    fn contact(
        &self,
        _pair: &PairParameters,
        geometry: &ContactGeometry,
        history: &mut StepsInContact,
        _dt: Real,
    ) -> ContactForce {
        history.0 += 1;
        let normal_force = self.stiffness * geometry.overlap;
        ContactForce {
            force: -geometry.normal * normal_force,
            normal_force,
            normal_stiffness: self.stiffness,
            ..Default::default()
        }
        .with_arm_torques(geometry)
    }

    fn elastic_energy(
        &self,
        _: &PairParameters,
        geometry: &ContactGeometry,
        _: &StepsInContact,
    ) -> Real {
        0.5 * self.stiffness * geometry.overlap * geometry.overlap
    }
}

#[test]
fn a_user_contact_law_runs_in_the_dem() {
    let stiffness = 1e4;
    let (radius, density, speed) = (0.01, 1000.0, 0.1);
    let materials = MaterialTable::single(SolidMaterial::coke_table1()).unwrap();
    let mut params = DemParams {
        dt: 1e-6,
        gravity: Vec3::zeros(),
        ..Default::default()
    };
    // The safety check knows xdem's laws, not this one; the step is chosen small by hand.
    params.time_step_limits.allow_unsafe = true;
    let mut world = DemWorld::new(ElasticSpring { stiffness }, materials, params).unwrap();
    for (x, v) in [(-0.0105, speed), (0.0105, -speed)] {
        world
            .particles
            .add_sphere(SphereSpec {
                position: Vec3::new(x, 0.0, 0.0),
                velocity: Vec3::new(v, 0.0, 0.0),
                radius,
                density,
                ..Default::default()
            })
            .unwrap();
    }
    let mass = density * 4.0 / 3.0 * PI * radius.powi(3);
    let mut steps_in_contact = 0u64;
    for _ in 0..200_000 {
        world.step().unwrap();
        if !world.particle_contacts().is_empty() {
            steps_in_contact += 1;
        }
        if world.particles.velocities()[0].x < 0.0 && world.particle_contacts().is_empty() {
            break;
        }
    }
    // Elastic: the spheres separate with the speed they came in with …
    let rebound = -world.particles.velocities()[0].x / speed;
    assert!((rebound - 1.0).abs() < 1e-4, "restitution {rebound}");
    // … after half a period of the pair oscillator, t_c = π √(m*/k).
    let contact_time = steps_in_contact as Real * 1e-6;
    let analytic = PI * (0.5 * mass / stiffness).sqrt();
    assert!(
        (contact_time - analytic).abs() / analytic < 2e-3,
        "t_c {contact_time} vs {analytic}"
    );
}

/// Stokes drag, β = 3π μ d, written outside xdem.
struct Stokes;

impl DragLaw for Stokes {
    fn name(&self) -> &'static str {
        "user Stokes"
    }
    fn coefficient_unchecked(&self, input: &DragInput) -> Real {
        3.0 * PI * input.gas_viscosity * input.diameter
    }
}

#[test]
fn a_user_drag_law_runs_in_the_settling_solver() {
    let sphere = SettlingSphere {
        diameter: 50e-6,
        ..Default::default()
    };
    let v = terminal_velocity(&Stokes, &sphere).unwrap();
    let analytic =
        (sphere.particle_density - sphere.gas_density) * sphere.gravity * sphere.diameter.powi(2)
            / (18.0 * sphere.gas_viscosity);
    assert!((v - analytic).abs() / analytic < 1e-10, "{v} vs {analytic}");
}
