//! [`DemPipeline`]: one DEM time step (paper Eqs 13–15) over state held in sets.
//!
//! Each step is velocity Verlet:
//! 1. half kick and drift: v ← v + ½dt F/m, ω ← ω + ½dt T/I, x ← x + dt v, q ← exp(½dt ω) q;
//! 2. walls move by their prescribed velocity;
//! 3. if some particle or wall moved more than half the skin since the last rebuild, the
//!    neighbour list is rebuilt (particles are wrapped through periodic/cyclic boundaries,
//!    re-sorted by grid cell, and histories carried over by particle id);
//! 4. contact forces, in two parallel passes over fixed blocks of particles: first each
//!    particle evaluates the pairs it is the first body of (contiguous in the list; distances
//!    in batches of 16 pairs ahead of the laws), keeps its own share and writes the reaction on
//!    the other body into that body's slot of a buffer ordered by second body; then each
//!    particle adds its contiguous run of reactions, in ascending pair order, and its wall
//!    contacts. Every sum has a fixed order, so one and two threads
//!    give the same bits;
//! 5. second half kick (fused with the second pass).
//!
//! The pipeline owns only scratch (buffers, reference positions); it can be dropped and rebuilt
//! at any time, at the price of one neighbour-list rebuild.

use crate::boundary::Boundaries;
use crate::boundary::{IDENTITY_IMAGE, ImageTable};
use crate::contact::{ContactGeometry, ContactHistory, ContactModel};
use crate::contacts::{
    ContactSet, KeyedHistory, PairEntry, ParticleContact, WallContact, WallEntry,
};
use crate::energy::EnergyReport;
use crate::error::DemError;
use crate::materials::MaterialTable;
use crate::particles::ParticleSet;
use crate::timestep::{TimeStepLimits, TimeStepReport, check_time_step};
use crate::walls::Wall;
use rayon::prelude::*;
use std::time::Instant;
use xdem_core::{CoreError, Location, Real, UnitQuat, Vec3, constants, nalgebra, validate};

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
    /// Checks dt > 0, skin > 0, finite gravity and the boundaries.
    ///
    /// # Errors
    /// [`DemError::Core`] or [`DemError::InvalidBoundary`] naming the parameter.
    pub fn validate(&self) -> Result<(), DemError> {
        validate::positive("dt", self.dt)?;
        validate::positive("skin", self.skin)?;
        validate::finite_vec_at(
            "gravity",
            &self.gravity,
            Location::Other("DemParams".into()),
        )?;
        self.boundaries.validate()
    }
}

/// Action of one contact on its second body for one step, in the frame of the first body.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Reaction {
    force: Vec3,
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

/// Counters of a pipeline's work.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PipelineStats {
    /// Steps taken.
    pub steps: u64,
    /// Neighbour-list rebuilds.
    pub rebuilds: u64,
    /// Energy dissipated by contacts since the pipeline was created, J.
    pub dissipated_energy: Real,
    /// Wall-clock time in the first half kick and drift, s.
    pub drift_seconds: Real,
    /// Wall-clock time in neighbour-list rebuilds (wrap, re-sort, search, history carry), s.
    pub neighbour_seconds: Real,
    /// Wall-clock time evaluating contact laws, s.
    pub contact_seconds: Real,
    /// Wall-clock time summing forces per particle and the second half kick, s.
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
    /// Wall origins at the last rebuild, m.
    pub reference_wall_origins: Vec<Vec3>,
    /// Work counters, including the cumulative dissipated energy.
    pub stats: PipelineStats,
}

/// Pair slots per parallel task.
const PAIR_CHUNK: usize = 1024;
/// Particles per parallel task.
const PARTICLE_CHUNK: usize = 256;

/// Scratch memory and bookkeeping for the DEM step; see the module documentation.
#[derive(Debug, Clone, Default)]
pub struct DemPipeline {
    images: Option<ImageTable>,
    reaction: Vec<Reaction>,
    own: Vec<Reaction>,
    reference_positions: Vec<Vec3>,
    reference_wall_origins: Vec<Vec3>,
    /// (particle count, layout version) the contact set was built for.
    built_for: Option<(usize, u64)>,
    forces_valid: bool,
    checked_for: Option<(usize, u64)>,
    time_step_report: Option<TimeStepReport>,
    chunk_dissipation: Vec<Real>,
    /// Trust the force columns at the first step (restart).
    resume: bool,
    /// Work counters.
    pub stats: PipelineStats,
}

/// Uniform grid of cubic cells over a bounding box.
struct Grid {
    origin: Vec3,
    inv_cell: Real,
    dims: [usize; 3],
}

impl Grid {
    fn new(lo: Vec3, hi: Vec3, min_cell: Real, entries: usize) -> Self {
        let extent = (hi - lo).map(|e| e.max(min_cell));
        let mut cell = min_cell;
        let limit = (4 * entries + 64) as Real;
        for _ in 0..4 {
            let count: Real = extent.iter().map(|e| (e / cell).ceil().max(1.0)).product();
            if count <= limit {
                break;
            }
            cell *= (count / limit).cbrt() * 1.01;
        }
        let dims = [0, 1, 2].map(|a| ((extent[a] / cell).ceil() as usize).max(1));
        Self {
            origin: lo,
            inv_cell: 1.0 / cell,
            dims,
        }
    }
    #[inline]
    fn coords(&self, x: &Vec3) -> [usize; 3] {
        [0, 1, 2].map(|a| {
            let c = ((x[a] - self.origin[a]) * self.inv_cell).floor();
            (c.max(0.0) as usize).min(self.dims[a] - 1)
        })
    }
    #[inline]
    fn linear(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }
    fn cell_count(&self) -> usize {
        self.dims.iter().product()
    }
}

/// Exact exponential map of a rotation by `omega · dt` applied to `q` (the orientation update
/// of a rigid body with world-frame angular velocity ω, valid for any shape).
#[inline]
fn rotate_orientation(q: &UnitQuat, omega: &Vec3, dt: Real) -> UnitQuat {
    let theta2 = omega.norm_squared() * dt * dt;
    if theta2 == 0.0 {
        return *q;
    }
    // cos(θ/2) and sin(θ/2)/θ; Taylor series below θ = 0.01 (error < 1e-17).
    let (c, s_over_theta) = if theta2 < 1e-4 {
        (
            1.0 - theta2 * (1.0 / 8.0) + theta2 * theta2 * (1.0 / 384.0),
            0.5 - theta2 * (1.0 / 48.0) + theta2 * theta2 * (1.0 / 3840.0),
        )
    } else {
        let theta = theta2.sqrt();
        ((0.5 * theta).cos(), (0.5 * theta).sin() / theta)
    };
    let v = omega * (dt * s_over_theta);
    // Hamilton product (c, v) ⊗ (w, u), written out: (c w − v·u, c u + w v + v × u).
    let (w, u) = (q.w, q.imag());
    let scalar = c * w - v.dot(&u);
    let vector = u * c + v * w + v.cross(&u);
    let increment = nalgebra::Quaternion::from_parts(scalar, vector);
    UnitQuat::new_unchecked(increment)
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
        params.validate()?;
        self.images(&params.boundaries)?;
        if self.checked_for != Some((particles.len(), params.dt.to_bits())) {
            self.time_step_report = Some(check_time_step(
                params.dt,
                particles,
                materials,
                &params.time_step_limits,
            )?);
            self.checked_for = Some((particles.len(), params.dt.to_bits()));
        }
        let layout = (particles.len(), particles.layout_version());
        if self.built_for != Some(layout) || self.reference_wall_origins.len() != walls.len() {
            self.forces_valid = false;
        }
        let mut rebuilt = false;
        if !self.forces_valid {
            self.rebuild(particles, contacts, walls, materials, params)?;
            rebuilt = true;
            // Forces at the start of the very first step; dt = 0 leaves the histories unchanged.
            // A resumed run trusts the force and torque columns it was handed instead.
            if !std::mem::take(&mut self.resume) {
                self.compute_forces(
                    model, particles, contacts, walls, materials, params, 0.0, false,
                )?;
            }
            self.forces_valid = true;
        }
        let dt = params.dt;
        let clock = Instant::now();
        let max_disp2 = kick_drift(
            particles,
            &self.reference_positions,
            dt,
            params.integrate_orientation,
        );
        self.stats.drift_seconds += clock.elapsed().as_secs_f64();
        let mut max_wall2: Real = 0.0;
        for (w, origin) in walls.iter_mut().zip(&self.reference_wall_origins) {
            w.advance(dt);
            max_wall2 = max_wall2.max((w.origin() - origin).norm_squared());
        }
        let trigger = 0.25 * params.skin * params.skin;
        if !(max_disp2 <= trigger && max_wall2 <= trigger) {
            if !max_disp2.is_finite() {
                return Err(self.non_finite(particles));
            }
            self.rebuild(particles, contacts, walls, materials, params)?;
            rebuilt = true;
        }
        let dissipation = self.compute_forces(
            model, particles, contacts, walls, materials, params, dt, true,
        )?;
        self.stats.steps += 1;
        self.stats.dissipated_energy += dissipation;
        Ok(StepReport {
            rebuilt,
            dissipation,
        })
    }

    fn non_finite(&self, particles: &ParticleSet) -> DemError {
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

    /// Evaluates all contacts, sums forces per particle and, if `kick`, applies the second
    /// half kick. Returns the energy dissipated in the step.
    ///
    /// Pass 1 runs over fixed blocks of particles: each particle evaluates the pairs it is the
    /// first body of (they are contiguous), sums their action on itself and leaves the reaction
    /// on the second body in the second body's slot (`ContactSet::j_slot`). Pass 2 runs over
    /// the same blocks: each particle adds its contiguous run of reactions (ascending pair
    /// order) and its wall contacts, then kicks. Every sum has a fixed order, so the result
    /// does not depend on the number of threads.
    #[allow(clippy::too_many_arguments)]
    fn compute_forces<M: ContactModel>(
        &mut self,
        model: &M,
        particles: &mut ParticleSet,
        contacts: &mut ContactSet<M::History>,
        walls: &[Wall],
        materials: &MaterialTable,
        params: &DemParams,
        dt: Real,
        kick: bool,
    ) -> Result<Real, DemError> {
        let clock = Instant::now();
        let images = self.images.as_ref().expect("image table built in step");
        let n = particles.len();
        let blocks = n.div_ceil(PARTICLE_CHUNK);
        self.reaction
            .resize(contacts.pairs.len(), Reaction::default());
        self.own.resize(n, Reaction::default());
        self.chunk_dissipation.clear();
        self.chunk_dissipation.resize(2 * blocks, 0.0);
        let (pair_sums, wall_sums) = self.chunk_dissipation.split_at_mut(blocks);
        let set_i_start = &contacts.i_start;
        // Split the pair-ordered histories at block boundaries.
        let mut pair_blocks = Vec::with_capacity(blocks);
        {
            let mut history: &mut [M::History] = &mut contacts.history;
            for b in 0..blocks {
                let lo = set_i_start[b * PARTICLE_CHUNK] as usize;
                let hi = set_i_start[((b + 1) * PARTICLE_CHUNK).min(n)] as usize;
                let (h, h_rest) = std::mem::take(&mut history).split_at_mut(hi - lo);
                history = h_rest;
                pair_blocks.push(h);
            }
        }
        check_pair_indices(&contacts.pairs, n)?;
        {
            let p = PairColumns::new(particles)?;
            let p = &p;
            let pairs = &contacts.pairs;
            let j_slot = &contacts.j_slot;
            let reaction = ReactionSlots::new(&mut self.reaction);
            pair_blocks
                .into_par_iter()
                .zip(self.own.par_chunks_mut(PARTICLE_CHUNK))
                .zip(pair_sums.par_iter_mut())
                .enumerate()
                .for_each(|(b, ((history, own), sum))| {
                    let first = b * PARTICLE_CHUNK;
                    let offset = set_i_start[first] as usize;
                    *sum = pair_block_dispatch(
                        model, p, materials, images, pairs, j_slot, first, offset, history,
                        &reaction, own, dt,
                    );
                });
        }
        self.stats.contact_seconds += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let mut wall_blocks = Vec::with_capacity(blocks);
        {
            let mut history: &mut [M::History] = &mut contacts.wall_history;
            for b in 0..blocks {
                let lo = contacts.wall_start[b * PARTICLE_CHUNK] as usize;
                let hi = contacts.wall_start[((b + 1) * PARTICLE_CHUNK).min(n)] as usize;
                let (h, rest) = std::mem::take(&mut history).split_at_mut(hi - lo);
                history = rest;
                wall_blocks.push(h);
            }
        }
        let ParticleSet {
            velocity,
            angular_velocity,
            force,
            torque,
            mass,
            inertia,
            flags,
            external_force,
            external_torque,
            material,
            id,
            position,
            radius,
            ..
        } = particles;
        let inputs = GatherInputs {
            model,
            materials,
            walls,
            reaction: &self.reaction,
            own: &self.own,
            j_start: &contacts.j_start,
            wall_pairs: &contacts.wall_pairs,
            wall_start: &contacts.wall_start,
            gravity: params.gravity,
            dt,
            kick,
            flags,
            mass,
            inertia,
            external_force,
            external_torque,
            material,
            position,
            radius,
        };
        let bad = velocity
            .par_chunks_mut(PARTICLE_CHUNK)
            .zip(angular_velocity.par_chunks_mut(PARTICLE_CHUNK))
            .zip(force.par_chunks_mut(PARTICLE_CHUNK))
            .zip(torque.par_chunks_mut(PARTICLE_CHUNK))
            .zip(wall_blocks.into_par_iter())
            .zip(wall_sums.par_iter_mut())
            .enumerate()
            .filter_map(|(b, (((((v, w), f), t), wall_history), wall_sum))| {
                let (dissipated, bad) = gather_block_dispatch(
                    &inputs,
                    b * PARTICLE_CHUNK,
                    BlockColumns { v, w, f, t },
                    wall_history,
                );
                *wall_sum = dissipated;
                bad
            })
            .min();
        self.stats.gather_seconds += clock.elapsed().as_secs_f64();
        if let Some(k) = bad {
            let (quantity, value) = [
                ("velocity", velocity[k]),
                ("angular velocity", angular_velocity[k]),
                ("force", force[k]),
            ]
            .into_iter()
            .find_map(|(q, v)| v.iter().find(|c| !c.is_finite()).map(|&c| (q, c)))
            .unwrap_or(("state", Real::NAN));
            return Err(CoreError::NonFinite {
                quantity: quantity.into(),
                value,
                location: Location::Particle(id[k]),
            }
            .into());
        }
        // Fixed blocks summed in order: the total does not depend on the thread count.
        Ok(self.chunk_dissipation.iter().sum())
    }

    /// Wraps particles into the primary domain, re-sorts them by grid cell, and rebuilds the
    /// particle and wall neighbour lists, carrying histories over by id.
    #[allow(clippy::needless_range_loop)] // many columns indexed by the same particle
    fn rebuild<H: ContactHistory>(
        &mut self,
        particles: &mut ParticleSet,
        contacts: &mut ContactSet<H>,
        walls: &[Wall],
        materials: &MaterialTable,
        params: &DemParams,
    ) -> Result<(), DemError> {
        let clock = Instant::now();
        let images = self.images.as_ref().expect("image table built in step");
        for w in walls {
            materials.check_index(w.material as usize)?;
        }
        let n = particles.len();
        if n >= u32::MAX as usize {
            return Err(
                CoreError::invalid("particle count", n as Real, "fewer than 2^32 - 1").into(),
            );
        }
        // 1. Old histories by id, valid only if the indices still mean what they meant.
        let indices_valid = match self.built_for {
            Some((count, version)) => version == particles.layout_version() && count <= n,
            None => contacts.i_start.len() == n + 1,
        };
        let (old_pairs, old_walls) = if let Some(restored) = contacts.restored.take() {
            restored
        } else if indices_valid {
            (
                contacts.keyed_pair_history(&particles.id),
                contacts.keyed_wall_history(&particles.id),
            )
        } else {
            (Vec::new(), Vec::new())
        };
        // 2. Wrap through periodic / cyclic boundaries.
        let mut wrap_rotation = vec![IDENTITY_IMAGE; n];
        let mut max_radius: Real = 0.0;
        let mut lo = Vec3::repeat(Real::INFINITY);
        let mut hi = Vec3::repeat(Real::NEG_INFINITY);
        for k in 0..n {
            if !particles.flags[k].is_active() {
                continue;
            }
            materials.check_index(particles.material[k] as usize)?;
            for _ in 0..3 {
                let code = images.wrap_code(&particles.position[k]);
                if code == IDENTITY_IMAGE {
                    break;
                }
                let t = images.get(code);
                particles.position[k] = images.apply_point(code, &particles.position[k]);
                if t.rotates {
                    particles.velocity[k] = t.rotation * particles.velocity[k];
                    particles.angular_velocity[k] = t.rotation * particles.angular_velocity[k];
                    particles.orientation[k] = t.rotation_quat * particles.orientation[k];
                    particles.force[k] = t.rotation * particles.force[k];
                    particles.torque[k] = t.rotation * particles.torque[k];
                    particles.external_force[k] = t.rotation * particles.external_force[k];
                    particles.external_torque[k] = t.rotation * particles.external_torque[k];
                    wrap_rotation[k] = code;
                }
            }
            particles.orientation[k].renormalize();
            let x = particles.position[k];
            if !x.iter().all(|c| c.is_finite()) {
                return Err(self.non_finite(particles));
            }
            max_radius = max_radius.max(particles.radius[k]);
            lo = lo.inf(&x);
            hi = hi.sup(&x);
        }
        let cutoff = 2.0 * max_radius + params.skin;
        if let Some(period) = images.shortest_period()
            && period < 2.0 * cutoff
        {
            return Err(DemError::InvalidBoundary(format!(
                "periodic length {period} m is shorter than two neighbour cut-offs ({cutoff} m)"
            )));
        }
        // 3. Spatial re-sort by cell (inactive particles last); stable counting sort.
        if n > 0 && lo.x.is_finite() {
            let grid = Grid::new(lo, hi, cutoff, n);
            let cells = grid.cell_count();
            let cell_of: Vec<usize> = (0..n)
                .map(|k| {
                    if particles.flags[k].is_active() {
                        grid.linear(grid.coords(&particles.position[k]))
                    } else {
                        cells
                    }
                })
                .collect();
            let mut start = vec![0u32; cells + 2];
            for &c in &cell_of {
                start[c + 1] += 1;
            }
            for c in 0..=cells {
                start[c + 1] += start[c];
            }
            let mut order = vec![0u32; n];
            for (k, &c) in cell_of.iter().enumerate() {
                order[start[c] as usize] = k as u32;
                start[c] += 1;
            }
            if order.iter().enumerate().any(|(k, &o)| o as usize != k) {
                particles.permute(&order);
                wrap_rotation = order.iter().map(|&k| wrap_rotation[k as usize]).collect();
            }
        }
        // 4. Grid entries: real particles and their ghost images.
        let mut entry_pos = Vec::with_capacity(n);
        let mut entry_index = Vec::with_capacity(n);
        let mut entry_image = Vec::with_capacity(n);
        let mut codes = Vec::new();
        for k in 0..n {
            if !particles.flags[k].is_active() {
                continue;
            }
            let x = particles.position[k];
            entry_pos.push(x);
            entry_index.push(k as u32);
            entry_image.push(IDENTITY_IMAGE);
            if images.boundaries().has_images() {
                codes.clear();
                images.ghost_codes(&x, cutoff, &mut codes);
                for &c in &codes {
                    let g = images.apply_point(c, &x);
                    lo = lo.inf(&g);
                    hi = hi.sup(&g);
                    entry_pos.push(g);
                    entry_index.push(k as u32);
                    entry_image.push(c);
                }
            }
        }
        let entries = entry_pos.len();
        let grid = Grid::new(lo, hi, cutoff, entries.max(1));
        let cells = grid.cell_count();
        let entry_cell: Vec<usize> = entry_pos
            .iter()
            .map(|x| grid.linear(grid.coords(x)))
            .collect();
        let mut cell_start = vec![0u32; cells + 1];
        for &c in &entry_cell {
            cell_start[c + 1] += 1;
        }
        for c in 0..cells {
            cell_start[c + 1] += cell_start[c];
        }
        let mut fill = cell_start.clone();
        let mut sorted_pos = vec![Vec3::zeros(); entries];
        let mut sorted_index = vec![0u32; entries];
        let mut sorted_image = vec![0u16; entries];
        for e in 0..entries {
            let slot = &mut fill[entry_cell[e]];
            sorted_pos[*slot as usize] = entry_pos[e];
            sorted_index[*slot as usize] = entry_index[e];
            sorted_image[*slot as usize] = entry_image[e];
            *slot += 1;
        }
        // 5. Pair search, in parallel over particles; chunks concatenated in order.
        let skin = params.skin;
        let p: &ParticleSet = particles;
        let chunks: Vec<Vec<PairEntry>> = (0..n)
            .into_par_iter()
            .chunks(PARTICLE_CHUNK)
            .map(|ks| {
                let mut out = Vec::with_capacity(ks.len() * 8);
                for k in ks {
                    if !p.flags[k].is_active() {
                        continue;
                    }
                    let x = p.position[k];
                    let (rk, idk) = (p.radius[k], p.id[k]);
                    let c = grid.coords(&x);
                    for cz in c[2].saturating_sub(1)..=(c[2] + 1).min(grid.dims[2] - 1) {
                        for cy in c[1].saturating_sub(1)..=(c[1] + 1).min(grid.dims[1] - 1) {
                            let row = grid.linear([0, cy, cz]);
                            let first = row + c[0].saturating_sub(1);
                            let last = row + (c[0] + 1).min(grid.dims[0] - 1);
                            for e in cell_start[first] as usize..cell_start[last + 1] as usize {
                                let q = sorted_index[e] as usize;
                                if p.id[q] <= idk {
                                    continue;
                                }
                                let reach = rk + p.radius[q] + skin;
                                if (sorted_pos[e] - x).norm_squared() < reach * reach {
                                    out.push(PairEntry {
                                        i: k as u32,
                                        j: q as u32,
                                        image: sorted_image[e],
                                    });
                                }
                            }
                        }
                    }
                }
                out
            })
            .collect();
        contacts.pairs.clear();
        for c in &chunks {
            contacts.pairs.extend_from_slice(c);
        }
        // 6. Carry histories over by id, rotating those whose first body was wrapped.
        let lookup = |old: &[KeyedHistory<H>], key: (u64, u64), rotation_code: u16| -> H {
            match old.binary_search_by_key(&key, |k| k.key) {
                Ok(found) => {
                    let mut h = old[found].history;
                    if rotation_code != IDENTITY_IMAGE {
                        h.rotate(&images.get(rotation_code).rotation);
                    }
                    h
                }
                Err(_) => H::default(),
            }
        };
        contacts.history = contacts
            .pairs
            .par_iter()
            .with_min_len(PAIR_CHUNK)
            .map(|e| {
                lookup(
                    &old_pairs,
                    (p.id[e.i as usize], p.id[e.j as usize]),
                    wrap_rotation[e.i as usize],
                )
            })
            .collect();
        // 7. Particle–wall pairs.
        contacts.wall_pairs.clear();
        for k in 0..n {
            if !p.flags[k].is_active() {
                continue;
            }
            for (w, wall) in walls.iter().enumerate() {
                if let Some((distance, _)) = wall.distance(&p.position[k])
                    && distance < p.radius[k] + skin
                {
                    contacts.wall_pairs.push(WallEntry {
                        particle: k as u32,
                        wall: w as u32,
                    });
                }
            }
        }
        contacts.wall_history = contacts
            .wall_pairs
            .iter()
            .map(|e| {
                lookup(
                    &old_walls,
                    (p.id[e.particle as usize], u64::from(e.wall)),
                    wrap_rotation[e.particle as usize],
                )
            })
            .collect();
        contacts.index(n);
        self.reference_positions.clone_from(&particles.position);
        self.reference_wall_origins = walls.iter().map(Wall::origin).collect();
        self.built_for = Some((n, particles.layout_version()));
        self.stats.rebuilds += 1;
        self.stats.neighbour_seconds += clock.elapsed().as_secs_f64();
        Ok(())
    }

    /// The particle–particle contacts with positive overlap at the current positions (for
    /// contact heat conduction and output). Valid after a step.
    pub fn particle_contacts<H>(
        &self,
        particles: &ParticleSet,
        contacts: &ContactSet<H>,
    ) -> Vec<ParticleContact> {
        let Some(images) = self.images.as_ref() else {
            return Vec::new();
        };
        contacts
            .pairs
            .iter()
            .filter_map(|e| {
                let (i, j) = (e.i as usize, e.j as usize);
                let d = images.apply_point(e.image, &particles.position[j]) - particles.position[i];
                let dist = d.norm();
                let overlap = particles.radius[i] + particles.radius[j] - dist;
                (overlap > 0.0).then(|| {
                    let r_eff = particles.radius[i] * particles.radius[j]
                        / (particles.radius[i] + particles.radius[j]);
                    ParticleContact {
                        i,
                        j,
                        id_i: particles.id[i],
                        id_j: particles.id[j],
                        normal: d / dist,
                        overlap,
                        contact_radius: (r_eff * overlap).sqrt(),
                        image: e.image,
                    }
                })
            })
            .collect()
    }

    /// The particle–wall contacts with positive overlap at the current positions.
    pub fn wall_contacts<H>(
        &self,
        particles: &ParticleSet,
        contacts: &ContactSet<H>,
        walls: &[Wall],
    ) -> Vec<WallContact> {
        contacts
            .wall_pairs
            .iter()
            .filter_map(|e| {
                let k = e.particle as usize;
                let (distance, normal) = walls
                    .get(e.wall as usize)?
                    .distance(&particles.position[k])?;
                let overlap = particles.radius[k] - distance;
                (overlap > 0.0).then(|| WallContact {
                    particle: k,
                    id: particles.id[k],
                    wall: e.wall as usize,
                    normal,
                    overlap,
                    contact_radius: (particles.radius[k] * overlap).sqrt(),
                })
            })
            .collect()
    }

    /// Kinetic, rotational, gravitational and elastic energy now, and the dissipation so far.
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
        for k in 0..particles.len() {
            if !particles.flags[k].is_active() {
                continue;
            }
            report.kinetic += 0.5 * particles.mass[k] * particles.velocity[k].norm_squared();
            report.rotational +=
                0.5 * particles.inertia[k] * particles.angular_velocity[k].norm_squared();
            report.potential -= particles.mass[k] * params.gravity.dot(&particles.position[k]);
        }
        let Some(images) = self.images.as_ref() else {
            return report;
        };
        for (e, h) in contacts.pairs.iter().zip(&contacts.history) {
            if let Some(g) = pair_geometry(particles, images, e) {
                let pair = materials.pair(
                    particles.material[e.i as usize],
                    particles.material[e.j as usize],
                );
                report.elastic += model.elastic_energy(pair, &g, h);
            }
        }
        for (e, h) in contacts.wall_pairs.iter().zip(&contacts.wall_history) {
            if let Some(wall) = walls.get(e.wall as usize)
                && let Some(g) = wall_geometry(particles, wall, e.particle as usize)
            {
                let pair = materials.pair(particles.material[e.particle as usize], wall.material);
                report.elastic += model.elastic_energy(pair, &g, h);
            }
        }
        report
    }
}

/// First half kick and drift of every moving particle; returns the largest squared
/// displacement since the last rebuild.
#[inline(never)]
fn kick_drift(particles: &mut ParticleSet, reference: &[Vec3], dt: Real, orient: bool) -> Real {
    let half = 0.5 * dt;
    let ParticleSet {
        position,
        velocity,
        orientation,
        angular_velocity,
        force,
        torque,
        mass,
        inertia,
        flags,
        ..
    } = particles;
    position
        .par_chunks_mut(PARTICLE_CHUNK)
        .zip(velocity.par_chunks_mut(PARTICLE_CHUNK))
        .zip(orientation.par_chunks_mut(PARTICLE_CHUNK))
        .zip(angular_velocity.par_chunks_mut(PARTICLE_CHUNK))
        .enumerate()
        .map(|(chunk, (((x, v), q), w))| {
            let base = chunk * PARTICLE_CHUNK;
            let block = base..base + x.len();
            // Cut to the block so that indexing by `m` needs no bounds checks.
            let (v, q, w) = (&mut v[..x.len()], &mut q[..x.len()], &mut w[..x.len()]);
            let (flags, force, torque) = (
                &flags[block.clone()],
                &force[block.clone()],
                &torque[block.clone()],
            );
            let (mass, inertia, reference) = (
                &mass[block.clone()],
                &inertia[block.clone()],
                &reference[block],
            );
            let mut max_disp2: Real = 0.0;
            for m in 0..x.len() {
                if !flags[m].is_moving() {
                    continue;
                }
                v[m] += force[m] * (half / mass[m]);
                w[m] += torque[m] * (half / inertia[m]);
                x[m] += v[m] * dt;
                if orient {
                    q[m] = rotate_orientation(&q[m], &w[m], dt);
                }
                max_disp2 = max_disp2.max((x[m] - reference[m]).norm_squared());
            }
            max_disp2
        })
        .reduce(|| 0.0, Real::max)
}

/// Geometry of a listed particle pair, `None` if the surfaces do not overlap.
#[inline(always)]
fn pair_geometry(p: &ParticleSet, images: &ImageTable, e: &PairEntry) -> Option<ContactGeometry> {
    let (i, j) = (e.i as usize, e.j as usize);
    let columns = PairColumns::new(p).expect("particle columns of equal length");
    assert!(
        i.max(j) < columns.len,
        "neighbour pair past the particle set"
    );
    let xj = if e.image == IDENTITY_IMAGE {
        p.position[j]
    } else {
        images.apply_point(e.image, &p.position[j])
    };
    let (ri, rj) = (p.radius[i], p.radius[j]);
    let d = xj - p.position[i];
    let dist2 = d.norm_squared();
    let sum = ri + rj;
    if dist2 >= sum * sum {
        return None;
    }
    let dist = dist2.sqrt();
    let overlap = sum - dist;
    let effective_radius = ri * rj / sum;
    let (mi, mj) = (p.mass[i], p.mass[j]);
    Some(pair_geometry_from(
        &columns,
        images,
        e,
        d * (1.0 / dist),
        overlap,
        effective_radius,
        mi * mj / (mi + mj),
        (effective_radius * overlap.max(0.0)).sqrt(),
    ))
}

/// Geometry of the touching pair `e` given its unit normal, overlap, effective radius and mass
/// and contact radius (computed beforehand, in a batch); reads the velocities of both bodies.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_geometry_from(
    p: &PairColumns<'_>,
    images: &ImageTable,
    e: &PairEntry,
    normal: Vec3,
    overlap: Real,
    effective_radius: Real,
    effective_mass: Real,
    contact_radius: Real,
) -> ContactGeometry {
    let (i, j) = (e.i as usize, e.j as usize);
    let (vj, wj) = if e.image != IDENTITY_IMAGE && images.get(e.image).rotates {
        let t = images.get(e.image);
        (
            t.rotation * p.velocity(j),
            t.rotation * p.angular_velocity(j),
        )
    } else {
        (p.velocity(j), p.angular_velocity(j))
    };
    let (ri, rj) = (p.radius(i), p.radius(j));
    let (vi, wi) = (p.velocity(i), p.angular_velocity(i));
    let (lever_i, lever_j) = (ri - 0.5 * overlap, rj - 0.5 * overlap);
    let arm_i = normal * lever_i;
    let arm_j = normal * -lever_j;
    // ωᵢ × armᵢ − ωⱼ × armⱼ with both arms along the normal: one cross product.
    let spin = (wi * lever_i + wj * lever_j).cross(&normal);
    ContactGeometry {
        normal,
        overlap,
        relative_velocity: vi - vj + spin,
        relative_angular_velocity: wi - wj,
        effective_radius,
        effective_mass,
        contact_radius,
        arm_i,
        arm_j,
        radius_i: ri,
        radius_j: rj,
        mass_i: p.mass(i),
        mass_j: p.mass(j),
        inertia_i: p.inertia(i),
        inertia_j: p.inertia(j),
    }
}

/// The particle columns the pair pass reads, indexed without per-access bounds checks: the
/// pair loop reads about a dozen of them per pair, and the checks were a tenth of its
/// instructions. Built only after checking that the columns have equal length; every index
/// passed to the accessors must be below [`PairColumns::len`] — the pair pass checks all pair
/// indices once per step ([`check_pair_indices`]).
#[derive(Clone, Copy)]
struct PairColumns<'a> {
    len: usize,
    position: &'a [Vec3],
    velocity: &'a [Vec3],
    angular_velocity: &'a [Vec3],
    radius: &'a [Real],
    mass: &'a [Real],
    inertia: &'a [Real],
    material: &'a [u32],
}

macro_rules! unchecked_column {
    ($name:ident, $ty:ty) => {
        #[inline(always)]
        fn $name(&self, k: usize) -> $ty {
            debug_assert!(k < self.len);
            // SAFETY: `k < self.len` (the contract of this type, checked per step for the pair
            // indices), and every column has `self.len` entries (checked in `new`).
            unsafe { *self.$name.get_unchecked(k) }
        }
    };
}

impl<'a> PairColumns<'a> {
    fn new(p: &'a ParticleSet) -> Result<Self, DemError> {
        p.check_columns()?;
        Ok(Self {
            len: p.len(),
            position: &p.position,
            velocity: &p.velocity,
            angular_velocity: &p.angular_velocity,
            radius: &p.radius,
            mass: &p.mass,
            inertia: &p.inertia,
            material: &p.material,
        })
    }
    unchecked_column!(position, Vec3);
    unchecked_column!(velocity, Vec3);
    unchecked_column!(angular_velocity, Vec3);
    unchecked_column!(radius, Real);
    unchecked_column!(mass, Real);
    unchecked_column!(inertia, Real);
    unchecked_column!(material, u32);
}

/// Checks that every pair refers to particles below `n` (the contract of [`PairColumns`]);
/// the pair list is public, so it is checked every step, branch-free, before the pair pass.
fn check_pair_indices(pairs: &[PairEntry], n: usize) -> Result<(), DemError> {
    let out_of_range = |e: &PairEntry| e.i as usize >= n || e.j as usize >= n;
    // Checked without branches; the offender is looked up only if there is one.
    let n32 = u32::try_from(n).unwrap_or(u32::MAX);
    // In parallel: a serial pass here would cap the two-thread speed-up (Amdahl).
    let all_in_range = pairs.par_chunks(PAIR_CHUNK).all(|chunk| {
        chunk
            .iter()
            .fold(true, |ok, e| ok & (e.i < n32) & (e.j < n32))
    });
    if !all_in_range && let Some(e) = pairs.iter().find(|e| out_of_range(e)) {
        return Err(CoreError::invalid(
            "neighbour pair index",
            Real::from(e.i.max(e.j)),
            format!("below the particle count {n}"),
        )
        .into());
    }
    Ok(())
}

/// Geometry of a particle–wall pair, `None` if not overlapping.
#[inline(always)]
fn wall_geometry(p: &ParticleSet, wall: &Wall, k: usize) -> Option<ContactGeometry> {
    wall_contact_geometry(
        &p.position[k],
        &p.velocity[k],
        &p.angular_velocity[k],
        p.radius[k],
        p.mass[k],
        p.inertia[k],
        wall,
    )
}

/// Geometry of a sphere (centre `x`, velocity `v`, angular velocity `omega`, radius `r`, mass
/// `m`, moment of inertia `inertia`) touching `wall`; `None` if not overlapping.
#[inline(always)]
fn wall_contact_geometry(
    x: &Vec3,
    v: &Vec3,
    omega: &Vec3,
    r: Real,
    m: Real,
    inertia: Real,
    wall: &Wall,
) -> Option<ContactGeometry> {
    let (distance, normal) = wall.distance(x)?;
    let overlap = r - distance;
    if overlap <= 0.0 {
        return None;
    }
    let arm_i = normal * distance;
    Some(ContactGeometry {
        normal,
        overlap,
        relative_velocity: v + omega.cross(&arm_i) - wall.velocity,
        relative_angular_velocity: *omega,
        effective_radius: r,
        effective_mass: m,
        contact_radius: (r * overlap).sqrt(),
        arm_i,
        arm_j: Vec3::zeros(),
        radius_i: r,
        radius_j: Real::INFINITY,
        mass_i: m,
        mass_j: Real::INFINITY,
        inertia_i: inertia,
        inertia_j: Real::INFINITY,
    })
}

/// Pairs whose distances are computed together before their contact laws are evaluated.
///
/// The distance and effective radius of a pair cost a square root and two divisions, and the
/// law needs them before it can start its own square roots; evaluating a batch of distances
/// in a short loop first lets the processor overlap those latencies across pairs.
const PAIR_BATCH: usize = 16;

/// Distances and derived quantities of up to [`PAIR_BATCH`] pairs, as a structure of arrays so
/// the arithmetic runs in SIMD lanes. Lanes past the batch's length hold harmless values.
struct BatchGeometry {
    /// xⱼ − xᵢ (components), m; becomes the unit normal in [`BatchGeometry::evaluate`].
    normal_x: [Real; PAIR_BATCH],
    normal_y: [Real; PAIR_BATCH],
    normal_z: [Real; PAIR_BATCH],
    /// rᵢ + rⱼ, m.
    radius_sum: [Real; PAIR_BATCH],
    /// rᵢ rⱼ, m².
    radius_product: [Real; PAIR_BATCH],
    /// mᵢ + mⱼ, kg.
    mass_sum: [Real; PAIR_BATCH],
    /// mᵢ mⱼ, kg².
    mass_product: [Real; PAIR_BATCH],
    /// 1 if the surfaces overlap, else 0.
    touching: [Real; PAIR_BATCH],
    /// δ = rᵢ + rⱼ − |xⱼ − xᵢ|, m.
    overlap: [Real; PAIR_BATCH],
    /// R*, m.
    effective_radius: [Real; PAIR_BATCH],
    /// m*, kg.
    effective_mass: [Real; PAIR_BATCH],
    /// √(R* max(δ, 0)), m.
    contact_radius: [Real; PAIR_BATCH],
}

impl Default for BatchGeometry {
    fn default() -> Self {
        let zero = [0.0; PAIR_BATCH];
        let one = [1.0; PAIR_BATCH];
        Self {
            normal_x: one,
            normal_y: zero,
            normal_z: zero,
            radius_sum: one,
            radius_product: one,
            mass_sum: one,
            mass_product: one,
            touching: zero,
            overlap: zero,
            effective_radius: zero,
            effective_mass: zero,
            contact_radius: zero,
        }
    }
}

impl BatchGeometry {
    /// Gathers positions, radii and masses of the pairs `batch` (at most [`PAIR_BATCH`]).
    #[inline(always)]
    fn load(&mut self, p: &PairColumns<'_>, images: &ImageTable, batch: &[PairEntry]) {
        for (s, e) in batch.iter().enumerate() {
            let (i, j) = (e.i as usize, e.j as usize);
            let xj = if e.image == IDENTITY_IMAGE {
                p.position(j)
            } else {
                images.apply_point(e.image, &p.position(j))
            };
            let d = xj - p.position(i);
            let (ri, rj) = (p.radius(i), p.radius(j));
            let (mi, mj) = (p.mass(i), p.mass(j));
            self.normal_x[s] = d.x;
            self.normal_y[s] = d.y;
            self.normal_z[s] = d.z;
            self.radius_sum[s] = ri + rj;
            self.radius_product[s] = ri * rj;
            self.mass_sum[s] = mi + mj;
            self.mass_product[s] = mi * mj;
        }
        // A short last batch: lanes past its end compute a separated unit pair.
        for s in batch.len()..PAIR_BATCH {
            self.normal_x[s] = 1.0e3;
            self.normal_y[s] = 0.0;
            self.normal_z[s] = 0.0;
            self.radius_sum[s] = 1.0;
            self.radius_product[s] = 1.0;
            self.mass_sum[s] = 1.0;
            self.mass_product[s] = 1.0;
        }
    }

    /// Distances, normals, overlaps, R*, m* and contact radii of all lanes (the same
    /// operations, in the same order, as for a single pair).
    #[inline(always)]
    fn evaluate(&mut self) {
        for s in 0..PAIR_BATCH {
            let (dx, dy, dz) = (self.normal_x[s], self.normal_y[s], self.normal_z[s]);
            let dist2 = dx * dx + dy * dy + dz * dz;
            let sum = self.radius_sum[s];
            let dist = dist2.sqrt();
            let inverse = 1.0 / dist;
            let overlap = sum - dist;
            let effective_radius = self.radius_product[s] / sum;
            self.touching[s] = if dist2 < sum * sum { 1.0 } else { 0.0 };
            self.normal_x[s] = dx * inverse;
            self.normal_y[s] = dy * inverse;
            self.normal_z[s] = dz * inverse;
            self.overlap[s] = overlap;
            self.effective_radius[s] = effective_radius;
            self.effective_mass[s] = self.mass_product[s] / self.mass_sum[s];
            self.contact_radius[s] = (effective_radius * overlap.max(0.0)).sqrt();
        }
    }
}

/// Pass 1 for the particles `first..first + own.len()`: evaluates the pairs each is the first
/// body of, stores its own total in `own` and the reaction on the second body in `reaction`.
/// `history` and `reaction` start at pair index `offset`. Returns the block's dissipation.
///
/// The pairs of the block are contiguous and grouped by first body in ascending order, so the
/// block is walked in batches of [`PAIR_BATCH`] pairs regardless of which particle they
/// belong to; each particle's own total is summed in pair order, as before.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_block<M: ContactModel>(
    model: &M,
    p: &PairColumns<'_>,
    materials: &MaterialTable,
    images: &ImageTable,
    pairs: &[PairEntry],
    j_slot: &[u32],
    first: usize,
    offset: usize,
    history: &mut [M::History],
    reaction: &ReactionSlots<'_>,
    own: &mut [Reaction],
    dt: Real,
) -> Real {
    own.fill(Reaction::default());
    let block_pairs = &pairs[offset..offset + history.len()];
    let mut dissipated = 0.0;
    let mut batch_geometry = BatchGeometry::default();
    let block_slots = &j_slot[offset..offset + history.len()];
    for ((batch, history), slots) in block_pairs
        .chunks(PAIR_BATCH)
        .zip(history.chunks_mut(PAIR_BATCH))
        .zip(block_slots.chunks(PAIR_BATCH))
    {
        batch_geometry.load(p, images, batch);
        batch_geometry.evaluate();
        let BatchGeometry {
            normal_x,
            normal_y,
            normal_z,
            touching,
            overlap,
            effective_radius,
            effective_mass,
            contact_radius,
            ..
        } = &batch_geometry;
        // Lanes split into touching and separated ones without a branch per pair (whether a
        // neighbour pair touches is close to a coin toss in a settled bed, so a branch would
        // be mispredicted on about a third of the pairs).
        let (mut lanes, mut touching_count, mut separated_from) =
            ([0u8; PAIR_BATCH], 0, batch.len());
        for (s, &touch) in touching.iter().enumerate().take(batch.len()) {
            let touches = touch != 0.0;
            let index = if touches {
                touching_count
            } else {
                separated_from - 1
            };
            lanes[index] = s as u8;
            touching_count += usize::from(touches);
            separated_from -= usize::from(!touches);
        }
        for &s in &lanes[separated_from..batch.len()] {
            let s = usize::from(s);
            history[s] = M::History::default();
            reaction.write(slots[s], Reaction::default());
        }
        // Laws, for the pairs in contact, in pair order.
        for &s in &lanes[..touching_count] {
            let s = usize::from(s);
            let (e, h, slot) = (&batch[s], &mut history[s], slots[s]);
            let (i, j) = (e.i as usize, e.j as usize);
            let g = pair_geometry_from(
                p,
                images,
                e,
                Vec3::new(normal_x[s], normal_y[s], normal_z[s]),
                overlap[s],
                effective_radius[s],
                effective_mass[s],
                contact_radius[s],
            );
            let pair = materials.pair(p.material(i), p.material(j));
            let c = model.contact(pair, &g, h, dt);
            let o = &mut own[i - first];
            o.force += c.force;
            o.torque += c.torque_i;
            dissipated += c.dissipation;
            let (force, torque) = (-c.force, c.torque_j);
            let on_j = if e.image != IDENTITY_IMAGE && images.get(e.image).rotates {
                // Back from i's frame into j's.
                let back = images.get(e.image).rotation.transpose();
                Reaction {
                    force: back * force,
                    torque: back * torque,
                }
            } else {
                Reaction { force, torque }
            };
            reaction.write(slot, on_j);
        }
    }
    dissipated
}

/// [`pair_block`] compiled for the processor it runs on: with AVX2 (three-operand VEX
/// encoding, 4-lane batch geometry) where the processor has it, else for the baseline target.
/// Only IEEE-exact operations are used (no fused multiply–add), so both give the same bits.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn pair_block_dispatch<M: ContactModel>(
    model: &M,
    p: &PairColumns<'_>,
    materials: &MaterialTable,
    images: &ImageTable,
    pairs: &[PairEntry],
    j_slot: &[u32],
    first: usize,
    offset: usize,
    history: &mut [M::History],
    reaction: &ReactionSlots<'_>,
    own: &mut [Reaction],
    dt: Real,
) -> Real {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && !baseline_only() {
        // SAFETY: the processor supports AVX2 (checked just above).
        return unsafe {
            pair_block_avx2(
                model, p, materials, images, pairs, j_slot, first, offset, history, reaction, own,
                dt,
            )
        };
    }
    pair_block(
        model, p, materials, images, pairs, j_slot, first, offset, history, reaction, own, dt,
    )
}

/// Tests switch the AVX2 path off to compare it with the baseline one.
#[cfg(test)]
static BASELINE_ONLY: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[cfg(all(test, target_arch = "x86_64"))]
fn baseline_only() -> bool {
    BASELINE_ONLY.load(std::sync::atomic::Ordering::Relaxed)
}

#[cfg(all(not(test), target_arch = "x86_64"))]
#[inline(always)]
fn baseline_only() -> bool {
    false
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
fn pair_block_avx2<M: ContactModel>(
    model: &M,
    p: &PairColumns<'_>,
    materials: &MaterialTable,
    images: &ImageTable,
    pairs: &[PairEntry],
    j_slot: &[u32],
    first: usize,
    offset: usize,
    history: &mut [M::History],
    reaction: &ReactionSlots<'_>,
    own: &mut [Reaction],
    dt: Real,
) -> Real {
    pair_block(
        model, p, materials, images, pairs, j_slot, first, offset, history, reaction, own, dt,
    )
}

/// What pass 2 reads: the contact law, the reactions of pass 1 and the particle columns.
struct GatherInputs<'a, M: ContactModel> {
    model: &'a M,
    materials: &'a MaterialTable,
    walls: &'a [Wall],
    reaction: &'a [Reaction],
    own: &'a [Reaction],
    j_start: &'a [u32],
    wall_pairs: &'a [WallEntry],
    wall_start: &'a [u32],
    gravity: Vec3,
    dt: Real,
    kick: bool,
    flags: &'a [crate::particles::ParticleFlags],
    mass: &'a [Real],
    inertia: &'a [Real],
    external_force: &'a [Vec3],
    external_torque: &'a [Vec3],
    material: &'a [u32],
    position: &'a [Vec3],
    radius: &'a [Real],
}

/// The columns pass 2 writes for one block of particles.
struct BlockColumns<'a> {
    v: &'a mut [Vec3],
    w: &'a mut [Vec3],
    f: &'a mut [Vec3],
    t: &'a mut [Vec3],
}

/// [`gather_block`] compiled for the processor it runs on (see [`pair_block_dispatch`]).
#[inline(never)]
fn gather_block_dispatch<M: ContactModel>(
    inputs: &GatherInputs<'_, M>,
    first: usize,
    out: BlockColumns<'_>,
    wall_history: &mut [M::History],
) -> (Real, Option<usize>) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && !baseline_only() {
        // SAFETY: the processor supports AVX2 (checked just above).
        return unsafe { gather_block_avx2(inputs, first, out, wall_history) };
    }
    gather_block(inputs, first, out, wall_history)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn gather_block_avx2<M: ContactModel>(
    inputs: &GatherInputs<'_, M>,
    first: usize,
    out: BlockColumns<'_>,
    wall_history: &mut [M::History],
) -> (Real, Option<usize>) {
    gather_block(inputs, first, out, wall_history)
}

/// Pass 2 for the particles `first..first + out.v.len()`: sums each particle's own total, its
/// reactions from pass 1, its wall contacts, gravity and external forces; applies the second
/// half kick. Returns the block's wall dissipation and the first particle whose state is not
/// finite.
#[inline(always)]
fn gather_block<M: ContactModel>(
    inputs: &GatherInputs<'_, M>,
    first: usize,
    out: BlockColumns<'_>,
    wall_history: &mut [M::History],
) -> (Real, Option<usize>) {
    let GatherInputs {
        model,
        materials,
        walls,
        reaction,
        own,
        j_start,
        wall_pairs,
        wall_start,
        gravity,
        dt,
        kick,
        flags,
        mass,
        inertia,
        external_force,
        external_torque,
        material,
        position,
        radius,
    } = inputs;
    let (gravity, dt, half) = (*gravity, *dt, 0.5 * *dt);
    let BlockColumns { v, w, f, t } = out;
    let wall_offset = wall_start[first] as usize;
    let mut dissipated = 0.0;
    let mut bad = None;
    // The block's share of each column, cut to the block length, so that indexing by
    // `m < len` needs no bounds checks.
    let len = v.len();
    let (w, f, t) = (&mut w[..len], &mut f[..len], &mut t[..len]);
    let block = first..first + len;
    let (flags_b, mass_b, inertia_b) = (
        &flags[block.clone()],
        &mass[block.clone()],
        &inertia[block.clone()],
    );
    let (external_force_b, external_torque_b, own_b) = (
        &external_force[block.clone()],
        &external_torque[block.clone()],
        &own[block],
    );
    let j_start_b = &j_start[first..first + len + 1];
    for m in 0..len {
        let k = first + m;
        if !flags_b[m].is_active() {
            continue;
        }
        let mut fk = external_force_b[m] + gravity * mass_b[m] + own_b[m].force;
        let mut tk = external_torque_b[m] + own_b[m].torque;
        // Stored by pass 1 in this particle's own slots, in ascending pair order and already
        // in its frame.
        for o in &reaction[j_start_b[m] as usize..j_start_b[m + 1] as usize] {
            fk += o.force;
            tk += o.torque;
        }
        // Held in registers: storing v and w and reading them back for the probe below would
        // stall on store forwarding.
        let (mut vk, mut wk) = (v[m], w[m]);
        for slot in wall_start[k] as usize..wall_start[k + 1] as usize {
            let e = &wall_pairs[slot];
            let h = &mut wall_history[slot - wall_offset];
            let wall = &walls[e.wall as usize];
            match wall_contact_geometry(
                &position[k],
                &vk,
                &wk,
                radius[k],
                mass_b[m],
                inertia_b[m],
                wall,
            ) {
                Some(g) => {
                    let pair = materials.pair(material[k], wall.material);
                    let c = model.contact(pair, &g, h, dt);
                    fk += c.force;
                    tk += c.torque_i;
                    dissipated += c.dissipation;
                }
                None => *h = M::History::default(),
            }
        }
        f[m] = fk;
        t[m] = tk;
        if *kick && flags_b[m].is_moving() {
            vk += fk * (half / mass_b[m]);
            wk += tk * (half / inertia_b[m]);
            v[m] = vk;
            w[m] = wk;
        }
        // NaN and infinities propagate through the sum.
        let probe = vk.sum() + wk.sum() + fk.sum();
        if !probe.is_finite() && bad.is_none() {
            bad = Some(k);
        }
    }
    (dissipated, bad)
}

/// The reaction buffer of pass 1, ordered by second body (`ContactSet::j_pairs` order), written
/// from several threads at once: pass 2 then reads each particle's reactions contiguously.
struct ReactionSlots<'a> {
    start: *mut Reaction,
    len: usize,
    _buffer: std::marker::PhantomData<&'a mut [Reaction]>,
}

// SAFETY: the slots are only written through `write`, and every slot is written by exactly one
// pair per pass (`j_slot` is a permutation), so no two threads touch the same element; the
// buffer is borrowed mutably for the struct's lifetime, so nothing reads it meanwhile.
unsafe impl Sync for ReactionSlots<'_> {}

impl<'a> ReactionSlots<'a> {
    fn new(buffer: &'a mut [Reaction]) -> Self {
        Self {
            start: buffer.as_mut_ptr(),
            len: buffer.len(),
            _buffer: std::marker::PhantomData,
        }
    }

    /// Stores the reaction of the pair whose slot is `slot` (each slot once per pass).
    #[inline(always)]
    fn write(&self, slot: u32, value: Reaction) {
        let slot = slot as usize;
        assert!(slot < self.len, "reaction slot out of range");
        // SAFETY: in bounds (checked above) and written by this pair only (see the Sync impl).
        unsafe { self.start.add(slot).write(value) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::HertzMindlin;
    use crate::particles::SphereSpec;
    use crate::rng::Rng;
    use xdem_core::SolidMaterial;

    /// A dense, randomly jittered lattice stepped 400 times (many rebuilds, sliding and
    /// sticking contacts); returns the final positions and angular velocities.
    fn run(baseline: bool) -> (Vec<Vec3>, Vec<Vec3>) {
        BASELINE_ONLY.store(baseline, std::sync::atomic::Ordering::Relaxed);
        let mut m = SolidMaterial::coke_table1();
        m.youngs_modulus = 1e7;
        m.density = 1000.0;
        let materials = MaterialTable::single(m).unwrap();
        let params = DemParams {
            dt: 2e-5,
            skin: 0.001,
            ..Default::default()
        };
        let mut particles = ParticleSet::new();
        particles.overlap_tolerance = 1e-3;
        let mut rng = Rng::seed_from_u64(5);
        for k in 0..6 {
            for j in 0..10 {
                for i in 0..10 {
                    particles
                        .add_sphere(SphereSpec {
                            position: Vec3::new(i as Real, j as Real, k as Real) * 0.0099
                                + Vec3::new(rng.range(0.0, 1e-4), rng.range(0.0, 1e-4), 0.0),
                            radius: 0.005,
                            density: 1000.0,
                            velocity: Vec3::new(rng.normal(), rng.normal(), rng.normal()) * 0.2,
                            ..Default::default()
                        })
                        .unwrap();
                }
            }
        }
        let mut contacts = ContactSet::new();
        let mut walls = vec![Wall::plane(Vec3::new(0.0, 0.0, -0.005), Vec3::z(), 0).unwrap()];
        let mut pipeline = DemPipeline::new();
        for _ in 0..400 {
            pipeline
                .step(
                    &HertzMindlin::default(),
                    &mut particles,
                    &mut contacts,
                    &mut walls,
                    &materials,
                    &params,
                )
                .unwrap();
        }
        assert!(pipeline.stats.rebuilds > 1);
        (particles.position, particles.angular_velocity)
    }

    #[test]
    fn processor_specific_pair_pass_gives_the_baseline_bits() {
        let baseline = run(true);
        let dispatched = run(false);
        assert_eq!(baseline, dispatched);
    }
}
