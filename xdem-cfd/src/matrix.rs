//! The finite-volume matrix: an implicit discretised operator on face addressing.
//!
//! An [`FvMatrix`] represents the expression `A ψ − b` (OpenFOAM's `fvMatrix`): a diagonal per
//! cell, `upper`/`lower` per internal face, a source `b` (volume-integrated), and per patch face
//! `internal_coeffs` (added to the diagonal), `boundary_coeffs` (added to the source) and, on
//! cyclic patches, `interface_coeffs` multiplying the (rotated) far cell. Matrices add and
//! subtract, so `fvm::ddt(…) + fvm::div(…) − fvm::laplacian(…)` reads like the equation.

use crate::boundary::BoundaryCondition;
use crate::error::CfdResult;
use crate::field::VolField;
use crate::linear::{self, LduSystem, LinearSolverParams, SolverPerformance, SolverWorkspace};
use crate::mesh::{Mesh, PatchKind};
use crate::value::FieldValue;
use std::ops::{Add, Neg, Sub};
use xdem_core::Real;

/// One component's scalar system: full diagonal, right-hand side, interface entries
/// (row, column, coefficient).
type ComponentSystem = (Vec<Real>, Vec<Real>, Vec<(usize, usize, Real)>);

/// An assembled finite-volume equation for a field of `T`.
#[derive(Debug, Clone, PartialEq)]
pub struct FvMatrix<T> {
    /// Name of the field solved for.
    pub field: String,
    /// Diagonal per cell.
    pub diag: Vec<Real>,
    /// Coefficient of the neighbour in the owner's row, per internal face.
    pub upper: Vec<Real>,
    /// Coefficient of the owner in the neighbour's row, per internal face.
    pub lower: Vec<Real>,
    /// Source `b` per cell (volume-integrated).
    pub source: Vec<T>,
    /// Per patch and face: component-wise addition to the owner's diagonal.
    pub internal_coeffs: Vec<Vec<T>>,
    /// Per patch and face: addition to the owner's source (non-coupled patches).
    pub boundary_coeffs: Vec<Vec<T>>,
    /// Per patch and face: coefficient of the far cell's rotated value (cyclic patches).
    pub interface_coeffs: Vec<Vec<Real>>,
    /// Explicit part of the face flux (non-orthogonal correction of a Laplacian), per face.
    pub face_flux_correction: Option<Vec<T>>,
}

impl<T: FieldValue> FvMatrix<T> {
    /// An empty (all-zero) matrix for `field` on `mesh`.
    pub fn new(mesh: &Mesh, field: &str) -> Self {
        let patches = mesh.patches();
        FvMatrix {
            field: field.to_string(),
            diag: vec![0.0; mesh.n_cells()],
            upper: vec![0.0; mesh.n_internal_faces()],
            lower: vec![0.0; mesh.n_internal_faces()],
            source: vec![T::zero(); mesh.n_cells()],
            internal_coeffs: patches.iter().map(|p| vec![T::zero(); p.size]).collect(),
            boundary_coeffs: patches.iter().map(|p| vec![T::zero(); p.size]).collect(),
            interface_coeffs: patches
                .iter()
                .map(|p| {
                    if matches!(p.kind, PatchKind::Cyclic { .. }) {
                        vec![0.0; p.size]
                    } else {
                        Vec::new()
                    }
                })
                .collect(),
            face_flux_correction: None,
        }
    }

    fn combine(self, other: Self, sign: Real) -> Self {
        self.combine_ref(&other, sign)
    }

    /// `self + sign · other`, `other` borrowed (kept by the caller, e.g. for its face fluxes).
    fn combine_ref(mut self, other: &Self, sign: Real) -> Self {
        for (a, b) in self.diag.iter_mut().zip(&other.diag) {
            *a += sign * b;
        }
        for (a, b) in self.upper.iter_mut().zip(&other.upper) {
            *a += sign * b;
        }
        for (a, b) in self.lower.iter_mut().zip(&other.lower) {
            *a += sign * b;
        }
        for (a, b) in self.source.iter_mut().zip(&other.source) {
            *a += *b * sign;
        }
        for (pa, pb) in self.internal_coeffs.iter_mut().zip(&other.internal_coeffs) {
            for (a, b) in pa.iter_mut().zip(pb) {
                *a += *b * sign;
            }
        }
        for (pa, pb) in self.boundary_coeffs.iter_mut().zip(&other.boundary_coeffs) {
            for (a, b) in pa.iter_mut().zip(pb) {
                *a += *b * sign;
            }
        }
        for (pa, pb) in self
            .interface_coeffs
            .iter_mut()
            .zip(&other.interface_coeffs)
        {
            // Processor patches get their interface coefficients only where an operator couples.
            if pa.len() < pb.len() {
                pa.resize(pb.len(), 0.0);
            }
            for (a, b) in pa.iter_mut().zip(pb) {
                *a += sign * b;
            }
        }
        self.face_flux_correction = match (self.face_flux_correction, &other.face_flux_correction) {
            (None, None) => None,
            (Some(a), None) => Some(a),
            (None, Some(b)) => Some(b.iter().map(|v| *v * sign).collect()),
            (Some(mut a), Some(b)) => {
                for (x, y) in a.iter_mut().zip(b) {
                    *x += *y * sign;
                }
                Some(a)
            }
        };
        self
    }

    /// `self == rhs` for an explicit field given per unit volume (e.g. `−∇p`, N/m³ for the
    /// momentum equation): adds `rhs · V` to the source.
    pub fn equals_field(mut self, mesh: &Mesh, rhs: &[T]) -> Self {
        for ((s, r), v) in self.source.iter_mut().zip(rhs).zip(mesh.cell_volumes()) {
            *s += *r * *v;
        }
        self
    }

    fn is_active_patch(mesh: &Mesh, patch: usize) -> bool {
        !matches!(mesh.patches()[patch].kind, PatchKind::Empty)
    }

    /// Diagonal including the boundary contributions, component `k`.
    pub fn full_diag(&self, mesh: &Mesh, k: usize) -> Vec<Real> {
        let mut d = self.diag.clone();
        for (p, patch) in mesh.patches().iter().enumerate() {
            if !Self::is_active_patch(mesh, p) {
                continue;
            }
            for i in 0..patch.size {
                d[mesh.owner()[patch.start + i]] += self.internal_coeffs[p][i].component(k);
            }
        }
        d
    }

    /// Diagonal with the component average of the boundary contributions (OpenFOAM `D()`).
    fn average_diag(&self, mesh: &Mesh) -> Vec<Real> {
        let mut d = self.diag.clone();
        for (p, patch) in mesh.patches().iter().enumerate() {
            if !Self::is_active_patch(mesh, p) {
                continue;
            }
            for i in 0..patch.size {
                let c = self.internal_coeffs[p][i];
                let average = (0..T::COMPONENTS).map(|k| c.component(k)).sum::<Real>()
                    / T::COMPONENTS as Real;
                d[mesh.owner()[patch.start + i]] += average;
            }
        }
        d
    }

    /// Under-relaxes the equation implicitly (OpenFOAM `fvMatrix::relax`): the diagonal is
    /// made at least as large as the sum of the off-diagonal magnitudes, divided by `alpha`, and
    /// the difference times the current `field` goes to the source so the converged solution is
    /// unchanged.
    pub fn relax(&mut self, mesh: &Mesh, field: &VolField<T>, alpha: Real) {
        if alpha >= 1.0 {
            return;
        }
        let n = mesh.n_cells();
        let full = self.average_diag(mesh);
        let mut off_sum = vec![0.0; n];
        for f in 0..mesh.n_internal_faces() {
            off_sum[mesh.owner()[f]] += self.upper[f].abs();
            off_sum[mesh.neighbour()[f]] += self.lower[f].abs();
        }
        for (p, patch) in mesh.patches().iter().enumerate() {
            for (i, a) in self.interface_coeffs[p].iter().enumerate() {
                off_sum[mesh.owner()[patch.start + i]] += a.abs();
            }
        }
        for c in 0..n {
            let dominant = full[c].abs().max(off_sum[c]);
            let relaxed = dominant / alpha;
            let increase = relaxed - full[c];
            self.diag[c] += increase;
            self.source[c] += field.values[c] * increase;
        }
    }

    /// `A`: the component-averaged diagonal per unit volume (OpenFOAM `A()`), per cell.
    pub fn a(&self, mesh: &Mesh) -> Vec<Real> {
        self.average_diag(mesh)
            .iter()
            .zip(mesh.cell_volumes())
            .map(|(d, v)| d / v)
            .collect()
    }

    /// `H`: source, boundary sources and off-diagonal terms evaluated with `field`, per unit
    /// volume, such that `A ψ = H` is the discrete equation (OpenFOAM `H()`).
    pub fn h(&self, mesh: &Mesh, field: &VolField<T>) -> Vec<T> {
        let (owner, neighbour) = (mesh.owner(), mesh.neighbour());
        let mut h = self.source.clone();
        for f in 0..mesh.n_internal_faces() {
            let (o, nb) = (owner[f], neighbour[f]);
            h[o] -= field.values[nb] * self.upper[f];
            h[nb] -= field.values[o] * self.lower[f];
        }
        for (p, patch) in mesh.patches().iter().enumerate() {
            if !Self::is_active_patch(mesh, p) {
                continue;
            }
            let coupling = mesh.cyclic(p);
            for i in 0..patch.size {
                let o = owner[patch.start + i];
                let ic = self.internal_coeffs[p][i];
                let average = (0..T::COMPONENTS).map(|k| ic.component(k)).sum::<Real>()
                    / T::COMPONENTS as Real;
                // Component-wise boundary diagonal beyond its average stays on the H side.
                h[o] -= (ic - T::splat(average)).cmul(field.values[o]);
                match coupling {
                    Some(c) => {
                        let far = field.values[c.neighbour_cells[i]].rotate(&c.rotation);
                        h[o] -= far * self.interface_coeffs[p][i];
                    }
                    None => {
                        h[o] += self.boundary_coeffs[p][i];
                        if let (BoundaryCondition::Processor { neighbour: n, .. }, Some(a)) = (
                            &field.boundary[p].condition,
                            self.interface_coeffs[p].get(i),
                        ) {
                            h[o] -= n[i] * *a;
                        }
                    }
                }
            }
        }
        for (c, v) in h.iter_mut().enumerate() {
            *v = *v * (1.0 / mesh.cell_volumes()[c]);
        }
        h
    }

    /// `H1 = −Σ_nb a_nb / V` per cell, used by SIMPLEC's consistent correction.
    pub fn h1(&self, mesh: &Mesh) -> Vec<Real> {
        let mut h1 = vec![0.0; mesh.n_cells()];
        for f in 0..mesh.n_internal_faces() {
            h1[mesh.owner()[f]] -= self.upper[f];
            h1[mesh.neighbour()[f]] -= self.lower[f];
        }
        for (p, patch) in mesh.patches().iter().enumerate() {
            for (i, a) in self.interface_coeffs[p].iter().enumerate() {
                h1[mesh.owner()[patch.start + i]] -= a;
            }
        }
        for (c, v) in h1.iter_mut().enumerate() {
            *v /= mesh.cell_volumes()[c];
        }
        h1
    }

    /// Face flux of the operator evaluated with `field` (OpenFOAM `fvMatrix::flux()`): for a
    /// Laplacian `∇·(Γ∇ψ)` this is `Γ_f S_f·(∇ψ)_f` per face, used to make the face fluxes
    /// conservative after the pressure equation.
    pub fn flux(&self, mesh: &Mesh, field: &VolField<T>) -> Vec<T> {
        let (owner, neighbour) = (mesh.owner(), mesh.neighbour());
        let mut out = Vec::with_capacity(mesh.n_faces());
        for f in 0..mesh.n_internal_faces() {
            out.push(
                field.values[neighbour[f]] * self.upper[f] - field.values[owner[f]] * self.lower[f],
            );
        }
        for (p, patch) in mesh.patches().iter().enumerate() {
            let active = Self::is_active_patch(mesh, p);
            let coupling = mesh.cyclic(p);
            for i in 0..patch.size {
                let o = owner[patch.start + i];
                if !active {
                    out.push(T::zero());
                    continue;
                }
                let own = self.internal_coeffs[p][i].cmul(field.values[o]);
                out.push(match coupling {
                    Some(c) => {
                        own + field.values[c.neighbour_cells[i]].rotate(&c.rotation)
                            * self.interface_coeffs[p][i]
                    }
                    None => match (
                        &field.boundary[p].condition,
                        self.interface_coeffs[p].get(i),
                    ) {
                        (BoundaryCondition::Processor { neighbour: n, .. }, Some(a)) => {
                            own + n[i] * *a
                        }
                        _ => own - self.boundary_coeffs[p][i],
                    },
                });
            }
        }
        if let Some(correction) = &self.face_flux_correction {
            for (o, c) in out.iter_mut().zip(correction) {
                *o += *c;
            }
        }
        out
    }

    /// The face flux of [`FvMatrix::flux`] on face `i` of patch `p`, a patch that is neither
    /// cyclic nor empty (`flux(mesh, field)[patch.start + i]` without forming the other faces).
    pub fn boundary_face_flux(&self, mesh: &Mesh, field: &VolField<T>, p: usize, i: usize) -> T {
        let f = mesh.patches()[p].start + i;
        let own = self.internal_coeffs[p][i].cmul(field.values[mesh.owner()[f]]);
        let mut out = own - self.boundary_coeffs[p][i];
        if let Some(correction) = &self.face_flux_correction {
            out += correction[f];
        }
        out
    }

    /// Fixes the level of a singular (pure-Neumann) equation: cell `cell` gets value `value`
    /// weakly, as OpenFOAM's `setReference` does.
    pub fn set_reference(&mut self, cell: usize, value: T) {
        let d = self.diag[cell];
        self.source[cell] += T::splat(value.component(0)) * d;
        self.diag[cell] += d;
    }

    /// The scalar system of component `k`: full diagonal, source and interface entries.
    /// Cross-component parts of a rotational coupling use the current `field` values.
    pub(crate) fn component_system(
        &self,
        mesh: &Mesh,
        field: &VolField<T>,
        k: usize,
    ) -> ComponentSystem {
        let diag = self.full_diag(mesh, k);
        let mut b: Vec<Real> = self.source.iter().map(|s| s.component(k)).collect();
        let mut interfaces = Vec::new();
        for (p, patch) in mesh.patches().iter().enumerate() {
            if !Self::is_active_patch(mesh, p) {
                continue;
            }
            let coupling = mesh.cyclic(p);
            for i in 0..patch.size {
                let o = mesh.owner()[patch.start + i];
                match coupling {
                    Some(c) => {
                        let a = self.interface_coeffs[p][i];
                        let far_cell = c.neighbour_cells[i];
                        let r = &c.rotation;
                        if T::COMPONENTS == 1 {
                            // Scalars do not rotate.
                            interfaces.push((o, far_cell, a));
                        } else {
                            interfaces.push((o, far_cell, a * r[(k, k)]));
                            // Lagged cross-component part of the rotation.
                            let far = field.values[far_cell];
                            let mut cross = 0.0;
                            for j in 0..T::COMPONENTS {
                                if j != k {
                                    cross += r[(k, j)] * far.component(j);
                                }
                            }
                            b[o] -= a * cross;
                        }
                    }
                    None => b[o] += self.boundary_coeffs[p][i].component(k),
                }
            }
        }
        (diag, b, interfaces)
    }

    /// Solves for `field` in place, component by component (skipping directions that
    /// `empty` patches make void), then re-evaluates its boundary values.
    ///
    /// Cyclic couplings are implicit; for rotated vectors the part of the rotation that mixes
    /// components is lagged (uses the values before this solve), as in OpenFOAM's segregated
    /// solve. With one workspace per component, the components are solved in parallel (rayon);
    /// each writes only its own solution vector, so the result is the same on any number of
    /// threads.
    pub fn solve(
        &self,
        mesh: &Mesh,
        field: &mut VolField<T>,
        params: &LinearSolverParams,
        workspaces: &mut [SolverWorkspace],
        face_flux: Option<&[Real]>,
    ) -> CfdResult<Vec<SolverPerformance>> {
        if workspaces.is_empty() {
            return Err(xdem_core::CoreError::LengthMismatch {
                name: format!("solver workspaces of `{}`", self.field),
                expected: T::COMPONENTS,
                actual: 0,
            }
            .into());
        }
        let directions = mesh.solution_directions();
        let active: Vec<usize> = (0..T::COMPONENTS)
            .filter(|&k| T::COMPONENTS == 1 || directions[k])
            .collect();
        let name = |k: usize| {
            if T::COMPONENTS == 1 {
                self.field.clone()
            } else {
                format!("{}{}", self.field, ["x", "y", "z"][k])
            }
        };
        let solve_component = |k: usize, workspace: &mut SolverWorkspace| {
            let (diag, b, interfaces) = self.component_system(mesh, field, k);
            let system = LduSystem {
                diag: &diag,
                upper: &self.upper,
                lower: &self.lower,
                owner: mesh.owner(),
                neighbour: mesh.neighbour(),
                interfaces: &interfaces,
            };
            let mut x: Vec<Real> = field.values.iter().map(|v| v.component(k)).collect();
            linear::solve(&system, &mut x, &b, params, workspace, &name(k)).map(|p| (k, x, p))
        };
        let results: Vec<CfdResult<(usize, Vec<Real>, SolverPerformance)>> =
            if active.len() > 1 && workspaces.len() >= T::COMPONENTS {
                use rayon::prelude::*;
                workspaces[..T::COMPONENTS]
                    .par_iter_mut()
                    .enumerate()
                    .filter(|(k, _)| active.contains(k))
                    .map(|(k, workspace)| solve_component(k, workspace))
                    .collect()
            } else {
                let last = workspaces.len() - 1;
                active
                    .iter()
                    .map(|&k| solve_component(k, &mut workspaces[k.min(last)]))
                    .collect()
            };
        let mut performances = Vec::with_capacity(active.len());
        for result in results {
            let (k, x, performance) = result?;
            for (value, xc) in field.values.iter_mut().zip(&x) {
                value.set_component(k, *xc);
            }
            performances.push(performance);
        }
        field.correct_boundary(mesh, face_flux);
        Ok(performances)
    }
}

impl<T: FieldValue> Add for FvMatrix<T> {
    type Output = Self;
    fn add(self, other: Self) -> Self {
        self.combine(other, 1.0)
    }
}

impl<T: FieldValue> Sub for FvMatrix<T> {
    type Output = Self;
    fn sub(self, other: Self) -> Self {
        self.combine(other, -1.0)
    }
}

impl<T: FieldValue> Add<&FvMatrix<T>> for FvMatrix<T> {
    type Output = Self;
    /// `self + other` with `other` kept (the same sums as `self + other.clone()`).
    fn add(self, other: &FvMatrix<T>) -> Self {
        self.combine_ref(other, 1.0)
    }
}

impl<T: FieldValue> Sub<&FvMatrix<T>> for FvMatrix<T> {
    type Output = Self;
    /// `self − other` with `other` kept (the same sums as `self − other.clone()`).
    fn sub(self, other: &FvMatrix<T>) -> Self {
        self.combine_ref(other, -1.0)
    }
}

impl<T: FieldValue> Neg for FvMatrix<T> {
    type Output = Self;
    fn neg(self) -> Self {
        let zero = FvMatrix {
            field: self.field.clone(),
            diag: vec![0.0; self.diag.len()],
            upper: vec![0.0; self.upper.len()],
            lower: vec![0.0; self.lower.len()],
            source: vec![T::zero(); self.source.len()],
            internal_coeffs: self
                .internal_coeffs
                .iter()
                .map(|p| vec![T::zero(); p.len()])
                .collect(),
            boundary_coeffs: self
                .boundary_coeffs
                .iter()
                .map(|p| vec![T::zero(); p.len()])
                .collect(),
            interface_coeffs: self
                .interface_coeffs
                .iter()
                .map(|p| vec![0.0; p.len()])
                .collect(),
            face_flux_correction: None,
        };
        zero.combine(self, -1.0)
    }
}
