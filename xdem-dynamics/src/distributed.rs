//! [`DistributedDem`]: the DEM over a spatial domain decomposition, one rank per sub-domain,
//! talking through a [`Communicator`] (MPI in `xdem-mpi`, threads in
//! [`xdem_core::comm::LocalRanks`] for tests).
//!
//! Each rank runs the serial [`crate::DemPipeline`] on the particles it owns plus *ghosts*: copies of
//! the other ranks' particles within the interaction cut-off (2 r_max + skin) of its
//! sub-domain, flagged [`ParticleFlags::GHOST`] and fixed, so this rank never integrates them.
//! A pair of an owned particle and a ghost is evaluated on both ranks from the same inputs, so
//! both hold the same contact history; a pair of two ghosts is left to their owners.
//!
//! One step:
//! 1. half kick and drift of the owned particles, the walls' motion (every rank moves every
//!    wall the same way);
//! 2. the largest displacement since the last rebuild, reduced over the ranks (exact, so every
//!    rank takes the rebuild decision of the serial run);
//! 3. without a rebuild: the owners send the ghosts' new position, velocity, orientation and
//!    angular velocity; with a rebuild: particles that left their sub-domain migrate with their
//!    whole state and every contact history that names them (keyed by particle id), are
//!    wrapped through periodic and cyclic boundaries (histories turn with a rotational wrap,
//!    on the owner and on every rank holding them as ghosts), and the ghosts are chosen anew;
//! 4. the contact forces and the second half kick, then the ranks agree that the step
//!    succeeded (an error on one rank reaches every rank; none is left waiting).
//!
//! The pipeline sums every particle's forces in an order of particle ids and evaluates every
//! pair with the lower id as first body, so a particle's force does not depend on where it is
//! stored, nor on which rank stores it: the trajectory on any number of ranks is the serial
//! one, bit for bit. Energies and the dissipation are counted once per particle and contact
//! (by the rank owning the particle, or the pair's first body): [`DistributedDem::energy`]
//! sums them over the ranks.
//!
//! Non-spherical bodies decompose like spheres (their parts' histories are keyed by ids too);
//! their shapes must be registered on every rank in the same order, as the same input does.

use crate::boundary::{IDENTITY_IMAGE, ImageTable};
use crate::contact::{ContactHistory, ContactModel};
use crate::contacts::{ContactSet, KeyedHistory, PartHistory};
use crate::decomposition::Decomposition;
use crate::energy::EnergyReport;
use crate::error::DemError;
use crate::particles::{ParticleFlags, ParticleRecord, ParticleSet};
use crate::pipeline::wrap_into_domain;
use crate::world::DemWorld;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};
use xdem_core::comm::{Communicator, agree_outcome as agree, decode, encode};
use xdem_core::{Real, UnitQuat, Vec3};

/// Contact histories keyed by particle ids: of sphere pairs, sphere–wall contacts, and the
/// parts of non-spherical bodies (pairs and walls).
#[derive(Serialize, Deserialize)]
#[serde(bound = "H: Serialize + DeserializeOwned")]
struct Histories<H> {
    pairs: Vec<KeyedHistory<H>>,
    walls: Vec<KeyedHistory<H>>,
    parts: Vec<PartHistory<H>>,
    part_walls: Vec<PartHistory<H>>,
}

impl<H: ContactHistory> Histories<H> {
    fn empty() -> Self {
        Self {
            pairs: Vec::new(),
            walls: Vec::new(),
            parts: Vec::new(),
            part_walls: Vec::new(),
        }
    }

    /// Every history of `contacts` (whose list indexes `ids`), or those waiting to be
    /// restored.
    fn of(contacts: &ContactSet<H>, ids: &[u64]) -> Self {
        let (pairs, walls) = match &contacts.restored {
            Some(restored) => restored.clone(),
            None if contacts.i_start.len() == ids.len() + 1 => (
                contacts.keyed_pair_history(ids),
                contacts.keyed_wall_history(ids),
            ),
            None => (Vec::new(), Vec::new()),
        };
        Self {
            pairs,
            walls,
            parts: contacts.part_history.clone(),
            part_walls: contacts.part_wall_history.clone(),
        }
    }

    /// Those naming a particle `named` accepts (a pair: either body; a wall contact: its
    /// particle).
    fn naming(&self, named: impl Fn(u64) -> bool) -> Self {
        Self {
            pairs: self
                .pairs
                .iter()
                .filter(|h| named(h.key.0) || named(h.key.1))
                .copied()
                .collect(),
            walls: self
                .walls
                .iter()
                .filter(|h| named(h.key.0))
                .copied()
                .collect(),
            parts: self
                .parts
                .iter()
                .filter(|h| named(h.key.first) || named(h.key.second))
                .copied()
                .collect(),
            part_walls: self
                .part_walls
                .iter()
                .filter(|h| named(h.key.first))
                .copied()
                .collect(),
        }
    }

    fn extend(&mut self, other: Self) {
        self.pairs.extend(other.pairs);
        self.walls.extend(other.walls);
        self.parts.extend(other.parts);
        self.part_walls.extend(other.part_walls);
    }

    /// Sorted by key, one per key (two ranks holding a contact hold the same bits).
    fn dedup(&mut self) {
        self.pairs.sort_unstable_by_key(|h| h.key);
        self.pairs.dedup_by_key(|h| h.key);
        self.walls.sort_unstable_by_key(|h| h.key);
        self.walls.dedup_by_key(|h| h.key);
        self.parts.sort_unstable_by_key(|h| h.key);
        self.parts.dedup_by_key(|h| h.key);
        self.part_walls.sort_unstable_by_key(|h| h.key);
        self.part_walls.dedup_by_key(|h| h.key);
    }

    /// Turns the histories whose first body took a rotational wrap (`rotated`: id → image
    /// code), as the serial rebuild does.
    fn rotate(&mut self, rotated: &HashMap<u64, u16>, images: &ImageTable) {
        if rotated.is_empty() {
            return;
        }
        let turn = |id: u64, h: &mut H| {
            if let Some(&code) = rotated.get(&id) {
                h.rotate(&images.get(code).rotation);
            }
        };
        for k in self.pairs.iter_mut().chain(self.walls.iter_mut()) {
            turn(k.key.0, &mut k.history);
        }
        for k in self.parts.iter_mut().chain(self.part_walls.iter_mut()) {
            turn(k.key.first, &mut k.history);
        }
    }

    /// A contact set that picks these up at its next rebuild.
    fn into_contacts(mut self) -> ContactSet<H> {
        self.dedup();
        let mut contacts = ContactSet::restore(self.pairs, self.walls);
        contacts.part_history = self.parts;
        contacts.part_wall_history = self.part_walls;
        contacts
    }
}

/// What the particles leaving a sub-domain take along.
#[derive(Serialize, Deserialize)]
#[serde(bound = "H: Serialize + DeserializeOwned")]
struct Migrants<H> {
    particles: Vec<ParticleRecord>,
    histories: Histories<H>,
}

/// A ghost as chosen at a rebuild: the particle and the code of the rotational wrap it took
/// at this rebuild (its histories turn with it on every rank).
#[derive(Serialize, Deserialize)]
struct Ghost {
    particle: ParticleRecord,
    rotation: u16,
}

/// One rank's share of [`DistributedDem::gather_world`].
#[derive(Serialize, Deserialize)]
#[serde(bound = "H: Serialize + DeserializeOwned")]
struct GatheredPart<H> {
    next_id: u64,
    particles: Vec<ParticleRecord>,
    reference_positions: Vec<Vec3>,
    histories: Histories<H>,
    dissipated_energy: Real,
}

/// The state of a ghost that changes every step, sent as raw little-endian `f64`s (13 per
/// ghost: position, velocity, orientation as i, j, k, w, angular velocity) — every step, so
/// without an encoding's overhead.
struct GhostState;

impl GhostState {
    const BYTES: usize = 13 * 8;

    fn pack(p: &ParticleSet, k: usize, out: &mut Vec<u8>) {
        let q = p.orientation[k].quaternion().coords;
        for v in p.position[k]
            .iter()
            .chain(p.velocity[k].iter())
            .chain(q.iter())
            .chain(p.angular_velocity[k].iter())
        {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }

    fn unpack(bytes: &[u8], p: &mut ParticleSet, k: usize) {
        let mut w = [0.0; 13];
        for (word, b) in w.iter_mut().zip(bytes.chunks_exact(8)) {
            *word = Real::from_le_bytes(b.try_into().expect("chunks of 8 bytes"));
        }
        p.position[k] = Vec3::new(w[0], w[1], w[2]);
        p.velocity[k] = Vec3::new(w[3], w[4], w[5]);
        p.orientation[k] =
            UnitQuat::new_unchecked(xdem_core::nalgebra::Quaternion::new(w[9], w[6], w[7], w[8]));
        p.angular_velocity[k] = Vec3::new(w[10], w[11], w[12]);
    }
}

/// Counters of a decomposed run on one rank.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DistributedStats {
    /// Redistributions (one per neighbour-list rebuild, and the first).
    pub redistributions: u64,
    /// Particles that arrived here from another rank.
    pub migrants_received: u64,
    /// Particles that left for another rank.
    pub migrants_sent: u64,
    /// Ghosts held after the last redistribution.
    pub ghosts: usize,
    /// The most ghosts held at once.
    pub peak_ghosts: usize,
    /// Bytes sent to other ranks (payloads), all steps.
    pub bytes_sent: u64,
    /// Times the sub-domains were cut anew to balance the load
    /// ([`DistributedDem::set_rebalancing`]).
    pub rebalances: u64,
}

/// When and how a decomposed run cuts its sub-domains anew (LAMMPS' `fix balance … rcb`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rebalancing {
    /// Largest particle count of a rank over the mean that is tolerated.
    threshold: Real,
    /// Smallest width of a sub-domain, m.
    min_size: Real,
}

/// One rank of a decomposed DEM run: the particles it owns and their ghosts in a
/// [`DemWorld`], the decomposition, and the communicator. See the module documentation.
pub struct DistributedDem<'c, M: ContactModel, C: Communicator> {
    comm: &'c C,
    decomposition: Decomposition,
    world: DemWorld<M>,
    /// (rank, ids of our particles it holds as ghosts, ascending).
    send_ids: Vec<(usize, Vec<u64>)>,
    /// (rank, ids of its ghosts here, in the order it sends them).
    receive_ids: Vec<(usize, Vec<u64>)>,
    /// `send_ids` as indices into the set (after the rebuild's re-sort).
    sends: Vec<(usize, Vec<usize>)>,
    /// `receive_ids` as indices into the set.
    receives: Vec<(usize, Vec<usize>)>,
    rebalancing: Option<Rebalancing>,
    stats: DistributedStats,
}

impl<'c, M, C> DistributedDem<'c, M, C>
where
    M: ContactModel,
    M::History: Serialize + DeserializeOwned,
    C: Communicator,
{
    /// Splits `world` over the ranks of `comm`: every rank passes the same world (the same
    /// particles with the same ids, walls, materials and parameters — as every rank of an MPI
    /// run that read the same input) and keeps the particles its sub-domain owns, with the
    /// contact histories that name them. The neighbour list is built and the forces evaluated
    /// at the start, as the serial run's first step does.
    ///
    /// # Errors
    /// On every rank: [`DemError::InvalidDecomposition`] if the decomposition has another
    /// number of sub-domains than `comm` has ranks;
    /// [`DemError::OutsideDomain`] naming a particle outside the decomposed domain; the
    /// pipeline's errors (as [`crate::DemPipeline::step`]) — on the rank where they arose as
    /// such, on the others as [`DemError::Comm`] naming that rank.
    pub fn new(
        comm: &'c C,
        decomposition: Decomposition,
        world: DemWorld<M>,
    ) -> Result<Self, DemError> {
        let mut world = world;
        let ranks = comm.size();
        let mut check = if decomposition.ranks() != ranks {
            Err(DemError::InvalidDecomposition {
                ranks,
                reason: format!(
                    "the decomposition has {} sub-domains for {ranks} ranks",
                    decomposition.ranks()
                ),
            })
        } else {
            Ok(())
        };
        let images = match ImageTable::new(world.params.boundaries) {
            Ok(table) => Some(table),
            Err(e) => {
                check = check.and(Err(e));
                None
            }
        };
        // The histories the world brings: those of its list, or those waiting to be restored.
        let histories = Histories::of(&world.contacts, &world.particles.id);
        // A world that ran already continues from its last rebuild: the list, the owners and
        // the ghosts are chosen at the positions of that rebuild, then every particle gets its
        // current position and orientation back.
        let saved = world.pipeline.neighbour_state();
        let now: Option<HashMap<u64, (Vec3, UnitQuat)>> = if saved.built {
            if saved.reference_positions.len() == world.particles.len() {
                let p = &mut world.particles;
                let now = (0..p.len())
                    .map(|k| (p.id[k], (p.position[k], p.orientation[k])))
                    .collect();
                p.position.clone_from(&saved.reference_positions);
                Some(now)
            } else {
                check = check.and(Err(xdem_core::CoreError::LengthMismatch {
                    name: "reference_positions".into(),
                    expected: world.particles.len(),
                    actual: saved.reference_positions.len(),
                }
                .into()));
                None
            }
        } else {
            None
        };
        // Every rank sees every particle here, so every rank finds the same outside particle.
        let mut keep = vec![false; world.particles.len()];
        if let (Ok(()), Some(images)) = (&check, &images) {
            let me = comm.rank();
            for (k, kept) in keep.iter_mut().enumerate() {
                let p = &world.particles;
                if !p.flags[k].is_active() {
                    // Inactive particles take no part; rank 0 keeps them for the record.
                    *kept = me == 0;
                    continue;
                }
                match decomposition.owner(p.id[k], &wrapped_position(images, &p.position[k])) {
                    Ok(owner) => *kept = owner == me,
                    Err(e) => {
                        check = Err(e);
                        break;
                    }
                }
            }
        }
        let agreed = agree(comm, check);
        agreed?;
        world.particles.retain(&keep);
        world.contacts = crate::contacts::ContactSet::new();
        world.pipeline = crate::pipeline::DemPipeline::new();
        let mut dem = Self {
            comm,
            decomposition,
            world,
            send_ids: Vec::new(),
            receive_ids: Vec::new(),
            sends: Vec::new(),
            receives: Vec::new(),
            rebalancing: None,
            stats: DistributedStats::default(),
        };
        let images = images.expect("checked above");
        dem.place_ghosts(&images, histories)?;
        let w = &mut dem.world;
        if let Some(now) = now {
            // Owned and ghosts alike: every rank holds the whole input.
            let p = &mut w.particles;
            for k in 0..p.len() {
                (p.position[k], p.orientation[k]) = now[&p.id[k]];
            }
            // The saved force columns stand for the forces at the start of the next step.
            w.pipeline
                .keep_saved_state(saved.reference_wall_origins, saved.stats);
        } else {
            let started = w.pipeline.start_forces(
                &w.model,
                &mut w.particles,
                &mut w.contacts,
                &w.walls,
                &w.materials,
                &w.params,
            );
            agree(dem.comm, started)?;
        }
        dem.resolve_exchange_lists();
        Ok(dem)
    }

    /// This rank's world: owned particles and ghosts ([`ParticleFlags::is_ghost`]), their
    /// contacts, the walls and the clock.
    pub fn world(&self) -> &DemWorld<M> {
        &self.world
    }

    /// The decomposition.
    pub fn decomposition(&self) -> &Decomposition {
        &self.decomposition
    }

    /// Re-balances the load: at each neighbour-list rebuild where the largest particle count
    /// of a rank exceeds `threshold` times the mean ([`Decomposition::imbalance`]; LAMMPS'
    /// `balance` thresholds are typically 1.1–1.2), the domain is cut anew by recursive
    /// coordinate bisection of all particles ([`Decomposition::bisection`], sub-domains at
    /// least `min_size` wide, m — use the interaction cut-off) and the particles migrate to
    /// their new owners. The trajectory does not depend on the cut. Call it on every rank with
    /// the same values.
    ///
    /// # Errors
    /// [`xdem_core::CoreError::InvalidParameter`] naming `threshold` (finite and ≥ 1) or
    /// `min_size` (finite and > 0).
    pub fn set_rebalancing(&mut self, threshold: Real, min_size: Real) -> Result<(), DemError> {
        if !(threshold.is_finite() && threshold >= 1.0) {
            return Err(xdem_core::CoreError::invalid(
                "rebalancing threshold",
                threshold,
                "a finite ratio >= 1 (largest count over the mean)",
            )
            .into());
        }
        xdem_core::validate::positive("rebalancing min_size", min_size)?;
        self.rebalancing = Some(Rebalancing {
            threshold,
            min_size,
        });
        Ok(())
    }

    /// Counters of this rank.
    pub fn stats(&self) -> DistributedStats {
        self.stats
    }

    /// Number of particles this rank owns.
    pub fn owned_count(&self) -> usize {
        self.world
            .particles
            .flags
            .iter()
            .filter(|f| !f.is_ghost())
            .count()
    }

    /// A copy of the particles this rank owns (no ghosts), in storage order: this rank's piece
    /// of a parallel output.
    pub fn owned_particles(&self) -> ParticleSet {
        let p = &self.world.particles;
        let mut set = ParticleSet::new();
        set.shapes.clone_from(&p.shapes);
        for k in (0..p.len()).filter(|&k| !p.flags[k].is_ghost()) {
            set.push_record(&p.record(k));
        }
        set.raise_next_id(p.next_id());
        set
    }

    /// The energies of the whole run (all ranks call it; every rank gets the same report):
    /// each rank's particles and the contacts whose first body it owns, so every particle and
    /// contact counts once; the dissipation likewise. Summed over the ranks in rank order, so it
    /// matches the serial run's report to rounding, not to the bit.
    ///
    /// # Errors
    /// [`DemError::Comm`] if the transport fails.
    pub fn energy(&self) -> Result<EnergyReport, DemError> {
        let mine = self.world.energy();
        let me = self.comm.rank();
        let mut total = EnergyReport::default();
        for (peer, bytes) in self
            .comm
            .all_gather(&encode(&mine, me)?)?
            .iter()
            .enumerate()
        {
            let r: EnergyReport = decode(bytes, peer)?;
            total.kinetic += r.kinetic;
            total.rotational += r.rotational;
            total.potential += r.potential;
            total.elastic += r.elastic;
            total.dissipated += r.dissipated;
        }
        Ok(total)
    }

    /// `steps` steps of `params.dt` on every rank (all ranks call it with the same `steps`).
    ///
    /// # Errors
    /// As [`DistributedDem::new`]; a particle that leaves the decomposed domain gives
    /// [`DemError::OutsideDomain`], a non-finite state [`xdem_core::CoreError::NonFinite`]
    /// naming the particle (on the rank owning it; [`DemError::Comm`] on the others).
    pub fn run(&mut self, steps: u64) -> Result<(), DemError> {
        if steps == 0 {
            return Ok(());
        }
        {
            let w = &mut self.world;
            let prepared = w
                .pipeline
                .prepare(
                    &w.model,
                    &mut w.particles,
                    &mut w.contacts,
                    &mut w.walls,
                    &w.materials,
                    &w.params,
                )
                .map(|_| ());
            let prepared = prepared.and_then(|()| {
                if w.clock.dt != w.params.dt {
                    w.clock.set_dt(w.params.dt).map_err(DemError::from)
                } else {
                    Ok(())
                }
            });
            agree(self.comm, prepared)?;
        }
        let images = ImageTable::new(self.world.params.boundaries)?;
        let trigger = 0.25 * self.world.params.skin * self.world.params.skin;
        for _ in 0..steps {
            let w = &mut self.world;
            let local = w
                .pipeline
                .begin_step(&mut w.particles, &mut w.walls, &w.params);
            let global = self.comm.all_reduce_max(local)?;
            if global <= trigger {
                self.send_ghost_states()?;
            } else {
                if global.is_nan() {
                    let w = &self.world;
                    let mine = if local.is_nan() {
                        Err(w.pipeline.non_finite(&w.particles))
                    } else {
                        Ok(())
                    };
                    agree(self.comm, mine)?;
                }
                self.redistribute(&images)?;
            }
            let w = &mut self.world;
            let finished = w.pipeline.finish_step(
                &w.model,
                &mut w.particles,
                &mut w.contacts,
                &w.walls,
                &w.materials,
                &w.params,
            );
            agree(self.comm, finished)?;
            self.world.clock.advance();
        }
        Ok(())
    }

    /// Every rank's owned particles, gathered on rank 0 in ascending id (`None` on the other
    /// ranks): the whole set as one serial run would hold it (all ranks call it).
    ///
    /// # Errors
    /// [`DemError::Comm`] if the transport fails or a rank's message is malformed.
    pub fn gather_particles(&self) -> Result<Option<ParticleSet>, DemError> {
        let p = &self.world.particles;
        let mine: Vec<ParticleRecord> = (0..p.len())
            .filter(|&k| !p.flags[k].is_ghost())
            .map(|k| p.record(k))
            .collect();
        let me = self.comm.rank();
        let all = self.comm.all_gather(&encode(&(p.next_id(), mine), me)?)?;
        if me != 0 {
            return Ok(None);
        }
        let mut records = Vec::new();
        let mut next_id = 0;
        for (peer, bytes) in all.iter().enumerate() {
            let (next, part): (u64, Vec<ParticleRecord>) = decode(bytes, peer)?;
            next_id = next_id.max(next);
            records.extend(part);
        }
        records.sort_unstable_by_key(|r| r.id);
        let mut set = ParticleSet::new();
        // Every rank registered the same shapes.
        set.shapes.clone_from(&p.shapes);
        for r in &records {
            set.push_record(r);
        }
        set.raise_next_id(next_id);
        Ok(Some(set))
    }

    /// The whole run as one serial [`DemWorld`] on rank 0 (`None` on the others; all ranks
    /// call it): particles in ascending id, every contact history, the walls, the clock and
    /// the neighbour list as the last rebuild built it, so that the world — or a checkpoint of
    /// it ([`DemWorld::save_checkpoint`]), restored on any number of ranks through
    /// [`DistributedDem::new`] — continues on the same bits. Its dissipated energy is the sum
    /// of the ranks' (in rank order: the serial run's to rounding).
    ///
    /// # Errors
    /// [`DemError::Comm`] if the transport fails; the rebuild's errors on rank 0.
    pub fn gather_world(&self) -> Result<Option<DemWorld<M>>, DemError>
    where
        M: Clone,
    {
        let w = &self.world;
        let p = &w.particles;
        let state = w.pipeline.neighbour_state();
        let owned: Vec<usize> = (0..p.len()).filter(|&k| !p.flags[k].is_ghost()).collect();
        let ids: HashSet<u64> = owned.iter().map(|&k| p.id[k]).collect();
        let part = GatheredPart::<M::History> {
            next_id: p.next_id(),
            particles: owned.iter().map(|&k| p.record(k)).collect(),
            reference_positions: owned
                .iter()
                .map(|&k| state.reference_positions[k])
                .collect(),
            histories: Histories::of(&w.contacts, &p.id).naming(|id| ids.contains(&id)),
            dissipated_energy: state.stats.dissipated_energy,
        };
        let me = self.comm.rank();
        let all = self.comm.all_gather(&encode(&part, me)?)?;
        if me != 0 {
            return Ok(None);
        }
        let mut entries: Vec<(ParticleRecord, Vec3)> = Vec::new();
        let mut histories = Histories::empty();
        let (mut next_id, mut dissipated) = (0, 0.0);
        for (peer, bytes) in all.iter().enumerate() {
            let part: GatheredPart<M::History> = decode(bytes, peer)?;
            next_id = part.next_id.max(next_id);
            dissipated += part.dissipated_energy;
            entries.extend(part.particles.into_iter().zip(part.reference_positions));
            histories.extend(part.histories);
        }
        entries.sort_unstable_by_key(|(r, _)| r.id);
        let mut particles = ParticleSet::new();
        // Every rank registered the same shapes.
        particles.shapes.clone_from(&w.particles.shapes);
        for (r, _) in &entries {
            particles.push_record(r);
        }
        particles.raise_next_id(next_id);
        let mut world = DemWorld {
            model: w.model.clone(),
            particles,
            contacts: histories.into_contacts(),
            walls: w.walls.clone(),
            materials: w.materials.clone(),
            params: w.params,
            pipeline: crate::pipeline::DemPipeline::new(),
            clock: w.clock,
        };
        let mut stats = state.stats;
        stats.dissipated_energy = dissipated;
        let saved = crate::pipeline::NeighbourState {
            built: true,
            reference_positions: entries.iter().map(|(_, x)| *x).collect(),
            reference_wall_origins: state.reference_wall_origins,
            stats,
        };
        let DemWorld {
            particles,
            contacts,
            walls,
            materials,
            params,
            pipeline,
            ..
        } = &mut world;
        pipeline.rebuild_at_reference(particles, contacts, walls, materials, params, saved)?;
        Ok(Some(world))
    }

    /// The global cut-off of the interactions: twice the largest radius over the ranks plus
    /// the skin, m.
    fn cutoff(&self) -> Result<Real, DemError> {
        let p = &self.world.particles;
        let local = (0..p.len())
            .filter(|&k| p.flags[k].is_active() && !p.flags[k].is_ghost())
            .map(|k| p.radius[k])
            .fold(0.0, Real::max);
        let max_radius = self.comm.all_reduce_max(local)?;
        Ok(2.0 * max_radius + self.world.params.skin)
    }

    /// A rebuild step: migrate the particles that left, wrap, choose the ghosts, rebuild.
    fn redistribute(&mut self, images: &ImageTable) -> Result<(), DemError> {
        let me = self.comm.rank();
        let others: Vec<usize> = (0..self.comm.size()).filter(|&r| r != me).collect();
        let p = &self.world.particles;
        let owned = |k: usize| !p.flags[k].is_ghost();
        // 1. The histories this rank is the authority for: those naming one of its particles.
        let owned_ids: HashSet<u64> = (0..p.len())
            .filter(|&k| owned(k))
            .map(|k| p.id[k])
            .collect();
        let mut histories =
            Histories::of(&self.world.contacts, &p.id).naming(|id| owned_ids.contains(&id));
        // 2. Where each owned particle belongs now (after a new cut, if the load drifted).
        if let Some(balance) = self.rebalancing {
            self.rebalance(images, balance)?;
        }
        let p = &self.world.particles;
        let owned = |k: usize| !p.flags[k].is_ghost();
        let mut keep = vec![false; p.len()];
        let mut leaving: HashMap<usize, Vec<usize>> = HashMap::new();
        let mut outcome = Ok(());
        for (k, kept) in keep.iter_mut().enumerate() {
            if !owned(k) {
                continue;
            }
            if !p.flags[k].is_active() {
                *kept = true;
                continue;
            }
            match self
                .decomposition
                .owner(p.id[k], &wrapped_position(images, &p.position[k]))
            {
                Ok(r) if r == me => *kept = true,
                Ok(r) => leaving.entry(r).or_default().push(k),
                Err(e) => {
                    outcome = Err(e);
                    break;
                }
            }
        }
        agree(self.comm, outcome)?;
        // 3. Migrate, with every history naming the migrants.
        let mut outgoing = Vec::with_capacity(others.len());
        for &r in &others {
            let ks = leaving.remove(&r).unwrap_or_default();
            let ids: HashSet<u64> = ks.iter().map(|&k| p.id[k]).collect();
            let message = Migrants {
                particles: ks.iter().map(|&k| p.record(k)).collect(),
                histories: histories.naming(|id| ids.contains(&id)),
            };
            self.stats.migrants_sent += ks.len() as u64;
            outgoing.push((r, encode(&message, me)?));
        }
        self.stats.bytes_sent += outgoing.iter().map(|(_, b)| b.len() as u64).sum::<u64>();
        let incoming = self.comm.exchange(&outgoing, &others)?;
        let particles = &mut self.world.particles;
        particles.retain(&keep);
        for (bytes, &peer) in incoming.iter().zip(&others) {
            let message: Migrants<M::History> = decode(bytes, peer)?;
            self.stats.migrants_received += message.particles.len() as u64;
            for r in &message.particles {
                particles.push_record(r);
            }
            histories.extend(message.histories);
        }
        // 4. Wrap, choose the ghosts, rebuild.
        self.place_ghosts(images, histories)?;
        self.resolve_exchange_lists();
        Ok(())
    }

    /// Cuts the domain anew by bisection of every rank's particles if the counts drifted past
    /// the threshold (every rank computes the same cut from the same gathered points).
    fn rebalance(&mut self, images: &ImageTable, balance: Rebalancing) -> Result<(), DemError> {
        let me = self.comm.rank();
        let p = &self.world.particles;
        let mine: Vec<(u64, Vec3)> = (0..p.len())
            .filter(|&k| p.flags[k].is_active() && !p.flags[k].is_ghost())
            .map(|k| (p.id[k], wrapped_position(images, &p.position[k])))
            .collect();
        let counts: Vec<usize> = self
            .comm
            .all_gather(&(mine.len() as u64).to_le_bytes())?
            .iter()
            .map(|b| u64::from_le_bytes(b.as_slice().try_into().unwrap_or([0; 8])) as usize)
            .collect();
        if Decomposition::imbalance(&counts) <= balance.threshold {
            return Ok(());
        }
        let mut points = Vec::with_capacity(counts.iter().sum());
        for (peer, bytes) in self
            .comm
            .all_gather(&encode(&mine, me)?)?
            .iter()
            .enumerate()
        {
            points.extend(decode::<Vec<(u64, Vec3)>>(bytes, peer)?);
        }
        points.sort_unstable_by_key(|(id, _)| *id);
        let cut = Decomposition::bisection(
            self.decomposition.domain(),
            &points,
            self.comm.size(),
            balance.min_size,
        );
        self.decomposition = agree(self.comm, cut)?;
        self.stats.rebalances += 1;
        Ok(())
    }

    /// With only owned particles in the set: wraps them, turns the histories of rotational
    /// wraps, sends and receives the ghosts, and rebuilds the neighbour list from the keyed
    /// histories.
    fn place_ghosts(
        &mut self,
        images: &ImageTable,
        mut histories: Histories<M::History>,
    ) -> Result<(), DemError> {
        let me = self.comm.rank();
        let others: Vec<usize> = (0..self.comm.size()).filter(|&r| r != me).collect();
        let cutoff = self.cutoff()?;
        let particles = &mut self.world.particles;
        let mut rotated: HashMap<u64, u16> = HashMap::new();
        for k in 0..particles.len() {
            if particles.flags[k].is_active() {
                let code = wrap_into_domain(images, particles, k);
                if code != IDENTITY_IMAGE {
                    rotated.insert(particles.id[k], code);
                }
            }
        }
        // Ghost destinations: the ranks near the particle or near one of its images.
        let mut to: HashMap<usize, Vec<Ghost>> = HashMap::new();
        let mut codes = Vec::new();
        let mut order: Vec<usize> = (0..particles.len()).collect();
        order.sort_unstable_by_key(|&k| particles.id[k]);
        for k in order {
            if !particles.flags[k].is_active() {
                continue;
            }
            let x = particles.position[k];
            let mut ranks = self.decomposition.ranks_near(me, &x, cutoff);
            if images.boundaries().has_images() {
                codes.clear();
                images.ghost_codes(&x, cutoff, &mut codes);
                for &c in &codes {
                    ranks.extend(self.decomposition.ranks_near(
                        me,
                        &images.apply_point(c, &x),
                        cutoff,
                    ));
                }
                ranks.sort_unstable();
                ranks.dedup();
            }
            for r in ranks {
                to.entry(r).or_default().push(Ghost {
                    particle: particles.record(k),
                    rotation: rotated
                        .get(&particles.id[k])
                        .copied()
                        .unwrap_or(IDENTITY_IMAGE),
                });
            }
        }
        let mut outgoing = Vec::with_capacity(others.len());
        self.send_ids.clear();
        for &r in &others {
            let ghosts = to.remove(&r).unwrap_or_default();
            if !ghosts.is_empty() {
                self.send_ids
                    .push((r, ghosts.iter().map(|g| g.particle.id).collect()));
            }
            outgoing.push((r, encode(&ghosts, me)?));
        }
        self.stats.bytes_sent += outgoing.iter().map(|(_, b)| b.len() as u64).sum::<u64>();
        let incoming = self.comm.exchange(&outgoing, &others)?;
        self.receive_ids.clear();
        let mut ghosts = 0;
        for (bytes, &peer) in incoming.iter().zip(&others) {
            let list: Vec<Ghost> = decode(bytes, peer)?;
            if list.is_empty() {
                continue;
            }
            let mut ids = Vec::with_capacity(list.len());
            for g in &list {
                let mut record = g.particle;
                record.flags =
                    ParticleFlags(record.flags.0 | ParticleFlags::FIXED | ParticleFlags::GHOST);
                particles.push_record(&record);
                ids.push(record.id);
                if g.rotation != IDENTITY_IMAGE {
                    rotated.insert(record.id, g.rotation);
                }
            }
            ghosts += ids.len();
            self.receive_ids.push((peer, ids));
        }
        self.stats.ghosts = ghosts;
        self.stats.peak_ghosts = self.stats.peak_ghosts.max(ghosts);
        histories.rotate(&rotated, images);
        self.world.contacts = histories.into_contacts();
        let w = &mut self.world;
        let rebuilt = w.pipeline.rebuild_for_ranks(
            &mut w.particles,
            &mut w.contacts,
            &w.walls,
            &w.materials,
            &w.params,
        );
        self.stats.redistributions += 1;
        agree(self.comm, rebuilt)
    }
}

impl<M: ContactModel, C: Communicator> DistributedDem<'_, M, C> {
    /// Maps the exchange lists' ids to the indices the rebuild's re-sort left them at.
    fn resolve_exchange_lists(&mut self) {
        let index: HashMap<u64, usize> = self
            .world
            .particles
            .id
            .iter()
            .enumerate()
            .map(|(k, &id)| (id, k))
            .collect();
        let resolve = |lists: &[(usize, Vec<u64>)]| -> Vec<(usize, Vec<usize>)> {
            lists
                .iter()
                .map(|(r, ids)| (*r, ids.iter().map(|id| index[id]).collect()))
                .collect()
        };
        self.sends = resolve(&self.send_ids);
        self.receives = resolve(&self.receive_ids);
    }

    /// The step's forward exchange: each owner sends its ghosts' moving state.
    fn send_ghost_states(&mut self) -> Result<(), DemError> {
        let p = &self.world.particles;
        let mut outgoing = Vec::with_capacity(self.sends.len());
        for (r, ks) in &self.sends {
            let mut bytes = Vec::with_capacity(ks.len() * GhostState::BYTES);
            for &k in ks {
                GhostState::pack(p, k, &mut bytes);
            }
            outgoing.push((*r, bytes));
        }
        self.stats.bytes_sent += outgoing.iter().map(|(_, b)| b.len() as u64).sum::<u64>();
        let sources: Vec<usize> = self.receives.iter().map(|(r, _)| *r).collect();
        let incoming = self.comm.exchange(&outgoing, &sources)?;
        let p = &mut self.world.particles;
        for (bytes, (peer, ks)) in incoming.iter().zip(&self.receives) {
            if bytes.len() != ks.len() * GhostState::BYTES {
                return Err(xdem_core::comm::CommError::Malformed {
                    peer: *peer,
                    detail: format!(
                        "{} bytes of ghost states for {} ghosts",
                        bytes.len(),
                        ks.len()
                    ),
                }
                .into());
            }
            for (state, &k) in bytes.chunks_exact(GhostState::BYTES).zip(ks) {
                GhostState::unpack(state, p, k);
            }
        }
        Ok(())
    }
}

/// The position `x` is wrapped to through the periodic and cyclic boundaries (the same
/// arithmetic as the rebuild's wrap), m.
fn wrapped_position(images: &ImageTable, x: &Vec3) -> Vec3 {
    let mut x = *x;
    for _ in 0..3 {
        let code = images.wrap_code(&x);
        if code == IDENTITY_IMAGE {
            break;
        }
        x = images.apply_point(code, &x);
    }
    x
}
