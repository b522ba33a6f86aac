//! Checkpoint and restart of a [`DemWorld`]: the `dynamics` section of an
//! [`xdem_core::checkpoint::Checkpoint`].
//!
//! The section holds everything the next step reads: every particle column (ids, positions,
//! velocities, orientations, angular velocities, the forces and torques of the last step, the
//! external inputs), the Verlet list in its current order with each pair's contact history
//! (tangential and rolling springs), the positions the list was built at (they decide when the
//! next rebuild happens), the walls with their current position, the contact model, materials
//! and parameters in force, the clock and the pipeline's counters. A world restored from it
//! takes the same steps, on the same bits, as the world that wrote it.
//!
//! Section layout version [`DYNAMICS_SECTION_VERSION`]; the contact model and its history type
//! are encoded by their own `serde` implementations, so a user's model that derives
//! `Serialize`/`Deserialize` checkpoints like the built-in ones.

use crate::contact::ContactModel;
use crate::contacts::ContactSet;
use crate::materials::MaterialTable;
use crate::particles::ParticleSet;
use crate::pipeline::{DemParams, DemPipeline, NeighbourState};
use crate::walls::Wall;
use crate::world::DemWorld;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use xdem_core::TimeStep;
use xdem_core::checkpoint::{Checkpoint, CheckpointError};

/// Name of the DEM's section in a checkpoint.
pub const DYNAMICS_SECTION: &str = "dynamics";
/// Layout version of the DEM's section written by this build.
pub const DYNAMICS_SECTION_VERSION: u32 = 2;

/// The saved state, by reference (writing does not copy the world).
#[derive(Serialize)]
struct SavedRef<'a, M, H> {
    model: &'a M,
    particles: &'a ParticleSet,
    contacts: &'a ContactSet<H>,
    walls: &'a [Wall],
    materials: &'a MaterialTable,
    params: &'a DemParams,
    clock: &'a TimeStep,
    neighbours: NeighbourState,
}

/// The saved state, owned (reading).
#[derive(Deserialize)]
struct Saved<M, H> {
    model: M,
    particles: ParticleSet,
    contacts: ContactSet<H>,
    walls: Vec<Wall>,
    materials: MaterialTable,
    params: DemParams,
    clock: TimeStep,
    neighbours: NeighbourState,
}

fn inconsistent(message: String) -> CheckpointError {
    CheckpointError::Decode {
        what: DYNAMICS_SECTION.into(),
        message,
    }
}

impl<M> DemWorld<M>
where
    M: ContactModel + Serialize + DeserializeOwned,
    M::History: Serialize + DeserializeOwned,
{
    /// Writes this world into `checkpoint` as section [`DYNAMICS_SECTION`], and records the
    /// DEM time and step as metadata (`dynamics.time`, `dynamics.step`).
    ///
    /// # Errors
    /// [`CheckpointError::Encode`] if a value cannot be encoded.
    pub fn save_checkpoint(&self, checkpoint: &mut Checkpoint) -> Result<(), CheckpointError> {
        let saved = SavedRef {
            model: &self.model,
            particles: &self.particles,
            contacts: &self.contacts,
            walls: &self.walls,
            materials: &self.materials,
            params: &self.params,
            clock: &self.clock,
            neighbours: self.pipeline.neighbour_state(),
        };
        checkpoint.insert(DYNAMICS_SECTION, DYNAMICS_SECTION_VERSION, &saved)?;
        checkpoint.set_metadata("dynamics.time", format!("{:e}", self.clock.time()));
        checkpoint.set_metadata("dynamics.step", self.clock.step.to_string());
        Ok(())
    }

    /// The world saved in `checkpoint` by [`DemWorld::save_checkpoint`], ready to continue
    /// exactly where it stopped.
    ///
    /// # Errors
    /// [`CheckpointError::MissingSection`], [`CheckpointError::UnsupportedSection`], or
    /// [`CheckpointError::Decode`] if the section does not decode or its parts do not fit
    /// together (column lengths, pair indices, parameters).
    pub fn from_checkpoint(checkpoint: &Checkpoint) -> Result<Self, CheckpointError> {
        let saved: Saved<M, M::History> =
            checkpoint.get(DYNAMICS_SECTION, DYNAMICS_SECTION_VERSION)?;
        let Saved {
            model,
            particles,
            mut contacts,
            walls,
            materials,
            params,
            clock,
            neighbours,
        } = saved;
        // The particle columns were checked as they were decoded (`ParticleSet`'s
        // `Deserialize`): equal lengths, bodies naming registered shapes.
        params.validate().map_err(|e| inconsistent(e.to_string()))?;
        let n = particles.len();
        if contacts.history.len() != contacts.pairs.len()
            || contacts.wall_history.len() != contacts.wall_pairs.len()
        {
            return Err(inconsistent(
                "contact histories and neighbour pairs differ in number".into(),
            ));
        }
        if let Some(bad) = contacts
            .pairs
            .iter()
            .chain(&contacts.shaped_pairs)
            .find(|p| p.first as usize >= n || p.second as usize >= n)
        {
            return Err(inconsistent(format!(
                "neighbour pair ({}, {}) refers past the {n} particles",
                bad.first, bad.second
            )));
        }
        if let Some(bad) = contacts
            .wall_pairs
            .iter()
            .chain(&contacts.shaped_wall_pairs)
            .find(|w| w.particle as usize >= n || w.wall as usize >= walls.len())
        {
            return Err(inconsistent(format!(
                "wall pair (particle {}, wall {}) refers past the {n} particles or {} walls",
                bad.particle,
                bad.wall,
                walls.len()
            )));
        }
        contacts.index(particles.ids());
        let pipeline = DemPipeline::restored(neighbours, &particles, &params.boundaries)
            .map_err(|e| inconsistent(e.to_string()))?;
        Ok(Self {
            model,
            particles,
            contacts,
            walls,
            materials,
            params,
            pipeline,
            clock,
        })
    }
}
