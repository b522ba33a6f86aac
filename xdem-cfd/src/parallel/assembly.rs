//! Implicit operators on a sub-domain (OpenFOAM's `fvMatrix` with `processorFvPatch`
//! interfaces): the serial operator on [`LocalMesh::mesh`], plus on every processor face the
//! coupling to the halo cell — its coefficient kept in the matrix's
//! [`FvMatrix::interface_coeffs`] of the processor patch, as for a cyclic — and the explicit
//! parts (non-orthogonal correction, deferred correction of the limited schemes) with the
//! halo cell's value and gradient. [`DecomposedMatrix`] turns a scalar matrix into the rows of
//! a [`DecomposedSystem`] and [`solve`] solves it with [`solve_decomposed`].
//!
//! Per own cell the coefficients are the global mesh's; the sums over a cell's faces run in
//! local face order (processor faces last), so on a cell next to a processor face they may
//! differ from the serial ones in the last bits.
//!
//! The fields passed here must have been [`super::fields::refresh`]ed since their cell values
//! last changed. Every function is collective where it reads halo gradients: every rank calls
//! it with the same scheme.

use super::fields::{self, HaloValue};
use super::linear::{DecomposedSystem, solve_decomposed};
use super::{HaloExchange, LocalMesh};
use crate::error::CfdResult;
use crate::field::{VolField, VolScalarField, VolVectorField};
use crate::fvc::{self, GradScheme};
use crate::fvm::{self, ConvectionScheme, DivScheme};
use crate::linear::{LduSystem, LinearSolverParams, SolverPerformance, SolverWorkspace};
use crate::matrix::FvMatrix;
use crate::value::FieldValue;
use xdem_core::comm::Communicator;
use xdem_core::{Real, Vec3};

/// Gives every processor patch of `m` its interface coefficients (zero).
fn with_interfaces<T: FieldValue>(local: &LocalMesh, m: &mut FvMatrix<T>) {
    for pp in local.processor_patches() {
        m.interface_coeffs[pp.patch].resize(pp.size, 0.0);
    }
}

/// Whether any rank's sub-domain is non-orthogonal (then every rank corrects). Collective.
fn any_rank<C: Communicator + ?Sized>(halo: &HaloExchange<'_, C>, mine: bool) -> CfdResult<bool> {
    let all = halo.comm().all_gather(&[u8::from(mine)])?;
    Ok(all.iter().any(|b| b.first() == Some(&1)))
}

/// `fvm::laplacian(Γ, ψ)` on a sub-domain ([`fvm::laplacian`]): `gamma` per local face
/// (Pa·s, m²/s, W/(m·K), …), the orthogonal part implicit with `Γ_f |S_f| / (n·d)` coupling
/// each processor face to its halo cell, and, if `corrected` and the global mesh is
/// non-orthogonal, the non-orthogonal correction `Γ_f |S_f| k·(∇ψ)_f` explicit with the
/// Gauss-linear gradient interpolated across processor faces from the halo cell's gradient
/// (also in [`FvMatrix::face_flux_correction`]). Collective.
///
/// # Errors
/// On every rank: [`crate::CfdError::IncompatibleBoundaryCondition`] for a field without its
/// processor conditions, [`crate::CfdError::Comm`] if the communication fails.
pub fn laplacian<T, C>(
    local: &LocalMesh,
    halo: &HaloExchange<'_, C>,
    gamma: &[Real],
    field: &VolField<T>,
    corrected: bool,
) -> CfdResult<FvMatrix<T>>
where
    T: FieldValue + HaloValue,
    T::Grad: HaloValue,
    C: Communicator + ?Sized,
{
    halo.agree(fields::check_field(local, field).and_then(|()| {
        length(
            &format!("Γ per local face of `{}`", field.name),
            local.mesh().n_faces(),
            gamma.len(),
        )
    }))?;
    let mesh = local.mesh();
    // Uncorrected here: the correction below computes the gradient once for both the own
    // faces (the serial loop, so the same bits) and the processor faces.
    let mut m = fvm::laplacian(mesh, gamma, field, false);
    with_interfaces(local, &mut m);
    let magnitudes = mesh.face_area_magnitudes();
    for pp in local.processor_patches() {
        for (i, f) in pp.faces().enumerate() {
            let coefficient = gamma[f] * magnitudes[f] * mesh.non_orth_delta_coeffs()[f];
            m.internal_coeffs[pp.patch][i] = T::splat(-coefficient);
            m.interface_coeffs[pp.patch][i] = coefficient;
        }
    }
    if !corrected || !any_rank(halo, fvm::is_non_orthogonal(mesh))? {
        return Ok(m);
    }
    let grad = fvc::gauss_grad(mesh, field);
    let halo_grad = fields::exchange(local, halo, &grad)?;
    let (owner, neighbour, weights) = (mesh.owner(), mesh.neighbour(), mesh.weights());
    let mut correction = vec![T::zero(); mesh.n_faces()];
    // As `fvm::laplacian` corrects the internal faces (also where this sub-domain alone looks
    // orthogonal: the global mesh corrects its faces too).
    for f in 0..mesh.n_internal_faces() {
        let (o, n) = (owner[f], neighbour[f]);
        let w = weights[f];
        let face_grad = grad[o] * w + grad[n] * (1.0 - w);
        let k = mesh.non_orth_correction()[f] * (gamma[f] * magnitudes[f]);
        let c = T::grad_dot(&k, &face_grad);
        m.source[o] -= c;
        m.source[n] += c;
        correction[f] = c;
    }
    // A processorCyclic face stays uncorrected, as the serial cyclic coupling is.
    for pp in local
        .processor_patches()
        .iter()
        .filter(|p| p.through.is_none())
    {
        for (s, f) in pp.slots().zip(pp.faces()) {
            let o = owner[f];
            let face_grad = grad[o] * weights[f] + halo_grad[s] * local.halo()[s].weight;
            let k = mesh.non_orth_correction()[f] * (gamma[f] * magnitudes[f]);
            let c = T::grad_dot(&k, &face_grad);
            m.source[o] -= c;
            correction[f] = c;
        }
    }
    m.face_flux_correction = Some(correction);
    Ok(m)
}

/// `fvm::div(φ, ψ)` on a sub-domain ([`fvm::div`]): `flux` per local face (kg/s or m³/s,
/// out of the own cell on processor faces), upwind implicit with the processor faces coupled
/// to their halo cells, and the chosen scheme by deferred correction with the halo cell as
/// the far cell — its value, its centre and, for linear-upwind and the TVD schemes, its
/// gradient by `scheme.gradient` (exchanged here). Collective.
///
/// # Errors
/// As [`laplacian`].
pub fn div<T, C>(
    local: &LocalMesh,
    halo: &HaloExchange<'_, C>,
    flux: &[Real],
    field: &VolField<T>,
    scheme: DivScheme,
) -> CfdResult<FvMatrix<T>>
where
    T: FieldValue + HaloValue,
    T::Grad: HaloValue,
    C: Communicator + ?Sized,
{
    halo.agree(fields::check_field(local, field).and_then(|()| {
        length(
            &format!("flux per local face for `{}`", field.name),
            local.mesh().n_faces(),
            flux.len(),
        )
    }))?;
    let mesh = local.mesh();
    let mut m = fvm::div(mesh, flux, field, scheme);
    with_interfaces(local, &mut m);
    let interpolation = scheme.interpolation;
    let needs_grad = fvm::needs_gradient(interpolation);
    let (grad, halo_grad) = if needs_grad {
        let grad = fvc::grad(mesh, field, scheme.gradient);
        let halo_grad = fields::exchange(local, halo, &grad)?;
        (grad, halo_grad)
    } else {
        (Vec::new(), Vec::new())
    };
    let neighbours = fields::halo_values(local, field)?;
    let (owner, weights, centres) = (mesh.owner(), mesh.weights(), mesh.cell_centres());
    for pp in local.processor_patches() {
        for (i, (s, f)) in pp.slots().zip(pp.faces()).enumerate() {
            let o = owner[f];
            let phi = flux[f];
            m.internal_coeffs[pp.patch][i] += T::splat(phi.max(0.0));
            m.interface_coeffs[pp.patch][i] += phi.min(0.0);
            if matches!(interpolation, ConvectionScheme::Upwind) {
                continue;
            }
            let far = neighbours[s];
            let linear = field.values[o] * weights[f] + far * local.halo()[s].weight;
            let (own_centre, far_centre) = (centres[o], local.halo()[s].centre);
            let face_centre = mesh.face_centres()[f];
            let (psi_u, psi_d, to_face, to_downwind) = if phi >= 0.0 {
                let (a, b) = if needs_grad {
                    (
                        T::grad_dot(&(face_centre - own_centre), &grad[o]),
                        T::grad_dot(&(far_centre - own_centre), &grad[o]),
                    )
                } else {
                    (T::zero(), T::zero())
                };
                (field.values[o], far, a, b)
            } else {
                let (a, b) = if needs_grad {
                    (
                        T::grad_dot(&(face_centre - far_centre), &halo_grad[s]),
                        T::grad_dot(&(own_centre - far_centre), &halo_grad[s]),
                    )
                } else {
                    (T::zero(), T::zero())
                };
                (far, field.values[o], a, b)
            };
            let high =
                fvm::high_order_value(interpolation, psi_u, psi_d, linear, to_face, to_downwind);
            m.source[o] -= (high - psi_u) * phi;
        }
    }
    Ok(m)
}

fn length(name: &str, expected: usize, actual: usize) -> CfdResult<()> {
    if expected == actual {
        Ok(())
    } else {
        Err(xdem_core::CoreError::LengthMismatch {
            name: name.into(),
            expected,
            actual,
        }
        .into())
    }
}

/// One rank's scalar system of a sub-domain matrix, owned: the full diagonal, the right-hand
/// side (source and boundary sources), the local cyclic couplings and the processor
/// interfaces `(row, halo_slot, coefficient)` (OpenFOAM's `interfaceBouCoeffs` of the
/// processor patches). [`DecomposedMatrix::system`] lends it as a [`DecomposedSystem`].
#[derive(Debug, Clone, PartialEq)]
pub struct DecomposedMatrix {
    /// Diagonal with the boundary and processor faces' own-cell parts, per local cell.
    pub diag: Vec<Real>,
    /// Right-hand side `b` per local cell.
    pub source: Vec<Real>,
    /// Off-diagonal per local internal face, owner's row.
    pub upper: Vec<Real>,
    /// Off-diagonal per local internal face, neighbour's row.
    pub lower: Vec<Real>,
    /// Cyclic couplings within this rank `(row, column, coefficient)`.
    pub cyclic: Vec<(usize, usize, Real)>,
    /// Processor interfaces `(row, halo_slot, coefficient)`.
    pub processor: Vec<(usize, usize, Real)>,
}

impl DecomposedMatrix {
    /// The rows of `matrix` (of `field` on `local`'s mesh) as a decomposed system.
    ///
    /// # Errors
    /// [`crate::CfdError::IncompatibleBoundaryCondition`] for a field without its processor
    /// conditions; [`xdem_core::CoreError::LengthMismatch`] for a matrix not of this mesh.
    pub fn new(
        matrix: &FvMatrix<Real>,
        local: &LocalMesh,
        field: &VolScalarField,
    ) -> CfdResult<Self> {
        fields::check_field(local, field)?;
        let mesh = local.mesh();
        length(
            "matrix diagonal (local cells)",
            mesh.n_cells(),
            matrix.diag.len(),
        )?;
        length(
            "matrix patches (local patches)",
            mesh.patches().len(),
            matrix.interface_coeffs.len(),
        )?;
        let (diag, source, cyclic) = matrix.component_system(mesh, field, 0);
        let mut processor = Vec::with_capacity(local.halo_len());
        for pp in local.processor_patches() {
            let coefficients = &matrix.interface_coeffs[pp.patch];
            for (i, (s, f)) in pp.slots().zip(pp.faces()).enumerate() {
                let a = coefficients.get(i).copied().unwrap_or(0.0);
                processor.push((mesh.owner()[f], s, a));
            }
        }
        Ok(DecomposedMatrix {
            diag,
            source,
            upper: matrix.upper.clone(),
            lower: matrix.lower.clone(),
            cyclic,
            processor,
        })
    }

    /// The system on `local`'s addressing with `halo` filling the halo in the products.
    pub fn system<'a>(
        &'a self,
        local: &'a LocalMesh,
        halo: &'a dyn super::HaloUpdate,
    ) -> DecomposedSystem<'a> {
        let mesh = local.mesh();
        DecomposedSystem {
            local: LduSystem {
                diag: &self.diag,
                upper: &self.upper,
                lower: &self.lower,
                owner: mesh.owner(),
                neighbour: mesh.neighbour(),
                interfaces: &self.cyclic,
            },
            interfaces: &self.processor,
            halo,
        }
    }
}

/// Solves the scalar `matrix` for `field` on every rank ([`FvMatrix::solve`] decomposed):
/// assembles the [`DecomposedMatrix`], runs [`solve_decomposed`] from the current values, then
/// refreshes the field's halo and boundary values ([`fields::refresh`], `face_flux` per local
/// face). Collective.
///
/// # Errors
/// As [`DecomposedMatrix::new`] (on every rank), [`solve_decomposed`] and
/// [`fields::refresh`].
pub fn solve<C: Communicator + ?Sized>(
    matrix: &FvMatrix<Real>,
    local: &LocalMesh,
    halo: &HaloExchange<'_, C>,
    field: &mut VolScalarField,
    params: &LinearSolverParams,
    workspace: &mut SolverWorkspace,
    face_flux: Option<&[Real]>,
) -> CfdResult<SolverPerformance> {
    let assembled = DecomposedMatrix::new(matrix, local, field);
    let check = assembled.as_ref().map(|_| ()).map_err(Clone::clone);
    halo.agree(check)?;
    let assembled = assembled?;
    let mut x = field.values.clone();
    let performance = solve_decomposed(
        &assembled.system(local, halo),
        halo.comm(),
        &mut x,
        &assembled.source,
        params,
        workspace,
        &matrix.field,
    )?;
    field.values = x;
    fields::refresh(local, halo, field, face_flux)?;
    Ok(performance)
}

/// The processor-face gradient schemes the solvers use: Gauss linear and cell-limited take
/// the halo values through the field's processor conditions; least squares would need the
/// halo cell's centre and is not decomposed (its processor faces act as boundary faces).
pub fn decomposes_grad(scheme: GradScheme) -> bool {
    !matches!(scheme, GradScheme::LeastSquares)
}

/// Solves the vector `matrix` for `field` on every rank, component by component
/// ([`FvMatrix::solve`] decomposed): each component's [`DecomposedSystem`] with its processor
/// interfaces; across a rotational processorCyclic the coefficient times the rotation's
/// diagonal entry is implicit and the part of the rotation that mixes components is lagged
/// (the halo values before this solve), as the serial cyclic does. A direction is solved
/// where it is on every rank's sub-domain (not normal to the `empty` faces). The components
/// are solved one after the other (`workspaces[k]`, or the last one), then the halo and
/// boundary values refreshed. Collective.
///
/// # Errors
/// As [`solve`]; [`xdem_core::CoreError::LengthMismatch`] for no workspace.
pub fn solve_vector<C: Communicator + ?Sized>(
    matrix: &FvMatrix<Vec3>,
    local: &LocalMesh,
    halo: &HaloExchange<'_, C>,
    field: &mut VolVectorField,
    params: &LinearSolverParams,
    workspaces: &mut [SolverWorkspace],
    face_flux: Option<&[Real]>,
) -> CfdResult<Vec<SolverPerformance>> {
    let mesh = local.mesh();
    let check = fields::check_field(local, field)
        .and_then(|()| {
            length(
                "matrix diagonal (local cells)",
                mesh.n_cells(),
                matrix.diag.len(),
            )
        })
        .and_then(|()| {
            length(
                "matrix patches (local patches)",
                mesh.patches().len(),
                matrix.interface_coeffs.len(),
            )
        })
        .and_then(|()| {
            if workspaces.is_empty() {
                length(&format!("solver workspaces of `{}`", matrix.field), 3, 0)
            } else {
                Ok(())
            }
        });
    halo.agree(check)?;
    let mine = mesh.solution_directions();
    let all = halo.comm().all_gather(&mine.map(u8::from))?;
    let active: Vec<usize> = (0..3)
        .filter(|&k| all.iter().all(|d| d.get(k) == Some(&1)))
        .collect();
    let far = fields::halo_values(local, field)?;
    let owner = mesh.owner();
    let last = workspaces.len() - 1;
    let mut solved = Vec::with_capacity(active.len());
    for &k in &active {
        let (diag, mut source, cyclic) = matrix.component_system(mesh, field, k);
        let mut processor = Vec::with_capacity(local.halo_len());
        for pp in local.processor_patches() {
            let coefficients = &matrix.interface_coeffs[pp.patch];
            for (i, (s, f)) in pp.slots().zip(pp.faces()).enumerate() {
                let a = coefficients.get(i).copied().unwrap_or(0.0);
                let o = owner[f];
                match local.halo()[s].rotation {
                    None => processor.push((o, s, a)),
                    Some(r) => {
                        processor.push((o, s, a * r[(k, k)]));
                        // The halo holds R u_far; the component solved is u_far's own.
                        let unrotated = r.transpose() * far[s];
                        let cross: Real = (0..3)
                            .filter(|&j| j != k)
                            .map(|j| r[(k, j)] * unrotated[j])
                            .sum();
                        source[o] -= a * cross;
                    }
                }
            }
        }
        let assembled = DecomposedMatrix {
            diag,
            source,
            upper: matrix.upper.clone(),
            lower: matrix.lower.clone(),
            cyclic,
            processor,
        };
        let mut x: Vec<Real> = field.values.iter().map(|v| v[k]).collect();
        let performance = solve_decomposed(
            &assembled.system(local, halo),
            halo.comm(),
            &mut x,
            &assembled.source,
            params,
            &mut workspaces[k.min(last)],
            &format!("{}{}", matrix.field, ["x", "y", "z"][k]),
        )?;
        solved.push((k, x, performance));
    }
    let mut performances = Vec::with_capacity(solved.len());
    for (k, x, performance) in solved {
        for (value, xc) in field.values.iter_mut().zip(&x) {
            value[k] = *xc;
        }
        performances.push(performance);
    }
    fields::refresh(local, halo, field, face_flux)?;
    Ok(performances)
}
