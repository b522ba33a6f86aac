//! Preconditioned Krylov solvers on face-addressed matrices.
//!
//! Each loop (PCG, BiCGStab) is written once, generic over a `Coupling`: the serial one adds
//! nothing to the compact product and sums locally (the kernels and bits of before); the
//! decomposed one ([`crate::parallel::linear`]) adds the processor-interface terms after a
//! halo update and makes every sum global, in rank order.

use super::compact::{CompactOperator, empty_sum};
use super::gamg::{Cycle, Hierarchy};
use super::{LduSystem, LinearSolverParams, Preconditioner, SolverWorkspace};
use crate::error::{CfdError, CfdResult};
use xdem_core::Real;

/// Residual growth over the initial residual that counts as divergence.
const DIVERGENCE_FACTOR: Real = 1e10;

fn dot(a: &[Real], b: &[Real]) -> Real {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn sum_abs(a: &[Real]) -> Real {
    a.iter().map(|x| x.abs()).sum()
}

/// OpenFOAM's normalisation factor `Σ|Ax − A x̄| + Σ|b − A x̄| + 1e-20`; `ax` holds `A x`.
pub(super) fn norm_factor(system: &LduSystem<'_>, x: &[Real], b: &[Real], ax: &[Real]) -> Real {
    let n = system.n();
    let mean = x.iter().sum::<Real>() / n.max(1) as Real;
    let mut row_sum = system.diag.to_vec();
    for f in 0..system.upper.len() {
        row_sum[system.owner[f]] += system.upper[f];
        row_sum[system.neighbour[f]] += system.lower[f];
    }
    for &(row, _, a) in system.interfaces {
        row_sum[row] += a;
    }
    let mut norm = 1e-20;
    for i in 0..n {
        let reference = row_sum[i] * mean;
        norm += (ax[i] - reference).abs() + (b[i] - reference).abs();
    }
    norm
}

/// Reciprocal diagonal of the preconditioner: DIC (symmetric) or DILU, or 1/diag for Jacobi;
/// for the incomplete factorisation also the sweep coefficients `r_diag[n]·lower` (forward)
/// and `r_diag[o]·upper` (backward) per face: the first product of each sweep's
/// `r_diag · a · w`, which it evaluates left to right, so precomputing it keeps the bits.
fn factorise(
    system: &LduSystem<'_>,
    op: &CompactOperator,
    preconditioner: Preconditioner,
    r_diag: &mut [Real],
    sweeps: &mut Sweeps,
) {
    r_diag.copy_from_slice(system.diag);
    let incomplete = preconditioner == Preconditioner::Incomplete;
    let faces = || {
        op.owner
            .iter()
            .zip(&op.neighbour)
            .zip(system.upper.iter().zip(system.lower))
    };
    if incomplete {
        for ((&o, &n), (&u, &l)) in faces() {
            r_diag[n as usize] -= u * l / r_diag[o as usize];
        }
    }
    for d in r_diag.iter_mut() {
        *d = 1.0 / *d;
    }
    if incomplete {
        sweeps.forward.clear();
        sweeps
            .forward
            .extend(faces().map(|((&o, &n), (_, &l))| SweepFace {
                from: o,
                to: n,
                a: r_diag[n as usize] * l,
            }));
        sweeps.backward.clear();
        sweeps
            .backward
            .extend(faces().map(|((&o, &n), (&u, _))| SweepFace {
                from: n,
                to: o,
                a: r_diag[o as usize] * u,
            }));
    }
}

/// `w = M⁻¹ r`.
fn precondition(
    preconditioner: Preconditioner,
    r_diag: &[Real],
    sweeps: &Sweeps,
    r: &[Real],
    w: &mut [Real],
) {
    match preconditioner {
        // GAMG is applied by the solvers with its hierarchy (see `apply`), never here.
        Preconditioner::None | Preconditioner::Gamg => w.copy_from_slice(r),
        Preconditioner::Jacobi => {
            for (w, (&d, &r)) in w.iter_mut().zip(r_diag.iter().zip(r)) {
                *w = d * r;
            }
        }
        Preconditioner::Incomplete => {
            for (w, (&d, &r)) in w.iter_mut().zip(r_diag.iter().zip(r)) {
                *w = d * r;
            }
            for face in &sweeps.forward {
                w[face.to as usize] -= face.a * w[face.from as usize];
            }
            for face in sweeps.backward.iter().rev() {
                w[face.to as usize] -= face.a * w[face.from as usize];
            }
        }
    }
}

/// `w = M⁻¹ r` with the hierarchy when the preconditioner is GAMG, else [`precondition`].
#[allow(clippy::too_many_arguments)]
fn apply(
    preconditioner: Preconditioner,
    r_diag: &[Real],
    sweeps: &Sweeps,
    hierarchy: &mut Option<&mut Hierarchy>,
    params: &LinearSolverParams,
    r: &[Real],
    w: &mut [Real],
) {
    match hierarchy {
        Some(h) => h.precondition(&params.gamg, r, w),
        None => precondition(preconditioner, r_diag, sweeps, r, w),
    }
}

/// Per-face coefficients of the incomplete factorisation's sweeps (see [`factorise`]).
#[derive(Debug, Default)]
pub(super) struct Sweeps {
    /// Per face in face order: `w[n] −= r_diag[n]·lower · w[o]`.
    forward: Vec<SweepFace>,
    /// Per face in face order (applied backwards): `w[o] −= r_diag[o]·upper · w[n]`.
    backward: Vec<SweepFace>,
}

/// One face's step of a sweep, `w[to] −= a · w[from]`, its indices and coefficient side by
/// side (one stream per sweep).
#[derive(Debug, Clone, Copy)]
struct SweepFace {
    from: u32,
    to: u32,
    a: Real,
}

/// Where a solve starts when [`super::solve`] has already evaluated the initial residual:
/// the first work vector holds `A x`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Start {
    /// Normalisation factor.
    pub(crate) norm: Real,
    /// Normalised initial residual.
    pub(crate) initial: Real,
}

/// What a Krylov solve borrows from its workspace.
struct Parts<'w> {
    v: &'w mut [Vec<Real>],
    hierarchy: Option<&'w mut Hierarchy>,
    op: &'w CompactOperator,
    sweeps: &'w mut Sweeps,
}

/// The work vectors, the compact operator of `system` (prepared here unless `start` says
/// [`super::solve`] did) and the GAMG hierarchy made ready for `system` if it preconditions.
fn parts<'w>(
    workspace: &'w mut SolverWorkspace,
    count: usize,
    system: &LduSystem<'_>,
    preconditioner: Preconditioner,
    params: &LinearSolverParams,
    field: &str,
    start: Option<Start>,
) -> CfdResult<Parts<'w>> {
    let n = system.n();
    let SolverWorkspace {
        gamg,
        vectors,
        compact,
        sweeps,
        ..
    } = workspace;
    if start.is_none() {
        compact.prepare(system)?;
    }
    let hierarchy = if preconditioner == Preconditioner::Gamg {
        let h = gamg.get_or_insert_with(Hierarchy::default);
        h.prepare(system, &params.gamg, field)?;
        Some(h)
    } else {
        None
    };
    while vectors.len() < count {
        vectors.push(Vec::new());
    }
    for v in vectors.iter_mut() {
        v.resize(n, 0.0);
    }
    Ok(Parts {
        v: &mut vectors[..count],
        hierarchy,
        op: compact,
        sweeps,
    })
}

/// `r = b − A x` into `r`, the normalisation factor and the normalised initial residual:
/// from `start` (`r` holds `A x`) or evaluated here (`ax` is scratch).
fn initial_residual(
    op: &CompactOperator,
    system: &LduSystem<'_>,
    x: &[Real],
    b: &[Real],
    r: &mut [Real],
    ax: &mut [Real],
    start: Option<Start>,
) -> (Real, Real) {
    match start {
        Some(start) => {
            for (r, &b) in r.iter_mut().zip(b) {
                *r = b - *r;
            }
            (start.norm, start.initial)
        }
        None => {
            let (_, norm) = op.residual_and_norm(system.diag, x, b, ax);
            for (r, (&b, &ax)) in r.iter_mut().zip(b.iter().zip(ax.iter())) {
                *r = b - ax;
            }
            (norm, sum_abs(r) / norm)
        }
    }
}

pub(super) fn check(field: &str, iteration: usize, residual: Real, initial: Real) -> CfdResult<()> {
    if !residual.is_finite() || residual > DIVERGENCE_FACTOR * initial.max(1e-300) {
        return Err(CfdError::Diverged {
            field: field.to_string(),
            iteration,
            residual,
        });
    }
    Ok(())
}

/// What the Krylov loops do differently on a decomposed system: the terms of the product that
/// couple to other ranks' cells, the global sums, and the agreement on a local failure. The
/// loops are generic over it and monomorphised, so the serial path ([`Serial`]) compiles to the
/// loops it always had (its sums are the partials, its agreement the outcome itself).
pub(crate) trait Coupling {
    /// Whether the product has terms beyond the local block; when false the local product is
    /// fused with the dot products that follow it (the serial kernels).
    const COUPLED: bool;

    /// Adds to `out` (= the local block's `A x`) the terms that couple to other ranks' cells.
    ///
    /// # Errors
    /// Whatever the halo update reports.
    fn add_coupled(&mut self, x: &[Real], out: &mut [Real]) -> CfdResult<()>;

    /// Adds the coupling coefficients to each row's sum (OpenFOAM's `sumA` over the full row).
    fn add_row_sums(&self, row_sum: &mut [Real]);

    /// Whether this rank's partial of the normalisation factor carries its `1e-20` (exactly one
    /// rank does, so that one rank's sum is the serial one bit for bit).
    fn carries_norm_floor(&self) -> bool;

    /// The global sums of `K` per-rank partials, the ranks' partials added in rank order.
    ///
    /// # Errors
    /// [`CfdError::Comm`] if the reduction fails.
    fn sums<const K: usize>(&self, partials: [Real; K]) -> CfdResult<[Real; K]>;

    /// `local` if every rank succeeded; else the failing rank keeps its own error and the
    /// others return [`CfdError::Comm`] naming the lowest failing rank.
    ///
    /// # Errors
    /// As above.
    fn agree<T>(&self, local: CfdResult<T>) -> CfdResult<T>;
}

/// One undecomposed system: no coupling, every sum is the local one.
pub(crate) struct Serial;

impl Coupling for Serial {
    const COUPLED: bool = false;

    #[inline(always)]
    fn add_coupled(&mut self, _: &[Real], _: &mut [Real]) -> CfdResult<()> {
        Ok(())
    }

    fn add_row_sums(&self, _: &mut [Real]) {}

    fn carries_norm_floor(&self) -> bool {
        true
    }

    #[inline(always)]
    fn sums<const K: usize>(&self, partials: [Real; K]) -> CfdResult<[Real; K]> {
        Ok(partials)
    }

    #[inline(always)]
    fn agree<T>(&self, local: CfdResult<T>) -> CfdResult<T> {
        local
    }
}

/// `out = A x`, then `each(i, out_i)` for every row in increasing `i`: fused into the compact
/// product's pass when there is no coupling, else a pass after the coupling terms.
#[inline(always)]
fn product<C: Coupling>(
    op: &CompactOperator,
    coupling: &mut C,
    diag: &[Real],
    x: &[Real],
    out: &mut [Real],
    mut each: impl FnMut(usize, Real),
) -> CfdResult<()> {
    if C::COUPLED {
        op.multiply(diag, x, out);
        coupling.add_coupled(x, out)?;
        for (i, &o) in out.iter().enumerate() {
            each(i, o);
        }
    } else {
        op.multiply_then(diag, x, out, each);
    }
    Ok(())
}

/// Makes the workspace's compact operator hold `system` (before [`coupled_start`]).
///
/// # Errors
/// As [`CompactOperator::prepare`].
pub(crate) fn prepare_operator(
    workspace: &mut SolverWorkspace,
    system: &LduSystem<'_>,
) -> CfdResult<()> {
    workspace.compact.prepare(system)
}

/// Adds a successful coupled solve's iterations to the workspace's count
/// ([`SolverWorkspace::total_iterations`]).
pub(crate) fn record_iterations(workspace: &mut SolverWorkspace, iterations: usize) {
    workspace.iterations += iterations;
}

/// The start of a coupled solve, as [`super::solve`] evaluates it for a serial one: `A x` into
/// the first work vector, OpenFOAM's normalisation factor with the global mean of `x` and the
/// full rows' sums, the normalised initial residual, all sums global. On one rank without
/// coupling terms, the bits of [`super::solve`]'s start (same terms in the same order). The
/// operator must be prepared ([`prepare_operator`]).
///
/// # Errors
/// What the coupling reports.
pub(crate) fn coupled_start<C: Coupling>(
    system: &LduSystem<'_>,
    coupling: &mut C,
    x: &[Real],
    b: &[Real],
    workspace: &mut SolverWorkspace,
) -> CfdResult<Start> {
    let n = system.n();
    workspace.vectors(1, n);
    let SolverWorkspace {
        compact: op,
        vectors,
        ..
    } = workspace;
    let ax = &mut vectors[0];
    op.multiply(system.diag, x, ax);
    coupling.add_coupled(x, ax)?;
    let [x_sum, cells] = coupling.sums([x.iter().sum::<Real>(), n as Real])?;
    let mean = x_sum / cells.max(1.0);
    // Row sums in the product's order of terms: faces in face order, then the interfaces.
    let mut row_sum = system.diag.to_vec();
    for f in 0..system.upper.len() {
        row_sum[system.owner[f]] += system.upper[f];
        row_sum[system.neighbour[f]] += system.lower[f];
    }
    for &(row, _, a) in system.interfaces {
        row_sum[row] += a;
    }
    coupling.add_row_sums(&mut row_sum);
    let mut residual = empty_sum();
    let mut norm = if coupling.carries_norm_floor() {
        1e-20
    } else {
        empty_sum()
    };
    for ((&axi, &bi), &rs) in ax.iter().zip(b).zip(&row_sum) {
        residual += (bi - axi).abs();
        let ax_mean = rs * mean;
        norm += (axi - ax_mean).abs() + (bi - ax_mean).abs();
    }
    let [residual, norm] = coupling.sums([residual, norm])?;
    Ok(Start {
        norm,
        initial: residual / norm,
    })
}

/// Preconditioned conjugate gradients. Returns (iterations, final normalised residual).
#[allow(clippy::too_many_arguments)]
pub fn pcg(
    system: &LduSystem<'_>,
    x: &mut [Real],
    b: &[Real],
    preconditioner: Preconditioner,
    target: Real,
    params: &LinearSolverParams,
    workspace: &mut SolverWorkspace,
    field: &str,
) -> CfdResult<(usize, Real)> {
    pcg_from(
        system,
        x,
        b,
        preconditioner,
        target,
        params,
        workspace,
        field,
        None,
    )
}

/// [`pcg`], from `start` if [`super::solve`] evaluated the initial residual.
#[allow(clippy::too_many_arguments)]
pub(super) fn pcg_from(
    system: &LduSystem<'_>,
    x: &mut [Real],
    b: &[Real],
    preconditioner: Preconditioner,
    target: Real,
    params: &LinearSolverParams,
    workspace: &mut SolverWorkspace,
    field: &str,
    start: Option<Start>,
) -> CfdResult<(usize, Real)> {
    pcg_with(
        system,
        &mut Serial,
        x,
        b,
        preconditioner,
        target,
        params,
        workspace,
        field,
        start,
    )
}

/// The one PCG loop, generic over the coupling (see [`Coupling`]): serial from
/// [`pcg_from`], decomposed from `parallel::linear` (with the start `coupled_start` evaluated).
#[allow(clippy::too_many_arguments)]
pub(crate) fn pcg_with<C: Coupling>(
    system: &LduSystem<'_>,
    coupling: &mut C,
    x: &mut [Real],
    b: &[Real],
    preconditioner: Preconditioner,
    target: Real,
    params: &LinearSolverParams,
    workspace: &mut SolverWorkspace,
    field: &str,
    start: Option<Start>,
) -> CfdResult<(usize, Real)> {
    let n = system.n();
    let Parts {
        v,
        mut hierarchy,
        op,
        sweeps,
    } = coupling.agree(parts(
        workspace,
        5,
        system,
        preconditioner,
        params,
        field,
        start,
    ))?;
    let (r, rest) = v.split_first_mut().expect("5 vectors");
    let (z, rest) = rest.split_first_mut().expect("4 vectors");
    let (p, rest) = rest.split_first_mut().expect("3 vectors");
    let (q, rest) = rest.split_first_mut().expect("2 vectors");
    let r_diag = &mut rest[0];
    let (norm, initial) = initial_residual(op, system, x, b, r, q, start);
    let mut residual = initial;
    if hierarchy.is_none() {
        factorise(system, op, preconditioner, r_diag, sweeps);
    }
    // The K-cycle is not a linear operator: its CG takes the flexible step (Notay, SIAM J.
    // Sci. Comput. 22 (2000) 1444), β = −z·q_old / p_old·q_old, which keeps the new direction
    // A-orthogonal to the last one; for a fixed preconditioner it equals PCG's ρ/ρ_old.
    let flexible = hierarchy.is_some() && params.gamg.cycle == Cycle::K;
    let mut rho_old = 1.0;
    let mut pq_old = 1.0;
    let mut iteration = 0;
    while iteration < params.max_iterations
        && (residual >= target || iteration < params.min_iterations)
    {
        apply(preconditioner, r_diag, sweeps, &mut hierarchy, params, r, z);
        let (rho, beta) = if flexible && iteration > 0 {
            let [rho, zq] = coupling.sums([dot(r, z), dot(z, q)])?;
            (rho, -zq / pq_old)
        } else {
            let [rho] = coupling.sums([dot(r, z)])?;
            (rho, rho / rho_old)
        };
        if iteration == 0 {
            p.copy_from_slice(z);
        } else {
            for (p, &z) in p.iter_mut().zip(z.iter()) {
                *p = z + beta * *p;
            }
        }
        // q = A p with p·q summed left to right in the same pass.
        let mut pq = empty_sum();
        product(op, coupling, system.diag, p, q, |i, qi| pq += p[i] * qi)?;
        let [pq] = coupling.sums([pq])?;
        if pq.abs() < 1e-300 {
            break;
        }
        let alpha = rho / pq;
        // x += α p, r −= α q and Σ|r| in one pass.
        let mut sum = empty_sum();
        for ((x, r), (&p, &q)) in x.iter_mut().zip(r.iter_mut()).zip(p.iter().zip(q.iter())) {
            *x += alpha * p;
            *r -= alpha * q;
            sum += r.abs();
        }
        let [sum] = coupling.sums([sum])?;
        rho_old = rho;
        pq_old = pq;
        iteration += 1;
        residual = sum / norm;
        check(field, iteration, residual, initial)?;
    }
    debug_assert_eq!(x.len(), n);
    if residual >= target && iteration >= params.max_iterations {
        return Err(CfdError::NoConvergence {
            field: field.to_string(),
            iterations: iteration,
            residual,
        });
    }
    Ok((iteration, residual))
}

/// Preconditioned BiCGStab. Returns (iterations, final normalised residual).
#[allow(clippy::too_many_arguments)]
pub fn pbicgstab(
    system: &LduSystem<'_>,
    x: &mut [Real],
    b: &[Real],
    preconditioner: Preconditioner,
    target: Real,
    params: &LinearSolverParams,
    workspace: &mut SolverWorkspace,
    field: &str,
) -> CfdResult<(usize, Real)> {
    pbicgstab_from(
        system,
        x,
        b,
        preconditioner,
        target,
        params,
        workspace,
        field,
        None,
    )
}

/// [`pbicgstab`], from `start` if [`super::solve`] evaluated the initial residual.
#[allow(clippy::too_many_arguments)]
pub(super) fn pbicgstab_from(
    system: &LduSystem<'_>,
    x: &mut [Real],
    b: &[Real],
    preconditioner: Preconditioner,
    target: Real,
    params: &LinearSolverParams,
    workspace: &mut SolverWorkspace,
    field: &str,
    start: Option<Start>,
) -> CfdResult<(usize, Real)> {
    pbicgstab_with(
        system,
        &mut Serial,
        x,
        b,
        preconditioner,
        target,
        params,
        workspace,
        field,
        start,
    )
}

/// The one BiCGStab loop, generic over the coupling (see [`Coupling`]): serial from
/// [`pbicgstab_from`], decomposed from `parallel::linear`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn pbicgstab_with<C: Coupling>(
    system: &LduSystem<'_>,
    coupling: &mut C,
    x: &mut [Real],
    b: &[Real],
    preconditioner: Preconditioner,
    target: Real,
    params: &LinearSolverParams,
    workspace: &mut SolverWorkspace,
    field: &str,
    start: Option<Start>,
) -> CfdResult<(usize, Real)> {
    let Parts {
        v,
        mut hierarchy,
        op,
        sweeps,
    } = coupling.agree(parts(
        workspace,
        9,
        system,
        preconditioner,
        params,
        field,
        start,
    ))?;
    let [r, r0, p, vv, y, s, z, t, r_diag] = v else {
        unreachable!("nine work vectors requested")
    };
    let (norm, initial) = initial_residual(op, system, x, b, r, t, start);
    r0.copy_from_slice(r);
    p.iter_mut().for_each(|e| *e = 0.0);
    vv.iter_mut().for_each(|e| *e = 0.0);
    let mut residual = initial;
    if hierarchy.is_none() {
        factorise(system, op, preconditioner, r_diag, sweeps);
    }
    let (mut rho, mut alpha, mut omega) = (1.0, 1.0, 1.0);
    // r0·r of the current r when the last update summed it in its pass.
    let mut r0_r: Option<Real> = None;
    let mut iteration = 0;
    while iteration < params.max_iterations
        && (residual >= target || iteration < params.min_iterations)
    {
        let rho_new = match r0_r.take() {
            Some(rho_new) => rho_new,
            None => coupling.sums([dot(r0, r)])?[0],
        };
        if rho_new.abs() < 1e-300 {
            // Breakdown: restart the shadow residual.
            r0.copy_from_slice(r);
            p.iter_mut().for_each(|e| *e = 0.0);
            vv.iter_mut().for_each(|e| *e = 0.0);
            rho = 1.0;
            alpha = 1.0;
            omega = 1.0;
            if coupling.sums([dot(r0, r)])?[0].abs() < 1e-300 {
                break;
            }
            continue;
        }
        let beta = (rho_new / rho) * (alpha / omega);
        for (p, (&r, &vv)) in p.iter_mut().zip(r.iter().zip(vv.iter())) {
            *p = r + beta * (*p - omega * vv);
        }
        apply(preconditioner, r_diag, sweeps, &mut hierarchy, params, p, y);
        // vv = A y with r0·vv in the same pass.
        let mut r0v = empty_sum();
        product(op, coupling, system.diag, y, vv, |i, vi| r0v += r0[i] * vi)?;
        let [r0v] = coupling.sums([r0v])?;
        if r0v.abs() < 1e-300 {
            break;
        }
        alpha = rho_new / r0v;
        let mut sum = empty_sum();
        for (s, (&r, &vv)) in s.iter_mut().zip(r.iter().zip(vv.iter())) {
            *s = r - alpha * vv;
            sum += s.abs();
        }
        let [sum] = coupling.sums([sum])?;
        iteration += 1;
        let s_residual = sum / norm;
        if s_residual < target && iteration >= params.min_iterations {
            for (x, &y) in x.iter_mut().zip(y.iter()) {
                *x += alpha * y;
            }
            residual = s_residual;
            break;
        }
        apply(preconditioner, r_diag, sweeps, &mut hierarchy, params, s, z);
        // t = A z with t·t and t·s in the same pass.
        let (mut tt, mut ts) = (empty_sum(), empty_sum());
        product(op, coupling, system.diag, z, t, |i, ti| {
            tt += ti * ti;
            ts += ti * s[i];
        })?;
        let [tt, ts] = coupling.sums([tt, ts])?;
        omega = if tt > 0.0 { ts / tt } else { 0.0 };
        // x += α y + ω z, r = s − ω t, Σ|r| and the next r0·r in one pass.
        let (mut sum, mut next_r0_r) = (empty_sum(), empty_sum());
        for (((x, r), &r0), ((&y, &z), (&s, &t))) in x
            .iter_mut()
            .zip(r.iter_mut())
            .zip(r0.iter())
            .zip(y.iter().zip(z.iter()).zip(s.iter().zip(t.iter())))
        {
            *x += alpha * y + omega * z;
            *r = s - omega * t;
            sum += r.abs();
            next_r0_r += r0 * *r;
        }
        let [sum, next_r0_r] = coupling.sums([sum, next_r0_r])?;
        r0_r = Some(next_r0_r);
        rho = rho_new;
        residual = sum / norm;
        check(field, iteration, residual, initial)?;
        if omega == 0.0 {
            break;
        }
    }
    if residual >= target && iteration >= params.max_iterations {
        return Err(CfdError::NoConvergence {
            field: field.to_string(),
            iterations: iteration,
            residual,
        });
    }
    Ok((iteration, residual))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The incomplete factorisation and its two sweeps as the face loops on `usize` addressing
    /// computed them before the compact kernels (the reference the bits must match).
    fn face_loop_reference(system: &LduSystem<'_>, r: &[Real]) -> Vec<Real> {
        let mut r_diag = system.diag.to_vec();
        for f in 0..system.upper.len() {
            let (o, n) = (system.owner[f], system.neighbour[f]);
            r_diag[n] -= system.upper[f] * system.lower[f] / r_diag[o];
        }
        for d in r_diag.iter_mut() {
            *d = 1.0 / *d;
        }
        let mut w: Vec<Real> = r_diag.iter().zip(r).map(|(d, r)| d * r).collect();
        for f in 0..system.upper.len() {
            let (o, n) = (system.owner[f], system.neighbour[f]);
            w[n] -= r_diag[n] * system.lower[f] * w[o];
        }
        for f in (0..system.upper.len()).rev() {
            let (o, n) = (system.owner[f], system.neighbour[f]);
            w[o] -= r_diag[o] * system.upper[f] * w[n];
        }
        w
    }

    /// (diag, upper, lower, owner, neighbour, r): faces between random cells in random order.
    type Parts = (
        Vec<Real>,
        Vec<Real>,
        Vec<Real>,
        Vec<usize>,
        Vec<usize>,
        Vec<Real>,
    );

    fn parts() -> impl Strategy<Value = Parts> {
        (2usize..40).prop_flat_map(|n| {
            (
                proptest::collection::vec(4.0..8.0f64, n),
                proptest::collection::vec((0..n, 0..n, -1.0..0.0f64, -1.0..0.0f64), 0..120),
                proptest::collection::vec(-1.0..1.0f64, n),
            )
                .prop_map(|(diag, faces, r)| {
                    (
                        diag,
                        faces.iter().map(|f| f.2).collect(),
                        faces.iter().map(|f| f.3).collect(),
                        faces.iter().map(|f| f.0).collect(),
                        faces.iter().map(|f| f.1).collect(),
                        r,
                    )
                })
        })
    }

    fn bits(v: &[Real]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    proptest! {
        /// DIC/DILU on the compact addressing (u32 indices, the sweep coefficients
        /// `r_diag·a` precomputed) gives the bits of the face loops it replaces; Jacobi gives
        /// `r / diag`'s bits as `(1 / diag) · r`.
        #[test]
        fn preconditioners_keep_the_bits(p in parts()) {
            let (diag, upper, lower, owner, neighbour, r) = &p;
            let system = LduSystem {
                diag, upper, lower, owner, neighbour, interfaces: &[(0, 1, -0.5)],
            };
            let mut op = CompactOperator::default();
            op.prepare(&system).unwrap();
            let n = system.n();
            let (mut r_diag, mut w) = (vec![0.0; n], vec![0.0; n]);
            let mut sweeps = Sweeps::default();
            factorise(&system, &op, Preconditioner::Incomplete, &mut r_diag, &mut sweeps);
            precondition(Preconditioner::Incomplete, &r_diag, &sweeps, r, &mut w);
            prop_assert_eq!(bits(&face_loop_reference(&system, r)), bits(&w));
            factorise(&system, &op, Preconditioner::Jacobi, &mut r_diag, &mut sweeps);
            precondition(Preconditioner::Jacobi, &r_diag, &sweeps, r, &mut w);
            let jacobi: Vec<Real> = diag.iter().zip(r).map(|(d, r)| (1.0 / d) * r).collect();
            prop_assert_eq!(bits(&jacobi), bits(&w));
        }
    }
}
