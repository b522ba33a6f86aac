//! Implicit finite-volume operators: each returns an [`FvMatrix`] for the field.
//!
//! Sign convention (OpenFOAM's): a matrix stands for `A ψ − b`; `laplacian` is `∇·(Γ∇ψ)`
//! (negative diagonal), so a transport equation reads
//! `ddt(ρ, ψ) + div(φ, ψ) − laplacian(Γ, ψ) == S`.
//! All operators are volume-integrated: `ddt` gives `ρ V (ψ − ψ⁰)/Δt`, `div` gives `Σ_f φ_f ψ_f`
//! with `φ_f` the face mass flux (kg/s for momentum), and `laplacian` `Σ_f Γ_f |S_f| ∂ψ/∂n`.

use crate::boundary::BoundaryCondition;
use crate::field::VolField;
use crate::fvc::{self, GradScheme};
use crate::matrix::FvMatrix;
use crate::mesh::{Mesh, PatchKind};
use crate::value::FieldValue;
use xdem_core::Real;

/// Time schemes (`ddtSchemes`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum DdtScheme {
    /// No time derivative (steady SIMPLE iterations).
    Steady,
    /// First-order implicit Euler.
    #[default]
    Euler,
    /// Second-order three-level backward differencing (Euler on the first step).
    Backward,
}

/// Face interpolation of the convected value (`divSchemes`).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub enum ConvectionScheme {
    /// First-order upwind.
    Upwind,
    /// Central differencing (second order, unbounded).
    Linear,
    /// Upwind cell value extrapolated with its gradient (second order).
    #[default]
    LinearUpwind,
    /// TVD blend of upwind and linear with Sweby's limiter `max(0, min(2r/k, 1))`,
    /// `k` in (0, 1] (OpenFOAM `limitedLinear k`).
    LimitedLinear(Real),
    /// TVD with van Leer's limiter `(r + |r|)/(1 + |r|)`.
    VanLeer,
}

impl ConvectionScheme {
    /// Checks the scheme's coefficient: `k` of [`ConvectionScheme::LimitedLinear`] must lie in
    /// (0, 1] (the limiter would otherwise replace a NaN or zero `k` by 1e-6 silently).
    ///
    /// # Errors
    /// [`crate::CfdError::Core`] naming `name` and the value.
    pub fn validate(&self, name: &str) -> crate::CfdResult<()> {
        if let ConvectionScheme::LimitedLinear(k) = *self {
            xdem_core::validate::left_open_interval(name, k, 0.0, 1.0)?;
        }
        Ok(())
    }
}

/// A convection scheme with OpenFOAM's `bounded` option.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct DivScheme {
    /// Face interpolation.
    pub interpolation: ConvectionScheme,
    /// Subtract `ψ ∇·φ` (`bounded Gauss …`), for steady or pseudo-transient runs where the
    /// flux is not yet conservative.
    pub bounded: bool,
    /// Gradient used by linear-upwind and the TVD ratio.
    pub gradient: GradScheme,
}

/// `ddt(ρ, ψ)`: `ρ V (ψ − ψ⁰)/Δt` (Euler) or `ρ V (1.5ψ − 2ψ⁰ + 0.5ψ⁰⁰)/Δt` (backward), with
/// `rho` per cell (kg/m³, or 1 for a kinematic equation) and `dt` in s.
pub fn ddt<T: FieldValue>(
    mesh: &Mesh,
    scheme: DdtScheme,
    rho: &[Real],
    field: &VolField<T>,
    dt: Real,
) -> FvMatrix<T> {
    let mut m = FvMatrix::new(mesh, &field.name);
    let volumes = mesh.cell_volumes();
    match (scheme, &field.old_old) {
        (DdtScheme::Steady, _) => {}
        (DdtScheme::Backward, Some(old_old)) => {
            for c in 0..mesh.n_cells() {
                let coefficient = rho[c] * volumes[c] / dt;
                m.diag[c] = 1.5 * coefficient;
                m.source[c] = (field.old[c] * 2.0 - old_old[c] * 0.5) * coefficient;
            }
        }
        _ => {
            for c in 0..mesh.n_cells() {
                let coefficient = rho[c] * volumes[c] / dt;
                m.diag[c] = coefficient;
                m.source[c] = field.old[c] * coefficient;
            }
        }
    }
    m
}

pub(crate) fn limiter(scheme: ConvectionScheme, r: Real) -> Real {
    match scheme {
        ConvectionScheme::Upwind => 0.0,
        ConvectionScheme::Linear => 1.0,
        ConvectionScheme::LimitedLinear(k) => (2.0 * r / k.max(1e-6)).clamp(0.0, 1.0),
        ConvectionScheme::VanLeer => (r + r.abs()) / (1.0 + r.abs()),
        ConvectionScheme::LinearUpwind => 1.0,
    }
}

/// Face value of a convected quantity: upwind value `psi_u`, downwind value `psi_d`, linear
/// interpolate `linear`, and the upwind cell's gradient projected on the displacement to the
/// face (`to_face`) and to the downwind centre (`to_downwind`).
pub(crate) fn high_order_value<T: FieldValue>(
    scheme: ConvectionScheme,
    psi_u: T,
    psi_d: T,
    linear: T,
    to_face: T,
    to_downwind: T,
) -> T {
    match scheme {
        ConvectionScheme::Upwind => psi_u,
        ConvectionScheme::Linear => linear,
        ConvectionScheme::LinearUpwind => psi_u + to_face,
        tvd => {
            let mut value = psi_u;
            for k in 0..T::COMPONENTS {
                let jump = psi_d.component(k) - psi_u.component(k);
                // OpenFOAM's NVD/TVD gradient ratio r = 2 d·∇ψ_U / (ψ_D − ψ_U) − 1.
                let r = if jump.abs() > 1e-300 {
                    2.0 * to_downwind.component(k) / jump - 1.0
                } else {
                    0.0
                };
                let towards_linear = linear.component(k) - psi_u.component(k);
                value.set_component(k, psi_u.component(k) + limiter(tvd, r) * towards_linear);
            }
            value
        }
    }
}

/// Whether the face interpolation reads the upwind cell's gradient.
pub(crate) fn needs_gradient(interpolation: ConvectionScheme) -> bool {
    !matches!(
        interpolation,
        ConvectionScheme::Upwind | ConvectionScheme::Linear
    )
}

/// Whether the mesh has a face with a non-orthogonal correction vector (where a corrected
/// Laplacian needs the field's gradient).
pub(crate) fn is_non_orthogonal(mesh: &Mesh) -> bool {
    mesh.non_orth_correction()
        .iter()
        .any(|k| k.norm_squared() > 1e-20)
}

/// `div(φ, ψ)`: convection with face flux `flux` (per face), implicit upwind plus a deferred
/// correction to the chosen scheme (evaluated with the current `field`).
pub fn div<T: FieldValue>(
    mesh: &Mesh,
    flux: &[Real],
    field: &VolField<T>,
    scheme: DivScheme,
) -> FvMatrix<T> {
    div_impl(mesh, flux, field, scheme, None)
}

/// [`div`] and [`laplacian`] of one field, the same two matrices, with the Gauss-linear
/// gradient of `field` computed once when both read it (a linear-upwind or TVD scheme on the
/// Gauss-linear gradient, and a corrected Laplacian on a non-orthogonal mesh). `gradient`, if
/// given, must be `fvc::grad(mesh, field, GradScheme::GaussLinear)` (one per cell): then
/// neither computes it.
pub fn div_and_laplacian<T: FieldValue>(
    mesh: &Mesh,
    flux: &[Real],
    gamma: &[Real],
    field: &VolField<T>,
    scheme: DivScheme,
    corrected: bool,
    gradient: Option<&[T::Grad]>,
) -> (FvMatrix<T>, FvMatrix<T>) {
    let div_reads =
        needs_gradient(scheme.interpolation) && matches!(scheme.gradient, GradScheme::GaussLinear);
    let laplacian_reads = corrected && is_non_orthogonal(mesh);
    let shared;
    let gradient = match gradient {
        Some(g) => Some(g),
        None if div_reads && laplacian_reads => {
            shared = fvc::gauss_grad(mesh, field);
            Some(shared.as_slice())
        }
        None => None,
    };
    let convection = div_impl(mesh, flux, field, scheme, gradient.filter(|_| div_reads));
    let correction = corrected.then_some(GradScheme::GaussLinear);
    let diffusion = laplacian_impl(mesh, gamma, field, correction, gradient);
    (convection, diffusion)
}

/// [`div`], with the gradient by `scheme.gradient` taken from `given` when it is there.
fn div_impl<T: FieldValue>(
    mesh: &Mesh,
    flux: &[Real],
    field: &VolField<T>,
    scheme: DivScheme,
    given: Option<&[T::Grad]>,
) -> FvMatrix<T> {
    let mut m = FvMatrix::new(mesh, &field.name);
    let (owner, neighbour, weights) = (mesh.owner(), mesh.neighbour(), mesh.weights());
    let needs_grad = needs_gradient(scheme.interpolation);
    // What the face value reads (the others are not formed): linear-upwind the projection to
    // the face, the TVD schemes the projection to the downwind centre and the linear value.
    let reads_to_face = matches!(scheme.interpolation, ConvectionScheme::LinearUpwind);
    let reads_to_downwind = needs_grad && !reads_to_face;
    let owned;
    let grad: &[T::Grad] = match given {
        Some(g) => g,
        None if needs_grad => {
            owned = fvc::grad(mesh, field, scheme.gradient);
            &owned
        }
        None => &[],
    };
    let centres = mesh.cell_centres();
    for f in 0..mesh.n_internal_faces() {
        let (o, n) = (owner[f], neighbour[f]);
        let phi = flux[f];
        // Upwind, implicit: row o gets φ⁺ψ_o + φ⁻ψ_n, row n the negative.
        let positive = phi.max(0.0);
        let negative = phi.min(0.0);
        m.diag[o] += positive;
        m.upper[f] += negative;
        m.diag[n] -= negative;
        m.lower[f] -= positive;
        if matches!(scheme.interpolation, ConvectionScheme::Upwind) {
            continue;
        }
        let (upwind, downwind) = if phi >= 0.0 { (o, n) } else { (n, o) };
        let psi_u = field.values[upwind];
        let psi_d = field.values[downwind];
        let w = weights[f];
        let linear = if reads_to_face {
            T::zero()
        } else {
            field.values[o] * w + field.values[n] * (1.0 - w)
        };
        let to_face = if reads_to_face {
            T::grad_dot(&(mesh.face_centres()[f] - centres[upwind]), &grad[upwind])
        } else {
            T::zero()
        };
        let to_downwind = if reads_to_downwind {
            T::grad_dot(&(centres[downwind] - centres[upwind]), &grad[upwind])
        } else {
            T::zero()
        };
        let high = high_order_value(
            scheme.interpolation,
            psi_u,
            psi_d,
            linear,
            to_face,
            to_downwind,
        );
        let correction = (high - psi_u) * phi;
        m.source[o] -= correction;
        m.source[n] += correction;
    }
    for (p, patch) in mesh.patches().iter().enumerate() {
        if matches!(patch.kind, PatchKind::Empty) {
            continue;
        }
        let coupling = mesh.cyclic(p);
        let condition = &field.boundary[p].condition;
        for i in 0..patch.size {
            let f = patch.start + i;
            let o = owner[f];
            let phi = flux[f];
            match coupling {
                Some(c) => {
                    // Upwind implicitly, the chosen scheme by deferred correction, exactly as
                    // on an internal face with the far cell brought over by the transform.
                    m.internal_coeffs[p][i] += T::splat(phi.max(0.0));
                    m.interface_coeffs[p][i] += phi.min(0.0);
                    if !matches!(scheme.interpolation, ConvectionScheme::Upwind) {
                        let far_cell = c.neighbour_cells[i];
                        let far = field.values[far_cell].rotate(&c.rotation);
                        let w = c.weights[i];
                        let linear = field.values[o] * w + far * (1.0 - w);
                        let owner_centre = centres[o];
                        let far_centre = owner_centre + c.delta[i];
                        let face_centre = mesh.face_centres()[f];
                        let (psi_u, psi_d, to_face, to_downwind) = if phi >= 0.0 {
                            let (a, b) = if needs_grad {
                                (
                                    T::grad_dot(&(face_centre - owner_centre), &grad[o]),
                                    T::grad_dot(&c.delta[i], &grad[o]),
                                )
                            } else {
                                (T::zero(), T::zero())
                            };
                            (field.values[o], far, a, b)
                        } else {
                            // Displacements taken into the far cell's frame, changes back.
                            let back = c.rotation.transpose();
                            let (a, b) = if needs_grad {
                                (
                                    T::grad_dot(
                                        &(back * (face_centre - far_centre)),
                                        &grad[far_cell],
                                    )
                                    .rotate(&c.rotation),
                                    T::grad_dot(&(back * (-c.delta[i])), &grad[far_cell])
                                        .rotate(&c.rotation),
                                )
                            } else {
                                (T::zero(), T::zero())
                            };
                            (far, field.values[o], a, b)
                        };
                        let high = high_order_value(
                            scheme.interpolation,
                            psi_u,
                            psi_d,
                            linear,
                            to_face,
                            to_downwind,
                        );
                        m.source[o] -= (high - psi_u) * phi;
                    }
                }
                None => {
                    let normal = mesh.face_areas()[f] / mesh.face_area_magnitudes()[f];
                    let (vic, vbc, _, _) = condition.coefficients(
                        i,
                        field.values[o],
                        phi,
                        mesh.delta_coeffs()[f],
                        &normal,
                    );
                    m.internal_coeffs[p][i] += vic * phi;
                    m.boundary_coeffs[p][i] -= vbc * phi;
                }
            }
        }
    }
    if scheme.bounded {
        let net = fvc::surface_sum(mesh, flux);
        for (d, s) in m.diag.iter_mut().zip(net) {
            *d -= s;
        }
    }
    m
}

/// `laplacian(Γ, ψ)`: `Σ_f Γ_f |S_f| (∂ψ/∂n)_f` with `gamma` per face (e.g. μ in Pa·s), the
/// orthogonal part implicit (1/(n·d)) and, if `corrected`, the non-orthogonal part
/// `Γ_f |S_f| k·(∇ψ)_f` explicit (also kept in `face_flux_correction`).
pub fn laplacian<T: FieldValue>(
    mesh: &Mesh,
    gamma: &[Real],
    field: &VolField<T>,
    corrected: bool,
) -> FvMatrix<T> {
    laplacian_with_gradient(
        mesh,
        gamma,
        field,
        corrected.then_some(GradScheme::GaussLinear),
    )
}

/// [`laplacian`] with the gradient scheme of the non-orthogonal correction chosen (`None`: no
/// correction). With an exact gradient (least squares for linear fields) the corrected
/// operator is exact for linear fields on any mesh; Gauss linear, OpenFOAM's usual choice, is
/// only first-order on skewed cells.
pub fn laplacian_with_gradient<T: FieldValue>(
    mesh: &Mesh,
    gamma: &[Real],
    field: &VolField<T>,
    correction: Option<GradScheme>,
) -> FvMatrix<T> {
    laplacian_impl(mesh, gamma, field, correction, None)
}

/// [`laplacian_with_gradient`], with the Gauss-linear gradient taken from `gauss_linear` when
/// it is there and the correction is Gauss linear.
fn laplacian_impl<T: FieldValue>(
    mesh: &Mesh,
    gamma: &[Real],
    field: &VolField<T>,
    correction: Option<GradScheme>,
    gauss_linear: Option<&[T::Grad]>,
) -> FvMatrix<T> {
    let mut m = FvMatrix::new(mesh, &field.name);
    let (owner, neighbour) = (mesh.owner(), mesh.neighbour());
    let magnitudes = mesh.face_area_magnitudes();
    for f in 0..mesh.n_internal_faces() {
        let coefficient = gamma[f] * magnitudes[f] * mesh.non_orth_delta_coeffs()[f];
        m.upper[f] = coefficient;
        m.lower[f] = coefficient;
        m.diag[owner[f]] -= coefficient;
        m.diag[neighbour[f]] -= coefficient;
    }
    for (p, patch) in mesh.patches().iter().enumerate() {
        if matches!(patch.kind, PatchKind::Empty) {
            continue;
        }
        let coupling = mesh.cyclic(p);
        let condition = &field.boundary[p].condition;
        for i in 0..patch.size {
            let f = patch.start + i;
            let gamma_area = gamma[f] * magnitudes[f];
            match coupling {
                Some(c) => {
                    let coefficient = gamma_area * c.delta_coeffs[i];
                    m.internal_coeffs[p][i] = T::splat(-coefficient);
                    m.interface_coeffs[p][i] = coefficient;
                }
                None => {
                    let normal = mesh.face_areas()[f] / magnitudes[f];
                    let (_, _, gic, gbc) = condition.coefficients(
                        i,
                        field.values[owner[f]],
                        0.0,
                        mesh.delta_coeffs()[f],
                        &normal,
                    );
                    m.internal_coeffs[p][i] = gic * gamma_area;
                    m.boundary_coeffs[p][i] = gbc * (-gamma_area);
                }
            }
        }
    }
    if let (Some(scheme), true) = (correction, is_non_orthogonal(mesh)) {
        let owned;
        let grad: &[T::Grad] = match (scheme, gauss_linear) {
            (GradScheme::GaussLinear, Some(g)) => g,
            _ => {
                owned = fvc::grad(mesh, field, scheme);
                &owned
            }
        };
        let weights = mesh.weights();
        let mut correction = vec![T::zero(); mesh.n_faces()];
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
        m.face_flux_correction = Some(correction);
    }
    m
}

/// `Sp(coeff, ψ)`: the implicit source term `coeff ψ` (coeff per cell, per unit volume).
pub fn sp<T: FieldValue>(mesh: &Mesh, coeff: &[Real], field: &VolField<T>) -> FvMatrix<T> {
    let mut m = FvMatrix::new(mesh, &field.name);
    for c in 0..mesh.n_cells() {
        m.diag[c] = coeff[c] * mesh.cell_volumes()[c];
    }
    m
}

/// `Su(s)`: the explicit source term `s` (per cell, per unit volume) on the left-hand side.
pub fn su<T: FieldValue>(mesh: &Mesh, source: &[T], field: &VolField<T>) -> FvMatrix<T> {
    let mut m = FvMatrix::new(mesh, &field.name);
    for c in 0..mesh.n_cells() {
        m.source[c] = source[c] * (-mesh.cell_volumes()[c]);
    }
    m
}

/// Whether any boundary condition of `field` fixes its level (otherwise an elliptic equation
/// for it is singular and needs a reference value).
pub fn has_fixed_level<T: FieldValue>(field: &VolField<T>) -> bool {
    field.boundary.iter().any(|b| {
        matches!(
            b.condition,
            BoundaryCondition::FixedValue(_)
                | BoundaryCondition::FixedValues(_)
                | BoundaryCondition::NoSlip
                | BoundaryCondition::MovingWall(_)
                | BoundaryCondition::InletOutlet { .. }
        )
    })
}

/// `ddt(ρ ψ)` in conservative two-level (implicit Euler) form: `(ρ ψ − ρ⁰ ψ⁰) V / Δt`, with the
/// new coefficient `rho` and the old one `rho_old` per cell (for the porous gas: ε_f ρ and
/// ε_f⁰ ρ⁰, kg/m³). Summed over cells with a conservative flux, the content `Σ ρ ψ V` changes
/// exactly by the boundary fluxes and sources, even while ρ changes in time.
pub fn ddt_conservative<T: FieldValue>(
    mesh: &Mesh,
    rho: &[Real],
    rho_old: &[Real],
    field: &VolField<T>,
    dt: Real,
) -> FvMatrix<T> {
    let mut m = FvMatrix::new(mesh, &field.name);
    let volumes = mesh.cell_volumes();
    for c in 0..mesh.n_cells() {
        m.diag[c] = rho[c] * volumes[c] / dt;
        m.source[c] = field.old[c] * (rho_old[c] * volumes[c] / dt);
    }
    m
}
