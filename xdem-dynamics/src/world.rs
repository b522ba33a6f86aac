//! [`DemWorld`]: the sets, the parameters and a pipeline bundled for simple use.

use crate::contact::ContactModel;
use crate::contacts::{ContactSet, ParticleContact, WallContact};
use crate::energy::EnergyReport;
use crate::error::DemError;
use crate::materials::MaterialTable;
use crate::particles::ParticleSet;
use crate::pipeline::{DemParams, DemPipeline, RunReport, StepReport};
use crate::walls::Wall;
use xdem_core::{Real, TimeStep};

/// Everything a DEM run needs, with public fields: state in `particles`, `contacts` and
/// `walls`, configuration in `model`, `materials` and `params`, scratch in `pipeline`.
#[derive(Debug, Clone)]
pub struct DemWorld<M: ContactModel> {
    /// The contact law.
    pub model: M,
    /// Particle state.
    pub particles: ParticleSet,
    /// Neighbour pairs and contact histories.
    pub contacts: ContactSet<M::History>,
    /// Walls.
    pub walls: Vec<Wall>,
    /// Materials and pair parameters.
    pub materials: MaterialTable,
    /// Step parameters.
    pub params: DemParams,
    /// Scratch and counters.
    pub pipeline: DemPipeline,
    /// Simulated time.
    pub clock: TimeStep,
}

impl<M: ContactModel> DemWorld<M> {
    /// An empty world at t = 0.
    ///
    /// # Errors
    /// [`DemError`] if the parameters are invalid.
    pub fn new(model: M, materials: MaterialTable, params: DemParams) -> Result<Self, DemError> {
        params.validate()?;
        Ok(Self {
            model,
            particles: ParticleSet::new(),
            contacts: ContactSet::new(),
            walls: Vec::new(),
            materials,
            params,
            pipeline: DemPipeline::new(),
            clock: TimeStep::new(0.0, params.dt)?,
        })
    }

    /// Keeps the particles whose `keep` entry is true (one entry per particle), in their order:
    /// a rank's share of a world every rank read whole. The neighbour list and the contact
    /// histories are discarded and built anew at the next step (as at the first).
    ///
    /// # Errors
    /// [`xdem_core::CoreError::LengthMismatch`] if `keep` is not one entry per particle.
    pub fn retain_particles(&mut self, keep: &[bool]) -> Result<(), DemError> {
        if keep.len() != self.particles.len() {
            return Err(xdem_core::CoreError::LengthMismatch {
                name: "keep".into(),
                expected: self.particles.len(),
                actual: keep.len(),
            }
            .into());
        }
        self.particles.retain(keep);
        self.contacts = ContactSet::new();
        self.pipeline = DemPipeline::new();
        Ok(())
    }

    /// One step of `params.dt`.
    ///
    /// # Errors
    /// As [`DemPipeline::step`].
    pub fn step(&mut self) -> Result<StepReport, DemError> {
        self.run(1).map(StepReport::from)
    }

    /// `steps` steps: the same bits as `steps` calls of [`DemWorld::step`], faster (see
    /// [`DemPipeline::run`]).
    ///
    /// # Errors
    /// As [`DemPipeline::step`]; the clock then counts the steps that were completed.
    pub fn run(&mut self, steps: u64) -> Result<RunReport, DemError> {
        if self.clock.dt != self.params.dt {
            self.clock.set_dt(self.params.dt)?;
        }
        let before = self.pipeline.stats.steps;
        let result = self.pipeline.run(
            &self.model,
            &mut self.particles,
            &mut self.contacts,
            &mut self.walls,
            &self.materials,
            &self.params,
            steps,
        );
        for _ in before..self.pipeline.stats.steps {
            self.clock.advance();
        }
        result
    }

    /// How the last [`DemWorld::step`] or [`DemWorld::run`] re-sorted the particles:
    /// `Some(order)` with `after[k] = before[order[k]]`, `None` if it kept their order (see
    /// [`DemPipeline::last_reorder`]).
    pub fn last_reorder(&self) -> Option<&[usize]> {
        self.pipeline.last_reorder()
    }

    /// The energies now (see [`EnergyReport`]).
    pub fn energy(&self) -> EnergyReport {
        self.pipeline.energy(
            &self.model,
            &self.particles,
            &self.contacts,
            &self.walls,
            &self.materials,
            &self.params,
        )
    }

    /// Translational plus rotational kinetic energy, J (of the particles this set owns: a
    /// decomposed run's ghosts are left out).
    pub fn kinetic_energy(&self) -> Real {
        let p = &self.particles;
        (0..p.len())
            .filter(|&k| p.flags[k].is_active() && !p.flags[k].is_ghost())
            .map(|k| {
                0.5 * (p.mass[k] * p.velocity[k].norm_squared()
                    + p.inertia[k] * p.angular_velocity[k].norm_squared())
            })
            .sum()
    }

    /// Particle–particle contacts with positive overlap.
    pub fn particle_contacts(&self) -> Vec<ParticleContact> {
        self.pipeline
            .particle_contacts(&self.particles, &self.contacts)
    }

    /// Particle–wall contacts with positive overlap.
    pub fn wall_contacts(&self) -> Vec<WallContact> {
        self.pipeline
            .wall_contacts(&self.particles, &self.contacts, &self.walls)
    }

    /// Pour and settle (the paper's preliminary packing): steps until the kinetic energy
    /// (translational + rotational) falls below `threshold` J, checking every `check_every`
    /// steps after at least `min_steps`. Returns the number of steps taken.
    ///
    /// # Errors
    /// [`DemError::NotSettled`] if `max_steps` pass first; step errors as [`DemPipeline::step`].
    pub fn settle(
        &mut self,
        threshold: Real,
        min_steps: u64,
        max_steps: u64,
        check_every: u64,
    ) -> Result<u64, DemError> {
        let check_every = check_every.max(1);
        let mut steps = 0;
        while steps < max_steps {
            self.step()?;
            steps += 1;
            if steps >= min_steps && steps % check_every == 0 && self.kinetic_energy() < threshold {
                return Ok(steps);
            }
        }
        Err(DemError::NotSettled {
            steps,
            kinetic_energy: self.kinetic_energy(),
            threshold,
        })
    }
}
