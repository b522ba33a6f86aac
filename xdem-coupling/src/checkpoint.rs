//! The coupled world's own section of an [`xdem_core::checkpoint::Checkpoint`].
//!
//! A coupled run's checkpoint holds one section per part, each written by its owner:
//! `dynamics` ([`xdem_dynamics::DemWorld::save_checkpoint`]), `conversion`
//! ([`xdem_conversion::ConversionModel::save_checkpoint`]), the gas solver's, and `coupling`
//! (this module): the coupling parameters, the coupled time, the fixed contact list of a static
//! bed, the particle locations (the incremental location may pick a different one of two cells
//! sharing a face than a fresh search would), the void-fraction field whose ε_f is the "old"
//! value of the next ∂ε_f/∂t, and the heat deferred to the next step by the semi-implicit
//! exchange. With all sections restored, the run continues bit for bit.
//!
//! ```no_run
//! # use xdem_coupling::CoupledWorld;
//! # fn save<M, D, H, K, F>(world: &CoupledWorld<M, D, H, K, F>) -> Result<(), Box<dyn std::error::Error>>
//! # where M: xdem_dynamics::ContactModel + serde::Serialize + serde::de::DeserializeOwned,
//! #       M::History: serde::Serialize + serde::de::DeserializeOwned,
//! #       D: xdem_coupling::DragLaw, H: xdem_coupling::HeatTransferCorrelation,
//! #       K: xdem_conversion::ReactionKinetics + serde::Serialize + serde::de::DeserializeOwned,
//! #       F: xdem_cfd::fluid::FluidSolver + Sync {
//! let mut checkpoint = xdem_core::checkpoint::Checkpoint::new();
//! world.dem.save_checkpoint(&mut checkpoint)?;
//! world.conversion.save_checkpoint(&world.conversion_states, &mut checkpoint)?;
//! world.save_checkpoint(&mut checkpoint)?;
//! checkpoint.write_atomic("run.xdem")?;
//! # Ok(()) }
//! ```

use crate::CouplingError;
use crate::drag::DragLaw;
use crate::heat_transfer::HeatTransferCorrelation;
use crate::location::Located;
use crate::void_fraction::VoidFractionField;
use crate::world::{CoupledWorld, CouplingModels, CouplingParams, FixedPair};
use xdem_cfd::fluid::FluidSolver;
use xdem_conversion::{ParticleStates, ReactionKinetics};
use xdem_core::Real;
use xdem_core::checkpoint::{Checkpoint, CheckpointError};
use xdem_dynamics::{ContactModel, DemWorld};

/// Name of the coupling section.
pub const COUPLING_SECTION: &str = "coupling";
/// Version of the coupling section this build writes and reads.
pub const COUPLING_SECTION_VERSION: u32 = 1;

#[derive(serde::Serialize, serde::Deserialize)]
struct SavedCoupling {
    params: CouplingParams,
    time: Real,
    fixed_pairs: Vec<FixedPair>,
    /// Persistent ids of the DEM particles, in the order of `located`.
    ids: Vec<u64>,
    located: Vec<Located>,
    void_fraction: VoidFractionField,
    /// Heat to hand back to the particles in the next step (semi-implicit exchange), J by id.
    #[serde(default)]
    deferred_heat: Vec<(u64, Real)>,
}

impl<M, D, H, K, F> CoupledWorld<M, D, H, K, F>
where
    M: ContactModel,
    D: DragLaw,
    H: HeatTransferCorrelation,
    K: ReactionKinetics,
    F: FluidSolver + Sync,
{
    /// Writes the coupling's own state into `checkpoint` as section [`COUPLING_SECTION`] (the
    /// parts' sections are written by their owners, see the module docs) and records the
    /// coupled time as metadata `coupling.time`.
    ///
    /// # Errors
    /// [`CheckpointError::Encode`] if a value cannot be encoded.
    pub fn save_checkpoint(&self, checkpoint: &mut Checkpoint) -> Result<(), CheckpointError> {
        let saved = SavedCoupling {
            params: self.params,
            time: self.time,
            fixed_pairs: self.fixed_pairs.clone(),
            ids: self.dem.particles.ids().to_vec(),
            located: self.locations().to_vec(),
            void_fraction: self.void_fraction().clone(),
            deferred_heat: self.deferred_heat(),
        };
        checkpoint.insert(COUPLING_SECTION, COUPLING_SECTION_VERSION, &saved)?;
        checkpoint.set_metadata("coupling.time", format!("{:e}", self.time));
        Ok(())
    }

    /// Rebuilds the coupled world from its restored parts and the coupling section of
    /// `checkpoint`, so it continues exactly where [`CoupledWorld::save_checkpoint`] left it.
    /// `conversion_states` are matched to the DEM by id (a checkpoint of this version holds
    /// them in the DEM's order already).
    ///
    /// # Errors
    /// [`CouplingError::Checkpoint`] if the section is missing, of another version or does not
    /// decode; [`CouplingError::ParticleMismatch`] if the DEM particles are not the saved ones;
    /// the errors of [`crate::CoupledWorldBuilder::build`].
    pub fn from_checkpoint(
        checkpoint: &Checkpoint,
        dem: DemWorld<M>,
        fluid: F,
        models: CouplingModels<D, H, K>,
        conversion_states: ParticleStates,
    ) -> Result<Self, CouplingError> {
        let saved: SavedCoupling = checkpoint
            .get(COUPLING_SECTION, COUPLING_SECTION_VERSION)
            .map_err(|e| CouplingError::Checkpoint(e.to_string()))?;
        if saved.ids != dem.particles.ids()
            || saved.located.len() != saved.ids.len()
            || saved.void_fraction.gas_volume_fraction.len() != fluid.mesh().n_cells()
        {
            return Err(CouplingError::ParticleMismatch {
                reason: "the DEM particles or the mesh differ from the checkpoint's".into(),
            });
        }
        let mut world = Self::assemble(dem, fluid, models, conversion_states, saved.params)?;
        world.time = saved.time;
        world.restore_coupling_state(
            saved.fixed_pairs,
            saved.located,
            saved.void_fraction,
            saved.deferred_heat,
        );
        Ok(world)
    }
}
