//! OpenFOAM's `smoothSolver`: sweeps of a smoother until the normalised residual meets the
//! tolerance, the residual evaluated after every `sweeps` sweeps (`nSweeps`). The smoother is
//! symmetric Gauss–Seidel (`symGaussSeidel`): one sweep is a forward pass over the cells, each
//! cell solved for with the newest values of the others, then a backward pass. It needs no
//! symmetry of the matrix, only a diagonal that dominates (as the upwind-based transport
//! matrices of U, h, k, ϵ and the species have). Cyclic couplings (the system's interface
//! entries) are explicit within a sweep: they enter with the values at the start of the sweep,
//! as OpenFOAM's interfaces do.

use super::{LduSystem, LinearSolverParams, SolverWorkspace};
use crate::error::{CfdError, CfdResult};
use xdem_core::Real;

/// Residual growth over the initial residual that counts as divergence.
const DIVERGENCE_FACTOR: Real = 1e10;

/// The smoother of [`super::SolverKind::Smooth`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Smoother {
    /// Symmetric Gauss–Seidel (OpenFOAM's `symGaussSeidel`), the residual checked after every
    /// `sweeps` sweeps (OpenFOAM's `nSweeps`, at least 1; each sweep is a forward and a backward
    /// pass). Iterations count sweeps.
    SymmetricGaussSeidel {
        /// Sweeps between residual checks (≥ 1).
        sweeps: usize,
    },
}

impl Default for Smoother {
    /// Symmetric Gauss–Seidel with the residual checked after every sweep (`nSweeps 1`).
    fn default() -> Self {
        Smoother::SymmetricGaussSeidel { sweeps: 1 }
    }
}

impl Smoother {
    /// Sweeps between residual checks.
    pub fn sweeps(&self) -> usize {
        match *self {
            Smoother::SymmetricGaussSeidel { sweeps } => sweeps,
        }
    }
}

/// The matrix by rows: per cell the off-diagonal entries (column, coefficient) of the internal
/// faces, whatever the face order.
struct Rows {
    offsets: Vec<usize>,
    entries: Vec<(usize, Real)>,
}

impl Rows {
    fn new(system: &LduSystem<'_>) -> Self {
        let n = system.n();
        let mut offsets = vec![0usize; n + 1];
        for f in 0..system.upper.len() {
            offsets[system.owner[f] + 1] += 1;
            offsets[system.neighbour[f] + 1] += 1;
        }
        for c in 0..n {
            offsets[c + 1] += offsets[c];
        }
        let mut fill = offsets.clone();
        let mut entries = vec![(0usize, 0.0); offsets[n]];
        for f in 0..system.upper.len() {
            let (o, nb) = (system.owner[f], system.neighbour[f]);
            entries[fill[o]] = (nb, system.upper[f]);
            fill[o] += 1;
            entries[fill[nb]] = (o, system.lower[f]);
            fill[nb] += 1;
        }
        Rows { offsets, entries }
    }

    /// `x_c ← (b'_c − Σ_j a_cj x_j)/a_cc` with the newest `x`.
    #[inline]
    fn relax(&self, diag: &[Real], b_prime: &[Real], x: &mut [Real], c: usize) {
        let mut value = b_prime[c];
        for &(j, a) in &self.entries[self.offsets[c]..self.offsets[c + 1]] {
            value -= a * x[j];
        }
        x[c] = value / diag[c];
    }
}

/// `Σ|b − A x|` with `ax` as scratch.
fn residual_sum(system: &LduSystem<'_>, x: &[Real], b: &[Real], ax: &mut [Real]) -> Real {
    system.multiply(x, ax);
    b.iter().zip(ax.iter()).map(|(b, ax)| (b - ax).abs()).sum()
}

/// OpenFOAM's normalisation factor `Σ|Ax − A x̄| + Σ|b − A x̄| + 1e-20`; `ax` holds `A x`.
fn norm_factor(system: &LduSystem<'_>, x: &[Real], b: &[Real], ax: &[Real]) -> Real {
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

/// OpenFOAM's `smoothSolver` with `smoother`: rounds of `sweeps` sweeps until the normalised
/// residual is below `target` (and at least `min_iterations` sweeps are done). Returns
/// (sweeps, final normalised residual).
///
/// # Errors
/// [`CfdError::Core`] naming `sweeps` when it is 0; [`CfdError::NoConvergence`] when
/// `max_iterations` sweeps do not reach `target`; [`CfdError::Diverged`] on a non-finite or
/// exploding residual.
#[allow(clippy::too_many_arguments)]
pub fn solve(
    system: &LduSystem<'_>,
    x: &mut [Real],
    b: &[Real],
    smoother: Smoother,
    target: Real,
    params: &LinearSolverParams,
    workspace: &mut SolverWorkspace,
    field: &str,
) -> CfdResult<(usize, Real)> {
    let sweeps = smoother.sweeps();
    if sweeps == 0 {
        return Err(xdem_core::CoreError::invalid(
            "smoother sweeps",
            sweeps as Real,
            "at least 1 sweep between residual checks",
        )
        .into());
    }
    let n = system.n();
    let rows = Rows::new(system);
    let v = workspace.vectors(2, n);
    let [ax, b_prime] = v else {
        unreachable!("two work vectors requested")
    };
    system.multiply(x, ax);
    let norm = norm_factor(system, x, b, ax);
    let initial = b
        .iter()
        .zip(ax.iter())
        .map(|(b, ax)| (b - ax).abs())
        .sum::<Real>()
        / norm;
    let mut iterations = 0;
    let residual = loop {
        for _ in 0..sweeps {
            // Cyclic couplings with the values at the start of the sweep.
            b_prime.copy_from_slice(b);
            for &(row, col, a) in system.interfaces {
                b_prime[row] -= a * x[col];
            }
            for c in 0..n {
                rows.relax(system.diag, b_prime, x, c);
            }
            for c in (0..n).rev() {
                rows.relax(system.diag, b_prime, x, c);
            }
        }
        iterations += sweeps;
        let residual = residual_sum(system, x, b, ax) / norm;
        if !residual.is_finite() || residual > DIVERGENCE_FACTOR * initial.max(1e-300) {
            return Err(CfdError::Diverged {
                field: field.to_string(),
                iteration: iterations,
                residual,
            });
        }
        let converged = residual < target && iterations >= params.min_iterations;
        if converged || iterations >= params.max_iterations {
            break residual;
        }
    };
    if residual >= target {
        return Err(CfdError::NoConvergence {
            field: field.to_string(),
            iterations,
            residual,
        });
    }
    Ok((iterations, residual))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linear::{self, SolverKind};

    /// A periodic chain of `n` cells (face i joins i and i+1, the last cell joined to the first
    /// by a cyclic coupling) with convection-diffusion coefficients: upwind with flux `phi`,
    /// diffusion `gamma`, a time term `a0` on the diagonal. Asymmetric for `phi` ≠ 0.
    fn chain(n: usize, phi: Real, gamma: Real, a0: Real) -> (Vec<Real>, Vec<Real>, Vec<Real>) {
        let faces = n - 1;
        let upper = vec![-gamma; faces];
        let lower = vec![-gamma - phi; faces];
        let diag = vec![a0 + 2.0 * gamma + phi; n];
        (diag, upper, lower)
    }

    fn solve_with(kind: SolverKind, cyclic: bool, tolerance: Real) -> CfdResult<Vec<Real>> {
        let n = 30;
        let (phi, gamma, a0) = (2.0, 0.5, 0.3);
        let (diag, upper, lower) = chain(n, phi, gamma, a0);
        let owner: Vec<usize> = (0..n - 1).collect();
        let neighbour: Vec<usize> = (1..n).collect();
        // Across the cyclic face (n−1 → 0): the first cell receives from the last upwind.
        let interfaces = if cyclic {
            vec![(0, n - 1, -gamma - phi), (n - 1, 0, -gamma)]
        } else {
            Vec::new()
        };
        let system = LduSystem {
            diag: &diag,
            upper: &upper,
            lower: &lower,
            owner: &owner,
            neighbour: &neighbour,
            interfaces: &interfaces,
        };
        let b: Vec<Real> = (0..n)
            .map(|i| 1.0 + (i as Real * 0.7).sin() + a0 * 0.25)
            .collect();
        let mut x = vec![0.0; n];
        let params = LinearSolverParams {
            kind,
            tolerance,
            rel_tol: 0.0,
            max_iterations: 1000,
            ..LinearSolverParams::default()
        };
        let mut workspace = SolverWorkspace::default();
        linear::solve(&system, &mut x, &b, &params, &mut workspace, "T")?;
        Ok(x)
    }

    fn max_difference(a: &[Real], b: &[Real]) -> Real {
        a.iter()
            .zip(b)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, Real::max)
    }

    /// The smoothed solution must be the direct (LU) one, on an asymmetric system with and
    /// without a cyclic coupling, and with the residual checked every 1 or 3 sweeps.
    #[test]
    fn symmetric_gauss_seidel_agrees_with_the_direct_solver() {
        for cyclic in [false, true] {
            let direct = solve_with(SolverKind::Direct, cyclic, 1e-14).unwrap();
            for sweeps in [1, 3] {
                let smooth = solve_with(
                    SolverKind::Smooth(Smoother::SymmetricGaussSeidel { sweeps }),
                    cyclic,
                    1e-13,
                )
                .unwrap();
                let diff = max_difference(&smooth, &direct);
                assert!(diff < 1e-10, "cyclic {cyclic}, sweeps {sweeps}: {diff:e}");
            }
        }
    }

    /// On a matrix whose rows are not diagonally dominant (a negative time term) Gauss–Seidel
    /// diverges: the error says so for the field; with too few sweeps allowed it does not
    /// converge; 0 sweeps between checks is refused by name.
    #[test]
    fn failures_are_reported_with_the_field_and_the_value() {
        let n = 30;
        let (diag, upper, lower) = chain(n, 0.0, 1.0, -1.9);
        let owner: Vec<usize> = (0..n - 1).collect();
        let neighbour: Vec<usize> = (1..n).collect();
        let system = LduSystem {
            diag: &diag,
            upper: &upper,
            lower: &lower,
            owner: &owner,
            neighbour: &neighbour,
            interfaces: &[],
        };
        let b = vec![1.0; n];
        let mut workspace = SolverWorkspace::default();
        let params = |sweeps, max_iterations| LinearSolverParams {
            kind: SolverKind::Smooth(Smoother::SymmetricGaussSeidel { sweeps }),
            tolerance: 1e-12,
            rel_tol: 0.0,
            max_iterations,
            ..LinearSolverParams::default()
        };
        let mut x = vec![0.0; n];
        let error =
            linear::solve(&system, &mut x, &b, &params(1, 1000), &mut workspace, "k").unwrap_err();
        assert!(
            matches!(&error, CfdError::Diverged { field, .. } if field == "k"),
            "{error}"
        );
        let (diag, upper, lower) = chain(n, 1.0, 1.0, 0.01);
        let slow = LduSystem {
            diag: &diag,
            upper: &upper,
            lower: &lower,
            ..system
        };
        let mut x = vec![0.0; n];
        let error =
            linear::solve(&slow, &mut x, &b, &params(1, 2), &mut workspace, "h").unwrap_err();
        assert!(
            matches!(&error, CfdError::NoConvergence { field, iterations: 2, .. } if field == "h"),
            "{error}"
        );
        let mut x = vec![0.0; n];
        let error =
            linear::solve(&slow, &mut x, &b, &params(0, 10), &mut workspace, "h").unwrap_err();
        let message = error.to_string();
        assert!(
            message.contains("smoother sweeps") && message.contains('0'),
            "{message}"
        );
    }
}
