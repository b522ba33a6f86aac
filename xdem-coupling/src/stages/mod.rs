//! The stages of one coupling step, one function each, called in this order by
//! [`crate::CoupledWorld::step`]:
//!
//! 1. [`sample::sample_gas`]: the gas at the particles, held for the whole step;
//! 2. [`motion::dem_substeps`]: the DEM sub-steps with the drag re-evaluated and averaged
//!    (the particles keep still in a static bed);
//! 3. relocation at the new positions (the world's own locator);
//! 4. [`conversion::convert_particles`]: contact heat, surroundings, the conversion step and
//!    the particle following its shrinking;
//! 5. [`exchange::exchange_with_gas`]: the exchange assembled and the gas advanced;
//! 6. the ledger closed (time, clamp report).
//!
//! Each stage takes its inputs in its signature and keeps its scratch in the
//! [`CouplingWorkspace`], which lives in the world and is reused from step to step. Every
//! per-particle buffer is in the DEM's order, which the conversion states follow (DEM index k
//! and conversion index k are the same particle); the few that stay in the order of the start
//! of the step say so and are reached through [`CouplingWorkspace::slot`].

pub(crate) mod conversion;
pub(crate) mod exchange;
pub(crate) mod motion;
pub(crate) mod sample;

use crate::CouplingError;
use crate::exchange::ParticleExchange;
use crate::interpolation::GasSample;
use xdem_conversion::Surroundings;
use xdem_core::{Mat3, Real, Species, Vec3};

/// What one particle hands to the gas after its conversion step: the particle's sources for
/// the gas and the conductances of their semi-implicit split.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ParticleGasSource {
    /// Heat, convection plus radiation, W.
    pub heat: Real,
    /// (α + 4 e σ T³) A, W/K (0: explicit exchange).
    pub heat_conductance: Real,
    /// β ρ_f A, kg/s (0: explicit exchange).
    pub mass_conductance: Real,
    /// Species mass flows (conversion order), kg/s.
    pub species: [Real; Species::COUNT],
}

/// Drag coefficient β (kg/s), drag force (N) and pressure-gradient force (N) of one particle.
pub(crate) type ParticleForces = (Real, Vec3, Vec3);

/// The buffers the stages of a coupling step reuse from step to step (kept in the world; none
/// is re-allocated while the particle count stays the same).
#[derive(Debug, Default)]
pub(crate) struct CouplingWorkspace {
    /// The gas at every particle, in the order of the start of the step (stage 1).
    pub samples: Vec<GasSample>,
    /// `slot[k]`: where DEM particle k was at the start of the step (the DEM's re-sorts
    /// composed, `after[k] = before[slot[k]]`).
    pub slot: Vec<usize>,
    /// Whether `slot` is not the identity (the DEM re-sorted during the sub-steps).
    pub reordered: bool,
    /// Σ β over the sub-steps, by slot, kg/s.
    pub drag_coefficient_sum: Vec<Real>,
    /// Σ F_drag over the sub-steps, by slot, N.
    pub drag_force_sum: Vec<Vec3>,
    /// Forces of the current sub-step, DEM order.
    pub forces: Vec<ParticleForces>,
    /// Forces at the start of the step (β once per step), by slot.
    pub start_forces: Vec<ParticleForces>,
    /// ε_f per cell before the step.
    pub old_fraction: Vec<Real>,
    /// Surface temperatures at the start of the step, K (DEM order).
    pub surface_temperature: Vec<Real>,
    /// Neighbour pairs (i, j, image) for the contact heat, DEM order.
    pub pairs: Vec<(usize, usize, u16)>,
    /// Heat flow of each pair, W.
    pub pair_flows: Vec<Real>,
    /// The pairs' heat flows as evaluated (in parallel), before the first error is taken.
    pub pair_results: Vec<Result<Real, CouplingError>>,
    /// Net contact heat into each particle, W.
    pub contact: Vec<Real>,
    /// Heat handed back from the last step (semi-implicit exchange), W.
    pub returned: Vec<Real>,
    /// Contact plus returned heat, W.
    pub surface_input: Vec<Real>,
    /// The particles' surroundings for the conversion step.
    pub surroundings: Vec<Surroundings>,
    /// Film mass-transfer coefficients β ρ_f, kg/(m² s).
    pub film_coefficients: Vec<Real>,
    /// Surroundings and film coefficients as evaluated, before the first error is taken.
    pub surrounding_results: Vec<Result<(Surroundings, Real), CouplingError>>,
    /// What each particle hands to the gas.
    pub gas_sources: Vec<ParticleGasSource>,
    /// The particles' step averages for the exchange assembly.
    pub exchange: Vec<ParticleExchange>,
    /// Cell → particle frame rotation of each particle.
    pub rotations: Vec<Mat3>,
}
