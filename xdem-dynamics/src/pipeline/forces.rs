//! Contact forces: pass 1 over the pairs (batched geometry, the contact law, own totals and
//! reactions in second-body slots) and pass 2 over the particles (reactions, walls, gravity,
//! external forces, second half kick), both dispatched to an AVX2 build where available.

use super::integrate::{DriftBody, drift_particle};
use super::mesh_contacts::mesh_run;
use super::*;

impl DemPipeline {
    /// Evaluates all contacts, sums forces per particle and, if `kick`, applies the second
    /// half kick. Returns the energy dissipated in the step and, if `drift_next` is given (only
    /// with `kick`), the largest squared displacement since the last rebuild after the first
    /// half kick and drift of the next step, fused with the gather (see [`DriftNext`]).
    ///
    /// Pass 1 runs over fixed blocks of particles: each particle evaluates the pairs it is the
    /// first body of (they are contiguous), sums their action on itself and leaves the reaction
    /// on the second body in the second body's slot (`ContactSet::j_slot`). Pass 2 runs over
    /// the same blocks: each particle adds its contiguous run of reactions (ascending pair
    /// order) and its wall contacts, then kicks. Every sum has a fixed order, so the result
    /// does not depend on the number of threads.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn compute_forces<M: ContactModel>(
        &mut self,
        model: &M,
        particles: &mut ParticleSet,
        contacts: &mut ContactSet<M::History>,
        walls: &[Wall],
        materials: &MaterialTable,
        params: &DemParams,
        dt: Real,
        kick: bool,
        drift_next: Option<DriftNext<'_>>,
    ) -> Result<(Real, Option<Real>), DemError> {
        debug_assert!(
            kick || drift_next.is_none(),
            "a fused drift follows the kick"
        );
        let clock = Instant::now();
        let images = self.images.as_ref().expect("image table built in step");
        let n = particles.len();
        let blocks = n.div_ceil(PARTICLE_CHUNK);
        self.reaction
            .resize(contacts.pairs.len(), ForceTorque::default());
        self.own.resize(n, ForceTorque::default());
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
        // The contract of `PairColumns`: the pairs were indexed for this particle count (all
        // their indices are below it; `ContactSet::index` is the only place that sets it).
        if contacts.indexed_for != Some(n) {
            return Err(CoreError::invalid(
                "neighbour list",
                n as Real,
                "a neighbour list built for this particle set",
            )
            .into());
        }
        {
            let inputs = PairInputs {
                model,
                columns: PairColumns::new(particles),
                materials,
                images,
                pairs: &contacts.pairs,
                j_slot: &contacts.j_slot,
                reaction: ReactionSlots::new(&mut self.reaction),
                dt,
            };
            let inputs = &inputs;
            pair_blocks
                .into_par_iter()
                .zip(self.own.par_chunks_mut(PARTICLE_CHUNK))
                .zip(pair_sums.par_iter_mut())
                .enumerate()
                .for_each(|(b, ((history, own), sum))| {
                    let first = b * PARTICLE_CHUNK;
                    let offset = set_i_start[first] as usize;
                    *sum = pair_block_dispatch(inputs, first, offset, history, own);
                });
        }
        let shaped_dissipation = shaped::shaped_forces(
            &shaped::ShapedInputs {
                model,
                particles,
                images,
                walls,
                materials,
                dt,
            },
            contacts,
            &mut self.own,
        );
        self.stats.contact_seconds += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let mut wall_blocks = Vec::with_capacity(blocks);
        self.chunk_displacement.clear();
        self.chunk_displacement.resize(blocks, 0.0);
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
            orientation,
            principal_inertia,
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
            drift_next,
            flags,
            mass,
            inertia,
            external_force,
            external_torque,
            material,
            radius,
            principal_inertia,
        };
        let bad = velocity
            .par_chunks_mut(PARTICLE_CHUNK)
            .zip(angular_velocity.par_chunks_mut(PARTICLE_CHUNK))
            .zip(force.par_chunks_mut(PARTICLE_CHUNK))
            .zip(torque.par_chunks_mut(PARTICLE_CHUNK))
            .zip(position.par_chunks_mut(PARTICLE_CHUNK))
            .zip(orientation.par_chunks_mut(PARTICLE_CHUNK))
            .zip(wall_blocks.into_par_iter())
            .zip(wall_sums.par_iter_mut())
            .zip(self.chunk_displacement.par_iter_mut())
            .enumerate()
            .filter_map(
                |(b, ((((((((v, w), f), t), x), q), wall_history), wall_sum), displacement))| {
                    let (dissipated, bad, max_disp2) = gather_block_dispatch(
                        &inputs,
                        b * PARTICLE_CHUNK,
                        BlockColumns { v, w, f, t, x, q },
                        wall_history,
                    );
                    *wall_sum = dissipated;
                    *displacement = max_disp2;
                    bad
                },
            )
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
        let dissipation = self.chunk_dissipation.iter().sum::<Real>() + shaped_dissipation;
        let displacement = drift_next.map(|_| {
            self.chunk_displacement
                .iter()
                .fold(0.0, |max: Real, &d| max.max(d))
        });
        Ok((dissipation, displacement))
    }
}

/// Geometry of a listed particle pair, `None` if the surfaces do not overlap.
#[inline(always)]
pub(super) fn pair_geometry(
    p: &ParticleSet,
    images: &ImageTable,
    e: &PairEntry,
) -> Option<ContactGeometry> {
    let (i, j) = (e.first as usize, e.second as usize);
    let columns = PairColumns::new(p);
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
    let (i, j) = (e.first as usize, e.second as usize);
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
/// instructions. The columns have equal length (an invariant of [`ParticleSet`]: they are
/// private to this crate, grown only together, and checked when a set is deserialised);
/// every index passed to the accessors must be below [`PairColumns::len`] — the pair pass
/// checks all pair indices through `ContactSet::indexed_for`).
#[derive(Clone, Copy)]
struct PairColumns<'a> {
    len: usize,
    position: &'a [Vec3],
    velocity: &'a [Vec3],
    angular_velocity: &'a [Vec3],
    radius: &'a [Real],
    mass: &'a [Real],
    inertia: &'a [Real],
    material: &'a [MaterialId],
    flags: &'a [ParticleFlags],
}

macro_rules! unchecked_column {
    ($name:ident, $ty:ty) => {
        #[inline(always)]
        fn $name(&self, k: usize) -> $ty {
            debug_assert!(k < self.len);
            // SAFETY: `k < self.len` (the contract of this type, checked per step for the pair
            // indices), and every column has `self.len` entries (a `ParticleSet` invariant).
            unsafe { *self.$name.get_unchecked(k) }
        }
    };
}

impl<'a> PairColumns<'a> {
    fn new(p: &'a ParticleSet) -> Self {
        Self {
            len: p.len(),
            position: &p.position,
            velocity: &p.velocity,
            angular_velocity: &p.angular_velocity,
            radius: &p.radius,
            mass: &p.mass,
            inertia: &p.inertia,
            material: &p.material,
            flags: &p.flags,
        }
    }
    unchecked_column!(position, Vec3);
    unchecked_column!(velocity, Vec3);
    unchecked_column!(angular_velocity, Vec3);
    unchecked_column!(radius, Real);
    unchecked_column!(mass, Real);
    unchecked_column!(inertia, Real);
    unchecked_column!(material, MaterialId);
    unchecked_column!(flags, ParticleFlags);
}

/// Geometry of particle `k` touching `wall` at `distance` (m) along the unit `normal` (from
/// [`Wall::distance`]), `None` if not overlapping.
#[inline(always)]
pub(super) fn wall_geometry(
    p: &ParticleSet,
    wall: &Wall,
    k: usize,
    distance: Real,
    normal: Vec3,
) -> Option<ContactGeometry> {
    wall_contact_geometry(
        &p.position[k],
        &p.velocity[k],
        &p.angular_velocity[k],
        p.radius[k],
        p.mass[k],
        p.inertia[k],
        wall,
        distance,
        normal,
    )
}

/// Geometry of a sphere (centre `x`, velocity `v`, angular velocity `omega`, radius `r`, mass
/// `m`, moment of inertia `inertia`) whose centre is `distance` from `wall` along the unit
/// `normal` towards it; `None` if not overlapping.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn wall_contact_geometry(
    x: &Vec3,
    v: &Vec3,
    omega: &Vec3,
    r: Real,
    m: Real,
    inertia: Real,
    wall: &Wall,
    distance: Real,
    normal: Vec3,
) -> Option<ContactGeometry> {
    let overlap = r - distance;
    if overlap <= 0.0 {
        return None;
    }
    let body = WallBody {
        x,
        v,
        omega,
        mass: m,
        inertia,
    };
    Some(wall_contact_at(
        &body,
        wall,
        normal * distance,
        normal,
        overlap,
        r,
        r,
    ))
}

/// The motion and mass of a body touching a wall.
pub(super) struct WallBody<'a> {
    /// Centre (of mass), m.
    pub x: &'a Vec3,
    /// Velocity, m/s.
    pub v: &'a Vec3,
    /// Angular velocity, rad/s.
    pub omega: &'a Vec3,
    /// Mass, kg.
    pub mass: Real,
    /// Moment of inertia, kg m².
    pub inertia: Real,
}

/// Geometry of `body` touching `wall` at the point `x + arm` along the unit `normal` (towards
/// the wall) with `overlap` (m > 0), for the effective radius R* `effective_radius` and the
/// body radius `radius` the rolling laws see (m). Spheres and non-spherical bodies alike.
#[inline(always)]
pub(super) fn wall_contact_at(
    body: &WallBody<'_>,
    wall: &Wall,
    arm: Vec3,
    normal: Vec3,
    overlap: Real,
    effective_radius: Real,
    radius: Real,
) -> ContactGeometry {
    let WallBody {
        x,
        v,
        omega,
        mass,
        inertia,
    } = *body;
    // A rotating wall's surface moves differently at each point, and spins.
    let (wall_velocity, relative_angular_velocity) = match &wall.rotation {
        None => (wall.velocity, *omega),
        Some(rotation) => (
            wall.velocity_at(&(x + arm)),
            omega - rotation.angular_velocity,
        ),
    };
    ContactGeometry {
        normal,
        overlap,
        relative_velocity: v + omega.cross(&arm) - wall_velocity,
        relative_angular_velocity,
        effective_radius,
        effective_mass: mass,
        contact_radius: (effective_radius * overlap).sqrt(),
        arm_i: arm,
        arm_j: Vec3::zeros(),
        radius_i: radius,
        radius_j: Real::INFINITY,
        mass_i: mass,
        mass_j: Real::INFINITY,
        inertia_i: inertia,
        inertia_j: Real::INFINITY,
    }
}

/// The state of one particle that its wall contacts read.
struct WallParticle<'a> {
    /// Centre, m.
    x: &'a Vec3,
    /// Velocity, m/s.
    v: &'a Vec3,
    /// Angular velocity, rad/s.
    omega: &'a Vec3,
    /// Radius, m.
    radius: Real,
    /// Mass, kg.
    mass: Real,
    /// Moment of inertia, kg m².
    inertia: Real,
    /// Material.
    material: MaterialId,
}

/// The contact law of `particle` against `wall` given the wall's `contact` (distance, m, and
/// unit normal, as [`Wall::distance`]; `None` if there is none); resets `history` and returns
/// `None` where the surfaces do not overlap.
#[inline(always)]
fn wall_force<M: ContactModel>(
    model: &M,
    materials: &MaterialTable,
    particle: &WallParticle<'_>,
    wall: &Wall,
    contact: Option<(Real, Vec3)>,
    history: &mut M::History,
    dt: Real,
) -> Option<crate::contact::ContactForce> {
    let geometry = contact.and_then(|(distance, normal)| {
        wall_contact_geometry(
            particle.x,
            particle.v,
            particle.omega,
            particle.radius,
            particle.mass,
            particle.inertia,
            wall,
            distance,
            normal,
        )
    });
    match geometry {
        Some(g) => {
            let pair = materials.pair(particle.material, wall.material);
            Some(model.contact(pair, &g, history, dt))
        }
        None => {
            *history = M::History::default();
            None
        }
    }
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
            let (i, j) = (e.first as usize, e.second as usize);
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

/// What pass 1 reads, shared by all blocks: the contact law, the particle columns, the pair
/// list and where each reaction goes.
struct PairInputs<'a, M: ContactModel> {
    model: &'a M,
    columns: PairColumns<'a>,
    materials: &'a MaterialTable,
    images: &'a ImageTable,
    pairs: &'a [PairEntry],
    j_slot: &'a [u32],
    reaction: ReactionSlots<'a>,
    /// Time step, s.
    dt: Real,
}

/// Pass 1 for the particles `first..first + own.len()`: evaluates the pairs each is the first
/// body of, stores its own total in `own` and the reaction on the second body in `reaction`.
/// `history` and `reaction` start at pair index `offset`. Returns the block's dissipation.
///
/// The pairs of the block are contiguous and grouped by first body in ascending order, so the
/// block is walked in batches of [`PAIR_BATCH`] pairs regardless of which particle they
/// belong to; each particle's own total is summed in pair order, as before.
#[inline(always)]
fn pair_block<M: ContactModel>(
    inputs: &PairInputs<'_, M>,
    first: usize,
    offset: usize,
    history: &mut [M::History],
    own: &mut [ForceTorque],
) -> Real {
    let PairInputs {
        model,
        columns: p,
        materials,
        images,
        pairs,
        j_slot,
        reaction,
        dt,
    } = inputs;
    let dt = *dt;
    own.fill(ForceTorque::default());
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
            reaction.write(slots[s], ForceTorque::default());
        }
        // Laws, for the pairs in contact, in pair order.
        for &s in &lanes[..touching_count] {
            let s = usize::from(s);
            let (e, h, slot) = (&batch[s], &mut history[s], slots[s]);
            let (i, j) = (e.first as usize, e.second as usize);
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
            // A pair with a ghost as first body is counted by the rank owning that body.
            if !p.flags(i).is_ghost() {
                dissipated += c.dissipation;
            }
            let (force, torque) = (-c.force, c.torque_j);
            let on_j = if e.image != IDENTITY_IMAGE && images.get(e.image).rotates {
                // Back from i's frame into j's.
                let back = images.get(e.image).rotation.transpose();
                ForceTorque {
                    force: back * force,
                    torque: back * torque,
                }
            } else {
                ForceTorque { force, torque }
            };
            reaction.write(slot, on_j);
        }
    }
    dissipated
}

/// [`pair_block`] compiled for the processor it runs on: with AVX2 (three-operand VEX
/// encoding, 4-lane batch geometry) where the processor has it, else for the baseline target.
/// Only IEEE-exact operations are used (no fused multiply–add), so both give the same bits.
#[inline(never)]
fn pair_block_dispatch<M: ContactModel>(
    inputs: &PairInputs<'_, M>,
    first: usize,
    offset: usize,
    history: &mut [M::History],
    own: &mut [ForceTorque],
) -> Real {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && !baseline_only() {
        // SAFETY: the processor supports AVX2 (checked just above).
        return unsafe { pair_block_avx2(inputs, first, offset, history, own) };
    }
    pair_block(inputs, first, offset, history, own)
}

/// Tests switch the AVX2 path off to compare it with the baseline one.
#[cfg(test)]
static BASELINE_ONLY: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[cfg(all(test, target_arch = "x86_64"))]
pub(super) fn baseline_only() -> bool {
    BASELINE_ONLY.load(std::sync::atomic::Ordering::Relaxed)
}

#[cfg(all(not(test), target_arch = "x86_64"))]
#[inline(always)]
pub(super) fn baseline_only() -> bool {
    false
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn pair_block_avx2<M: ContactModel>(
    inputs: &PairInputs<'_, M>,
    first: usize,
    offset: usize,
    history: &mut [M::History],
    own: &mut [ForceTorque],
) -> Real {
    pair_block(inputs, first, offset, history, own)
}

/// What pass 2 reads: the contact law, the reactions of pass 1 and the particle columns.
struct GatherInputs<'a, M: ContactModel> {
    model: &'a M,
    materials: &'a MaterialTable,
    walls: &'a [Wall],
    reaction: &'a [ForceTorque],
    own: &'a [ForceTorque],
    j_start: &'a [u32],
    wall_pairs: &'a [WallEntry],
    wall_start: &'a [u32],
    gravity: Vec3,
    dt: Real,
    kick: bool,
    drift_next: Option<DriftNext<'a>>,
    flags: &'a [crate::particles::ParticleFlags],
    mass: &'a [Real],
    inertia: &'a [Real],
    external_force: &'a [Vec3],
    external_torque: &'a [Vec3],
    material: &'a [MaterialId],
    radius: &'a [Real],
    principal_inertia: &'a [Vec3],
}

/// The first half kick and drift of the next step, done by the gather right after this
/// step's second half kick while the particle's state is at hand (one pass over the particles
/// less per step). Valid only when nothing else changes the particles between the two steps,
/// as inside [`DemPipeline::run`]; the arithmetic is that of the drift pass
/// (`integrate::drift_particle`), so the bits are the same as stepping one at a time.
#[derive(Clone, Copy)]
pub(super) struct DriftNext<'a> {
    /// Positions at the last rebuild, m.
    pub reference: &'a [Vec3],
    /// Whether sphere orientations are advanced.
    pub orient: bool,
}

/// The columns pass 2 writes for one block of particles (positions and orientations only
/// when it fuses the next drift).
struct BlockColumns<'a> {
    v: &'a mut [Vec3],
    w: &'a mut [Vec3],
    f: &'a mut [Vec3],
    t: &'a mut [Vec3],
    x: &'a mut [Vec3],
    q: &'a mut [UnitQuat],
}

/// [`gather_block`] compiled for the processor it runs on (see [`pair_block_dispatch`]).
#[inline(never)]
fn gather_block_dispatch<M: ContactModel>(
    inputs: &GatherInputs<'_, M>,
    first: usize,
    out: BlockColumns<'_>,
    wall_history: &mut [M::History],
) -> (Real, Option<usize>, Real) {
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
) -> (Real, Option<usize>, Real) {
    gather_block(inputs, first, out, wall_history)
}

/// Pass 2 for the particles `first..first + out.v.len()`: sums each particle's own total, its
/// reactions from pass 1, its wall contacts, gravity and external forces; applies the second
/// half kick (and the next step's drift if asked). Returns the block's wall dissipation, the
/// first particle whose state is not finite and the block's largest squared displacement
/// since the last rebuild (0 without the fused drift).
#[inline(always)]
fn gather_block<M: ContactModel>(
    inputs: &GatherInputs<'_, M>,
    first: usize,
    out: BlockColumns<'_>,
    wall_history: &mut [M::History],
) -> (Real, Option<usize>, Real) {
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
        drift_next,
        flags,
        mass,
        inertia,
        external_force,
        external_torque,
        material,
        radius,
        principal_inertia,
    } = inputs;
    let (gravity, dt, half) = (*gravity, *dt, 0.5 * *dt);
    let BlockColumns { v, w, f, t, x, q } = out;
    let mut max_disp2: Real = 0.0;
    let wall_offset = wall_start[first] as usize;
    let mut dissipated = 0.0;
    let mut bad = None;
    let mut touches = Vec::new();
    // The block's share of each column, cut to the block length, so that indexing by
    // `m < len` needs no bounds checks.
    let len = v.len();
    let (w, f, t, x, q) = (
        &mut w[..len],
        &mut f[..len],
        &mut t[..len],
        &mut x[..len],
        &mut q[..len],
    );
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
        let first_slot = wall_start[k] as usize;
        let entries = &wall_pairs[first_slot..wall_start[k + 1] as usize];
        let histories =
            &mut wall_history[first_slot - wall_offset..first_slot - wall_offset + entries.len()];
        let particle = WallParticle {
            x: &x[m],
            v: &vk,
            omega: &wk,
            radius: radius[k],
            mass: mass_b[m],
            inertia: inertia_b[m],
            material: material[k],
        };
        // Plain walls inline; the triangles of a mesh as a run, de-duplicated first. No closure
        // here: one capturing the sums would keep them out of registers.
        let mut s = 0;
        while s < entries.len() {
            let wall = &walls[entries[s].wall as usize];
            if !wall.is_triangle() {
                if let Some(c) = wall_force(
                    *model,
                    materials,
                    &particle,
                    wall,
                    wall.distance(particle.x),
                    &mut histories[s],
                    dt,
                ) {
                    fk += c.force;
                    tk += c.torque_i;
                    dissipated += c.dissipation;
                }
                s += 1;
                continue;
            }
            let end = mesh_run(
                walls,
                entries,
                histories,
                s,
                true,
                particle.x,
                particle.radius,
                &mut touches,
            );
            for (g, touch) in (s..end).zip(&touches) {
                let wall = &walls[entries[g].wall as usize];
                if let Some(c) = wall_force(
                    *model,
                    materials,
                    &particle,
                    wall,
                    touch.contact(),
                    &mut histories[g],
                    dt,
                ) {
                    fk += c.force;
                    tk += c.torque_i;
                    dissipated += c.dissipation;
                }
            }
            s = end;
        }
        f[m] = fk;
        t[m] = tk;
        let kicked = *kick && flags_b[m].is_moving();
        if kicked {
            vk += fk * (half / mass_b[m]);
            if flags_b[m].is_shaped() {
                wk = super::integrate::kick_body(&q[m], &wk, &tk, half, &principal_inertia[k]);
            } else {
                wk += tk * (half / inertia_b[m]);
            }
        }
        // NaN and infinities propagate through the sum.
        let probe = vk.sum() + wk.sum() + fk.sum();
        if !probe.is_finite() && bad.is_none() {
            bad = Some(k);
        }
        if kicked {
            if let Some(next) = drift_next {
                let body = DriftBody {
                    shaped: flags_b[m].is_shaped(),
                    force: &fk,
                    torque: &tk,
                    mass: mass_b[m],
                    inertia: inertia_b[m],
                    principal_inertia: &principal_inertia[k],
                };
                drift_particle(
                    &body,
                    &mut x[m],
                    &mut vk,
                    &mut q[m],
                    &mut wk,
                    dt,
                    next.orient,
                );
                max_disp2 = max_disp2.max((x[m] - next.reference[k]).norm_squared());
            }
            // Stored once, after the kick and the fused drift.
            v[m] = vk;
            w[m] = wk;
        }
    }
    (dissipated, bad, max_disp2)
}

/// The reaction buffer of pass 1, ordered by second body (`ContactSet::j_pairs` order), written
/// from several threads at once: pass 2 then reads each particle's reactions contiguously.
struct ReactionSlots<'a> {
    start: *mut ForceTorque,
    len: usize,
    _buffer: std::marker::PhantomData<&'a mut [ForceTorque]>,
}

// SAFETY: the slots are only written through `write`, and every slot is written by exactly one
// pair per pass (`j_slot` is a permutation), so no two threads touch the same element; the
// buffer is borrowed mutably for the struct's lifetime, so nothing reads it meanwhile.
unsafe impl Sync for ReactionSlots<'_> {}

impl<'a> ReactionSlots<'a> {
    fn new(buffer: &'a mut [ForceTorque]) -> Self {
        Self {
            start: buffer.as_mut_ptr(),
            len: buffer.len(),
            _buffer: std::marker::PhantomData,
        }
    }

    /// Stores the reaction of the pair whose slot is `slot` (each slot once per pass).
    #[inline(always)]
    fn write(&self, slot: u32, value: ForceTorque) {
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
        let mut walls =
            vec![Wall::plane(Vec3::new(0.0, 0.0, -0.005), Vec3::z(), MaterialId::new(0)).unwrap()];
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
