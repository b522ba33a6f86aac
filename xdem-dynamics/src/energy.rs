//! Energy bookkeeping of the particle system.

use xdem_core::Real;

/// Energies of the particle system at one instant, J.
///
/// For a closed system (fixed walls, no external forces) `total() + dissipated` is constant up
/// to the integration error.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct EnergyReport {
    /// Translational kinetic energy Σ ½ m v², J.
    pub kinetic: Real,
    /// Rotational kinetic energy Σ ½ I ω², J.
    pub rotational: Real,
    /// Gravitational potential energy −Σ m g·x, J.
    pub potential: Real,
    /// Elastic energy stored in the contact springs (normal, tangential, rolling), J.
    pub elastic: Real,
    /// Energy dissipated by contact damping and sliding since the pipeline started, J.
    pub dissipated: Real,
}

impl EnergyReport {
    /// Mechanical energy: kinetic + rotational + potential + elastic, J.
    pub fn total(&self) -> Real {
        self.kinetic + self.rotational + self.potential + self.elastic
    }
}
