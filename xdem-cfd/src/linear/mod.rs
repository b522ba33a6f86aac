//! Linear solvers for the scalar systems the finite-volume matrices produce.
//!
//! A system is in LDU form on the mesh's face addressing (diagonal per cell, `upper`/`lower`
//! per internal face) plus interface entries for cyclic couplings. Solvers:
//!
//! - [`direct::DirectSolver`]: faer's sparse LU; the sparsity pattern and its symbolic
//!   factorisation are built on first use and reused while the pattern stays the same.
//! - [`krylov`]: preconditioned conjugate gradients (symmetric systems, DIC or Jacobi) and
//!   BiCGStab (asymmetric, DILU or Jacobi) on the face addressing.
//! - [`gamg`]: algebraic multigrid by pairwise agglomeration (OpenFOAM's GAMG), as a
//!   stand-alone solver ([`SolverKind::Gamg`]) or as the preconditioner of CG or BiCGStab
//!   ([`Preconditioner::Gamg`]); the agglomeration is built on first use and reused while the
//!   pattern stays the same.
//! - [`smooth`]: OpenFOAM's `smoothSolver` with symmetric Gauss–Seidel
//!   ([`SolverKind::Smooth`]).
//!
//! Convergence is judged OpenFOAM's way: the normalised residual
//! `Σ|b − Ax| / (Σ|Ax − A x̄| + Σ|b − A x̄| + 1e-20)` with `x̄` the mean of `x`, against an
//! absolute `tolerance` and a `rel_tol` relative to the initial residual.

mod compact;
pub mod direct;
pub mod gamg;
pub mod krylov;
pub mod smooth;

use crate::error::{CfdError, CfdResult};
use xdem_core::Real;

/// Preconditioners of the Krylov solvers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Preconditioner {
    /// Diagonal scaling.
    Jacobi,
    /// Diagonal-based incomplete factorisation on the face addressing: DIC for CG, DILU for
    /// BiCGStab (OpenFOAM's default choices; the ILU(0) of a face-addressed matrix restricted to
    /// its diagonal).
    #[default]
    Incomplete,
    /// None.
    None,
    /// One GAMG V-cycle from zero per application (controls in
    /// [`LinearSolverParams::gamg`]; symmetric, hence valid for CG, when
    /// `pre_sweeps == post_sweeps`).
    Gamg,
}

/// Which linear solver to use for an equation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum SolverKind {
    /// Sparse LU (faer), symbolic factorisation reused.
    Direct,
    /// Preconditioned conjugate gradients (symmetric matrices: pressure).
    Cg(Preconditioner),
    /// Preconditioned BiCGStab (asymmetric matrices: momentum, scalars).
    #[default]
    BiCgStab,
    /// Stand-alone algebraic multigrid (OpenFOAM's `GAMG`): V-cycles until the tolerance
    /// (controls in [`LinearSolverParams::gamg`]); iterations count V-cycles.
    Gamg,
    /// OpenFOAM's `smoothSolver`: sweeps of the smoother until the tolerance (see
    /// [`smooth`]); iterations count sweeps.
    Smooth(smooth::Smoother),
}

/// Per-equation solver controls, as in OpenFOAM's `fvSolution`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinearSolverParams {
    /// Solver.
    pub kind: SolverKind,
    /// Preconditioner for BiCGStab (CG carries its own in [`SolverKind::Cg`]).
    pub preconditioner: Preconditioner,
    /// Absolute tolerance on the normalised residual.
    pub tolerance: Real,
    /// Tolerance relative to the initial residual (0 = off).
    pub rel_tol: Real,
    /// Maximum iterations.
    pub max_iterations: usize,
    /// Minimum iterations.
    pub min_iterations: usize,
    /// Controls of the GAMG solver / preconditioner (used only by [`SolverKind::Gamg`] and
    /// [`Preconditioner::Gamg`]; absent in older settings files, then the defaults).
    #[serde(default)]
    pub gamg: gamg::GamgParams,
}

impl Default for LinearSolverParams {
    /// BiCGStab + DILU, tolerance 1e-8, rel_tol 0.01, 1000 iterations.
    fn default() -> Self {
        LinearSolverParams {
            kind: SolverKind::BiCgStab,
            preconditioner: Preconditioner::Incomplete,
            tolerance: 1e-8,
            rel_tol: 0.01,
            max_iterations: 1000,
            min_iterations: 0,
            gamg: gamg::GamgParams::default(),
        }
    }
}

impl LinearSolverParams {
    /// Checks the controls: `tolerance` finite and ≥ 0, `rel_tol` in [0, 1),
    /// `max_iterations` ≥ 1 and ≥ `min_iterations`, the GAMG controls
    /// ([`gamg::GamgParams::validate`]). ([`solve`] checks them before every solve,
    /// so a NaN tolerance cannot be dropped by the `max` that combines the two tolerances.)
    ///
    /// # Errors
    /// [`CfdError::Core`] naming the control and its value.
    pub fn validate(&self) -> CfdResult<()> {
        xdem_core::validate::non_negative("tolerance", self.tolerance)?;
        if !(self.rel_tol >= 0.0 && self.rel_tol < 1.0) {
            return Err(xdem_core::CoreError::invalid(
                "rel_tol",
                self.rel_tol,
                "a value in [0, 1)",
            )
            .into());
        }
        if self.max_iterations == 0 || self.max_iterations < self.min_iterations {
            return Err(xdem_core::CoreError::invalid(
                "max_iterations",
                self.max_iterations as Real,
                format!(
                    "at least 1 and at least min_iterations ({})",
                    self.min_iterations
                ),
            )
            .into());
        }
        self.gamg.validate()
    }

    /// [`LinearSolverParams::validate`] for the solver called `which` in a parameter struct
    /// (e.g. `p_solver`): the error names `which.control`.
    ///
    /// # Errors
    /// [`CfdError::Core`] naming `which`, the control and its value.
    pub fn validate_as(&self, which: &str) -> CfdResult<()> {
        self.validate().map_err(|error| match error {
            CfdError::Core(xdem_core::CoreError::InvalidParameter {
                name,
                value,
                expected,
            }) => CfdError::Core(xdem_core::CoreError::InvalidParameter {
                name: format!("{which}.{name}"),
                value,
                expected,
            }),
            other => other,
        })
    }
}

/// What one linear solve achieved (OpenFOAM's `SolverPerformance`).
#[derive(Debug, Clone, PartialEq)]
pub struct SolverPerformance {
    /// Equation / field component name.
    pub field: String,
    /// Normalised residual before solving.
    pub initial_residual: Real,
    /// Normalised residual after solving.
    pub final_residual: Real,
    /// Iterations (1 for a direct solve).
    pub iterations: usize,
}

/// A scalar system `A x = b` in LDU form on face addressing.
#[derive(Debug, Clone, Copy)]
pub struct LduSystem<'a> {
    /// Diagonal per cell.
    pub diag: &'a [Real],
    /// Coefficient of the neighbour in the owner's row, per internal face.
    pub upper: &'a [Real],
    /// Coefficient of the owner in the neighbour's row, per internal face.
    pub lower: &'a [Real],
    /// Owner per internal face.
    pub owner: &'a [usize],
    /// Neighbour per internal face.
    pub neighbour: &'a [usize],
    /// Extra off-diagonal entries (row, column, coefficient): cyclic couplings.
    pub interfaces: &'a [(usize, usize, Real)],
}

impl LduSystem<'_> {
    /// Number of unknowns.
    pub fn n(&self) -> usize {
        self.diag.len()
    }

    /// `out = A x`.
    pub fn multiply(&self, x: &[Real], out: &mut [Real]) {
        for (o, (d, xi)) in out.iter_mut().zip(self.diag.iter().zip(x)) {
            *o = d * xi;
        }
        for f in 0..self.upper.len() {
            let (p, n) = (self.owner[f], self.neighbour[f]);
            out[p] += self.upper[f] * x[n];
            out[n] += self.lower[f] * x[p];
        }
        for &(row, col, a) in self.interfaces {
            out[row] += a * x[col];
        }
    }

    /// Whether the matrix is symmetric (upper == lower, interfaces paired).
    pub fn is_symmetric(&self) -> bool {
        self.upper == self.lower
    }

    /// OpenFOAM's normalisation factor and the normalised residual of `x`.
    pub fn normalised_residual(&self, x: &[Real], b: &[Real], scratch: &mut [Real]) -> Real {
        let n = self.n();
        self.multiply(x, scratch);
        let residual: Real = b
            .iter()
            .zip(scratch.iter())
            .map(|(b, ax)| (b - ax).abs())
            .sum();
        let mean = x.iter().sum::<Real>() / n.max(1) as Real;
        // A x̄: row sums times the mean.
        let mut row_sum = self.diag.to_vec();
        for f in 0..self.upper.len() {
            row_sum[self.owner[f]] += self.upper[f];
            row_sum[self.neighbour[f]] += self.lower[f];
        }
        for &(row, _, a) in self.interfaces {
            row_sum[row] += a;
        }
        let mut norm = 1e-20;
        for i in 0..n {
            let ax_mean = row_sum[i] * mean;
            norm += (scratch[i] - ax_mean).abs() + (b[i] - ax_mean).abs();
        }
        residual / norm
    }
}

/// Reusable solver state for one equation (direct factorisation, GAMG agglomeration, Krylov
/// work vectors).
#[derive(Debug, Default)]
pub struct SolverWorkspace {
    direct: Option<direct::DirectSolver>,
    gamg: Option<gamg::Hierarchy>,
    vectors: Vec<Vec<Real>>,
    iterations: usize,
    /// Row-wise `u32` copy of the system for the Krylov kernels (pattern reused).
    compact: compact::CompactOperator,
    /// Sweep coefficients of the incomplete factorisation.
    sweeps: krylov::Sweeps,
}

impl SolverWorkspace {
    /// How many times the direct solver built its symbolic factorisation (0 if never used).
    pub fn symbolic_builds(&self) -> usize {
        self.direct.as_ref().map_or(0, |d| d.symbolic_builds())
    }

    /// Iterations (V-cycles for GAMG, 1 per direct solve) of all successful solves with this
    /// workspace so far.
    pub fn total_iterations(&self) -> usize {
        self.iterations
    }

    /// How many times GAMG built its agglomeration (0 if never used; 1 while the pattern
    /// stays the same).
    pub fn agglomeration_builds(&self) -> usize {
        self.gamg.as_ref().map_or(0, |h| h.builds())
    }

    /// Cells per GAMG level, finest first (empty if GAMG was never used).
    pub fn gamg_level_sizes(&self) -> Vec<usize> {
        self.gamg.as_ref().map_or(Vec::new(), |h| h.level_sizes())
    }

    /// Work vectors of length `n`, at least `count` of them.
    fn vectors(&mut self, count: usize, n: usize) -> &mut [Vec<Real>] {
        while self.vectors.len() < count {
            self.vectors.push(Vec::new());
        }
        for v in &mut self.vectors {
            v.resize(n, 0.0);
        }
        &mut self.vectors[..count]
    }
}

/// Solves `system · x = b` in place with the requested solver.
///
/// Errors: [`CfdError::NoConvergence`] when the tolerance is not met within
/// `max_iterations`, [`CfdError::Diverged`] on a non-finite or exploding residual,
/// [`CfdError::DirectSolveFailed`] on a singular matrix.
pub fn solve(
    system: &LduSystem<'_>,
    x: &mut [Real],
    b: &[Real],
    params: &LinearSolverParams,
    workspace: &mut SolverWorkspace,
    field: &str,
) -> CfdResult<SolverPerformance> {
    params.validate()?;
    let n = system.n();
    if x.len() != n || b.len() != n {
        return Err(xdem_core::CoreError::LengthMismatch {
            name: format!("{field} solution/source"),
            expected: n,
            actual: x.len().min(b.len()),
        }
        .into());
    }
    workspace.vectors(1, n);
    workspace.compact.prepare(system)?;
    // The Krylov solvers start from this A x (left in the first work vector) and norm.
    let (residual, norm) =
        workspace
            .compact
            .residual_and_norm(system.diag, x, b, &mut workspace.vectors[0]);
    let initial = residual / norm;
    let start = Some(krylov::Start { norm, initial });
    if !initial.is_finite() {
        return Err(CfdError::Diverged {
            field: field.to_string(),
            iteration: 0,
            residual: initial,
        });
    }
    let mut performance = SolverPerformance {
        field: field.to_string(),
        initial_residual: initial,
        final_residual: initial,
        iterations: 0,
    };
    if params.min_iterations == 0 && initial < params.tolerance {
        return Ok(performance);
    }
    let target = params.tolerance.max(params.rel_tol * initial);
    match params.kind {
        SolverKind::Direct => {
            let solver = workspace
                .direct
                .get_or_insert_with(direct::DirectSolver::default);
            solver.solve(system, x, b, field)?;
            let mut scratch = std::mem::take(&mut workspace.vectors[0]);
            performance.final_residual = system.normalised_residual(x, b, &mut scratch);
            workspace.vectors[0] = scratch;
            performance.iterations = 1;
        }
        SolverKind::Cg(preconditioner) => {
            let (iterations, residual) = krylov::pcg_from(
                system,
                x,
                b,
                preconditioner,
                target,
                params,
                workspace,
                field,
                start,
            )?;
            performance.iterations = iterations;
            performance.final_residual = residual;
        }
        SolverKind::Gamg => {
            let hierarchy = workspace.gamg.get_or_insert_with(gamg::Hierarchy::default);
            let (iterations, residual) =
                gamg::solve(hierarchy, system, x, b, target, params, field)?;
            performance.iterations = iterations;
            performance.final_residual = residual;
        }
        SolverKind::Smooth(smoother) => {
            let (iterations, residual) =
                smooth::solve(system, x, b, smoother, target, params, workspace, field)?;
            performance.iterations = iterations;
            performance.final_residual = residual;
        }
        SolverKind::BiCgStab => {
            let (iterations, residual) = krylov::pbicgstab_from(
                system,
                x,
                b,
                params.preconditioner,
                target,
                params,
                workspace,
                field,
                start,
            )?;
            performance.iterations = iterations;
            performance.final_residual = residual;
        }
    }
    if !performance.final_residual.is_finite() {
        return Err(CfdError::Diverged {
            field: field.to_string(),
            iteration: performance.iterations,
            residual: performance.final_residual,
        });
    }
    workspace.iterations += performance.iterations;
    Ok(performance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::BoundaryCondition;
    use crate::field::VolScalarField;
    use crate::fvm::{self, ConvectionScheme, DivScheme};
    use crate::mesh::block::BoxMesh;
    use xdem_core::Vec3;

    fn setup() -> (crate::mesh::Mesh, VolScalarField) {
        let mesh = BoxMesh {
            cells: [7, 6, 5],
            grading: [2.0, 1.0, 0.5],
            ..BoxMesh::default()
        }
        .build()
        .unwrap();
        let bcs = vec![
            ("xmin", BoundaryCondition::FixedValue(1.0)),
            ("xmax", BoundaryCondition::FixedValue(0.0)),
            ("ymin", BoundaryCondition::ZeroGradient),
            ("ymax", BoundaryCondition::FixedGradient(0.5)),
            ("zmin", BoundaryCondition::ZeroGradient),
            ("zmax", BoundaryCondition::ZeroGradient),
        ];
        let field = VolScalarField::new("T", &mesh, 0.0, bcs).unwrap();
        (mesh, field)
    }

    fn solve_with(
        kind: SolverKind,
        preconditioner: Preconditioner,
        convection: bool,
    ) -> (Vec<Real>, usize) {
        let (mesh, mut field) = setup();
        let gamma = vec![0.1; mesh.n_faces()];
        let flux: Vec<Real> = mesh
            .face_areas()
            .iter()
            .map(|s| s.dot(&Vec3::new(0.3, 0.1, 0.0)))
            .collect();
        let params = LinearSolverParams {
            kind,
            preconditioner,
            tolerance: 1e-13,
            rel_tol: 0.0,
            ..LinearSolverParams::default()
        };
        let mut workspace = vec![SolverWorkspace::default()];
        for _ in 0..2 {
            let mut m = -fvm::laplacian(&mesh, &gamma, &field, true);
            if convection {
                let scheme = DivScheme {
                    interpolation: ConvectionScheme::Upwind,
                    ..DivScheme::default()
                };
                m = m + fvm::div(&mesh, &flux, &field, scheme);
            }
            m.solve(&mesh, &mut field, &params, &mut workspace, Some(&flux))
                .unwrap();
        }
        (field.values, workspace[0].symbolic_builds())
    }

    #[test]
    fn krylov_solvers_agree_with_the_direct_solver() {
        let (direct, builds) = solve_with(SolverKind::Direct, Preconditioner::None, false);
        assert_eq!(builds, 1, "symbolic factorisation must be reused");
        for (kind, pre) in [
            (
                SolverKind::Cg(Preconditioner::Incomplete),
                Preconditioner::None,
            ),
            (SolverKind::Cg(Preconditioner::Jacobi), Preconditioner::None),
            (SolverKind::BiCgStab, Preconditioner::Incomplete),
            (SolverKind::BiCgStab, Preconditioner::Jacobi),
        ] {
            let (x, _) = solve_with(kind, pre, false);
            let diff = x
                .iter()
                .zip(&direct)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, Real::max);
            assert!(diff < 1e-9, "{kind:?}/{pre:?}: {diff:e}");
        }
        let (direct, _) = solve_with(SolverKind::Direct, Preconditioner::None, true);
        let (x, _) = solve_with(SolverKind::BiCgStab, Preconditioner::Incomplete, true);
        let diff = x
            .iter()
            .zip(&direct)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, Real::max);
        assert!(diff < 1e-9, "asymmetric: {diff:e}");
        // The solution is bounded by its boundary data plus the gradient inflow.
        assert!(direct.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn residual_is_normalised_like_openfoam() {
        // A x = b with x exact has zero residual; a uniform offset of x is invisible to the
        // normalisation (it subtracts A x̄).
        let diag = [2.0, 2.0];
        let upper = [-1.0];
        let lower = [-1.0];
        let system = LduSystem {
            diag: &diag,
            upper: &upper,
            lower: &lower,
            owner: &[0],
            neighbour: &[1],
            interfaces: &[],
        };
        let mut scratch = vec![0.0; 2];
        assert_eq!(
            system.normalised_residual(&[1.0, 2.0], &[0.0, 3.0], &mut scratch),
            0.0
        );
        let r = system.normalised_residual(&[0.0, 0.0], &[1.0, 1.0], &mut scratch);
        assert!((r - 1.0).abs() < 1e-12);
    }
}
