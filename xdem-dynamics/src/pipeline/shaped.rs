//! Contact forces of non-spherical bodies: the pairs and wall neighbours the rebuild set aside
//! (`ContactSet::shaped_pairs`, `shaped_wall_pairs`) through the narrow phase
//! ([`crate::narrow_phase`]), one contact per touching point, each with its own history keyed
//! by ids, parts and features ([`PartKey`]).
//!
//! The pass runs between the sphere pair pass and the gather: pairs are evaluated in parallel
//! and their totals added to the bodies' own sums in pair order, so the result does not depend
//! on the number of threads.

use super::forces::{WallBody, wall_contact_at};
use super::*;
use crate::contacts::{PartHistory, PartKey, find_part_history};
use crate::narrow_phase::{
    BodyPose, PartContact, UNKNOWN_FEATURE, body_contacts, plane_contacts, triangle_contacts,
};
use crate::walls::WallShape;

/// Contacts of one part with two triangles of one mesh closer than this fraction of the part
/// radius are one contact (found twice where the triangles meet).
const SAME_MESH_POINT: Real = 1e-6;

/// A body's kinematic state in some frame.
#[derive(Debug, Clone, Copy)]
struct Kinematics {
    position: Vec3,
    velocity: Vec3,
    angular_velocity: Vec3,
}

/// One evaluated contact: its key, geometry and the wall or body material it touches.
pub(super) struct ShapedContact {
    pub key: PartKey,
    pub geometry: ContactGeometry,
    pub material_j: MaterialId,
}

fn pose<'a>(p: &'a ParticleSet, k: usize, position: Vec3, orientation: UnitQuat) -> BodyPose<'a> {
    BodyPose {
        shape: p.shape_of(k),
        radius: p.radius[k],
        position,
        orientation,
    }
}

/// The geometry of one part contact between `i` and `j` (kinematics in `i`'s frame).
fn pair_contact_geometry(
    p: &ParticleSet,
    (i, ki): (usize, &Kinematics),
    (j, kj): (usize, &Kinematics),
    c: &PartContact,
) -> ContactGeometry {
    let arm_i = c.point - ki.position;
    let arm_j = c.point - kj.position;
    let effective_radius = c.radius_a * c.radius_b / (c.radius_a + c.radius_b);
    let (mi, mj) = (p.mass[i], p.mass[j]);
    ContactGeometry {
        normal: c.normal,
        overlap: c.depth,
        relative_velocity: ki.velocity + ki.angular_velocity.cross(&arm_i)
            - kj.velocity
            - kj.angular_velocity.cross(&arm_j),
        relative_angular_velocity: ki.angular_velocity - kj.angular_velocity,
        effective_radius,
        effective_mass: mi * mj / (mi + mj),
        contact_radius: (effective_radius * c.depth).sqrt(),
        arm_i,
        arm_j,
        radius_i: arm_i.norm(),
        radius_j: arm_j.norm(),
        mass_i: mi,
        mass_j: mj,
        inertia_i: p.inertia[i],
        inertia_j: p.inertia[j],
    }
}

/// The part contacts of the neighbour pair `e`, with `j` seen through its image.
pub(super) fn shaped_pair_contacts(
    p: &ParticleSet,
    images: &ImageTable,
    e: &PairEntry,
    scratch: &mut Vec<PartContact>,
    out: &mut Vec<ShapedContact>,
) {
    let (i, j) = (e.first as usize, e.second as usize);
    let ki = Kinematics {
        position: p.position[i],
        velocity: p.velocity[i],
        angular_velocity: p.angular_velocity[i],
    };
    let mut kj = Kinematics {
        position: p.position[j],
        velocity: p.velocity[j],
        angular_velocity: p.angular_velocity[j],
    };
    let mut qj = p.orientation[j];
    if e.image != IDENTITY_IMAGE {
        let t = images.get(e.image);
        kj.position = images.apply_point(e.image, &kj.position);
        if t.rotates {
            kj.velocity = t.rotation * kj.velocity;
            kj.angular_velocity = t.rotation * kj.angular_velocity;
            qj = t.rotation_quat * qj;
        }
    }
    let (bi, bj) = (
        pose(p, i, ki.position, p.orientation[i]),
        pose(p, j, kj.position, qj),
    );
    // Bounding spheres first: a listed pair is often apart.
    let reach = bi.radius + bj.radius;
    if (kj.position - ki.position).norm_squared() >= reach * reach {
        return;
    }
    scratch.clear();
    body_contacts(&bi, &bj, scratch);
    for c in scratch.iter() {
        out.push(ShapedContact {
            key: PartKey {
                first: p.id[i],
                second: p.id[j],
                parts: c.parts,
                feature: c.feature,
            },
            geometry: pair_contact_geometry(p, (i, &ki), (j, &kj), c),
            material_j: p.material[j],
        });
    }
}

/// The part contacts of body `k` with its wall neighbours `entries` (one run of
/// `shaped_wall_pairs`). A contact that two triangles of one mesh both find (the same vertex,
/// or the same point where they meet) counts once, for the first of them.
pub(super) fn shaped_wall_contacts(
    p: &ParticleSet,
    walls: &[Wall],
    k: usize,
    entries: &[WallEntry],
    scratch: &mut Vec<PartContact>,
    out: &mut Vec<ShapedContact>,
) {
    let x = p.position[k];
    let body = pose(p, k, x, p.orientation[k]);
    // (wall index, mesh id or none, contact), merged per mesh below.
    let mut found: Vec<(usize, Option<u32>, PartContact)> = Vec::new();
    for e in entries {
        let w = e.wall as usize;
        let wall = &walls[w];
        scratch.clear();
        match wall.shape {
            WallShape::Triangle {
                a,
                b,
                c,
                normal,
                mesh,
            } => {
                triangle_contacts(&body, [a, b, c], &normal, scratch);
                for contact in scratch.iter() {
                    // Where triangles of one mesh meet, each finds the same vertex or point.
                    let seen = found.iter().any(|(_, m, other)| {
                        *m == Some(mesh)
                            && other.parts == contact.parts
                            && ((other.feature == contact.feature
                                && contact.feature != 0
                                && contact.feature != UNKNOWN_FEATURE)
                                || (other.point - contact.point).norm()
                                    <= SAME_MESH_POINT * contact.radius_a)
                    });
                    if !seen {
                        found.push((w, Some(mesh), *contact));
                    }
                }
            }
            _ => {
                // Planes and cylinders: the tangent plane at the foot of the centre.
                if let Some((distance, towards_wall)) = wall.distance(&x)
                    && distance < body.radius
                {
                    let foot = x + towards_wall * distance;
                    plane_contacts(&body, &foot, &-towards_wall, scratch);
                    found.extend(scratch.iter().map(|c| (w, None, *c)));
                }
            }
        }
    }
    let body = WallBody {
        x: &x,
        v: &p.velocity[k],
        omega: &p.angular_velocity[k],
        mass: p.mass[k],
        inertia: p.inertia[k],
    };
    for (w, _, c) in found {
        let wall = &walls[w];
        let arm = c.point - x;
        out.push(ShapedContact {
            key: PartKey {
                first: p.id[k],
                second: w as u64,
                parts: c.parts,
                feature: c.feature,
            },
            geometry: wall_contact_at(&body, wall, arm, c.normal, c.depth, c.radius_a, arm.norm()),
            material_j: wall.material,
        });
    }
}

/// What one pair or one body's walls gave: totals on both bodies (each in its own frame), the
/// dissipation and the new histories.
#[derive(Default)]
struct Outcome<H> {
    first: ForceTorque,
    second: ForceTorque,
    dissipation: Real,
    histories: Vec<PartHistory<H>>,
}

fn evaluate<M: ContactModel>(
    model: &M,
    materials: &MaterialTable,
    material_i: MaterialId,
    contacts: &[ShapedContact],
    old: &[PartHistory<M::History>],
    dt: Real,
) -> Outcome<M::History> {
    let mut outcome = Outcome::default();
    for c in contacts {
        let mut history = find_part_history(old, &c.key);
        let pair = materials.pair(material_i, c.material_j);
        let force = model.contact(pair, &c.geometry, &mut history, dt);
        outcome.first.force += force.force;
        outcome.first.torque += force.torque_i;
        outcome.second.force -= force.force;
        outcome.second.torque += force.torque_j;
        outcome.dissipation += force.dissipation;
        outcome.histories.push(PartHistory {
            key: c.key,
            history,
        });
    }
    outcome
}

/// The runs of `entries` that belong to one particle each: (particle, range).
fn wall_runs(entries: &[WallEntry]) -> Vec<(usize, std::ops::Range<usize>)> {
    let mut runs = Vec::new();
    let mut start = 0;
    while start < entries.len() {
        let k = entries[start].particle;
        let end = start
            + entries[start..]
                .iter()
                .take_while(|e| e.particle == k)
                .count();
        runs.push((k as usize, start..end));
        start = end;
    }
    runs
}

/// What the non-spherical pass reads besides the contact set.
pub(super) struct ShapedInputs<'a, M: ContactModel> {
    pub model: &'a M,
    pub particles: &'a ParticleSet,
    pub images: &'a ImageTable,
    pub walls: &'a [Wall],
    pub materials: &'a MaterialTable,
    /// Time step, s.
    pub dt: Real,
}

/// Evaluates the non-spherical contacts, adds their totals to `own` and replaces the part
/// histories; returns the dissipation.
pub(super) fn shaped_forces<M: ContactModel>(
    inputs: &ShapedInputs<'_, M>,
    contacts: &mut ContactSet<M::History>,
    own: &mut [ForceTorque],
) -> Real {
    let ShapedInputs {
        model,
        particles: p,
        images,
        walls,
        materials,
        dt,
    } = *inputs;
    {
        if contacts.shaped_pairs.is_empty() && contacts.shaped_wall_pairs.is_empty() {
            contacts.part_history.clear();
            contacts.part_wall_history.clear();
            return 0.0;
        }
        let old = &contacts.part_history;
        let pair_outcomes: Vec<Outcome<M::History>> = contacts
            .shaped_pairs
            .par_iter()
            .with_min_len(64)
            .map_init(
                || (Vec::new(), Vec::new()),
                |(scratch, found), e| {
                    found.clear();
                    shaped_pair_contacts(p, images, e, scratch, found);
                    evaluate(
                        model,
                        materials,
                        p.material[e.first as usize],
                        found,
                        old,
                        dt,
                    )
                },
            )
            .collect();
        let runs = wall_runs(&contacts.shaped_wall_pairs);
        let old_walls = &contacts.part_wall_history;
        let wall_entries = &contacts.shaped_wall_pairs;
        let wall_outcomes: Vec<Outcome<M::History>> = runs
            .par_iter()
            .map_init(
                || (Vec::new(), Vec::new()),
                |(scratch, found), (k, range)| {
                    found.clear();
                    shaped_wall_contacts(
                        p,
                        walls,
                        *k,
                        &wall_entries[range.clone()],
                        scratch,
                        found,
                    );
                    evaluate(model, materials, p.material[*k], found, old_walls, dt)
                },
            )
            .collect();
        // Totals in pair order, then walls in particle order: a fixed order.
        let mut dissipation = 0.0;
        let mut histories = Vec::new();
        for (e, outcome) in contacts.shaped_pairs.iter().zip(pair_outcomes) {
            let (i, j) = (e.first as usize, e.second as usize);
            own[i].force += outcome.first.force;
            own[i].torque += outcome.first.torque;
            let (mut force, mut torque) = (outcome.second.force, outcome.second.torque);
            if e.image != IDENTITY_IMAGE && images.get(e.image).rotates {
                let back = images.get(e.image).rotation.transpose();
                force = back * force;
                torque = back * torque;
            }
            own[j].force += force;
            own[j].torque += torque;
            // A pair with a ghost as first body is counted by the rank owning that body.
            if !p.flags[i].is_ghost() {
                dissipation += outcome.dissipation;
            }
            histories.extend(outcome.histories);
        }
        let mut wall_histories = Vec::new();
        for ((k, _), outcome) in runs.iter().zip(wall_outcomes) {
            own[*k].force += outcome.first.force;
            own[*k].torque += outcome.first.torque;
            dissipation += outcome.dissipation;
            wall_histories.extend(outcome.histories);
        }
        histories.sort_unstable_by_key(|h: &PartHistory<M::History>| h.key);
        wall_histories.sort_unstable_by_key(|h: &PartHistory<M::History>| h.key);
        contacts.part_history = histories;
        contacts.part_wall_history = wall_histories;
        dissipation
    }
}

/// Calls `f` with each contact of the non-spherical pairs at the current positions, with its
/// pair (the queries: energy, contact lists).
pub(super) fn for_each_shaped_pair_contact<H>(
    particles: &ParticleSet,
    images: &ImageTable,
    contacts: &ContactSet<H>,
    mut f: impl FnMut(&PairEntry, &ShapedContact),
) {
    let (mut scratch, mut found) = (Vec::new(), Vec::new());
    for e in &contacts.shaped_pairs {
        found.clear();
        shaped_pair_contacts(particles, images, e, &mut scratch, &mut found);
        found.iter().for_each(|c| f(e, c));
    }
}

/// Calls `f` with each contact of a non-spherical body and its walls at the current
/// positions, with the body's index; a body whose wall neighbours name walls `walls` does not
/// have (a wall list changed since the rebuild) is skipped, as for spheres.
pub(super) fn for_each_shaped_wall_contact<H>(
    particles: &ParticleSet,
    walls: &[Wall],
    contacts: &ContactSet<H>,
    mut f: impl FnMut(usize, &ShapedContact),
) {
    let (mut scratch, mut found) = (Vec::new(), Vec::new());
    for (k, range) in wall_runs(&contacts.shaped_wall_pairs) {
        let entries = &contacts.shaped_wall_pairs[range];
        if entries.iter().any(|e| e.wall as usize >= walls.len()) {
            continue;
        }
        found.clear();
        shaped_wall_contacts(particles, walls, k, entries, &mut scratch, &mut found);
        found.iter().for_each(|c| f(k, c));
    }
}

impl DemPipeline {
    /// Elastic energy stored in the non-spherical contacts, J.
    pub(super) fn shaped_elastic_energy<M: ContactModel>(
        &self,
        model: &M,
        particles: &ParticleSet,
        contacts: &ContactSet<M::History>,
        walls: &[Wall],
        materials: &MaterialTable,
    ) -> Real {
        let Some(images) = self.images.as_ref() else {
            return 0.0;
        };
        let mut energy = 0.0;
        for_each_shaped_pair_contact(particles, images, contacts, |e, c| {
            if particles.flags[e.first as usize].is_ghost() {
                return; // the owning rank's
            }
            let pair = materials.pair(particles.material[e.first as usize], c.material_j);
            let h = find_part_history(&contacts.part_history, &c.key);
            energy += model.elastic_energy(pair, &c.geometry, &h);
        });
        for_each_shaped_wall_contact(particles, walls, contacts, |k, c| {
            let pair = materials.pair(particles.material[k], c.material_j);
            let h = find_part_history(&contacts.part_wall_history, &c.key);
            energy += model.elastic_energy(pair, &c.geometry, &h);
        });
        energy
    }
}
