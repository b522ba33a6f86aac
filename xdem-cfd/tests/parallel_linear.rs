//! The Krylov solvers on a decomposed system (`parallel::linear::solve_decomposed`) on 1–4
//! in-process ranks: one rank gives the serial bits, N ranks the serial solution to the
//! tolerance, two runs on N ranks the same bits, and every rank returns the error when one
//! rank's input is bad.

use xdem_cfd::linear::{
    LduSystem, LinearSolverParams, Preconditioner, SolverKind, SolverPerformance, SolverWorkspace,
    solve,
};
use xdem_cfd::parallel::HaloUpdate;
use xdem_cfd::parallel::linear::{DecomposedSystem, solve_decomposed};
use xdem_cfd::{CfdError, CfdResult};
use xdem_core::Real;
use xdem_core::comm::{CommError, Communicator, LocalCommunicator, LocalRanks};

/// Lattice size: 720 cells.
const N: [usize; 3] = [10, 9, 8];

/// Diagonal dominance margin `δ = a_ii − Σ_j |a_ij|` of every row of [`lattice`].
const MARGIN: Real = 0.1;

/// A global system in LDU form and its source.
struct Global {
    diag: Vec<Real>,
    upper: Vec<Real>,
    lower: Vec<Real>,
    owner: Vec<usize>,
    neighbour: Vec<usize>,
    b: Vec<Real>,
}

impl Global {
    fn system(&self) -> LduSystem<'_> {
        LduSystem {
            diag: &self.diag,
            upper: &self.upper,
            lower: &self.lower,
            owner: &self.owner,
            neighbour: &self.neighbour,
            interfaces: &[],
        }
    }

    /// `max_i |b − A x|_i`.
    fn residual_max(&self, x: &[Real]) -> Real {
        let mut ax = vec![0.0; x.len()];
        self.system().multiply(x, &mut ax);
        ax.iter()
            .zip(&self.b)
            .map(|(a, b)| (b - a).abs())
            .fold(0.0, Real::max)
    }
}

/// The 7-point Laplacian on the lattice `N` (faces in owner order, +x, +y, +z), with a drift
/// making `upper = −1 − drift`, `lower = −1 + drift` (asymmetric unless 0), and the diagonal
/// `Σ|off-diagonal| + MARGIN` (strictly diagonally dominant, positive definite when symmetric).
fn lattice(drift: Real) -> Global {
    let [nx, ny, nz] = N;
    let id = |i: usize, j: usize, k: usize| i + nx * (j + ny * k);
    let cells = nx * ny * nz;
    let mut g = Global {
        diag: vec![MARGIN; cells],
        upper: Vec::new(),
        lower: Vec::new(),
        owner: Vec::new(),
        neighbour: Vec::new(),
        b: (0..cells).map(|c| (0.7 * c as Real).sin() + 0.3).collect(),
    };
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let c = id(i, j, k);
                for (inside, other) in [
                    (i + 1 < nx, id(i + 1, j, k)),
                    (j + 1 < ny, id(i, j + 1, k)),
                    (k + 1 < nz, id(i, j, k + 1)),
                ] {
                    if inside {
                        let (u, l) = (-1.0 - drift, -1.0 + drift);
                        g.owner.push(c);
                        g.neighbour.push(other);
                        g.upper.push(u);
                        g.lower.push(l);
                        g.diag[c] += u.abs();
                        g.diag[other] += l.abs();
                    }
                }
            }
        }
    }
    g
}

/// One rank's part of a [`Global`] system.
struct Part {
    /// Global index of each local cell (increasing).
    cells: Vec<usize>,
    diag: Vec<Real>,
    upper: Vec<Real>,
    lower: Vec<Real>,
    owner: Vec<usize>,
    neighbour: Vec<usize>,
    interfaces: Vec<(usize, usize, Real)>,
    b: Vec<Real>,
    halo_len: usize,
    /// (rank, local cells whose values it receives, in its slot order).
    sends: Vec<(usize, Vec<usize>)>,
    /// (rank, halo slots filled from its message, in message order).
    receives: Vec<(usize, Vec<usize>)>,
}

/// Splits `g` by the owner rank of each cell: local cells in global order, internal faces in
/// global face order, processor interfaces in face order, halo slots by first appearance.
fn split(g: &Global, rank_of: &[usize], ranks: usize) -> Vec<Part> {
    let mut local = vec![0; rank_of.len()];
    let mut parts: Vec<Part> = (0..ranks)
        .map(|_| Part {
            cells: Vec::new(),
            diag: Vec::new(),
            upper: Vec::new(),
            lower: Vec::new(),
            owner: Vec::new(),
            neighbour: Vec::new(),
            interfaces: Vec::new(),
            b: Vec::new(),
            halo_len: 0,
            sends: Vec::new(),
            receives: Vec::new(),
        })
        .collect();
    for (c, &r) in rank_of.iter().enumerate() {
        local[c] = parts[r].cells.len();
        parts[r].cells.push(c);
        parts[r].diag.push(g.diag[c]);
        parts[r].b.push(g.b[c]);
    }
    // halo[r]: (global cell, slot) in slot order.
    let mut halo: Vec<Vec<usize>> = vec![Vec::new(); ranks];
    let mut slot_of = |r: usize, cell: usize| -> usize {
        match halo[r].iter().position(|&h| h == cell) {
            Some(s) => s,
            None => {
                halo[r].push(cell);
                halo[r].len() - 1
            }
        }
    };
    for f in 0..g.upper.len() {
        let (o, n) = (g.owner[f], g.neighbour[f]);
        let (ro, rn) = (rank_of[o], rank_of[n]);
        if ro == rn {
            let p = &mut parts[ro];
            p.owner.push(local[o]);
            p.neighbour.push(local[n]);
            p.upper.push(g.upper[f]);
            p.lower.push(g.lower[f]);
        } else {
            let s = slot_of(ro, n);
            parts[ro].interfaces.push((local[o], s, g.upper[f]));
            let s = slot_of(rn, o);
            parts[rn].interfaces.push((local[n], s, g.lower[f]));
        }
    }
    for r in 0..ranks {
        parts[r].halo_len = halo[r].len();
        for q in 0..ranks {
            // What rank q sends to r: r's halo cells that q owns, in r's slot order.
            let (slots, cells): (Vec<usize>, Vec<usize>) = halo[r]
                .iter()
                .enumerate()
                .filter(|&(_, &c)| rank_of[c] == q)
                .map(|(s, &c)| (s, local[c]))
                .unzip();
            if !slots.is_empty() {
                parts[r].receives.push((q, slots));
                parts[q].sends.push((r, cells));
            }
        }
    }
    parts
}

/// A halo update over [`Communicator::exchange`] (test-only; the mesh's comes from the
/// decomposition).
struct TestHalo<'a> {
    comm: &'a LocalCommunicator,
    part: &'a Part,
}

impl HaloUpdate for TestHalo<'_> {
    fn halo_len(&self) -> usize {
        self.part.halo_len
    }

    fn update(&self, owned: &[Real], halo: &mut [Real]) -> CfdResult<()> {
        let outgoing: Vec<(usize, Vec<u8>)> = self
            .part
            .sends
            .iter()
            .map(|(rank, cells)| {
                let bytes = cells.iter().flat_map(|&c| owned[c].to_le_bytes()).collect();
                (*rank, bytes)
            })
            .collect();
        let sources: Vec<usize> = self.part.receives.iter().map(|(r, _)| *r).collect();
        let messages = self.comm.exchange(&outgoing, &sources)?;
        for (bytes, (_, slots)) in messages.iter().zip(&self.part.receives) {
            for (chunk, &s) in bytes.chunks_exact(8).zip(slots) {
                halo[s] = Real::from_le_bytes(chunk.try_into().unwrap());
            }
        }
        Ok(())
    }
}

/// Each rank's outcome and local solution.
type Outcome = (CfdResult<SolverPerformance>, Vec<Real>);

/// Solves the split system from x = 0 on `parts.len()` ranks; `edit` may spoil one rank's
/// input (its rank, its x, its interfaces).
fn run_with(
    parts: &[Part],
    params: &LinearSolverParams,
    edit: impl Fn(usize, &mut Vec<Real>, &mut Vec<(usize, usize, Real)>) + Sync,
) -> Vec<Outcome> {
    LocalRanks::run(parts.len(), |comm| {
        let part = &parts[comm.rank()];
        let halo = TestHalo { comm, part };
        let mut x = vec![0.0; part.cells.len()];
        let mut interfaces = part.interfaces.clone();
        edit(comm.rank(), &mut x, &mut interfaces);
        let system = DecomposedSystem {
            local: LduSystem {
                diag: &part.diag,
                upper: &part.upper,
                lower: &part.lower,
                owner: &part.owner,
                neighbour: &part.neighbour,
                interfaces: &[],
            },
            interfaces: &interfaces,
            halo: &halo,
        };
        let mut workspace = SolverWorkspace::default();
        let outcome = solve_decomposed(&system, comm, &mut x, &part.b, params, &mut workspace, "p");
        (outcome, x)
    })
    .unwrap()
}

/// The global solution and each rank's performance (all must have succeeded).
fn run(parts: &[Part], params: &LinearSolverParams) -> (Vec<Real>, Vec<SolverPerformance>) {
    let outcomes = run_with(parts, params, |_, _, _| {});
    let cells: usize = parts.iter().map(|p| p.cells.len()).sum();
    let mut x = vec![Real::NAN; cells];
    let mut performances = Vec::new();
    for (part, (outcome, local)) in parts.iter().zip(outcomes) {
        performances.push(outcome.unwrap());
        for (&c, v) in part.cells.iter().zip(local) {
            x[c] = v;
        }
    }
    (x, performances)
}

fn serial(g: &Global, params: &LinearSolverParams) -> (Vec<Real>, SolverPerformance) {
    let mut x = vec![0.0; g.b.len()];
    let mut workspace = SolverWorkspace::default();
    let performance = solve(&g.system(), &mut x, &g.b, params, &mut workspace, "p").unwrap();
    (x, performance)
}

fn params(kind: SolverKind, preconditioner: Preconditioner) -> LinearSolverParams {
    LinearSolverParams {
        kind,
        preconditioner,
        tolerance: 1e-12,
        rel_tol: 0.0,
        max_iterations: 2000,
        ..LinearSolverParams::default()
    }
}

fn bits(v: &[Real]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Slabs along z, and an irregular split (cells dealt out by a scrambled index).
fn splits(ranks: usize) -> Vec<(&'static str, Vec<usize>)> {
    let [nx, ny, nz] = N;
    let cells = nx * ny * nz;
    let slabs = (0..cells).map(|c| (c / (nx * ny)) * ranks / nz).collect();
    let irregular = (0..cells)
        .map(|c| ((c * 37) % 101 + c / 50) % ranks)
        .collect();
    vec![("slabs", slabs), ("irregular", irregular)]
}

/// The solver settings exercised: CG with DIC, Jacobi and GAMG on the symmetric system,
/// BiCGStab with DILU and Jacobi on both.
fn cases() -> Vec<(Real, LinearSolverParams)> {
    vec![
        (
            0.0,
            params(
                SolverKind::Cg(Preconditioner::Incomplete),
                Preconditioner::None,
            ),
        ),
        (
            0.0,
            params(SolverKind::Cg(Preconditioner::Jacobi), Preconditioner::None),
        ),
        (
            0.0,
            params(SolverKind::Cg(Preconditioner::Gamg), Preconditioner::None),
        ),
        (
            0.0,
            params(SolverKind::BiCgStab, Preconditioner::Incomplete),
        ),
        (
            0.4,
            params(SolverKind::BiCgStab, Preconditioner::Incomplete),
        ),
        (0.4, params(SolverKind::BiCgStab, Preconditioner::Jacobi)),
        (0.4, params(SolverKind::BiCgStab, Preconditioner::Gamg)),
    ]
}

#[test]
fn one_rank_gives_the_serial_bits() {
    let mut all = cases();
    all.push((0.4, params(SolverKind::Direct, Preconditioner::None)));
    all.push((0.4, params(SolverKind::Gamg, Preconditioner::None)));
    for (drift, params) in all {
        let g = lattice(drift);
        let parts = split(&g, &vec![0; g.b.len()], 1);
        let (expected, performance) = serial(&g, &params);
        let (x, performances) = run(&parts, &params);
        let label = format!(
            "{:?}/{:?} drift {drift}",
            params.kind, params.preconditioner
        );
        assert_eq!(bits(&x), bits(&expected), "{label}");
        assert_eq!(performances[0], performance, "{label}");
        assert!(performance.iterations >= 1, "{label}: {performance:?}");
    }
}

/// With `δ` the diagonal dominance margin, `‖A⁻¹‖_∞ ≤ 1/δ` (Varah), so two solutions whose
/// residuals are `r₁`, `r₂` differ by at most `(‖r₁‖_∞ + ‖r₂‖_∞)/δ`: the bound used against the
/// serial solution, with both residuals measured (plus 1e-13 for the rounding of measuring
/// them, ~1e-16 of |A||x| ~ 10).
#[test]
fn several_ranks_agree_with_the_serial_solution_and_repeat_their_bits() {
    for (drift, params) in cases() {
        let g = lattice(drift);
        let (expected, _) = serial(&g, &params);
        let r_serial = g.residual_max(&expected);
        for ranks in 2..=4 {
            for (name, rank_of) in splits(ranks) {
                let label = format!(
                    "{:?}/{:?} drift {drift}, {ranks} ranks, {name}",
                    params.kind, params.preconditioner
                );
                let parts = split(&g, &rank_of, ranks);
                assert!(parts.iter().all(|p| !p.interfaces.is_empty()), "{label}");
                let (x, performances) = run(&parts, &params);
                // Every rank reports the same global figures.
                assert!(
                    performances.iter().all(|p| p == &performances[0]),
                    "{label}"
                );
                let performance = &performances[0];
                assert!(performance.final_residual < params.tolerance, "{label}");
                let difference = x
                    .iter()
                    .zip(&expected)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, Real::max);
                let bound = (g.residual_max(&x) + r_serial) / MARGIN + 1e-13;
                assert!(difference <= bound, "{label}: {difference:e} > {bound:e}");
                assert!(bound < 1e-8, "{label}: bound {bound:e}");
                let (again, performances_again) = run(&parts, &params);
                assert_eq!(bits(&again), bits(&x), "{label}: not reproducible");
                assert_eq!(performances_again, performances, "{label}");
            }
        }
    }
}

/// Every rank's error: the failing rank's own, the others' naming it.
fn errors(outcomes: Vec<Outcome>) -> Vec<CfdError> {
    outcomes.into_iter().map(|(o, _)| o.unwrap_err()).collect()
}

fn remote_from(error: &CfdError, failing: usize, text: &str) {
    match error {
        CfdError::Comm(CommError::Remote { rank, message }) => {
            assert_eq!(*rank, failing);
            assert!(message.contains(text), "{message}");
        }
        other => panic!("expected a remote error, got {other:?}"),
    }
}

#[test]
fn a_bad_length_on_one_rank_stops_every_rank() {
    let g = lattice(0.0);
    let parts = split(&g, &splits(3).remove(0).1, 3);
    let p = params(
        SolverKind::Cg(Preconditioner::Incomplete),
        Preconditioner::None,
    );
    let errors = errors(run_with(&parts, &p, |rank, x, _| {
        if rank == 1 {
            x.pop();
        }
    }));
    let n = parts[1].cells.len();
    match &errors[1] {
        CfdError::Core(xdem_core::CoreError::LengthMismatch {
            expected, actual, ..
        }) => assert_eq!((*expected, *actual), (n, n - 1)),
        other => panic!("{other:?}"),
    }
    assert!(errors[1].to_string().contains(&format!("got {}", n - 1)));
    remote_from(&errors[0], 1, &format!("got {}", n - 1));
    remote_from(&errors[2], 1, &format!("got {}", n - 1));
}

#[test]
fn a_halo_slot_out_of_range_is_named_on_every_rank() {
    let g = lattice(0.0);
    let parts = split(&g, &splits(2).remove(1).1, 2);
    let p = params(SolverKind::BiCgStab, Preconditioner::Incomplete);
    let errors = errors(run_with(&parts, &p, |rank, _, interfaces| {
        if rank == 0 {
            interfaces[2].1 = 9999;
        }
    }));
    match &errors[0] {
        CfdError::Core(xdem_core::CoreError::InvalidParameter { name, value, .. }) => {
            assert_eq!(*value, 9999.0);
            assert!(
                name.contains("halo slot of processor interface 2"),
                "{name}"
            );
        }
        other => panic!("{other:?}"),
    }
    remote_from(&errors[1], 0, "9999");
}

#[test]
fn cg_refuses_an_asymmetric_system_on_every_rank() {
    let g = lattice(0.4);
    let parts = split(&g, &splits(2).remove(0).1, 2);
    let p = params(
        SolverKind::Cg(Preconditioner::Incomplete),
        Preconditioner::None,
    );
    let (upper, lower): (Real, Real) = (-1.0 - 0.4, -1.0 + 0.4);
    // Both ranks' blocks are asymmetric: each returns its own error.
    for error in errors(run_with(&parts, &p, |_, _, _| {})) {
        match &error {
            CfdError::Core(xdem_core::CoreError::InvalidParameter { name, value, .. }) => {
                assert_eq!(*value, upper);
                assert!(
                    name.contains("face 0") && name.contains(&format!("{lower}")),
                    "{name}"
                );
            }
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn solvers_without_global_sums_are_refused_on_several_ranks() {
    let g = lattice(0.0);
    let parts = split(&g, &splits(2).remove(0).1, 2);
    for kind in [SolverKind::Direct, SolverKind::Gamg] {
        let p = params(kind, Preconditioner::None);
        for error in errors(run_with(&parts, &p, |_, _, _| {})) {
            let text = error.to_string();
            assert!(
                text.contains(&format!("{kind:?}")) && text.contains("= 2"),
                "{text}"
            );
        }
    }
}

#[test]
fn no_convergence_is_decided_together() {
    let g = lattice(0.4);
    let parts = split(&g, &splits(3).remove(1).1, 3);
    let p = LinearSolverParams {
        max_iterations: 3,
        ..params(SolverKind::BiCgStab, Preconditioner::Jacobi)
    };
    let errors = errors(run_with(&parts, &p, |_, _, _| {}));
    for error in &errors {
        match error {
            CfdError::NoConvergence {
                iterations, field, ..
            } => assert_eq!((*iterations, field.as_str()), (3, "p")),
            other => panic!("{other:?}"),
        }
        assert_eq!(error, &errors[0]);
    }
}

#[test]
fn a_non_finite_start_on_one_rank_diverges_on_every_rank() {
    let g = lattice(0.0);
    let parts = split(&g, &splits(3).remove(1).1, 3);
    let p = params(
        SolverKind::Cg(Preconditioner::Incomplete),
        Preconditioner::None,
    );
    let errors = errors(run_with(&parts, &p, |rank, x, _| {
        if rank == 2 {
            x[0] = Real::NAN;
        }
    }));
    for error in &errors {
        match error {
            CfdError::Diverged {
                iteration,
                residual,
                field,
            } => {
                assert_eq!((*iteration, field.as_str()), (0, "p"));
                assert!(residual.is_nan());
            }
            other => panic!("{other:?}"),
        }
    }
}

/// A rank without cells takes part in every collective and changes nothing.
#[test]
fn a_rank_without_cells_joins_in() {
    let g = lattice(0.4);
    let (_, two) = splits(2).remove(1);
    for p in [
        params(SolverKind::BiCgStab, Preconditioner::Incomplete),
        params(SolverKind::BiCgStab, Preconditioner::Gamg),
    ] {
        let (expected, _) = run(&split(&g, &two, 2), &p);
        // The same cells on ranks 0 and 2, rank 1 empty.
        let three: Vec<usize> = two.iter().map(|&r| 2 * r).collect();
        let parts = split(&g, &three, 3);
        assert!(parts[1].cells.is_empty());
        let (x, performances) = run(&parts, &p);
        assert!(performances.iter().all(|q| q == &performances[0]));
        assert_eq!(bits(&x), bits(&expected), "{:?}", p.preconditioner);
    }
}
