//! Explicit finite-volume calculus: values computed from the current fields.
//!
//! Boundary faces take the field's boundary values; `empty` patches contribute nothing; cyclic
//! faces use the (rotated) far cell.

use crate::boundary::BoundaryCondition;
use crate::field::VolField;
use crate::mesh::{Mesh, PatchKind};
use crate::value::FieldValue;
use xdem_core::{Mat3, Real, Vec3};

/// Gradient schemes (`gradSchemes`).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub enum GradScheme {
    /// Gauss theorem with linear face interpolation (`Gauss linear`).
    #[default]
    GaussLinear,
    /// Weighted least squares over face neighbours (`leastSquares`).
    LeastSquares,
    /// Gauss linear limited per cell so that extrapolated face values stay within the
    /// neighbouring cell values (`cellLimited Gauss linear 1`).
    CellLimited,
}

fn is_empty_patch(mesh: &Mesh, patch: usize) -> bool {
    matches!(mesh.patches()[patch].kind, PatchKind::Empty)
}

/// Face values by linear interpolation (`fvc::interpolate`), boundary faces from the field's
/// boundary values.
pub fn interpolate<T: FieldValue>(mesh: &Mesh, field: &VolField<T>) -> Vec<T> {
    let mut out = Vec::with_capacity(mesh.n_faces());
    let (owner, neighbour, weights) = (mesh.owner(), mesh.neighbour(), mesh.weights());
    for f in 0..mesh.n_internal_faces() {
        let w = weights[f];
        out.push(field.values[owner[f]] * w + field.values[neighbour[f]] * (1.0 - w));
    }
    for patch_field in &field.boundary {
        out.extend_from_slice(&patch_field.values);
    }
    out
}

/// Gradient by the chosen scheme (`fvc::grad`), per cell.
pub fn grad<T: FieldValue>(mesh: &Mesh, field: &VolField<T>, scheme: GradScheme) -> Vec<T::Grad> {
    match scheme {
        GradScheme::GaussLinear => gauss_grad(mesh, field),
        GradScheme::LeastSquares => least_squares_grad(mesh, field),
        GradScheme::CellLimited => {
            let mut g = gauss_grad(mesh, field);
            limit_grad(mesh, field, &mut g);
            g
        }
    }
}

/// Gauss linear gradient: (1/V) Σ_f S_f ⊗ φ_f.
pub fn gauss_grad<T: FieldValue>(mesh: &Mesh, field: &VolField<T>) -> Vec<T::Grad> {
    let mut g = vec![T::zero_grad(); mesh.n_cells()];
    let (owner, neighbour, weights, areas) = (
        mesh.owner(),
        mesh.neighbour(),
        mesh.weights(),
        mesh.face_areas(),
    );
    for f in 0..mesh.n_internal_faces() {
        let w = weights[f];
        let value = field.values[owner[f]] * w + field.values[neighbour[f]] * (1.0 - w);
        let flux = T::outer(&areas[f], value);
        g[owner[f]] += flux;
        g[neighbour[f]] += flux * -1.0;
    }
    for (p, patch) in mesh.patches().iter().enumerate() {
        if is_empty_patch(mesh, p) {
            continue;
        }
        for i in 0..patch.size {
            let f = patch.start + i;
            g[owner[f]] += T::outer(&areas[f], field.boundary[p].values[i]);
        }
    }
    for (c, gc) in g.iter_mut().enumerate() {
        *gc = *gc * (1.0 / mesh.cell_volumes()[c]);
    }
    g
}

/// Least-squares gradient with inverse-distance-squared weights over all faces of the cell
/// (boundary faces use the face value at the face centre; `empty` faces are skipped, and the
/// normal matrix is regularised in directions with no neighbours, as for 2-D meshes).
pub fn least_squares_grad<T: FieldValue>(mesh: &Mesh, field: &VolField<T>) -> Vec<T::Grad> {
    let n = mesh.n_cells();
    let mut normal_matrix = vec![Mat3::zeros(); n];
    let mut rhs = vec![T::zero_grad(); n];
    let (owner, neighbour, centres) = (mesh.owner(), mesh.neighbour(), mesh.cell_centres());
    for f in 0..mesh.n_internal_faces() {
        let (o, nb) = (owner[f], neighbour[f]);
        let d = centres[nb] - centres[o];
        let w = 1.0 / d.norm_squared();
        let dd = d * d.transpose() * w;
        normal_matrix[o] += dd;
        normal_matrix[nb] += dd;
        let diff = field.values[nb] - field.values[o];
        let contribution = T::outer(&d, diff) * w;
        rhs[o] += contribution;
        rhs[nb] += contribution; // (−d) ⊗ (−diff)
    }
    for (p, patch) in mesh.patches().iter().enumerate() {
        if is_empty_patch(mesh, p) {
            continue;
        }
        let coupling = mesh.cyclic(p);
        for i in 0..patch.size {
            let f = patch.start + i;
            let o = owner[f];
            let (d, diff) = match coupling {
                Some(c) => (
                    c.delta[i],
                    field.values[c.neighbour_cells[i]].rotate(&c.rotation) - field.values[o],
                ),
                None => (
                    mesh.face_centres()[f] - centres[o],
                    field.boundary[p].values[i] - field.values[o],
                ),
            };
            let w = 1.0 / d.norm_squared();
            normal_matrix[o] += d * d.transpose() * w;
            rhs[o] += T::outer(&d, diff) * w;
        }
    }
    (0..n)
        .map(|c| {
            let mut m = normal_matrix[c];
            let scale = m.trace().max(Real::MIN_POSITIVE);
            // Directions without neighbours (2-D) get a tiny diagonal so the inverse exists
            // and the gradient there is zero.
            let eig = m.symmetric_eigen();
            let mut regularised = Mat3::zeros();
            for k in 0..3 {
                let lambda = eig.eigenvalues[k];
                let v = eig.eigenvectors.column(k);
                if lambda > 1e-9 * scale {
                    regularised += v * v.transpose() * (1.0 / lambda);
                }
            }
            m = regularised;
            T::grad_left_multiply(&m, &rhs[c])
        })
        .collect()
}

/// Limits a gradient cell by cell (Barth–Jespersen, OpenFOAM `cellLimited … 1`): each
/// component's gradient is scaled so that φ_P + d·∇φ stays within the range of φ over the
/// cell and its face neighbours at every face centre.
pub fn limit_grad<T: FieldValue>(mesh: &Mesh, field: &VolField<T>, grad: &mut [T::Grad]) {
    let n = mesh.n_cells();
    let mut min = field.values.clone();
    let mut max = field.values.clone();
    let (owner, neighbour) = (mesh.owner(), mesh.neighbour());
    let update = |min: &mut Vec<T>, max: &mut Vec<T>, c: usize, v: T| {
        for k in 0..T::COMPONENTS {
            if v.component(k) < min[c].component(k) {
                min[c].set_component(k, v.component(k));
            }
            if v.component(k) > max[c].component(k) {
                max[c].set_component(k, v.component(k));
            }
        }
    };
    for f in 0..mesh.n_internal_faces() {
        let (o, nb) = (owner[f], neighbour[f]);
        update(&mut min, &mut max, o, field.values[nb]);
        update(&mut min, &mut max, nb, field.values[o]);
    }
    for (p, patch) in mesh.patches().iter().enumerate() {
        if is_empty_patch(mesh, p) {
            continue;
        }
        // A processor face bounds by the neighbour cell, as an internal face does.
        let neighbour = match &field.boundary[p].condition {
            BoundaryCondition::Processor { neighbour: n, .. } => n.as_slice(),
            _ => &field.boundary[p].values,
        };
        for (i, &v) in neighbour.iter().enumerate().take(patch.size) {
            update(&mut min, &mut max, owner[patch.start + i], v);
        }
    }
    let mut limiter = vec![T::splat(1.0); n];
    for c in 0..n {
        for &f in mesh.cell_faces(c) {
            if f >= mesh.n_internal_faces() {
                let p = mesh
                    .patches()
                    .iter()
                    .position(|patch| patch.faces().contains(&f))
                    .unwrap_or(0);
                if is_empty_patch(mesh, p) {
                    continue;
                }
            }
            let d = mesh.face_centres()[f] - mesh.cell_centres()[c];
            let change = T::grad_dot(&d, &grad[c]);
            for k in 0..T::COMPONENTS {
                let dk = change.component(k);
                let value = field.values[c].component(k);
                let bound = if dk > 0.0 {
                    max[c].component(k) - value
                } else {
                    min[c].component(k) - value
                };
                if dk.abs() > 1e-300 {
                    let ratio = (bound / dk).clamp(0.0, 1.0);
                    if ratio < limiter[c].component(k) {
                        limiter[c].set_component(k, ratio);
                    }
                }
            }
        }
    }
    for c in 0..n {
        for k in 0..T::COMPONENTS {
            let g = T::grad_component(&grad[c], k) * limiter[c].component(k);
            T::set_grad_component(&mut grad[c], k, g);
        }
    }
}

/// Divergence of a face flux (`fvc::div(phi)`): (1/V) Σ_f φ_f, per cell (flux units per m³).
pub fn div_flux(mesh: &Mesh, flux: &[Real]) -> Vec<Real> {
    let mut out = surface_sum(mesh, flux);
    for (c, v) in out.iter_mut().enumerate() {
        *v /= mesh.cell_volumes()[c];
    }
    out
}

/// Σ_f of a face quantity over each cell with outward sign (no division by volume); `empty`
/// patches skipped.
pub fn surface_sum(mesh: &Mesh, face_values: &[Real]) -> Vec<Real> {
    let mut out = vec![0.0; mesh.n_cells()];
    let (owner, neighbour) = (mesh.owner(), mesh.neighbour());
    for f in 0..mesh.n_internal_faces() {
        out[owner[f]] += face_values[f];
        out[neighbour[f]] -= face_values[f];
    }
    for (p, patch) in mesh.patches().iter().enumerate() {
        if is_empty_patch(mesh, p) {
            continue;
        }
        for f in patch.faces() {
            out[owner[f]] += face_values[f];
        }
    }
    out
}

/// Divergence of `flux ⊗ field` with linear interpolation (`fvc::div(phi, U)`), per cell.
pub fn div<T: FieldValue>(mesh: &Mesh, flux: &[Real], field: &VolField<T>) -> Vec<T> {
    let faces = interpolate(mesh, field);
    let mut out = vec![T::zero(); mesh.n_cells()];
    let (owner, neighbour) = (mesh.owner(), mesh.neighbour());
    for f in 0..mesh.n_internal_faces() {
        let v = faces[f] * flux[f];
        out[owner[f]] += v;
        out[neighbour[f]] -= v;
    }
    for (p, patch) in mesh.patches().iter().enumerate() {
        if is_empty_patch(mesh, p) {
            continue;
        }
        for f in patch.faces() {
            out[owner[f]] += faces[f] * flux[f];
        }
    }
    for (c, v) in out.iter_mut().enumerate() {
        *v = *v * (1.0 / mesh.cell_volumes()[c]);
    }
    out
}

/// Surface-normal gradient per face (`fvc::snGrad`, uncorrected): (φ_N − φ_P)/|d| on internal
/// faces (1/(n·d) on the boundary and cyclic faces).
pub fn sn_grad<T: FieldValue>(mesh: &Mesh, field: &VolField<T>) -> Vec<T> {
    let mut out = Vec::with_capacity(mesh.n_faces());
    let (owner, neighbour) = (mesh.owner(), mesh.neighbour());
    for f in 0..mesh.n_internal_faces() {
        out.push(
            (field.values[neighbour[f]] - field.values[owner[f]]) * mesh.non_orth_delta_coeffs()[f],
        );
    }
    for (p, patch) in mesh.patches().iter().enumerate() {
        let coupling = mesh.cyclic(p);
        // A processor face: the internal face's gradient, the neighbour from the halo.
        let processor = match &field.boundary[p].condition {
            BoundaryCondition::Processor { neighbour: n, .. } => Some(n.as_slice()),
            _ => None,
        };
        for i in 0..patch.size {
            let f = patch.start + i;
            let cell = field.values[owner[f]];
            out.push(match coupling {
                Some(c) => {
                    (field.values[c.neighbour_cells[i]].rotate(&c.rotation) - cell)
                        * c.delta_coeffs[i]
                }
                None if is_empty_patch(mesh, p) => T::zero(),
                None if processor.is_some() => {
                    (processor.map_or(cell, |n| n[i]) - cell) * mesh.non_orth_delta_coeffs()[f]
                }
                None => (field.boundary[p].values[i] - cell) * mesh.delta_coeffs()[f],
            });
        }
    }
    out
}

/// Flux of a vector field through the faces: `φ_f = (interpolated u)_f · S_f`, per face.
pub fn flux(mesh: &Mesh, field: &VolField<Vec3>) -> Vec<Real> {
    let faces = interpolate(mesh, field);
    faces
        .iter()
        .zip(mesh.face_areas())
        .enumerate()
        .map(|(f, (u, s))| {
            if f >= mesh.n_internal_faces() && face_is_empty(mesh, f) {
                0.0
            } else {
                u.dot(s)
            }
        })
        .collect()
}

/// Whether boundary face `f` lies on an `empty` patch.
pub fn face_is_empty(mesh: &Mesh, f: usize) -> bool {
    mesh.patches()
        .iter()
        .any(|p| matches!(p.kind, PatchKind::Empty) && p.faces().contains(&f))
}
