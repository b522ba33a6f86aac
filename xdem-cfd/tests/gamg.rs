//! The GAMG solver and preconditioner (`xdem_cfd::linear::gamg`) on 3-D face-addressed
//! systems built here directly: against the sparse direct solver on a Poisson problem with
//! Dirichlet, Neumann and cyclic parts; V-cycle counts nearly independent of the mesh size
//! while DIC-PCG's grow; GAMG-preconditioned CG against DIC; an asymmetric
//! convection–diffusion system; the agglomeration reused and rebuilt; bad controls refused.

use xdem_cfd::CfdError;
use xdem_cfd::linear::gamg::{Cycle, GamgParams};
use xdem_cfd::linear::{
    LduSystem, LinearSolverParams, Preconditioner, SolverKind, SolverWorkspace, solve,
};
use xdem_core::Real;

/// A face-addressed system on an `n`³ grid of unit cells (OpenFOAM's ordering: faces by
/// owner, then neighbour).
struct Grid {
    diag: Vec<Real>,
    upper: Vec<Real>,
    lower: Vec<Real>,
    owner: Vec<usize>,
    neighbour: Vec<usize>,
    interfaces: Vec<(usize, usize, Real)>,
    b: Vec<Real>,
}

impl Grid {
    fn system(&self) -> LduSystem<'_> {
        LduSystem {
            diag: &self.diag,
            upper: &self.upper,
            lower: &self.lower,
            owner: &self.owner,
            neighbour: &self.neighbour,
            interfaces: &self.interfaces,
        }
    }
}

/// `−∇²T + u ∂T/∂x = s` (unit conductance per face, upwind flux `velocity` along x):
/// T = 1 at x = 0 (half-cell conductance 2), a unit heat flux in at x = n, zero gradient on
/// y, and on z either zero gradient or cyclic (`cyclic`), with a smooth source.
fn grid(n: usize, velocity: Real, cyclic: bool) -> Grid {
    let id = |i: usize, j: usize, k: usize| i + n * (j + n * k);
    let cells = n * n * n;
    let mut g = Grid {
        diag: vec![0.0; cells],
        upper: Vec::new(),
        lower: Vec::new(),
        owner: Vec::new(),
        neighbour: Vec::new(),
        interfaces: Vec::new(),
        b: vec![0.0; cells],
    };
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let c = id(i, j, k);
                let (x, y) = (i as Real / n as Real, j as Real / n as Real);
                g.b[c] = (3.0 * x).sin() * (2.0 * y).cos();
                // Faces to the higher neighbours, in increasing neighbour index.
                for (nb, flux) in [
                    (i + 1 < n).then(|| (id(i + 1, j, k), velocity)),
                    (j + 1 < n).then(|| (id(i, j + 1, k), 0.0)),
                    (k + 1 < n).then(|| (id(i, j, k + 1), 0.0)),
                ]
                .into_iter()
                .flatten()
                {
                    g.owner.push(c);
                    g.neighbour.push(nb);
                    g.upper.push(-1.0);
                    g.lower.push(-1.0 - flux);
                    g.diag[c] += 1.0 + flux;
                    g.diag[nb] += 1.0;
                }
                if i == 0 {
                    g.diag[c] += 2.0 + velocity;
                    g.b[c] += 2.0 + velocity;
                }
                if i == n - 1 {
                    g.diag[c] += velocity;
                    g.b[c] += 1.0;
                }
                if cyclic && k == 0 {
                    let other = id(i, j, n - 1);
                    g.interfaces.push((c, other, -1.0));
                    g.interfaces.push((other, c, -1.0));
                    g.diag[c] += 1.0;
                    g.diag[other] += 1.0;
                }
            }
        }
    }
    g
}

fn params(kind: SolverKind, tolerance: Real) -> LinearSolverParams {
    LinearSolverParams {
        kind,
        preconditioner: Preconditioner::Incomplete,
        tolerance,
        rel_tol: 0.0,
        max_iterations: 2000,
        ..LinearSolverParams::default()
    }
}

/// Solves from zero; returns the solution and the iteration count.
fn run(
    g: &Grid,
    params: &LinearSolverParams,
    workspace: &mut SolverWorkspace,
) -> (Vec<Real>, usize) {
    let mut x = vec![0.0; g.b.len()];
    let performance = solve(&g.system(), &mut x, &g.b, params, workspace, "T").unwrap();
    assert!(performance.final_residual < params.tolerance);
    (x, performance.iterations)
}

fn max_difference(a: &[Real], b: &[Real]) -> Real {
    a.iter()
        .zip(b)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, Real::max)
}

/// Agreement with `SolverKind::Direct` to the tolerance (normalised residual 1e-11, so the
/// solutions, of order 10, agree to ≈ 1e-7 or better) with and without cyclic couplings.
#[test]
fn gamg_agrees_with_the_direct_solver() {
    for cyclic in [false, true] {
        let g = grid(12, 0.0, cyclic);
        let (direct, _) = run(
            &g,
            &params(SolverKind::Direct, 1e-11),
            &mut SolverWorkspace::default(),
        );
        let scale = direct.iter().fold(0.0, |m: Real, v| m.max(v.abs()));
        for kind in [SolverKind::Gamg, SolverKind::Cg(Preconditioner::Gamg)] {
            let mut workspace = SolverWorkspace::default();
            let (x, iterations) = run(&g, &params(kind, 1e-11), &mut workspace);
            let diff = max_difference(&x, &direct);
            eprintln!(
                "cyclic {cyclic} {kind:?}: {iterations} iterations, diff {diff:e}, levels {:?}",
                workspace.gamg_level_sizes()
            );
            assert!(
                diff < 1e-7 * scale,
                "cyclic {cyclic} {kind:?}: {diff:e} of {scale}"
            );
        }
    }
}

/// Multigrid's defining property: the V-cycle count barely grows with the mesh (16³ → 32³:
/// at most 1.5×) while DIC-PCG's roughly doubles with the cells per side (its count grows as
/// the square root of the condition number, ∝ n).
#[test]
fn cycle_count_is_nearly_independent_of_the_mesh_size() {
    let count = |n: usize, kind: SolverKind| {
        let g = grid(n, 0.0, false);
        run(&g, &params(kind, 1e-9), &mut SolverWorkspace::default()).1
    };
    let (gamg16, gamg32) = (count(16, SolverKind::Gamg), count(32, SolverKind::Gamg));
    let pcg = SolverKind::Cg(Preconditioner::Incomplete);
    let (dic16, dic32) = (count(16, pcg), count(32, pcg));
    let gcg = SolverKind::Cg(Preconditioner::Gamg);
    let (gcg16, gcg32) = (count(16, gcg), count(32, gcg));
    eprintln!("gamg {gamg16} {gamg32}, dic {dic16} {dic32}, gamg-cg {gcg16} {gcg32}");
    assert!(2 * gamg32 <= 3 * gamg16, "GAMG: {gamg16} → {gamg32} cycles");
    assert!(2 * gcg32 <= 3 * gcg16, "GAMG-PCG: {gcg16} → {gcg32}");
    assert!(
        dic32 as Real >= 1.7 * dic16 as Real,
        "DIC-PCG: {dic16} → {dic32}"
    );
    // As preconditioner, far fewer iterations than DIC.
    assert!(3 * gcg32 <= dic32, "GAMG-PCG {gcg32} vs DIC-PCG {dic32}");
}

/// The K-cycle (Notay & Vassilevski 2008): two flexible-CG steps on every coarse level make
/// the aggregation multigrid's convergence independent of the number of levels, so CG
/// preconditioned by it needs at most 1.25× the iterations from 16³ to 32³ and fewer than with
/// the V-cycle; the stand-alone K-cycle solver converges too; both reach the direct solution.
#[test]
fn k_cycle_converges_faster_than_the_v_cycle() {
    let k = GamgParams {
        cycle: Cycle::K,
        ..GamgParams::default()
    };
    let with = |kind: SolverKind, gamg: GamgParams| LinearSolverParams {
        gamg,
        ..params(kind, 1e-9)
    };
    let gcg = SolverKind::Cg(Preconditioner::Gamg);
    let count = |n: usize, p: LinearSolverParams| {
        run(&grid(n, 0.0, false), &p, &mut SolverWorkspace::default()).1
    };
    let (k16, k32) = (count(16, with(gcg, k)), count(32, with(gcg, k)));
    let v32 = count(32, with(gcg, GamgParams::default()));
    let (sk16, sk32) = (
        count(16, with(SolverKind::Gamg, k)),
        count(32, with(SolverKind::Gamg, k)),
    );
    let sv32 = count(32, with(SolverKind::Gamg, GamgParams::default()));
    eprintln!("K-PCG {k16} {k32} (V-PCG {v32}), K stand-alone {sk16} {sk32} (V {sv32})");
    assert!(4 * k32 <= 5 * k16, "K-cycle PCG: {k16} → {k32}");
    assert!(k32 < v32, "K-cycle PCG {k32} vs V-cycle PCG {v32}");
    assert!(sk32 < sv32, "K-cycle GAMG {sk32} vs V-cycle GAMG {sv32}");
    let g = grid(20, 0.0, true);
    let (direct, _) = run(
        &g,
        &params(SolverKind::Direct, 1e-12),
        &mut SolverWorkspace::default(),
    );
    let scale = direct.iter().fold(0.0, |m: Real, v| m.max(v.abs()));
    for p in [with(gcg, k), with(SolverKind::Gamg, k)] {
        let (x, _) = run(&g, &p, &mut SolverWorkspace::default());
        let diff = max_difference(&x, &direct);
        assert!(diff < 1e-6 * scale, "{:?}: {diff:e} of {scale:e}", p.kind);
    }
}

/// An asymmetric (upwind convection–diffusion, cell Péclet number 2) system converges with
/// the stand-alone solver and with GAMG-preconditioned BiCGStab, to the direct solution.
#[test]
fn asymmetric_convection_diffusion_converges() {
    let g = grid(12, 2.0, false);
    assert!(!g.system().is_symmetric());
    let (direct, _) = run(
        &g,
        &params(SolverKind::Direct, 1e-11),
        &mut SolverWorkspace::default(),
    );
    let scale = direct.iter().fold(0.0, |m: Real, v| m.max(v.abs()));
    let mut bicg = params(SolverKind::BiCgStab, 1e-11);
    bicg.preconditioner = Preconditioner::Gamg;
    for p in [params(SolverKind::Gamg, 1e-11), bicg] {
        let (x, iterations) = run(&g, &p, &mut SolverWorkspace::default());
        let diff = max_difference(&x, &direct);
        eprintln!("asym {:?}: {iterations} it, diff {diff:e}", p.kind);
        assert!(diff < 1e-7 * scale, "{:?}: {diff:e}", p.kind);
    }
}

/// The agglomeration is built once while the pattern stays the same (new coefficients only
/// refresh the coarse matrices) and rebuilt when the pattern or its controls change.
#[test]
fn agglomeration_is_reused_and_rebuilt_when_the_pattern_changes() {
    let mut workspace = SolverWorkspace::default();
    let p = params(SolverKind::Gamg, 1e-10);
    let mut g = grid(10, 0.0, false);
    run(&g, &p, &mut workspace);
    let levels = workspace.gamg_level_sizes();
    assert!(levels.len() >= 3 && levels[0] == 1000, "{levels:?}");
    assert!(
        *levels.last().unwrap() <= p.gamg.coarsest_cells,
        "{levels:?}"
    );
    // ≈ 4× fewer cells per level with two merge passes.
    for w in levels.windows(2) {
        assert!(w[1] * 3 <= w[0] && w[1] * 6 >= w[0], "{levels:?}");
    }
    // New coefficients, same pattern: reused, still converging to the new solution.
    g.diag.iter_mut().for_each(|d| *d *= 1.5);
    let (x, _) = run(&g, &p, &mut workspace);
    let (direct, _) = run(
        &g,
        &params(SolverKind::Direct, 1e-12),
        &mut SolverWorkspace::default(),
    );
    assert!(max_difference(&x, &direct) < 1e-6);
    assert_eq!(workspace.agglomeration_builds(), 1);
    // Cyclic couplings added: a new pattern.
    let cyclic = grid(10, 0.0, true);
    run(&cyclic, &p, &mut workspace);
    assert_eq!(workspace.agglomeration_builds(), 2);
    // A different mesh size.
    run(&grid(8, 0.0, true), &p, &mut workspace);
    assert_eq!(workspace.agglomeration_builds(), 3);
    // Different agglomeration controls.
    let mut coarser = p;
    coarser.gamg.coarsest_cells = 20;
    run(&grid(8, 0.0, true), &coarser, &mut workspace);
    assert_eq!(workspace.agglomeration_builds(), 4);
    // The preconditioner shares the workspace's hierarchy.
    run(
        &grid(8, 0.0, true),
        &params(SolverKind::Cg(Preconditioner::Gamg), 1e-10),
        &mut workspace,
    );
    assert_eq!(workspace.agglomeration_builds(), 5);
}

/// Bad GAMG controls give a typed error naming the control and its value, before any work.
#[test]
fn bad_controls_are_refused_by_name() {
    let g = grid(4, 0.0, false);
    for (gamg, name, value) in [
        (
            GamgParams {
                coarsest_cells: 0,
                ..GamgParams::default()
            },
            "gamg.coarsest_cells",
            "0",
        ),
        (
            GamgParams {
                coarsest_cells: 5000,
                ..GamgParams::default()
            },
            "gamg.coarsest_cells",
            "5000",
        ),
        (
            GamgParams {
                merge_passes: 9,
                ..GamgParams::default()
            },
            "gamg.merge_passes",
            "9",
        ),
        (
            GamgParams {
                pre_sweeps: 0,
                post_sweeps: 0,
                ..GamgParams::default()
            },
            "gamg.post_sweeps",
            "0",
        ),
        (
            GamgParams {
                post_sweeps: 500,
                ..GamgParams::default()
            },
            "gamg.post_sweeps",
            "500",
        ),
    ] {
        let p = LinearSolverParams {
            gamg,
            ..params(SolverKind::Gamg, 1e-8)
        };
        let mut x = vec![0.0; g.b.len()];
        let error = solve(
            &g.system(),
            &mut x,
            &g.b,
            &p,
            &mut SolverWorkspace::default(),
            "p",
        )
        .unwrap_err();
        assert!(
            matches!(
                error,
                CfdError::Core(xdem_core::CoreError::InvalidParameter { .. })
            ),
            "{error:?}"
        );
        let text = p.validate_as("p_solver").unwrap_err().to_string();
        assert!(
            text.contains(&format!("p_solver.{name}")) && text.contains(value),
            "{text}"
        );
        assert!(error.to_string().contains(name), "{error}");
    }
}

/// A zero diagonal (Gauss–Seidel cannot divide by it) is a typed error naming the cell.
#[test]
fn zero_diagonal_is_a_typed_error() {
    let mut g = grid(8, 0.0, false);
    g.diag[3] = 0.0;
    let mut x = vec![0.0; g.b.len()];
    let error = solve(
        &g.system(),
        &mut x,
        &g.b,
        &params(SolverKind::Gamg, 1e-8),
        &mut SolverWorkspace::default(),
        "p",
    )
    .unwrap_err();
    assert!(matches!(error, CfdError::Core(_)), "{error:?}");
    assert!(error.to_string().contains("cell 3"), "{error}");
}

/// The compressible pressure equation of a closed box is a pure-Neumann Laplacian with a tiny
/// diagonal shift (ψV/Δt, here 10⁻⁶ of the coefficients): nearly singular, the hard case for
/// DIC. GAMG-preconditioned CG needs a fraction of DIC-PCG's iterations and agrees with it;
/// the stand-alone solver converges too.
#[test]
fn near_singular_neumann_pressure_equation() {
    let n = 20;
    let mut g = grid(n, 0.0, false);
    for c in 0..n * n * n {
        if c % n == 0 {
            g.diag[c] -= 2.0; // no Dirichlet face
        }
        g.diag[c] += 1e-6;
        g.b[c] = ((c * 7919) % 1000) as Real / 1000.0 - 0.5;
    }
    let mut counts = Vec::new();
    let mut solutions = Vec::new();
    for kind in [
        SolverKind::Cg(Preconditioner::Incomplete),
        SolverKind::Cg(Preconditioner::Gamg),
        SolverKind::Gamg,
    ] {
        let (x, iterations) = run(&g, &params(kind, 1e-9), &mut SolverWorkspace::default());
        counts.push(iterations);
        solutions.push(x);
    }
    assert!(
        3 * counts[1] <= counts[0],
        "GAMG-PCG {} vs DIC-PCG {}",
        counts[1],
        counts[0]
    );
    let scale = solutions[0].iter().fold(0.0, |m: Real, v| m.max(v.abs()));
    for x in &solutions[1..] {
        let diff = max_difference(x, &solutions[0]);
        assert!(diff < 1e-5 * scale, "{diff:e} of {scale:e}");
    }
}
