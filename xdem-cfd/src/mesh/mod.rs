//! Polyhedral meshes with OpenFOAM-style face addressing.
//!
//! Faces are numbered internal faces first (`0..n_internal_faces`, each with an owner cell and a
//! neighbour cell, owner < neighbour, area vector pointing from owner to neighbour), then
//! boundary faces grouped in contiguous named [`Patch`]es (area vector pointing out of the
//! domain). Cells are implied by the addressing. This is exactly OpenFOAM's `polyMesh`, so
//! meshes come in from [`polymesh`] unchanged and the operators loop over faces with two
//! index arrays.
//!
//! All lengths are metres, areas m², volumes m³.

pub mod block;
pub mod builder;
pub mod cylinder;
pub mod geometry;
mod nearest;
pub mod polymesh;
pub mod quality;
mod subdomain;

pub(crate) use subdomain::InheritedGeometry;

pub use block::BoxMesh;
pub use cylinder::{CylinderSector, InletWindow, SideWalls};

use crate::error::{CfdError, CfdResult};
use xdem_core::{Mat3, Real, Vec3};

pub use quality::MeshQuality;

/// What a boundary patch is, geometrically and for the solvers.
#[derive(Debug, Clone, PartialEq)]
pub enum PatchKind {
    /// A generic patch (inlets, outlets): conditions come from the fields.
    Patch,
    /// A solid wall.
    Wall,
    /// A symmetry plane: normal component of vectors vanishes, scalars have zero gradient.
    Symmetry,
    /// The front and back of a one-cell-thick 2-D mesh: no flux and no contribution to any
    /// operator (OpenFOAM's `empty`).
    Empty,
    /// One side of a periodic pair. Face `i` of this patch is glued to face `i` of
    /// `neighbour_patch`.
    Cyclic {
        /// Name of the partner patch.
        neighbour_patch: String,
        /// Maps points and vectors of the partner patch onto this patch.
        transform: CyclicTransform,
    },
}

impl PatchKind {
    /// The OpenFOAM keyword of this kind.
    pub fn keyword(&self) -> &'static str {
        match self {
            PatchKind::Patch => "patch",
            PatchKind::Wall => "wall",
            PatchKind::Symmetry => "symmetry",
            PatchKind::Empty => "empty",
            PatchKind::Cyclic { .. } => "cyclic",
        }
    }
}

/// Rigid map from the partner patch of a cyclic pair onto this patch.
#[derive(Debug, Clone, PartialEq)]
pub enum CyclicTransform {
    /// `x_this = x_partner + separation` (m).
    Translation(Vec3),
    /// `x_this = origin + R(axis, angle) (x_partner − origin)`; vectors rotate by `R`.
    Rotation {
        /// A point on the rotation axis (m).
        origin: Vec3,
        /// Rotation axis (normalised on use).
        axis: Vec3,
        /// Rotation angle (rad), right-handed about `axis`.
        angle: Real,
    },
}

impl CyclicTransform {
    /// Rotation matrix applied to vectors (identity for a translation).
    pub fn rotation(&self) -> Mat3 {
        match self {
            CyclicTransform::Translation(_) => Mat3::identity(),
            CyclicTransform::Rotation { axis, angle, .. } => {
                let axis = nalgebra::Unit::new_normalize(*axis);
                *nalgebra::Rotation3::from_axis_angle(&axis, *angle).matrix()
            }
        }
    }

    /// Maps a point of the partner patch onto this patch.
    pub fn apply_to_point(&self, point: Vec3) -> Vec3 {
        match self {
            CyclicTransform::Translation(separation) => point + separation,
            CyclicTransform::Rotation { origin, .. } => origin + self.rotation() * (point - origin),
        }
    }

    /// The inverse map (for the partner patch).
    pub fn inverse(&self) -> Self {
        match self {
            CyclicTransform::Translation(s) => CyclicTransform::Translation(-s),
            CyclicTransform::Rotation {
                origin,
                axis,
                angle,
            } => CyclicTransform::Rotation {
                origin: *origin,
                axis: *axis,
                angle: -angle,
            },
        }
    }
}

/// A named, contiguous range of boundary faces.
#[derive(Debug, Clone, PartialEq)]
pub struct Patch {
    /// Name users refer to in boundary conditions.
    pub name: String,
    /// What the patch is.
    pub kind: PatchKind,
    /// First face (global face index).
    pub start: usize,
    /// Number of faces.
    pub size: usize,
}

impl Patch {
    /// Global face indices of this patch.
    pub fn faces(&self) -> std::ops::Range<usize> {
        self.start..self.start + self.size
    }
}

/// Geometry of the coupling across a cyclic patch, seen from one side.
#[derive(Debug, Clone, PartialEq)]
pub struct CyclicCoupling {
    /// Cell on the far side of each face.
    pub neighbour_cells: Vec<usize>,
    /// Rotation applied to the far cell's vector values to bring them to this side.
    pub rotation: Mat3,
    /// Whether `rotation` is the identity (translational cyclic).
    pub is_identity: bool,
    /// Owner-cell → (transformed) far-cell vector per face (m).
    pub delta: Vec<Vec3>,
    /// Interpolation weight of the owner cell per face.
    pub weights: Vec<Real>,
    /// `1 / (n · delta)` per face (1/m).
    pub delta_coeffs: Vec<Real>,
}

/// An unstructured finite-volume mesh of polyhedral cells with its geometry.
#[derive(Debug, Clone)]
pub struct Mesh {
    points: Vec<Vec3>,
    faces: Vec<Vec<usize>>,
    owner: Vec<usize>,
    neighbour: Vec<usize>,
    patches: Vec<Patch>,
    n_cells: usize,
    face_centres: Vec<Vec3>,
    face_areas: Vec<Vec3>,
    face_area_magnitudes: Vec<Real>,
    cell_centres: Vec<Vec3>,
    cell_volumes: Vec<Real>,
    weights: Vec<Real>,
    delta_coeffs: Vec<Real>,
    non_orth_delta_coeffs: Vec<Real>,
    non_orth_correction: Vec<Vec3>,
    cell_face_offsets: Vec<usize>,
    cell_face_list: Vec<usize>,
    cyclic: Vec<Option<CyclicCoupling>>,
}

/// Relative tolerance on the closedness of a cell (|Σ S_f| / Σ |S_f|), as OpenFOAM's checkMesh.
pub const CLOSED_CELL_TOLERANCE: Real = 1e-6;

/// Most cells a generated mesh may have: OpenFOAM's default 32-bit labels, and far beyond what
/// one process can hold; a larger (or overflowing) count is refused before anything is
/// allocated.
pub const MAX_GENERATED_CELLS: usize = u32::MAX as usize;

/// Refuses a generated mesh of `cells` cells (`None`: the product overflowed) above
/// [`MAX_GENERATED_CELLS`], naming `what`.
fn check_cell_count(what: &str, cells: Option<usize>) -> CfdResult<()> {
    match cells {
        Some(n) if n <= MAX_GENERATED_CELLS => Ok(()),
        _ => Err(xdem_core::CoreError::invalid(
            what,
            cells.map_or(Real::INFINITY, |n| n as Real),
            format!("at most {MAX_GENERATED_CELLS} cells"),
        )
        .into()),
    }
}

impl Mesh {
    /// Builds a mesh from OpenFOAM-style addressing and computes and checks its geometry.
    ///
    /// * `points` (m); `faces` as point-index loops (outward normal by the right-hand rule:
    ///   owner → neighbour for internal faces, out of the domain for boundary faces);
    /// * `owner` for every face, `neighbour` for the first `neighbour.len()` (internal) faces;
    /// * `patches` covering the boundary faces contiguously, in order.
    ///
    /// Errors: bad addressing, open cells, non-positive volumes, internal faces whose area
    /// vector points from neighbour to owner, and inconsistent cyclic pairs.
    pub fn new(
        points: Vec<Vec3>,
        faces: Vec<Vec<usize>>,
        owner: Vec<usize>,
        neighbour: Vec<usize>,
        patches: Vec<Patch>,
    ) -> CfdResult<Self> {
        let n_faces = faces.len();
        let n_internal = neighbour.len();
        if owner.len() != n_faces {
            return Err(xdem_core::CoreError::LengthMismatch {
                name: "owner".into(),
                expected: n_faces,
                actual: owner.len(),
            }
            .into());
        }
        if n_internal > n_faces {
            return Err(xdem_core::CoreError::LengthMismatch {
                name: "neighbour (internal faces)".into(),
                expected: n_faces,
                actual: n_internal,
            }
            .into());
        }
        if let Some((point, p)) = points
            .iter()
            .enumerate()
            .find(|(_, p)| !p.iter().all(|x| x.is_finite()))
        {
            return Err(CfdError::NonFinitePoint {
                point,
                x: p.x,
                y: p.y,
                z: p.z,
            });
        }
        for (f, face) in faces.iter().enumerate() {
            if face.len() < 3 {
                return Err(CfdError::InvalidFace {
                    face: f,
                    reason: format!("{} points (need at least 3)", face.len()),
                });
            }
            if let Some(&p) = face.iter().find(|&&p| p >= points.len()) {
                return Err(CfdError::InvalidFace {
                    face: f,
                    reason: format!("point {p} does not exist ({} points)", points.len()),
                });
            }
        }
        // Every cell has faces, so a cell index beyond the number of face sides is a corrupted
        // label: refused here, before it sizes any array (or overflows at usize::MAX).
        let sides = owner.len() + n_internal;
        if let Some((k, &cell)) = owner
            .iter()
            .chain(neighbour.iter())
            .enumerate()
            .find(|(_, c)| **c >= sides)
        {
            let (face, list) = if k < n_faces {
                (k, "owner")
            } else {
                (k - n_faces, "neighbour")
            };
            return Err(CfdError::InvalidAddressing {
                face,
                reason: format!(
                    "{list} cell {cell} is beyond any cell of a mesh with {sides} owner and \
                     neighbour entries"
                ),
            });
        }
        let n_cells = owner
            .iter()
            .chain(neighbour.iter())
            .copied()
            .max()
            .map_or(0, |m| m + 1);
        if n_cells == 0 {
            return Err(CfdError::NoCells { faces: n_faces });
        }
        for f in 0..n_internal {
            if owner[f] >= neighbour[f] {
                return Err(CfdError::InvalidAddressing {
                    face: f,
                    reason: format!(
                        "owner {} must be lower than neighbour {}",
                        owner[f], neighbour[f]
                    ),
                });
            }
            if f > 0 && owner[f] < owner[f - 1] {
                return Err(CfdError::InvalidAddressing {
                    face: f,
                    reason: "internal faces must be sorted by owner (upper-triangular order)"
                        .into(),
                });
            }
        }
        let mut expected_start = n_internal;
        for patch in &patches {
            if patch.start != expected_start {
                return Err(CfdError::InvalidAddressing {
                    face: patch.start,
                    reason: format!(
                        "patch `{}` starts at face {} but the previous faces end at {}",
                        patch.name, patch.start, expected_start
                    ),
                });
            }
            expected_start = expected_start.checked_add(patch.size).ok_or_else(|| {
                CfdError::InvalidAddressing {
                    face: patch.start,
                    reason: format!(
                        "patch `{}` has {} faces, more than a mesh can address",
                        patch.name, patch.size
                    ),
                }
            })?;
        }
        if expected_start != n_faces {
            return Err(CfdError::InvalidAddressing {
                face: expected_start.min(n_faces),
                reason: format!(
                    "patches cover faces {n_internal}..{expected_start} but there are {n_faces} faces"
                ),
            });
        }

        let mut face_centres = Vec::with_capacity(n_faces);
        let mut face_areas = Vec::with_capacity(n_faces);
        for face in &faces {
            let (c, a) = geometry::face_centre_and_area(&points, face);
            face_centres.push(c);
            face_areas.push(a);
        }
        let face_area_magnitudes: Vec<Real> = face_areas.iter().map(|a| a.norm()).collect();
        // A face of zero area has no normal (NaN): refuse it here, where it can be named, rather
        // than let it through quality checks that NaN comparisons cannot fail.
        for (f, (&area, face)) in face_area_magnitudes.iter().zip(&faces).enumerate() {
            let extent = face
                .iter()
                .map(|&p| (points[p] - points[face[0]]).norm())
                .fold(0.0, Real::max);
            if area.is_nan() || area <= 1e-12 * extent * extent {
                return Err(CfdError::InvalidFace {
                    face: f,
                    reason: format!(
                        "zero area ({area:e} m² for points {face:?} spanning {extent:e} m): its \
                         points coincide or are collinear, so it has no normal"
                    ),
                });
            }
        }

        // Cell → faces (CSR).
        let mut count = vec![0usize; n_cells + 1];
        for f in 0..n_faces {
            count[owner[f] + 1] += 1;
            if f < n_internal {
                count[neighbour[f] + 1] += 1;
            }
        }
        for c in 0..n_cells {
            count[c + 1] += count[c];
        }
        let cell_face_offsets = count.clone();
        let mut fill = count;
        let mut cell_face_list = vec![0usize; cell_face_offsets[n_cells]];
        for f in 0..n_faces {
            cell_face_list[fill[owner[f]]] = f;
            fill[owner[f]] += 1;
            if f < n_internal {
                cell_face_list[fill[neighbour[f]]] = f;
                fill[neighbour[f]] += 1;
            }
        }

        let mut cell_centres = Vec::with_capacity(n_cells);
        let mut cell_volumes = Vec::with_capacity(n_cells);
        for c in 0..n_cells {
            let list = &cell_face_list[cell_face_offsets[c]..cell_face_offsets[c + 1]];
            let outward = list.iter().map(|&f| {
                let sign = if owner[f] == c { 1.0 } else { -1.0 };
                (face_centres[f], sign * face_areas[f])
            });
            let (centre, volume) = geometry::cell_centre_and_volume(outward);
            cell_centres.push(centre);
            cell_volumes.push(volume);
        }

        let mut mesh = Mesh {
            points,
            faces,
            owner,
            neighbour,
            patches,
            n_cells,
            face_centres,
            face_areas,
            face_area_magnitudes,
            cell_centres,
            cell_volumes,
            weights: Vec::new(),
            delta_coeffs: Vec::new(),
            non_orth_delta_coeffs: Vec::new(),
            non_orth_correction: Vec::new(),
            cell_face_offsets,
            cell_face_list,
            cyclic: Vec::new(),
        };
        mesh.check_closed_and_positive()?;
        mesh.compute_interpolation_geometry()?;
        mesh.compute_cyclic_couplings()?;
        Ok(mesh)
    }

    fn check_closed_and_positive(&self) -> CfdResult<()> {
        for c in 0..self.n_cells {
            let mut sum = Vec3::zeros();
            let mut magnitude = 0.0;
            for &f in self.cell_faces(c) {
                let sign = if self.owner[f] == c { 1.0 } else { -1.0 };
                sum += sign * self.face_areas[f];
                magnitude += self.face_area_magnitudes[f];
            }
            let imbalance = sum.norm() / magnitude.max(Real::MIN_POSITIVE);
            if imbalance.is_nan() || imbalance > CLOSED_CELL_TOLERANCE {
                return Err(CfdError::OpenCell { cell: c, imbalance });
            }
            let volume = self.cell_volumes[c];
            if volume.is_nan() || volume <= 0.0 {
                return Err(CfdError::NonPositiveVolume { cell: c, volume });
            }
        }
        Ok(())
    }

    fn compute_interpolation_geometry(&mut self) -> CfdResult<()> {
        let n_faces = self.n_faces();
        let mut weights = vec![1.0; n_faces];
        let mut delta_coeffs = vec![0.0; n_faces];
        let mut non_orth_delta_coeffs = vec![0.0; n_faces];
        let mut non_orth_correction = vec![Vec3::zeros(); n_faces];
        for f in 0..n_faces {
            let owner_centre = self.cell_centres[self.owner[f]];
            let area = self.face_areas[f];
            let normal = area / self.face_area_magnitudes[f];
            if f < self.n_internal_faces() {
                let neighbour_centre = self.cell_centres[self.neighbour[f]];
                let owner_distance = area.dot(&(self.face_centres[f] - owner_centre));
                let neighbour_distance = area.dot(&(neighbour_centre - self.face_centres[f]));
                weights[f] = neighbour_distance / (owner_distance + neighbour_distance);
                let delta = neighbour_centre - owner_centre;
                let normal_distance = normal.dot(&delta);
                if normal_distance.is_nan() || normal_distance <= 0.0 {
                    let angle_deg = (normal_distance / delta.norm())
                        .clamp(-1.0, 1.0)
                        .acos()
                        .to_degrees();
                    return Err(CfdError::InvertedFace { face: f, angle_deg });
                }
                delta_coeffs[f] = 1.0 / delta.norm();
                // Over-relaxed non-orthogonal split (OpenFOAM "corrected"): the orthogonal part
                // uses 1/(n·d), the remainder k = n − d/(n·d) goes to the explicit correction.
                let limited = normal_distance.max(0.05 * delta.norm());
                non_orth_delta_coeffs[f] = 1.0 / limited;
                non_orth_correction[f] = normal - delta / limited;
            } else {
                let delta = self.face_centres[f] - owner_centre;
                let normal_distance = normal.dot(&delta).max(0.05 * delta.norm());
                delta_coeffs[f] = 1.0 / normal_distance;
                non_orth_delta_coeffs[f] = 1.0 / normal_distance;
            }
        }
        self.weights = weights;
        self.delta_coeffs = delta_coeffs;
        self.non_orth_delta_coeffs = non_orth_delta_coeffs;
        self.non_orth_correction = non_orth_correction;
        Ok(())
    }

    fn compute_cyclic_couplings(&mut self) -> CfdResult<()> {
        let mut couplings = Vec::with_capacity(self.patches.len());
        for patch in &self.patches {
            let PatchKind::Cyclic {
                neighbour_patch,
                transform,
            } = &patch.kind
            else {
                couplings.push(None);
                continue;
            };
            let partner = self
                .patches
                .iter()
                .find(|p| &p.name == neighbour_patch)
                .ok_or_else(|| CfdError::UnknownPatch {
                    name: neighbour_patch.clone(),
                    context: format!("cyclic partner of patch `{}`", patch.name),
                })?;
            if partner.size != patch.size {
                return Err(CfdError::InvalidCyclic {
                    patch: patch.name.clone(),
                    reason: format!(
                        "{} faces but partner `{}` has {}",
                        patch.size, partner.name, partner.size
                    ),
                });
            }
            let rotation = transform.rotation();
            let is_identity = (rotation - Mat3::identity()).norm() < 1e-12;
            let mut neighbour_cells = Vec::with_capacity(patch.size);
            let mut delta = Vec::with_capacity(patch.size);
            let mut weights = Vec::with_capacity(patch.size);
            let mut delta_coeffs = Vec::with_capacity(patch.size);
            for i in 0..patch.size {
                let f = patch.start + i;
                let g = partner.start + i;
                let mapped_centre = transform.apply_to_point(self.face_centres[g]);
                let mismatch = (mapped_centre - self.face_centres[f]).norm();
                let scale = self.face_area_magnitudes[f].sqrt();
                if mismatch > 1e-6 * scale.max(1e-300) + 1e-12 {
                    return Err(CfdError::InvalidCyclic {
                        patch: patch.name.clone(),
                        reason: format!(
                            "face {i} does not map onto face {i} of `{}` (distance {mismatch:e} m)",
                            partner.name
                        ),
                    });
                }
                let far_cell = self.owner[g];
                let far_centre = transform.apply_to_point(self.cell_centres[far_cell]);
                let owner_centre = self.cell_centres[self.owner[f]];
                let area = self.face_areas[f];
                let normal = area / self.face_area_magnitudes[f];
                let owner_distance = area.dot(&(self.face_centres[f] - owner_centre));
                let far_distance = area.dot(&(far_centre - self.face_centres[f]));
                let d = far_centre - owner_centre;
                let normal_distance = normal.dot(&d).max(0.05 * d.norm());
                neighbour_cells.push(far_cell);
                delta.push(d);
                weights.push(far_distance / (owner_distance + far_distance));
                delta_coeffs.push(1.0 / normal_distance);
            }
            couplings.push(Some(CyclicCoupling {
                neighbour_cells,
                rotation,
                is_identity,
                delta,
                weights,
                delta_coeffs,
            }));
        }
        self.cyclic = couplings;
        Ok(())
    }

    /// Number of cells.
    pub fn n_cells(&self) -> usize {
        self.n_cells
    }
    /// Number of faces (internal and boundary).
    pub fn n_faces(&self) -> usize {
        self.faces.len()
    }
    /// Number of internal faces (the first faces).
    pub fn n_internal_faces(&self) -> usize {
        self.neighbour.len()
    }
    /// Mesh points (m).
    pub fn points(&self) -> &[Vec3] {
        &self.points
    }
    /// Point loops of all faces.
    pub fn faces(&self) -> &[Vec<usize>] {
        &self.faces
    }
    /// Owner cell of every face.
    pub fn owner(&self) -> &[usize] {
        &self.owner
    }
    /// Neighbour cell of every internal face.
    pub fn neighbour(&self) -> &[usize] {
        &self.neighbour
    }
    /// Boundary patches, in face order.
    pub fn patches(&self) -> &[Patch] {
        &self.patches
    }
    /// Index of the patch called `name`.
    pub fn patch_index(&self, name: &str) -> Option<usize> {
        self.patches.iter().position(|p| p.name == name)
    }
    /// Face centres (m).
    pub fn face_centres(&self) -> &[Vec3] {
        &self.face_centres
    }
    /// Face area vectors S_f (m²): owner → neighbour, or out of the domain on the boundary.
    pub fn face_areas(&self) -> &[Vec3] {
        &self.face_areas
    }
    /// |S_f| (m²).
    pub fn face_area_magnitudes(&self) -> &[Real] {
        &self.face_area_magnitudes
    }
    /// Cell centroids (m).
    pub fn cell_centres(&self) -> &[Vec3] {
        &self.cell_centres
    }
    /// Cell volumes (m³).
    pub fn cell_volumes(&self) -> &[Real] {
        &self.cell_volumes
    }
    /// Linear interpolation weight of the owner per face (1 on boundary faces):
    /// φ_f = w φ_P + (1 − w) φ_N.
    pub fn weights(&self) -> &[Real] {
        &self.weights
    }
    /// 1/|d| per internal face, 1/(n·d) per boundary face (1/m).
    pub fn delta_coeffs(&self) -> &[Real] {
        &self.delta_coeffs
    }
    /// 1/(n·d) per face (1/m): the orthogonal part of the surface-normal gradient.
    pub fn non_orth_delta_coeffs(&self) -> &[Real] {
        &self.non_orth_delta_coeffs
    }
    /// k = n − d/(n·d) per face: the non-orthogonal correction vector (zero on the boundary).
    pub fn non_orth_correction(&self) -> &[Vec3] {
        &self.non_orth_correction
    }
    /// Faces of cell `cell` (internal and boundary).
    pub fn cell_faces(&self, cell: usize) -> &[usize] {
        &self.cell_face_list[self.cell_face_offsets[cell]..self.cell_face_offsets[cell + 1]]
    }
    /// Coupling geometry of patch `patch` if it is cyclic.
    pub fn cyclic(&self, patch: usize) -> Option<&CyclicCoupling> {
        self.cyclic[patch].as_ref()
    }
    /// Sum of all cell volumes (m³), summed in cell order.
    pub fn total_volume(&self) -> Real {
        self.cell_volumes.iter().sum()
    }
    /// Index of the cell whose centre is nearest to `point` (linear search).
    pub fn nearest_cell(&self, point: Vec3) -> usize {
        let mut best = 0;
        let mut best_distance = Real::INFINITY;
        for (c, centre) in self.cell_centres.iter().enumerate() {
            let d = (centre - point).norm_squared();
            if d < best_distance {
                best_distance = d;
                best = c;
            }
        }
        best
    }
    /// Whether `point` lies inside cell `cell` (on the inner side of all its faces; exact for
    /// convex cells).
    pub fn cell_contains(&self, cell: usize, point: Vec3) -> bool {
        self.cell_faces(cell).iter().all(|&f| {
            let sign = if self.owner[f] == cell { 1.0 } else { -1.0 };
            (sign * self.face_areas[f]).dot(&(point - self.face_centres[f]))
                <= 1e-12 * self.face_area_magnitudes[f]
        })
    }
    /// The cell containing `point` (nearest centre first, then its neighbours), or `None`.
    pub fn find_cell(&self, point: Vec3) -> Option<usize> {
        self.find_cell_from(self.nearest_cell(point), point)
    }
    /// [`Self::find_cell`] of each of `points`, the same answer for every point, at a cost that
    /// does not grow with the mesh per point: the nearest cell centre comes from a bucket grid
    /// over the centres built once for the call (for many points, such as the sample grid of a
    /// figure; for a few points [`Self::find_cell`] is as fast).
    pub fn find_cells(&self, points: &[Vec3]) -> Vec<Option<usize>> {
        if self.n_cells == 0 || points.len() < 8 {
            return points.iter().map(|&x| self.find_cell(x)).collect();
        }
        let grid = nearest::CentreGrid::new(self);
        points
            .iter()
            .map(|&x| {
                if x.iter().all(|v| v.is_finite()) {
                    self.find_cell_from(grid.nearest(self, x), x)
                } else {
                    self.find_cell(x)
                }
            })
            .collect()
    }
    /// [`Self::find_cell`] given the nearest cell `start` of `point`.
    fn find_cell_from(&self, start: usize, point: Vec3) -> Option<usize> {
        if self.cell_contains(start, point) {
            return Some(start);
        }
        for &f in self.cell_faces(start) {
            if f < self.n_internal_faces() {
                let other = if self.owner[f] == start {
                    self.neighbour[f]
                } else {
                    self.owner[f]
                };
                if self.cell_contains(other, point) {
                    return Some(other);
                }
            }
        }
        (0..self.n_cells).find(|&c| self.cell_contains(c, point))
    }
    /// Directions in which the solution varies: `false` for an axis normal to every face of the
    /// `empty` patches (the third direction of a 2-D case), whose vector component is not solved.
    pub fn solution_directions(&self) -> [bool; 3] {
        let mut directions = [true; 3];
        let empty: Vec<&Patch> = self
            .patches
            .iter()
            .filter(|p| matches!(p.kind, PatchKind::Empty) && p.size > 0)
            .collect();
        if empty.is_empty() {
            return directions;
        }
        for (axis, direction) in directions.iter_mut().enumerate() {
            let all_normal = empty.iter().all(|p| {
                p.faces().all(|f| {
                    (self.face_areas[f][axis].abs() - self.face_area_magnitudes[f]).abs()
                        < 1e-9 * self.face_area_magnitudes[f]
                })
            });
            if all_normal {
                *direction = false;
            }
        }
        directions
    }

    /// Geometric quality statistics (closedness, non-orthogonality, skewness).
    pub fn quality(&self) -> MeshQuality {
        MeshQuality::of(self)
    }
}
