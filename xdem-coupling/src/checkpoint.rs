//! The coupled world's own section of an [`xdem_core::checkpoint::Checkpoint`].
//!
//! A coupled run's checkpoint holds one section per part, each written by its owner:
//! `dynamics` ([`xdem_dynamics::DemWorld::save_checkpoint`]), `conversion`
//! ([`xdem_conversion::ConversionModel::save_checkpoint`]), the gas solver's, and `coupling`
//! (this module): the coupling parameters, the world's parts (its mode), the coupled time, the
//! fixed contact list of a static bed, the particle locations (the incremental location may
//! pick a different one of two cells sharing a face than a fresh search would), the
//! void-fraction field whose ε_f is the "old" value of the next ∂ε_f/∂t, and the heat deferred
//! to the next step by the semi-implicit exchange. With all sections restored, the run continues bit for bit.
//!
//! ```no_run
//! # use xdem_coupling::CoupledWorld;
//! # fn save<M, D, H, K, F>(world: &CoupledWorld<M, D, H, K, F>) -> Result<(), Box<dyn std::error::Error>>
//! # where M: xdem_dynamics::ContactModel + serde::Serialize + serde::de::DeserializeOwned,
//! #       M::History: serde::Serialize + serde::de::DeserializeOwned,
//! #       D: xdem_coupling::DragLaw, H: xdem_coupling::HeatTransferCorrelation,
//! #       K: xdem_conversion::ReactionKinetics + serde::Serialize + serde::de::DeserializeOwned,
//! #       F: xdem_cfd::fluid::FluidSolver {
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
use crate::world::{
    CoupledWorld, CouplingModels, CouplingParams, CouplingParts, FixedPair, Motion,
};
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
    /// The world's parts (its mode); absent in checkpoints written before the parts, whose
    /// `params` carry the mode as flags.
    #[serde(default)]
    parts: Option<CouplingParts>,
}

/// The mode of a checkpoint written before [`CouplingParts`]: the flags its `params` held
/// (all on when absent, their old default).
#[derive(serde::Deserialize)]
#[serde(default)]
struct ModeFlags {
    dynamics: bool,
    conversion: bool,
    gas: bool,
}

impl Default for ModeFlags {
    fn default() -> Self {
        Self {
            dynamics: true,
            conversion: true,
            gas: true,
        }
    }
}

/// The part of the coupling section that says the mode (other fields ignored).
#[derive(serde::Deserialize)]
struct SavedMode {
    #[serde(default)]
    params: ModeFlags,
    #[serde(default)]
    parts: Option<CouplingParts>,
}

/// The parts (mode) of the world saved in `checkpoint`: written since [`CouplingParts`], or
/// from the flags of an older checkpoint's parameters.
///
/// # Errors
/// [`CouplingError::Checkpoint`] if the coupling section is missing, of another version or
/// does not decode.
pub fn saved_parts(checkpoint: &Checkpoint) -> Result<CouplingParts, CouplingError> {
    let saved: SavedMode = checkpoint
        .get(COUPLING_SECTION, COUPLING_SECTION_VERSION)
        .map_err(|e| CouplingError::Checkpoint(e.to_string()))?;
    Ok(saved.parts.unwrap_or(CouplingParts {
        motion: if saved.params.dynamics {
            Motion::Moving
        } else {
            Motion::StaticBed
        },
        conversion: saved.params.conversion,
        gas: saved.params.gas,
    }))
}

impl<M, D, H, K, F> CoupledWorld<M, D, H, K, F>
where
    M: ContactModel,
    D: DragLaw,
    H: HeatTransferCorrelation,
    K: ReactionKinetics,
    F: FluidSolver,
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
            parts: Some(self.parts()),
        };
        checkpoint.insert(COUPLING_SECTION, COUPLING_SECTION_VERSION, &saved)?;
        checkpoint.set_metadata("coupling.time", format!("{:e}", self.time));
        Ok(())
    }

    /// Rebuilds the coupled world from its restored parts and the coupling section of
    /// `checkpoint`, so it continues exactly where [`CoupledWorld::save_checkpoint`] left it.
    /// `conversion_states` are matched to the DEM by id (a checkpoint of this version holds
    /// them in the DEM's order already). `parts` must be the saved world's
    /// ([`saved_parts`] reads them).
    ///
    /// # Errors
    /// [`CouplingError::Checkpoint`] if the section is missing, of another version or does not
    /// decode; [`CouplingError::ModeMismatch`] naming both if `parts` are not the saved
    /// world's; [`CouplingError::ParticleMismatch`] if the DEM particles are not the saved
    /// ones; the errors of [`crate::CoupledWorldBuilder::build`].
    pub fn from_checkpoint(
        checkpoint: &Checkpoint,
        dem: DemWorld<M>,
        fluid: F,
        models: CouplingModels<D, H, K>,
        parts: CouplingParts,
        conversion_states: ParticleStates,
    ) -> Result<Self, CouplingError> {
        let saved: SavedCoupling = checkpoint
            .get(COUPLING_SECTION, COUPLING_SECTION_VERSION)
            .map_err(|e| CouplingError::Checkpoint(e.to_string()))?;
        let saved_parts = saved_parts(checkpoint)?;
        if saved_parts != parts {
            return Err(CouplingError::ModeMismatch {
                checkpoint: saved_parts,
                world: parts,
            });
        }
        if saved.ids != dem.particles.ids()
            || saved.located.len() != saved.ids.len()
            || saved.void_fraction.gas_volume_fraction.len() != fluid.mesh().n_cells()
        {
            return Err(CouplingError::ParticleMismatch {
                reason: "the DEM particles or the mesh differ from the checkpoint's".into(),
            });
        }
        let mut world = Self::assemble(
            dem,
            fluid,
            models,
            conversion_states,
            saved.params,
            parts,
            crate::domain::SerialCoupling,
        )?;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The parameters as checkpoints before the parts wrote them: with the mode flags.
    #[derive(serde::Serialize)]
    struct ParamsWithFlags {
        #[serde(flatten)]
        params: CouplingParams,
        dynamics: bool,
        conversion: bool,
        gas: bool,
    }

    #[derive(serde::Serialize)]
    struct OldSection {
        params: ParamsWithFlags,
        time: Real,
    }

    #[test]
    fn old_checkpoints_give_their_mode_from_the_flags() {
        let params = CouplingParams {
            fluid_dt: 2e-3,
            ..CouplingParams::default()
        };
        let mut checkpoint = Checkpoint::new();
        let old = OldSection {
            params: ParamsWithFlags {
                params,
                dynamics: false,
                conversion: true,
                gas: false,
            },
            time: 1.0,
        };
        checkpoint
            .insert(COUPLING_SECTION, COUPLING_SECTION_VERSION, &old)
            .unwrap();
        let read = Checkpoint::from_bytes(&checkpoint.to_bytes().unwrap()).unwrap();
        assert_eq!(
            saved_parts(&read).unwrap(),
            CouplingParts {
                motion: Motion::StaticBed,
                conversion: true,
                gas: false,
            }
        );
        // The flags are ignored by the parameters themselves.
        #[derive(serde::Deserialize)]
        struct ParamsOnly {
            params: CouplingParams,
        }
        let decoded: ParamsOnly = read
            .get(COUPLING_SECTION, COUPLING_SECTION_VERSION)
            .unwrap();
        assert_eq!(decoded.params, params);
    }

    #[test]
    fn a_section_without_flags_or_parts_has_every_part() {
        #[derive(serde::Serialize)]
        struct Bare {
            params: CouplingParams,
        }
        let mut checkpoint = Checkpoint::new();
        checkpoint
            .insert(
                COUPLING_SECTION,
                COUPLING_SECTION_VERSION,
                &Bare {
                    params: CouplingParams::default(),
                },
            )
            .unwrap();
        assert_eq!(saved_parts(&checkpoint).unwrap(), CouplingParts::ALL);
    }
}
