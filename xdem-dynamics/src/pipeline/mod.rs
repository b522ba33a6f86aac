//! [`DemPipeline`]: one DEM time step (paper Eqs 13–15) over state held in sets.
//!
//! Each step is velocity Verlet:
//! 1. half kick and drift: v ← v + ½dt F/m, ω ← ω + ½dt T/I, x ← x + dt v, q ← exp(½dt ω) q;
//! 2. walls move by their prescribed velocity and rotation;
//! 3. if some particle or wall moved more than half the skin since the last rebuild, the
//!    neighbour list is rebuilt (particles are wrapped through periodic/cyclic boundaries,
//!    re-sorted by grid cell, and histories carried over by particle id);
//! 4. contact forces, in two parallel passes over fixed blocks of particles: first each
//!    particle evaluates the pairs it is the first body of (contiguous in the list; distances
//!    in batches of 16 pairs ahead of the laws), keeps its own share and writes the reaction on
//!    the other body into that body's slot of a buffer ordered by second body; then each
//!    particle adds its contiguous run of reactions, in ascending pair order, and its wall
//!    contacts (one per point where triangles of a mesh meet, see `mesh_contacts.rs`). Every sum has a fixed order, so one and two threads
//!    give the same bits;
//! 5. second half kick (fused with the second pass).
//!
//! [`DemPipeline::run`] takes several steps at once and also fuses step 1 of each step but the
//! first into step 5 of the one before (one pass over the particles less per step, the same
//! bits as single steps).
//!
//! The pipeline owns only scratch (buffers, reference positions); it can be dropped and rebuilt
//! at any time, at the price of one neighbour-list rebuild.
//!
//! Files: this one holds the parameters, the step and the queries (contacts, energy);
//! `integrate.rs` the kick–drift and orientation update (1), `neighbours.rs` the rebuild (3),
//! `forces.rs` the two force passes (4–5), `triangle_grid.rs` the binning of triangle walls
//! for (3) and `mesh_contacts.rs` the choice of which particle–triangle contacts count (4).

use crate::boundary::Boundaries;
use crate::boundary::{IDENTITY_IMAGE, ImageTable};
use crate::contact::{ContactGeometry, ContactHistory, ContactModel};
use crate::contacts::{
    ContactSet, KeyedHistory, PairEntry, ParticleContact, WallContact, WallEntry,
};
use crate::energy::EnergyReport;
use crate::error::DemError;
use crate::materials::{MaterialId, MaterialTable};
use crate::particles::{ParticleFlags, ParticleSet};
use crate::timestep::{TimeStepLimits, TimeStepReport, check_model_time_step};
use crate::walls::Wall;
use rayon::prelude::*;
use std::time::Instant;
use xdem_core::{CoreError, Location, Real, UnitQuat, Vec3, constants, nalgebra, validate};

mod forces;
mod integrate;
mod mesh_contacts;
mod neighbours;
mod shaped;
mod triangle_grid;

use forces::{pair_geometry, wall_geometry};
use integrate::kick_drift;
use mesh_contacts::for_each_wall_contact;
pub(crate) use neighbours::wrap_into_domain;

/// Parameters of the DEM step. All SI.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DemParams {
    /// Time step, s. Default 1e-5 s.
    pub dt: Real,
    /// Gravitational acceleration, m/s². Default (0, 0, −9.80665).
    pub gravity: Vec3,
    /// Verlet skin: pairs closer than this (surface to surface) are listed, m. The list is
    /// rebuilt when something moved more than half of it. Default 1e-3 m.
    pub skin: Real,
    /// Periodic and cyclic boundaries. Default none.
    pub boundaries: Boundaries,
    /// Time-step safety check applied at the first step and whenever the particle count or
    /// `dt` changes.
    pub time_step_limits: TimeStepLimits,
    /// Integrate the orientation quaternions. Default true. Spheres' orientation does not enter
    /// their dynamics, so a pure-sphere run that never reads it may switch this off (LAMMPS
    /// `fix nve/sphere` and LIGGGHTS do not track it either); keep it on for anything that
    /// reads orientations.
    pub integrate_orientation: bool,
}

impl Default for DemParams {
    fn default() -> Self {
        Self {
            dt: 1e-5,
            gravity: Vec3::new(0.0, 0.0, -constants::STANDARD_GRAVITY),
            skin: 1e-3,
            boundaries: Boundaries::default(),
            time_step_limits: TimeStepLimits::default(),
            integrate_orientation: true,
        }
    }
}

impl DemParams {
    /// Checks every field: dt > 0, skin > 0 (both finite), finite gravity, the boundaries and
    /// the time-step limits (`integrate_orientation` is a plain switch).
    ///
    /// # Errors
    /// [`DemError::Core`] or [`DemError::InvalidBoundary`] naming the parameter.
    pub fn validate(&self) -> Result<(), DemError> {
        let Self {
            dt,
            gravity,
            skin,
            boundaries,
            time_step_limits,
            integrate_orientation: _,
        } = self;
        validate::positive("dt", *dt)?;
        validate::positive("skin", *skin)?;
        validate::finite_vec_at("gravity", gravity, Location::Other("DemParams".into()))?;
        boundaries.validate()?;
        time_step_limits.validate()
    }
}

/// Says which wall of the run a wall error belongs to.
fn wall_error(index: usize, error: DemError) -> DemError {
    let at = || Location::Other(format!("wall {index}"));
    match error {
        DemError::Core(CoreError::NonFinite {
            quantity, value, ..
        }) => CoreError::NonFinite {
            quantity,
            value,
            location: at(),
        }
        .into(),
        DemError::Core(CoreError::InvalidParameter {
            name,
            value,
            expected,
        }) => CoreError::InvalidValueAt {
            name,
            value,
            location: at(),
            expected,
        }
        .into(),
        other => other,
    }
}

/// The force and torque of contacts on one body for one step: a pair's reaction on its second
/// body (in the frame of the first body), or the share a first body keeps of its own pairs.
/// (Not the conversion's chemical `xdem_conversion::Reaction`.)
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct ForceTorque {
    /// Force, N.
    force: Vec3,
    /// Torque about the body's centre, N m.
    torque: Vec3,
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Whether the neighbour list was rebuilt in this step.
    pub rebuilt: bool,
    /// Energy dissipated by contacts in this step, J.
    pub dissipation: Real,
}

/// What a run of several steps did ([`DemPipeline::run`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunReport {
    /// Steps taken.
    pub steps: u64,
    /// Neighbour-list rebuilds, including one before the first step if it needed one.
    pub rebuilds: u64,
    /// Energy dissipated by contacts over the steps, J (the steps' dissipations summed in
    /// order).
    pub dissipation: Real,
}

impl From<RunReport> for StepReport {
    /// The report of a run of one step.
    fn from(run: RunReport) -> Self {
        Self {
            rebuilt: run.rebuilds > 0,
            dissipation: run.dissipation,
        }
    }
}

/// Counters of a pipeline's work.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PipelineStats {
    /// Steps taken.
    pub steps: u64,
    /// Neighbour-list rebuilds.
    pub rebuilds: u64,
    /// Energy dissipated by contacts since the pipeline was created, J.
    pub dissipated_energy: Real,
    /// Wall-clock time in the first half kick and drift, s (in [`DemPipeline::run`] only the
    /// first step's: the others are fused into the gather and counted there).
    pub drift_seconds: Real,
    /// Wall-clock time in neighbour-list rebuilds (wrap, re-sort, search, history carry), s.
    pub neighbour_seconds: Real,
    /// Wall-clock time evaluating contact laws, s.
    pub contact_seconds: Real,
    /// Wall-clock time summing forces per particle and the second half kick (with the next
    /// step's drift where fused), s.
    pub gather_seconds: Real,
}

/// The part of a [`DemPipeline`] that is state rather than scratch (see
/// [`DemPipeline::neighbour_state`]).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct NeighbourState {
    /// Whether a neighbour list had been built and the force columns are current.
    pub built: bool,
    /// Particle positions at the last rebuild, m.
    pub reference_positions: Vec<Vec3>,
    /// Tracked wall points at the last rebuild ([`Wall::tracked_points`], wall by wall), m.
    pub reference_wall_origins: Vec<Vec3>,
    /// Work counters, including the cumulative dissipated energy.
    pub stats: PipelineStats,
}

/// Pair slots per parallel task.
const PAIR_CHUNK: usize = 1024;
/// Particles per parallel task.
const PARTICLE_CHUNK: usize = 512;

/// Scratch memory and bookkeeping for the DEM step; see the module documentation.
#[derive(Debug, Clone, Default)]
pub struct DemPipeline {
    images: Option<ImageTable>,
    reaction: Vec<ForceTorque>,
    own: Vec<ForceTorque>,
    reference_positions: Vec<Vec3>,
    reference_wall_origins: Vec<Vec3>,
    /// (particle count, layout version) the contact set was built for.
    built_for: Option<(usize, u64)>,
    forces_valid: bool,
    checked_for: Option<(usize, u64)>,
    time_step_report: Option<TimeStepReport>,
    chunk_dissipation: Vec<Real>,
    chunk_displacement: Vec<Real>,
    /// Trust the force columns at the first step (restart).
    resume: bool,
    /// How the last `run` re-sorted the particles (`after[k] = before[order[k]]`); `None`: it
    /// kept their order.
    last_reorder: Option<Vec<usize>>,
    /// Work counters.
    pub stats: PipelineStats,
}

impl DemPipeline {
    /// A fresh pipeline; the first step builds the neighbour list.
    pub fn new() -> Self {
        Self::default()
    }

    /// A fresh pipeline for a restarted run: the first step trusts the `force` and `torque`
    /// columns of the particle set (saved with it) instead of re-evaluating the contacts, so
    /// the run continues on the same bits as one that never stopped.
    pub fn resuming() -> Self {
        Self {
            resume: true,
            ..Self::default()
        }
    }

    /// What this pipeline must carry across a restart so the run continues on the same bits:
    /// the positions the Verlet list was built at (they decide when it is rebuilt next) and
    /// the work counters (the cumulative dissipation of the energy report).
    pub fn neighbour_state(&self) -> NeighbourState {
        NeighbourState {
            built: self.built_for.is_some() && self.forces_valid,
            reference_positions: self.reference_positions.clone(),
            reference_wall_origins: self.reference_wall_origins.clone(),
            stats: self.stats,
        }
    }

    /// A pipeline continuing from a saved [`NeighbourState`]: when the state says the list was
    /// built, the next step reuses `contacts` as they are (which must be the set saved with it)
    /// and the saved `force` and `torque` columns instead of rebuilding and re-evaluating.
    ///
    /// # Errors
    /// [`DemError::InvalidBoundary`] if `boundaries` is inconsistent, or
    /// [`CoreError::LengthMismatch`] if the saved reference positions do not match the set.
    pub fn restored(
        state: NeighbourState,
        particles: &ParticleSet,
        boundaries: &Boundaries,
    ) -> Result<Self, DemError> {
        let mut pipeline = Self {
            stats: state.stats,
            ..Self::default()
        };
        pipeline.images = Some(ImageTable::new(*boundaries)?);
        if state.built {
            if state.reference_positions.len() != particles.len() {
                return Err(CoreError::LengthMismatch {
                    name: "reference_positions".into(),
                    expected: particles.len(),
                    actual: state.reference_positions.len(),
                }
                .into());
            }
            pipeline.reference_positions = state.reference_positions;
            pipeline.reference_wall_origins = state.reference_wall_origins;
            pipeline.built_for = Some((particles.len(), particles.layout_version()));
            pipeline.forces_valid = true;
        }
        Ok(pipeline)
    }

    /// How the last [`DemPipeline::run`] (or [`DemPipeline::step`]) re-sorted the particles at
    /// its neighbour-list rebuilds, all of them composed: `Some(order)` with the convention
    /// `after[k] = before[order[k]]` (particle `k` after the call is the one that was at
    /// `order[k]` before it; apply the same to any per-particle data kept outside the set, e.g.
    /// conversion states), or `None` if the call kept the order (no rebuild, or every rebuild
    /// left the order as it was).
    pub fn last_reorder(&self) -> Option<&[usize]> {
        self.last_reorder.as_deref()
    }

    /// The time-step report of the last check, if one ran.
    pub fn time_step_report(&self) -> Option<TimeStepReport> {
        self.time_step_report
    }

    /// Forgets the neighbour list so the next step rebuilds it (call after moving particles by
    /// hand or changing walls or boundaries).
    pub fn invalidate(&mut self) {
        self.built_for = None;
        self.forces_valid = false;
    }

    fn images(&mut self, boundaries: &Boundaries) -> Result<&ImageTable, DemError> {
        let stale = self
            .images
            .as_ref()
            .is_none_or(|t| t.boundaries() != boundaries);
        if stale {
            self.images = Some(ImageTable::new(*boundaries)?);
            self.built_for = None;
        }
        Ok(self.images.as_ref().expect("image table just built"))
    }

    /// Advances the particles and walls by one step of `params.dt`.
    ///
    /// # Errors
    /// [`DemError::UnsafeTimeStep`] (first step, or after the particle count or `dt` changed),
    /// [`DemError::UnknownMaterial`], [`DemError::InvalidBoundary`], or
    /// [`DemError::Core`] with [`CoreError::NonFinite`] naming the particle whose state became
    /// non-finite.
    pub fn step<M: ContactModel>(
        &mut self,
        model: &M,
        particles: &mut ParticleSet,
        contacts: &mut ContactSet<M::History>,
        walls: &mut [Wall],
        materials: &MaterialTable,
        params: &DemParams,
    ) -> Result<StepReport, DemError> {
        self.run(model, particles, contacts, walls, materials, params, 1)
            .map(StepReport::from)
    }

    /// Advances the particles and walls by `steps` steps of `params.dt`: the same bits as
    /// `steps` calls of [`DemPipeline::step`], faster, because the first half kick and drift of
    /// each step but the first are done by the previous step's force gather while each
    /// particle's state is at hand (the drift's time is then counted in
    /// [`PipelineStats::gather_seconds`]). Use it wherever nothing has to change the particles
    /// between the steps.
    ///
    /// # Errors
    /// As [`DemPipeline::step`]; the particles are then left as the failing step found them.
    #[allow(clippy::too_many_arguments)]
    pub fn run<M: ContactModel>(
        &mut self,
        model: &M,
        particles: &mut ParticleSet,
        contacts: &mut ContactSet<M::History>,
        walls: &mut [Wall],
        materials: &MaterialTable,
        params: &DemParams,
        steps: u64,
    ) -> Result<RunReport, DemError> {
        let mut report = RunReport::default();
        self.last_reorder = None;
        if steps == 0 {
            return Ok(report);
        }
        report.rebuilds += self.prepare(model, particles, contacts, walls, materials, params)?;
        let dt = params.dt;
        let trigger = 0.25 * params.skin * params.skin;
        // The largest squared displacement after a drift the previous gather already did.
        let mut drifted: Option<Real> = None;
        for step in 0..steps {
            let max_disp2 = match drifted.take() {
                Some(max_disp2) => max_disp2,
                None => self.kick_drift(particles, params),
            };
            let max_wall2 = self.advance_walls(walls, dt);
            if !(max_disp2 <= trigger && max_wall2 <= trigger) {
                if !max_disp2.is_finite() {
                    return Err(self.non_finite(particles));
                }
                self.rebuild(particles, contacts, walls, materials, params)?;
                report.rebuilds += 1;
            }
            // Taken out of `self` for the call: the fused drift reads them while the force
            // passes borrow the pipeline mutably.
            let reference = std::mem::take(&mut self.reference_positions);
            let drift_next = (step + 1 < steps).then_some(forces::DriftNext {
                reference: &reference,
                orient: params.integrate_orientation,
            });
            let result = self.compute_forces(
                model, particles, contacts, walls, materials, params, dt, true, drift_next,
            );
            self.reference_positions = reference;
            let (dissipation, displacement) = result?;
            drifted = displacement;
            self.stats.steps += 1;
            self.stats.dissipated_energy += dissipation;
            report.steps += 1;
            report.dissipation += dissipation;
        }
        Ok(report)
    }

    /// Checks the run's set-up (parameters, model, walls, boundaries, the time step) and, if
    /// the neighbour list is not current, rebuilds it and evaluates the forces at the start of
    /// the step (with dt = 0, which leaves the histories unchanged; a resumed run trusts the
    /// saved force columns instead). Returns the number of rebuilds (0 or 1).
    pub(crate) fn prepare<M: ContactModel>(
        &mut self,
        model: &M,
        particles: &mut ParticleSet,
        contacts: &mut ContactSet<M::History>,
        walls: &mut [Wall],
        materials: &MaterialTable,
        params: &DemParams,
    ) -> Result<u64, DemError> {
        params.validate()?;
        model.validate()?;
        for (index, wall) in walls.iter().enumerate() {
            wall.validate().map_err(|error| wall_error(index, error))?;
        }
        self.images(&params.boundaries)?;
        if self.checked_for != Some((particles.len(), params.dt.to_bits())) {
            self.time_step_report = Some(check_model_time_step(
                model,
                params.dt,
                particles,
                materials,
                &params.time_step_limits,
            )?);
            self.checked_for = Some((particles.len(), params.dt.to_bits()));
        }
        let layout = (particles.len(), particles.layout_version());
        let tracked_points: usize = walls.iter().map(|w| w.tracked_points().1).sum();
        if self.built_for != Some(layout) || self.reference_wall_origins.len() != tracked_points {
            self.forces_valid = false;
        }
        if self.forces_valid {
            return Ok(0);
        }
        self.rebuild(particles, contacts, walls, materials, params)?;
        // Forces at the start of the very first step; dt = 0 leaves the histories unchanged.
        // A resumed run trusts the force and torque columns it was handed instead.
        if !std::mem::take(&mut self.resume) {
            self.start_forces(model, particles, contacts, walls, materials, params)?;
        }
        self.forces_valid = true;
        Ok(1)
    }

    /// The first half kick and drift of the moving particles (timed); returns their largest
    /// squared displacement since the last rebuild, m².
    fn kick_drift(&mut self, particles: &mut ParticleSet, params: &DemParams) -> Real {
        let clock = Instant::now();
        let max_disp2 = kick_drift(
            particles,
            &self.reference_positions,
            params.dt,
            params.integrate_orientation,
        );
        self.stats.drift_seconds += clock.elapsed().as_secs_f64();
        max_disp2
    }

    /// Moves the walls by one step and returns the largest squared displacement of a tracked
    /// wall point since the last rebuild, m².
    fn advance_walls(&self, walls: &mut [Wall], dt: Real) -> Real {
        let mut max_wall2: Real = 0.0;
        let mut references = self.reference_wall_origins.iter();
        for w in walls.iter_mut() {
            w.advance(dt);
            let (points, count) = w.tracked_points();
            for (point, origin) in points[..count].iter().zip(references.by_ref()) {
                max_wall2 = max_wall2.max((point - origin).norm_squared());
            }
        }
        max_wall2
    }

    /// First half of one step of a decomposed run (`crate::distributed`): the half kick and
    /// drift of the moving particles and the walls' motion. Returns the largest squared
    /// displacement since the last rebuild over particles and walls, m², compared with
    /// `(skin/2)²` by the caller after the ranks agreed on it; NaN if a particle's is not finite.
    pub(crate) fn begin_step(
        &mut self,
        particles: &mut ParticleSet,
        walls: &mut [Wall],
        params: &DemParams,
    ) -> Real {
        let max_disp2 = self.kick_drift(particles, params);
        let max_wall2 = self.advance_walls(walls, params.dt);
        if max_disp2.is_nan() {
            Real::NAN
        } else {
            max_disp2.max(max_wall2)
        }
    }

    /// Rebuilds the neighbour list of a decomposed run's rank after its particles changed
    /// (migrants and ghosts), taking the histories from `contacts`' restored keyed histories.
    pub(crate) fn rebuild_for_ranks<H: ContactHistory>(
        &mut self,
        particles: &mut ParticleSet,
        contacts: &mut ContactSet<H>,
        walls: &[Wall],
        materials: &MaterialTable,
        params: &DemParams,
    ) -> Result<(), DemError> {
        self.images(&params.boundaries)?;
        // The set changed by more than a permutation: there is no reorder to publish.
        self.last_reorder = None;
        self.rebuild(particles, contacts, walls, materials, params)?;
        self.forces_valid = true;
        Ok(())
    }

    /// Rebuilds the neighbour list as it was built at the last rebuild of the run that saved
    /// `state` (a restart onto another number of ranks): the search runs at the saved
    /// reference positions (`state.reference_positions`, by index of `particles`), then the
    /// particles get their current positions and orientations back; the saved counters and
    /// wall reference points are kept, and the next step trusts the saved force columns.
    ///
    /// # Errors
    /// [`CoreError::LengthMismatch`] if the reference positions do not match the set; the
    /// rebuild's errors.
    pub(crate) fn rebuild_at_reference<H: ContactHistory>(
        &mut self,
        particles: &mut ParticleSet,
        contacts: &mut ContactSet<H>,
        walls: &[Wall],
        materials: &MaterialTable,
        params: &DemParams,
        state: NeighbourState,
    ) -> Result<(), DemError> {
        if state.reference_positions.len() != particles.len() {
            return Err(CoreError::LengthMismatch {
                name: "reference_positions".into(),
                expected: particles.len(),
                actual: state.reference_positions.len(),
            }
            .into());
        }
        let now: std::collections::HashMap<u64, (Vec3, UnitQuat)> = (0..particles.len())
            .map(|k| {
                (
                    particles.id[k],
                    (particles.position[k], particles.orientation[k]),
                )
            })
            .collect();
        particles.position = state.reference_positions;
        self.rebuild_for_ranks(particles, contacts, walls, materials, params)?;
        for k in 0..particles.len() {
            (particles.position[k], particles.orientation[k]) = now[&particles.id[k]];
        }
        self.keep_saved_state(state.reference_wall_origins, state.stats);
        Ok(())
    }

    /// Takes over the wall reference points and counters of a saved run (after a rebuild at
    /// its reference positions).
    pub(crate) fn keep_saved_state(
        &mut self,
        reference_wall_origins: Vec<Vec3>,
        stats: PipelineStats,
    ) {
        self.reference_wall_origins = reference_wall_origins;
        self.stats = stats;
    }

    /// The forces at the start of a run's first step, after its first rebuild: dt = 0, which
    /// leaves the histories unchanged ([`DemPipeline::prepare`]; a decomposed run after
    /// [`DemPipeline::rebuild_for_ranks`]).
    pub(crate) fn start_forces<M: ContactModel>(
        &mut self,
        model: &M,
        particles: &mut ParticleSet,
        contacts: &mut ContactSet<M::History>,
        walls: &[Wall],
        materials: &MaterialTable,
        params: &DemParams,
    ) -> Result<(), DemError> {
        self.compute_forces(
            model, particles, contacts, walls, materials, params, 0.0, false, None,
        )?;
        Ok(())
    }

    /// Second half of one step of a decomposed run: the contact forces and the second half
    /// kick. Returns the energy dissipated on this rank, J.
    pub(crate) fn finish_step<M: ContactModel>(
        &mut self,
        model: &M,
        particles: &mut ParticleSet,
        contacts: &mut ContactSet<M::History>,
        walls: &[Wall],
        materials: &MaterialTable,
        params: &DemParams,
    ) -> Result<Real, DemError> {
        let (dissipation, _) = self.compute_forces(
            model, particles, contacts, walls, materials, params, params.dt, true, None,
        )?;
        self.stats.steps += 1;
        self.stats.dissipated_energy += dissipation;
        Ok(dissipation)
    }

    /// The error naming the first particle whose state is not finite.
    pub(crate) fn non_finite(&self, particles: &ParticleSet) -> DemError {
        for k in 0..particles.len() {
            for (quantity, v) in [
                ("position", particles.position[k]),
                ("velocity", particles.velocity[k]),
                ("angular velocity", particles.angular_velocity[k]),
            ] {
                if let Some(&c) = v.iter().find(|c| !c.is_finite()) {
                    return CoreError::NonFinite {
                        quantity: quantity.into(),
                        value: c,
                        location: Location::Particle(particles.id[k]),
                    }
                    .into();
                }
            }
        }
        CoreError::NonFinite {
            quantity: "displacement".into(),
            value: Real::NAN,
            location: Location::Other("particle set".into()),
        }
        .into()
    }

    /// The particle–particle contacts with positive overlap at the current positions (for
    /// contact heat conduction and output): sphere pairs first, then one entry per touching
    /// point of the pairs with a non-spherical body. Valid after a step.
    pub fn particle_contacts<H>(
        &self,
        particles: &ParticleSet,
        contacts: &ContactSet<H>,
    ) -> Vec<ParticleContact> {
        let Some(images) = self.images.as_ref() else {
            return Vec::new();
        };
        let mut out: Vec<ParticleContact> = contacts
            .pairs
            .iter()
            .filter_map(|e| {
                let (i, j) = (e.first as usize, e.second as usize);
                let d = images.apply_point(e.image, &particles.position[j]) - particles.position[i];
                let dist = d.norm();
                let overlap = particles.radius[i] + particles.radius[j] - dist;
                (overlap > 0.0).then(|| {
                    let r_eff = particles.radius[i] * particles.radius[j]
                        / (particles.radius[i] + particles.radius[j]);
                    ParticleContact {
                        first: i,
                        second: j,
                        first_id: particles.id[i],
                        second_id: particles.id[j],
                        normal: d / dist,
                        overlap,
                        contact_radius: (r_eff * overlap).sqrt(),
                        image: e.image,
                    }
                })
            })
            .collect();
        shaped::for_each_shaped_pair_contact(particles, images, contacts, |e, c| {
            out.push(ParticleContact {
                first: e.first as usize,
                second: e.second as usize,
                first_id: particles.id[e.first as usize],
                second_id: particles.id[e.second as usize],
                normal: c.geometry.normal,
                overlap: c.geometry.overlap,
                contact_radius: c.geometry.contact_radius,
                image: e.image,
            })
        });
        out
    }

    /// The particle–wall contacts with positive overlap at the current positions (one per
    /// touching point for a non-spherical body).
    pub fn wall_contacts<H>(
        &self,
        particles: &ParticleSet,
        contacts: &ContactSet<H>,
        walls: &[Wall],
    ) -> Vec<WallContact> {
        let mut out = Vec::new();
        let mut touches = Vec::new();
        for k in 0..particles
            .len()
            .min(contacts.wall_start.len().saturating_sub(1))
        {
            let entries = &contacts.wall_pairs
                [contacts.wall_start[k] as usize..contacts.wall_start[k + 1] as usize];
            if entries.iter().any(|e| e.wall as usize >= walls.len()) {
                continue;
            }
            let radius = particles.radius[k];
            for_each_wall_contact(
                walls,
                entries,
                &mut vec![(); entries.len()],
                false,
                &particles.position[k],
                radius,
                &mut touches,
                |s, _, contact, _| {
                    if let Some((distance, normal)) = contact
                        && radius - distance > 0.0
                    {
                        let overlap = radius - distance;
                        out.push(WallContact {
                            particle: k,
                            id: particles.id[k],
                            wall: entries[s].wall as usize,
                            normal,
                            overlap,
                            contact_radius: (radius * overlap).sqrt(),
                        });
                    }
                },
            );
        }
        // Non-spherical bodies: one entry per touching point.
        shaped::for_each_shaped_wall_contact(particles, walls, contacts, |k, c| {
            out.push(WallContact {
                particle: k,
                id: particles.id[k],
                wall: c.key.second as usize,
                normal: c.geometry.normal,
                overlap: c.geometry.overlap,
                contact_radius: c.geometry.contact_radius,
            })
        });
        out
    }

    /// Kinetic, rotational, gravitational and elastic energy now, and the dissipation so far
    /// (on a rank of a decomposed run: of the particles it owns and the contacts whose first
    /// body it owns; see `DistributedDem::energy`).
    ///
    /// The potential energy is −Σ m g·x (zero at the origin); with periodicity along gravity
    /// it jumps at wraps.
    pub fn energy<M: ContactModel>(
        &self,
        model: &M,
        particles: &ParticleSet,
        contacts: &ContactSet<M::History>,
        walls: &[Wall],
        materials: &MaterialTable,
        params: &DemParams,
    ) -> EnergyReport {
        let mut report = EnergyReport {
            dissipated: self.stats.dissipated_energy,
            ..EnergyReport::default()
        };
        // A decomposed run's ghosts, and their pairs as first body, are other ranks' energy.
        for k in 0..particles.len() {
            if !particles.flags[k].is_active() || particles.flags[k].is_ghost() {
                continue;
            }
            report.kinetic += 0.5 * particles.mass[k] * particles.velocity[k].norm_squared();
            report.rotational += if particles.flags[k].is_shaped() {
                particles.rotational_energy(k)
            } else {
                0.5 * particles.inertia[k] * particles.angular_velocity[k].norm_squared()
            };
            report.potential -= particles.mass[k] * params.gravity.dot(&particles.position[k]);
        }
        let Some(images) = self.images.as_ref() else {
            return report;
        };
        for (e, h) in contacts.pairs.iter().zip(&contacts.history) {
            if particles.flags[e.first as usize].is_ghost() {
                continue;
            }
            if let Some(g) = pair_geometry(particles, images, e) {
                let pair = materials.pair(
                    particles.material[e.first as usize],
                    particles.material[e.second as usize],
                );
                report.elastic += model.elastic_energy(pair, &g, h);
            }
        }
        report.elastic += self.shaped_elastic_energy(model, particles, contacts, walls, materials);
        let (mut touches, mut histories) = (Vec::new(), Vec::new());
        for k in 0..particles
            .len()
            .min(contacts.wall_start.len().saturating_sub(1))
        {
            let first_slot = contacts.wall_start[k] as usize;
            let entries = &contacts.wall_pairs[first_slot..contacts.wall_start[k + 1] as usize];
            if entries.iter().any(|e| e.wall as usize >= walls.len()) {
                continue;
            }
            // A copy: the springs as the last step left them (no handover here).
            histories.clear();
            histories
                .extend_from_slice(&contacts.wall_history[first_slot..first_slot + entries.len()]);
            for_each_wall_contact(
                walls,
                entries,
                &mut histories,
                false,
                &particles.position[k],
                particles.radius[k],
                &mut touches,
                |_, wall, contact, h| {
                    if let Some((distance, normal)) = contact
                        && let Some(g) = wall_geometry(particles, wall, k, distance, normal)
                    {
                        let pair = materials.pair(particles.material[k], wall.material);
                        report.elastic += model.elastic_energy(pair, &g, h);
                    }
                },
            );
        }
        report
    }
}
