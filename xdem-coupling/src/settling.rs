//! A single sphere settling in gas: the terminal velocity of any [`DragLaw`] and a small
//! time integrator of one particle under gravity, the pressure-gradient (buoyancy) force and
//! drag.
//!
//! At terminal velocity v_t in still gas the drag balances the buoyant weight,
//!
//! ```text
//! β_p(v_t) v_t = (ρ_p − ρ_f) V_p g,
//! ```
//!
//! which [`terminal_velocity`] solves by bracketing and bisection (robust against the jump of
//! Schiller–Naumann at Re = 1000). For the Dallavalle curve (Di Felice at ε_f = 1) the balance
//! C_d Re² = 4/3 Ar becomes a quadratic in √Re, 0.63 Re + 4.8 √Re = √(4 Ar/3), solved in closed
//! form by [`dallavalle_terminal_velocity`].

use crate::drag::{DragInput, DragLaw, pressure_gradient_force};
use crate::{CouplingError, bracketing};
use std::f64::consts::PI;
use xdem_core::{Location, Real, Vec3, validate};

/// A sphere settling in unbounded still gas (ε_f = 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettlingSphere {
    /// Diameter d, m.
    pub diameter: Real,
    /// Particle density ρ_p, kg/m³ (must exceed the gas density).
    pub particle_density: Real,
    /// Gas density ρ_f, kg/m³.
    pub gas_density: Real,
    /// Gas dynamic viscosity μ_f, Pa s.
    pub gas_viscosity: Real,
    /// Magnitude of gravity g, m/s².
    pub gravity: Real,
}

impl Default for SettlingSphere {
    /// A 1 mm sand grain (2650 kg/m³) in air (1.2 kg/m³, 1.8e-5 Pa s), g = 9.81 m/s².
    fn default() -> Self {
        Self {
            diameter: 1e-3,
            particle_density: 2650.0,
            gas_density: 1.2,
            gas_viscosity: 1.8e-5,
            gravity: 9.81,
        }
    }
}

impl SettlingSphere {
    /// Checks every field, and that the particle is denser than the gas.
    pub fn validate(&self) -> Result<(), CouplingError> {
        validate::positive("diameter", self.diameter)?;
        validate::positive("gas_density", self.gas_density)?;
        validate::positive("gas_viscosity", self.gas_viscosity)?;
        validate::positive("gravity", self.gravity)?;
        if !(self.particle_density.is_finite() && self.particle_density > self.gas_density) {
            return Err(xdem_core::CoreError::invalid(
                "particle_density",
                self.particle_density,
                format!("a finite value > the gas density {}", self.gas_density),
            )
            .into());
        }
        Ok(())
    }

    /// Particle volume π d³/6, m³.
    pub fn volume(&self) -> Real {
        PI * self.diameter.powi(3) / 6.0
    }

    /// Particle mass, kg.
    pub fn mass(&self) -> Real {
        self.particle_density * self.volume()
    }

    /// Buoyant weight (ρ_p − ρ_f) V_p g, N.
    pub fn buoyant_weight(&self) -> Real {
        (self.particle_density - self.gas_density) * self.volume() * self.gravity
    }

    /// Archimedes number Ar = ρ_f (ρ_p − ρ_f) g d³ / μ_f².
    pub fn archimedes_number(&self) -> Real {
        self.gas_density
            * (self.particle_density - self.gas_density)
            * self.gravity
            * self.diameter.powi(3)
            / (self.gas_viscosity * self.gas_viscosity)
    }

    /// Stokes terminal velocity (ρ_p − ρ_f) g d² / (18 μ_f), m/s.
    pub fn stokes_velocity(&self) -> Real {
        (self.particle_density - self.gas_density) * self.gravity * self.diameter.powi(2)
            / (18.0 * self.gas_viscosity)
    }

    /// Particle Reynolds number ρ_f d v / μ_f at settling speed `speed` (m/s).
    pub fn reynolds(&self, speed: Real) -> Real {
        self.gas_density * self.diameter * speed / self.gas_viscosity
    }

    /// The drag input of this sphere moving at `speed` through still gas.
    pub fn drag_input(&self, speed: Real) -> DragInput {
        DragInput {
            diameter: self.diameter,
            gas_volume_fraction: 1.0,
            slip_speed: speed,
            gas_density: self.gas_density,
            gas_viscosity: self.gas_viscosity,
            sphericity: 1.0,
        }
    }
}

/// The terminal settling speed (m/s) of `sphere` under `law`: the root of
/// β_p(v) v − (ρ_p − ρ_f) V_p g, to 1e-13 relative.
pub fn terminal_velocity<L: DragLaw + ?Sized>(
    law: &L,
    sphere: &SettlingSphere,
) -> Result<Real, CouplingError> {
    sphere.validate()?;
    let weight = sphere.buoyant_weight();
    bracketing::positive_root(
        "terminal velocity",
        sphere.stokes_velocity(),
        1e-13,
        |speed| Ok(law.coefficient(&sphere.drag_input(speed))? * speed - weight),
    )
}

/// The closed-form terminal speed (m/s) for the Dallavalle curve C_d = (0.63 + 4.8/√Re)²,
/// i.e. Di Felice at ε_f = 1: √Re = 2s / (4.8 + √(4.8² + 4·0.63 s)) with s = √(4 Ar/3).
pub fn dallavalle_terminal_velocity(sphere: &SettlingSphere) -> Result<Real, CouplingError> {
    sphere.validate()?;
    let s = (4.0 * sphere.archimedes_number() / 3.0).sqrt();
    // The root of 0.63 x² + 4.8 x − s = 0 in its cancellation-free form.
    let x = 2.0 * s / (4.8 + (4.8 * 4.8 + 4.0 * 0.63 * s).sqrt());
    Ok(x * x * sphere.gas_viscosity / (sphere.gas_density * sphere.diameter))
}

/// The state of one particle in [`step_particle`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleState {
    /// Centre position, m.
    pub position: Vec3,
    /// Velocity, m/s.
    pub velocity: Vec3,
    /// Time, s.
    pub time: Real,
}

/// A uniform gas around the particle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniformGas {
    /// Interstitial gas velocity u_f, m/s.
    pub velocity: Vec3,
    /// Density ρ_f, kg/m³.
    pub density: Real,
    /// Dynamic viscosity μ_f, Pa s.
    pub viscosity: Real,
    /// Pressure gradient ∇p, Pa/m (ρ_f g for still gas under gravity g).
    pub pressure_gradient: Vec3,
    /// Gas volume fraction ε_f around the particle, in (0, 1].
    pub volume_fraction: Real,
}

impl UniformGas {
    /// Still, unbounded gas in hydrostatic equilibrium under `gravity` (m/s²): ∇p = ρ_f g.
    pub fn still(density: Real, viscosity: Real, gravity: &Vec3) -> Self {
        Self {
            velocity: Vec3::zeros(),
            density,
            viscosity,
            pressure_gradient: density * gravity,
            volume_fraction: 1.0,
        }
    }
}

/// Advances one particle (diameter `diameter` m, density `particle_density` kg/m³) by `dt` s
/// under gravity `gravity` (m/s²), the pressure-gradient force −V_p ∇p and drag.
///
/// Drag is treated semi-implicitly with β_p frozen at the old velocity, exactly as the coupled
/// step will do on the particle side:
/// `v⁺ = (m v + dt (m g − V_p ∇p + β_p u_f)) / (m + dt β_p)`, `x⁺ = x + dt v⁺`. This is stable for
/// any dt and its fixed point is the exact terminal velocity of the law.
pub fn step_particle<L: DragLaw + ?Sized>(
    law: &L,
    diameter: Real,
    particle_density: Real,
    gas: &UniformGas,
    gravity: &Vec3,
    state: &mut ParticleState,
    dt: Real,
) -> Result<(), CouplingError> {
    validate::positive("dt", dt)?;
    validate::positive("particle_density", particle_density)?;
    let input = DragInput::from_velocities(
        diameter,
        gas.volume_fraction,
        &gas.velocity,
        &state.velocity,
        gas.density,
        gas.viscosity,
    );
    let beta = law.coefficient(&input)?;
    let volume = input.particle_volume();
    let mass = particle_density * volume;
    let explicit_force = mass * gravity + pressure_gradient_force(volume, &gas.pressure_gradient);
    let velocity =
        (mass * state.velocity + dt * (explicit_force + beta * gas.velocity)) / (mass + dt * beta);
    validate::finite_vec_at(
        "velocity",
        &velocity,
        Location::Other("settling particle".into()),
    )?;
    state.velocity = velocity;
    state.position += dt * velocity;
    state.time += dt;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Pure Stokes drag 3π μ d, to check the integrator against the analytic exponential.
    struct Stokes;
    impl DragLaw for Stokes {
        fn name(&self) -> &'static str {
            "Stokes"
        }
        fn coefficient_unchecked(&self, input: &DragInput) -> Real {
            3.0 * PI * input.gas_viscosity * input.diameter
        }
    }

    #[test]
    fn stokes_particle_follows_the_exponential_approach() {
        let sphere = SettlingSphere {
            diameter: 2e-5,
            ..SettlingSphere::default()
        };
        let v_t = terminal_velocity(&Stokes, &sphere).unwrap();
        assert_relative_eq!(v_t, sphere.stokes_velocity(), max_relative = 1e-12);
        let tau = sphere.mass() / (3.0 * PI * sphere.gas_viscosity * sphere.diameter);
        let gravity = Vec3::new(0.0, 0.0, -sphere.gravity);
        let gas = UniformGas::still(sphere.gas_density, sphere.gas_viscosity, &gravity);
        let mut state = ParticleState {
            position: Vec3::zeros(),
            velocity: Vec3::zeros(),
            time: 0.0,
        };
        let dt = tau / 2000.0;
        for step in 1..=4000 {
            step_particle(
                &Stokes,
                sphere.diameter,
                sphere.particle_density,
                &gas,
                &gravity,
                &mut state,
                dt,
            )
            .unwrap();
            if step % 1000 == 0 {
                let exact = -v_t * (1.0 - (-state.time / tau).exp());
                // Backward Euler on a linear ODE: error O(dt/τ) = 5e-4 relative.
                assert_relative_eq!(state.velocity.z, exact, max_relative = 1e-3);
            }
        }
        assert_eq!(state.velocity.x, 0.0);
    }

    #[test]
    fn lighter_than_gas_is_rejected() {
        let sphere = SettlingSphere {
            particle_density: 1.0,
            ..SettlingSphere::default()
        };
        let err = terminal_velocity(&Stokes, &sphere).unwrap_err();
        assert!(err.to_string().contains("particle_density"));
    }
}
