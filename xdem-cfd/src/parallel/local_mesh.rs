//! One rank's sub-domain of a decomposed mesh (OpenFOAM's `processor<N>/constant/polyMesh`):
//! its own cells as a [`Mesh`] of their own, the faces it shares with each neighbour rank as
//! one processor patch per neighbour, and the halo — one slot per processor face holding the
//! value of the neighbour rank's cell across it.
//!
//! Numbering, the same on every rank so that both sides of a processor patch agree without
//! talking:
//! - local cells: the rank's cells in ascending global order;
//! - local faces: the internal faces between own cells, then the faces of every global patch
//!   (all patches are kept, empty ones too, as `decomposePar` does), then the processor
//!   patches by ascending neighbour rank: `procBoundary<me>to<nbr>` for the internal faces
//!   shared with that rank, in ascending global face order, then one
//!   `procBoundary<me>to<nbr>through<patch>` (OpenFOAM's `processorCyclic`) per cyclic pair
//!   cut by the decomposition, faces in the order of the cyclic patch, pairs in the order of
//!   the lower rank's patches — so the two sides list the same couplings in the same order;
//! - a processor face is oriented out of the own cell: where the own cell is the global face's
//!   neighbour the point loop is reversed (first point kept) and the face is *flipped*;
//! - halo slot `s` is processor face `s` (slots by neighbour rank, then face order).
//!
//! Geometry is the global mesh's to the bit: cell centres and volumes, face centres and
//! areas (negated where flipped), and on processor faces the global internal face's weight,
//! delta coefficients and non-orthogonal correction (which use the halo cell's centre),
//! `1 − w` and `−k` where flipped. On a processorCyclic face the weight and `1/(n·d)` are
//! the global cyclic coupling's ([`crate::mesh::CyclicCoupling`]), `d` the vector to the far
//! cell's centre transformed to this side, and the halo slot carries the rotation that brings
//! the far cell's vectors here.

use super::CellDecomposition;
use crate::error::{CfdError, CfdResult};
use crate::mesh::{CyclicCoupling, InheritedGeometry, Mesh, Patch, PatchKind};
use std::collections::BTreeMap;
use xdem_core::{Mat3, Real, Vec3};

/// The faces one rank shares with one neighbour rank (OpenFOAM's `processorPolyPatch`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProcessorPatch {
    /// The rank on the other side.
    pub neighbour_rank: usize,
    /// Index of the patch in the local mesh's [`Mesh::patches`] (named
    /// `procBoundary<me>to<nbr>`, of kind [`PatchKind::Patch`]).
    pub patch: usize,
    /// First local face of the patch.
    pub start: usize,
    /// Number of faces (and of halo slots).
    pub size: usize,
    /// First halo slot of the patch.
    pub halo_start: usize,
    /// For faces of a cyclic pair cut by the decomposition (OpenFOAM's `processorCyclic`,
    /// named `procBoundary<me>to<nbr>through<patch>`): the global cyclic patch they belong to
    /// on this side. `None` for faces internal to the global mesh.
    pub through: Option<usize>,
}

impl ProcessorPatch {
    /// Local faces of the patch.
    pub fn faces(&self) -> std::ops::Range<usize> {
        self.start..self.start + self.size
    }

    /// Halo slots of the patch.
    pub fn slots(&self) -> std::ops::Range<usize> {
        self.halo_start..self.halo_start + self.size
    }
}

/// One halo slot: the neighbour rank's cell across one processor face.
#[derive(Debug, Clone, PartialEq)]
pub struct HaloSlot {
    /// The rank owning the cell.
    pub rank: usize,
    /// The cell's global index.
    pub global_cell: usize,
    /// The cell's local index on its owning rank.
    pub remote_cell: usize,
    /// The local (own) cell on this side of the face.
    pub own_cell: usize,
    /// The local processor face.
    pub face: usize,
    /// The cell's centre (m).
    pub centre: Vec3,
    /// The cell's volume (m³).
    pub volume: Real,
    /// The cell's interpolation weight on the face, `1 − w` of the face's weight `w` as the
    /// global mesh computes it (on a flipped face the global face's own weight), so that
    /// `w φ_P + w_N φ_N` is the global face value to the bit.
    pub weight: Real,
    /// For a slot across a rotational cyclic cut by the decomposition: the rotation that brings
    /// the far cell's vectors to this side (applied by the halo exchange); `None` otherwise.
    pub rotation: Option<Mat3>,
}

/// One rank's part of a decomposed mesh: a [`Mesh`] of its own cells plus the maps to the
/// global mesh and the halo.
#[derive(Debug, Clone)]
pub struct LocalMesh {
    rank: usize,
    ranks: usize,
    mesh: Mesh,
    cells: Vec<usize>,
    faces: Vec<usize>,
    flipped: Vec<bool>,
    points: Vec<usize>,
    processor_patches: Vec<ProcessorPatch>,
    halo: Vec<HaloSlot>,
}

/// A face of the local mesh: its global face and whether it is flipped.
#[derive(Clone, Copy)]
struct Pick {
    face: usize,
    flipped: bool,
    /// For a cyclic face whose partner is on another rank: (global patch, face in the patch).
    cyclic: Option<(usize, usize)>,
}

impl Pick {
    fn plain(face: usize, flipped: bool) -> Self {
        Pick {
            face,
            flipped,
            cyclic: None,
        }
    }
}

impl LocalMesh {
    /// The sub-domain of rank `rank` of `global` decomposed by `decomposition`. Every rank can
    /// build every other rank's sub-domain (no communication).
    ///
    /// A cyclic face whose partner face is on another rank becomes a processorCyclic face
    /// (a processor face across the cyclic coupling); cyclic faces whose partner is here stay
    /// in their cyclic patch.
    ///
    /// # Errors
    /// [`xdem_core::CoreError::LengthMismatch`] if `decomposition` is not of `global`'s cells;
    /// [`CfdError::InvalidDecomposition`] for `rank` not below the ranks.
    pub fn new(global: &Mesh, decomposition: &CellDecomposition, rank: usize) -> CfdResult<Self> {
        let ranks = decomposition.ranks();
        if decomposition.n_cells() != global.n_cells() {
            return Err(xdem_core::CoreError::LengthMismatch {
                name: "decomposition (cells of the mesh)".into(),
                expected: global.n_cells(),
                actual: decomposition.n_cells(),
            }
            .into());
        }
        if rank >= ranks {
            return Err(CfdError::InvalidDecomposition {
                ranks,
                reason: format!("rank {rank} is not below {ranks}"),
            });
        }
        let owners = decomposition.owners();
        let mut local_index = vec![0usize; global.n_cells()];
        for r in 0..ranks {
            for (i, &c) in decomposition.cells_of(r).iter().enumerate() {
                local_index[c] = i;
            }
        }
        let mine = |c: usize| owners[c] == rank;
        let g_owner = global.owner();
        let g_neighbour = global.neighbour();
        let g_patches = global.patches();
        let partner_of: Vec<Option<usize>> = g_patches
            .iter()
            .map(|p| match &p.kind {
                PatchKind::Cyclic {
                    neighbour_patch, ..
                } => global.patch_index(neighbour_patch),
                _ => None,
            })
            .collect();

        let mut picks = Vec::new();
        for (f, (&o, &n)) in g_owner.iter().zip(g_neighbour).enumerate() {
            if mine(o) && mine(n) {
                picks.push(Pick::plain(f, false));
            }
        }
        let n_internal = picks.len();
        // Processor faces per neighbour rank: the shared internal faces, then the cyclic faces
        // whose partner is there, per cyclic pair keyed by the patch on the lower rank (so both
        // sides list the pairs in the same order).
        let mut shared: BTreeMap<usize, Vec<Pick>> = BTreeMap::new();
        let mut through: BTreeMap<(usize, usize), Vec<Pick>> = BTreeMap::new();
        let mut patches = Vec::with_capacity(g_patches.len());
        for (p, patch) in g_patches.iter().enumerate() {
            let start = picks.len();
            for (i, f) in patch.faces().enumerate() {
                if !mine(g_owner[f]) {
                    continue;
                }
                let across = partner_of[p].map(|q| (q, owners[g_owner[g_patches[q].start + i]]));
                match across {
                    Some((q, r)) if r != rank => {
                        let key = if rank < r { p } else { q };
                        through.entry((r, key)).or_default().push(Pick {
                            face: f,
                            flipped: false,
                            cyclic: Some((p, i)),
                        });
                    }
                    _ => picks.push(Pick::plain(f, false)),
                }
            }
            patches.push(Patch {
                name: patch.name.clone(),
                kind: patch.kind.clone(),
                start,
                size: picks.len() - start,
            });
        }
        for (f, (&o, &n)) in g_owner.iter().zip(g_neighbour).enumerate() {
            match (mine(o), mine(n)) {
                (true, false) => shared
                    .entry(owners[n])
                    .or_default()
                    .push(Pick::plain(f, false)),
                (false, true) => shared
                    .entry(owners[o])
                    .or_default()
                    .push(Pick::plain(f, true)),
                _ => {}
            }
        }
        let mut groups: Vec<(usize, Option<usize>, Vec<Pick>)> = Vec::new();
        for (r, list) in shared {
            groups.push((r, None, list));
        }
        for ((r, _), list) in through {
            let p = list[0].cyclic.map(|(p, _)| p);
            groups.push((r, p, list));
        }
        // By neighbour rank; the plain patch first, the cyclic ones in key order (stable sort).
        groups.sort_by_key(|(r, p, _)| (*r, p.is_some()));
        let mut processor_patches = Vec::with_capacity(groups.len());
        let mut halo = Vec::new();
        for (neighbour_rank, cyclic, list) in groups {
            let start = picks.len();
            processor_patches.push(ProcessorPatch {
                neighbour_rank,
                patch: patches.len(),
                start,
                size: list.len(),
                halo_start: halo.len(),
                through: cyclic,
            });
            let name = match cyclic {
                None => format!("procBoundary{rank}to{neighbour_rank}"),
                Some(p) => format!(
                    "procBoundary{rank}to{neighbour_rank}through{}",
                    g_patches[p].name
                ),
            };
            patches.push(Patch {
                name,
                kind: PatchKind::Patch,
                start,
                size: list.len(),
            });
            for (k, pick) in list.iter().enumerate() {
                let (own, other, centre, rotation, weight) = match pick.cyclic {
                    Some((p, i)) => {
                        let coupling = cyclic_coupling(global, p)?;
                        let far = coupling.neighbour_cells[i];
                        let centre = match &g_patches[p].kind {
                            PatchKind::Cyclic { transform, .. } => {
                                transform.apply_to_point(global.cell_centres()[far])
                            }
                            _ => global.cell_centres()[far],
                        };
                        let rotation = (!coupling.is_identity).then_some(coupling.rotation);
                        let weight = 1.0 - coupling.weights[i];
                        (g_owner[pick.face], far, centre, rotation, weight)
                    }
                    None => {
                        let (own, other) = if pick.flipped {
                            (g_neighbour[pick.face], g_owner[pick.face])
                        } else {
                            (g_owner[pick.face], g_neighbour[pick.face])
                        };
                        let w = global.weights()[pick.face];
                        let weight = if pick.flipped { w } else { 1.0 - w };
                        (own, other, global.cell_centres()[other], None, weight)
                    }
                };
                halo.push(HaloSlot {
                    rank: neighbour_rank,
                    global_cell: other,
                    remote_cell: local_index[other],
                    own_cell: local_index[own],
                    face: start + k,
                    centre,
                    volume: global.cell_volumes()[other],
                    weight,
                    rotation,
                });
            }
            picks.extend(list);
        }

        // Points used by the local faces, in ascending global order.
        let mut point_index = vec![usize::MAX; global.points().len()];
        for pick in &picks {
            for &p in &global.faces()[pick.face] {
                point_index[p] = 0;
            }
        }
        let mut points = Vec::new();
        for (p, slot) in point_index.iter_mut().enumerate() {
            if *slot == 0 {
                *slot = points.len();
                points.push(p);
            }
        }
        let cells = decomposition.cells_of(rank).to_vec();
        let mut faces = Vec::with_capacity(picks.len());
        let mut owner = Vec::with_capacity(picks.len());
        for pick in &picks {
            let loop_ = &global.faces()[pick.face];
            let mut face: Vec<usize> = loop_.iter().map(|&p| point_index[p]).collect();
            let own = if pick.flipped {
                face[1..].reverse();
                g_neighbour[pick.face]
            } else {
                g_owner[pick.face]
            };
            faces.push(face);
            owner.push(local_index[own]);
        }
        let neighbour = picks[..n_internal]
            .iter()
            .map(|pick| local_index[g_neighbour[pick.face]])
            .collect();
        let mut mesh = Mesh::new(
            points.iter().map(|&p| global.points()[p]).collect(),
            faces,
            owner,
            neighbour,
            patches,
        )?;
        mesh.inherit_geometry(inherited(global, &picks, &cells)?)?;
        Ok(LocalMesh {
            rank,
            ranks,
            mesh,
            cells,
            faces: picks.iter().map(|p| p.face).collect(),
            flipped: picks.iter().map(|p| p.flipped).collect(),
            points,
            processor_patches,
            halo,
        })
    }

    /// This sub-domain's rank.
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// Ranks of the decomposition.
    pub fn ranks(&self) -> usize {
        self.ranks
    }

    /// The sub-domain as a mesh: own cells, internal faces between them, the global patches
    /// (possibly empty here), then the processor patches.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Number of own cells.
    pub fn n_owned(&self) -> usize {
        self.cells.len()
    }

    /// Global cell of every local cell (OpenFOAM's `cellProcAddressing`).
    pub fn cell_to_global(&self) -> &[usize] {
        &self.cells
    }

    /// Global face of every local face (OpenFOAM's `faceProcAddressing`, which stores
    /// `±(face + 1)`; here the sign is [`LocalMesh::face_flipped`]).
    pub fn face_to_global(&self) -> &[usize] {
        &self.faces
    }

    /// Whether every local face is the global face reversed (a processor face whose own cell
    /// is the global face's neighbour).
    pub fn face_flipped(&self) -> &[bool] {
        &self.flipped
    }

    /// Global point of every local point (OpenFOAM's `pointProcAddressing`).
    pub fn point_to_global(&self) -> &[usize] {
        &self.points
    }

    /// The processor patches, by ascending neighbour rank.
    pub fn processor_patches(&self) -> &[ProcessorPatch] {
        &self.processor_patches
    }

    /// The ranks this sub-domain shares faces with, ascending.
    pub fn neighbour_ranks(&self) -> Vec<usize> {
        self.processor_patches
            .iter()
            .map(|p| p.neighbour_rank)
            .collect()
    }

    /// The halo slots, one per processor face, by neighbour rank then face order.
    pub fn halo(&self) -> &[HaloSlot] {
        &self.halo
    }

    /// Number of halo slots (= processor faces).
    pub fn halo_len(&self) -> usize {
        self.halo.len()
    }
}

/// The coupling of global cyclic patch `patch` (always there: the mesh built it).
fn cyclic_coupling(global: &Mesh, patch: usize) -> CfdResult<&CyclicCoupling> {
    global.cyclic(patch).ok_or_else(|| CfdError::InvalidCyclic {
        patch: global.patches()[patch].name.clone(),
        reason: "no coupling geometry".into(),
    })
}

/// The global geometry of the picked faces and the given cells, turned where flipped; on a
/// cyclic face cut by the decomposition, the coupled geometry across it (as on an internal
/// face, with the far cell's centre transformed to this side).
fn inherited(global: &Mesh, picks: &[Pick], cells: &[usize]) -> CfdResult<InheritedGeometry> {
    let mut g = InheritedGeometry {
        cell_centres: cells.iter().map(|&c| global.cell_centres()[c]).collect(),
        cell_volumes: cells.iter().map(|&c| global.cell_volumes()[c]).collect(),
        ..Default::default()
    };
    for pick in picks {
        let f = pick.face;
        let sign = if pick.flipped { -1.0 } else { 1.0 };
        g.face_centres.push(global.face_centres()[f]);
        g.face_areas.push(sign * global.face_areas()[f]);
        if let Some((patch, i)) = pick.cyclic {
            let coupling = cyclic_coupling(global, patch)?;
            let d = coupling.delta[i];
            let normal = global.face_areas()[f] / global.face_area_magnitudes()[f];
            // As the cyclic coupling and the internal faces compute them.
            let limited = normal.dot(&d).max(0.05 * d.norm());
            g.weights.push(coupling.weights[i]);
            g.delta_coeffs.push(1.0 / d.norm());
            g.non_orth_delta_coeffs.push(1.0 / limited);
            g.non_orth_correction.push(normal - d / limited);
            continue;
        }
        let weight = global.weights()[f];
        g.weights
            .push(if pick.flipped { 1.0 - weight } else { weight });
        g.delta_coeffs.push(global.delta_coeffs()[f]);
        g.non_orth_delta_coeffs
            .push(global.non_orth_delta_coeffs()[f]);
        g.non_orth_correction
            .push(sign * global.non_orth_correction()[f]);
    }
    Ok(g)
}
