//! Energy bookkeeping of the particle system.

use xdem_core::Real;

/// Energies of the particle system at one instant, J.
///
/// For a closed system (fixed walls, no external forces) `total() + dissipated` is constant up
/// to the integration error (second order in dt), with one exception: the incremental
/// tangential spring of Hertz–Mindlin has a stiffness k_t that grows with the overlap, so its
/// stored energy ½k_tξ² also changes without work being done. That change is a property of the
/// incremental model (as in LIGGGHTS), not a loss, and is not counted in `dissipated`; in a
/// sliding impact it is a few tenths of a percent of the impact energy (a spinning sphere
/// dropped on a plane: 0.3 %, independent of dt).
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
