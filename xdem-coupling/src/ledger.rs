//! The conservation ledger of one coupling step: what the particles and the gas exchanged,
//! measured on both sides, so a test (or a user) can see that it closes. It comes back in
//! [`crate::CouplingReport::ledger`]; print it with `{}`.
//!
//! The particles' drag impulse is Σ over the DEM sub-steps of the force written to
//! `external_force` times the sub-step; the DEM's velocity-Verlet integrator applies each such
//! force half in the sub-step it is set for and half in the next, so over a run the two agree
//! up to the half sub-step at the ends.

use std::fmt;
use xdem_core::species::Element;
use xdem_core::{Real, Vec3};

/// The elements tracked by the ledger.
pub const LEDGER_ELEMENTS: [Element; 4] = [Element::C, Element::O, Element::H, Element::N];

/// What was exchanged during one coupling step Δt. All SI; amounts over the step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepLedger {
    /// Simulated time at the end of the step, s.
    pub time: Real,
    /// Drag impulse the particles received, Σ_substeps Σ_p F_p dt_DEM, N s.
    pub impulse_on_particles: Vec3,
    /// Drag impulse handed to the gas, Σ_c V_c (S_c − β_c u_c) Δt, N s (should be the negative).
    pub impulse_on_gas: Vec3,
    /// Heat the particles gave to the gas, Σ_p Q_p Δt, J.
    pub heat_from_particles: Real,
    /// Heat the gas took, Σ_c V_c q_c Δt, J (semi-implicit exchange: less what it held back
    /// as its temperature moved).
    pub heat_to_gas: Real,
    /// Semi-implicit exchange: heat the particles gave this step that the gas held back,
    /// handed back to the particles in the next step, J.
    pub heat_deferred: Real,
    /// Semi-implicit exchange: heat handed back to the particles this step (the previous
    /// step's `heat_deferred`), J.
    pub heat_returned: Real,
    /// Heat the particles lost to the surroundings when the gas is off (convection/radiation to
    /// the fixed ambient), J.
    pub heat_to_ambient: Real,
    /// Σ_p contact heat Δt over all particles (pair exchanges cancel: should be 0), J.
    pub contact_heat_sum: Real,
    /// Σ_p |contact heat| Δt, the scale of the contact exchanges, J.
    pub contact_heat_scale: Real,
    /// Heat that entered the particles through their surfaces (conversion's ledger), J.
    pub heat_into_particles: Real,
    /// Element masses the particles released into the gas (C, O, H, N), kg.
    pub elements_from_particles: [Real; 4],
    /// Element masses the gas source terms carry (C, O, H, N), kg.
    pub elements_to_gas: [Real; 4],
}

impl StepLedger {
    /// |impulse on particles + impulse on gas| / max(|impulse on particles|, tiny).
    pub fn momentum_imbalance(&self) -> Real {
        let scale = self.impulse_on_particles.norm().max(Real::MIN_POSITIVE);
        (self.impulse_on_particles + self.impulse_on_gas).norm() / scale
    }

    /// Relative mismatch of the particle heat and the gas heat source plus the heat deferred to
    /// the next step.
    pub fn heat_exchange_imbalance(&self) -> Real {
        let scale = self
            .heat_from_particles
            .abs()
            .max(self.heat_to_gas.abs() + self.heat_deferred.abs())
            .max(Real::MIN_POSITIVE);
        (self.heat_from_particles - self.heat_to_gas - self.heat_deferred).abs() / scale
    }

    /// Relative closure of the particles' surface energy: heat in through the surface versus
    /// contacts minus what left to the gas or ambient, over the scale of those flows.
    pub fn particle_energy_imbalance(&self) -> Real {
        let expected = self.contact_heat_sum + self.heat_returned
            - self.heat_from_particles
            - self.heat_to_ambient;
        let scale = (self.contact_heat_scale
            + self.heat_returned.abs()
            + self.heat_from_particles.abs()
            + self.heat_to_ambient.abs())
        .max(Real::MIN_POSITIVE);
        (self.heat_into_particles - expected).abs() / scale
    }

    /// Relative mismatch of the element masses released and received (largest over elements).
    pub fn element_imbalance(&self) -> Real {
        (0..4)
            .map(|e| {
                let scale = self.elements_from_particles[e]
                    .abs()
                    .max(self.elements_to_gas[e].abs());
                if scale == 0.0 {
                    0.0
                } else {
                    (self.elements_from_particles[e] - self.elements_to_gas[e]).abs() / scale
                }
            })
            .fold(0.0, Real::max)
    }
}

impl fmt::Display for StepLedger {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "coupling ledger at t = {:.6e} s", self.time)?;
        writeln!(
            f,
            "  drag impulse  particles {:+.6e} {:+.6e} {:+.6e} N s | gas {:+.6e} {:+.6e} {:+.6e} N s | rel. imbalance {:.2e}",
            self.impulse_on_particles.x,
            self.impulse_on_particles.y,
            self.impulse_on_particles.z,
            self.impulse_on_gas.x,
            self.impulse_on_gas.y,
            self.impulse_on_gas.z,
            self.momentum_imbalance()
        )?;
        writeln!(
            f,
            "  heat          particles→gas {:+.6e} J | gas source {:+.6e} J | deferred {:+.6e} J, returned {:+.6e} J | to ambient {:+.6e} J | rel. imbalance {:.2e}",
            self.heat_from_particles,
            self.heat_to_gas,
            self.heat_deferred,
            self.heat_returned,
            self.heat_to_ambient,
            self.heat_exchange_imbalance()
        )?;
        writeln!(
            f,
            "  contacts      Σ heat {:+.3e} J of {:.6e} J exchanged | into particles {:+.6e} J | rel. closure {:.2e}",
            self.contact_heat_sum,
            self.contact_heat_scale,
            self.heat_into_particles,
            self.particle_energy_imbalance()
        )?;
        write!(f, "  elements      ")?;
        for (e, element) in LEDGER_ELEMENTS.iter().enumerate() {
            write!(
                f,
                "{element:?}: {:+.6e}/{:+.6e} kg  ",
                self.elements_from_particles[e], self.elements_to_gas[e]
            )?;
        }
        write!(f, "| rel. imbalance {:.2e}", self.element_imbalance())
    }
}
