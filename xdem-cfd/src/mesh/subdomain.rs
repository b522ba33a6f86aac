//! A mesh whose geometry is copied from the mesh it was cut from (a sub-domain of a decomposed
//! run), so that every face and cell of a sub-domain has the bits of the same face and cell of
//! the whole mesh: recomputing them from the sub-domain's own face lists would add the same
//! terms in another order.

use super::Mesh;
use crate::error::CfdResult;
use xdem_core::{Real, Vec3};

/// Face and cell geometry to put into a mesh of the same addressing (one entry per face or
/// cell of that mesh), as the accessors of [`Mesh`] of the same names give them.
#[derive(Debug, Clone, Default)]
pub(crate) struct InheritedGeometry {
    pub face_centres: Vec<Vec3>,
    pub face_areas: Vec<Vec3>,
    pub cell_centres: Vec<Vec3>,
    pub cell_volumes: Vec<Real>,
    pub weights: Vec<Real>,
    pub delta_coeffs: Vec<Real>,
    pub non_orth_delta_coeffs: Vec<Real>,
    pub non_orth_correction: Vec<Vec3>,
}

impl Mesh {
    /// Replaces the geometry of this mesh by `geometry` and recomputes the cyclic couplings
    /// from it. Lengths are the caller's invariant (checked in debug builds).
    pub(crate) fn inherit_geometry(&mut self, geometry: InheritedGeometry) -> CfdResult<()> {
        debug_assert_eq!(geometry.face_centres.len(), self.n_faces());
        debug_assert_eq!(geometry.face_areas.len(), self.n_faces());
        debug_assert_eq!(geometry.weights.len(), self.n_faces());
        debug_assert_eq!(geometry.delta_coeffs.len(), self.n_faces());
        debug_assert_eq!(geometry.non_orth_delta_coeffs.len(), self.n_faces());
        debug_assert_eq!(geometry.non_orth_correction.len(), self.n_faces());
        debug_assert_eq!(geometry.cell_centres.len(), self.n_cells);
        debug_assert_eq!(geometry.cell_volumes.len(), self.n_cells);
        self.face_area_magnitudes = geometry.face_areas.iter().map(|a| a.norm()).collect();
        self.face_centres = geometry.face_centres;
        self.face_areas = geometry.face_areas;
        self.cell_centres = geometry.cell_centres;
        self.cell_volumes = geometry.cell_volumes;
        self.weights = geometry.weights;
        self.delta_coeffs = geometry.delta_coeffs;
        self.non_orth_delta_coeffs = geometry.non_orth_delta_coeffs;
        self.non_orth_correction = geometry.non_orth_correction;
        self.compute_cyclic_couplings()
    }
}
