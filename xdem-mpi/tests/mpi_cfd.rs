//! The decomposed gas phase under `mpirun -np N` (N = 1, 2, 3, …): every rank builds the same
//! global meshes, decomposes them (`simple`, `hierarchical`, `bisection`) into N sub-domains
//! and takes its own. Checked on every rank: the halo exchange brings the owners' values to
//! the bit (across rotational cyclics too), a diffusion step assembled from the sub-domain's
//! geometry and solved by `solve_decomposed` matches the serial solve of the global system
//! to the solver tolerance and gives the same bits twice, bad input on one rank reaches every
//! rank as an error without a hang, the parallel VTK output holds each rank's piece, and the
//! decomposed porous reacting solver takes the Re = 100 lid-driven cavity to Ghia's profiles
//! (rank 0 compares). Rank 0 prints one line per case, then the closing
//! `mpi_cfd: N passed, N failed`; the exit code is nonzero if any case failed on any rank.

mod report;

#[path = "../../xdem-cfd/tests/ghia_case/mod.rs"]
mod ghia_case;

use std::path::PathBuf;
use std::sync::Arc;
use xdem_cfd::fluid::FluidSolver;
use xdem_cfd::linear::{
    LduSystem, LinearSolverParams, Preconditioner, SolverKind, SolverWorkspace, solve,
};
use xdem_cfd::mesh::{BoxMesh, CylinderSector, Mesh};
use xdem_cfd::parallel::linear::{DecomposedSystem, solve_decomposed};
use xdem_cfd::parallel::{
    CellDecomposition, HaloExchange, HaloUpdate, LocalMesh, ParallelVtuSeries, write_pvtu,
};
use xdem_cfd::reacting::PorousReactingSolver;
use xdem_cfd::vtk::{CellData, write_vtu};
use xdem_cfd::{CfdError, CfdResult};
use xdem_core::comm::{CommError, Communicator, decode, encode};
use xdem_core::{CoreError, Real, Vec3};
use xdem_mpi::MpiCommunicator;

type Outcome = Result<String, String>;

fn text(e: impl ToString) -> String {
    e.to_string()
}

/// A graded box of 240 cells (weights and deltas not all equal).
fn block() -> CfdResult<Mesh> {
    BoxMesh {
        lengths: Vec3::new(1.0, 0.7, 0.4),
        grading: [1.7, 0.6, 1.3],
        cells: [8, 6, 5],
        ..BoxMesh::default()
    }
    .build()
}

fn value(mesh: &Mesh, cell: usize) -> Real {
    cell as Real + mesh.cell_centres()[cell].x.sqrt()
}

fn bits(v: &Vec3) -> [u64; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

/// The halo of this rank's sub-domain of `d`, filled by the exchange of a scalar set from
/// the global cell and of the cell centres, holds the owners' values to the bit (vectors
/// rotated across a rotational cyclic).
fn halo_exact(comm: &MpiCommunicator, mesh: &Mesh, d: &CellDecomposition) -> Outcome {
    let local = LocalMesh::new(mesh, d, comm.rank()).map_err(text)?;
    let exchange = HaloExchange::new(&local, comm).map_err(text)?;
    let cells = local.cell_to_global();
    let owned: Vec<Real> = cells.iter().map(|&c| value(mesh, c)).collect();
    let mut halo = vec![Real::NAN; local.halo_len()];
    exchange.update(&owned, &mut halo).map_err(text)?;
    for (h, slot) in halo.iter().zip(local.halo()) {
        if h.to_bits() != value(mesh, slot.global_cell).to_bits() {
            return Err(format!("halo slot of cell {}: {h}", slot.global_cell));
        }
    }
    let owned: Vec<Vec3> = cells.iter().map(|&c| mesh.cell_centres()[c]).collect();
    let mut halo = vec![Vec3::repeat(Real::NAN); local.halo_len()];
    exchange.update_vectors(&owned, &mut halo).map_err(text)?;
    let mut rotated = 0;
    for (h, slot) in halo.iter().zip(local.halo()) {
        let far = mesh.cell_centres()[slot.global_cell];
        rotated += usize::from(slot.rotation.is_some());
        if bits(h) != bits(&slot.rotation.map_or(far, |r| r * far)) {
            return Err(format!("halo vector of cell {}: {h:?}", slot.global_cell));
        }
    }
    let slots = gather_sum(comm, local.halo_len())?;
    let rotated = gather_sum(comm, rotated)?;
    Ok(format!("{slots} halo slots, {rotated} rotated"))
}

/// The sum over the ranks of a count.
fn gather_sum(comm: &MpiCommunicator, n: usize) -> Result<usize, String> {
    let all = comm.all_gather(&(n as u64).to_le_bytes()).map_err(text)?;
    Ok(all
        .iter()
        .map(|b| u64::from_le_bytes(b.as_slice().try_into().unwrap_or([0; 8])) as usize)
        .sum())
}

/// Time step of the diffusion step (s); diffusivity 1 m²/s.
const DT: Real = 0.01;

/// One backward-Euler step of `∂φ/∂t = ∇²φ + s` on a mesh (OpenFOAM's
/// `fvm::ddt(phi) == fvm::laplacian(phi) + s`, orthogonal): `|S_f|·Δ_f` (face area magnitude ×
/// delta coefficient) between the cells of every internal face, and of every processor face
/// (an interface coefficient to its halo slot), Dirichlet `φ = 1 + y` on `xmin`, zero gradient
/// elsewhere, `V/Δt` on the diagonal. Rows strictly diagonally dominant by at least `V/Δt`.
struct Diffusion {
    diag: Vec<Real>,
    upper: Vec<Real>,
    lower: Vec<Real>,
    owner: Vec<usize>,
    neighbour: Vec<usize>,
    interfaces: Vec<(usize, usize, Real)>,
    b: Vec<Real>,
}

impl Diffusion {
    fn assemble(mesh: &Mesh, local: Option<&LocalMesh>) -> Diffusion {
        let n_internal = mesh.n_internal_faces();
        let coefficient = |f: usize| mesh.face_area_magnitudes()[f] * mesh.delta_coeffs()[f];
        let mut s = Diffusion {
            diag: mesh.cell_volumes().iter().map(|v| v / DT).collect(),
            upper: Vec::with_capacity(n_internal),
            lower: Vec::with_capacity(n_internal),
            owner: mesh.owner()[..n_internal].to_vec(),
            neighbour: mesh.neighbour().to_vec(),
            interfaces: Vec::new(),
            b: mesh
                .cell_centres()
                .iter()
                .zip(mesh.cell_volumes())
                .map(|(x, v)| v / DT * x.x + v * ((3.0 * x.x).sin() + x.y * x.z))
                .collect(),
        };
        for f in 0..n_internal {
            let a = coefficient(f);
            s.upper.push(-a);
            s.lower.push(-a);
            s.diag[mesh.owner()[f]] += a;
            s.diag[mesh.neighbour()[f]] += a;
        }
        for patch in mesh.patches() {
            if patch.name != "xmin" {
                continue;
            }
            for f in patch.faces() {
                let (a, c) = (coefficient(f), mesh.owner()[f]);
                s.diag[c] += a;
                s.b[c] += a * (1.0 + mesh.face_centres()[f].y);
            }
        }
        for p in local.map_or(&[][..], |l| l.processor_patches()) {
            for (f, slot) in p.faces().zip(p.slots()) {
                let (a, c) = (coefficient(f), mesh.owner()[f]);
                s.diag[c] += a;
                s.interfaces.push((c, slot, -a));
            }
        }
        s
    }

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

/// Solves this rank's part of the diffusion step on `d` from zero; the local solution and
/// the iterations.
fn solve_part(
    comm: &MpiCommunicator,
    local: &LocalMesh,
    part: &Diffusion,
    params: &LinearSolverParams,
) -> CfdResult<(Vec<Real>, usize, Real)> {
    let halo = HaloExchange::new(local, comm)?;
    let system = DecomposedSystem {
        local: part.system(),
        interfaces: &part.interfaces,
        halo: &halo,
    };
    let mut x = vec![0.0; local.n_owned()];
    let mut workspace = SolverWorkspace::default();
    let performance =
        solve_decomposed(&system, comm, &mut x, &part.b, params, &mut workspace, "T")?;
    Ok((x, performance.iterations, performance.final_residual))
}

/// The decomposed solve against the serial one of the global system (solved on every rank):
/// two solutions whose residuals are `r₁`, `r₂` differ by at most `(‖r₁‖_∞ + ‖r₂‖_∞)/δ` in
/// the maximum norm, `δ = min V/Δt` the rows' diagonal dominance; and the same bits twice.
fn diffusion_matches_serial(
    comm: &MpiCommunicator,
    mesh: &Mesh,
    d: &CellDecomposition,
    params: &LinearSolverParams,
) -> Outcome {
    let global = Diffusion::assemble(mesh, None);
    let mut expected = vec![0.0; mesh.n_cells()];
    let mut workspace = SolverWorkspace::default();
    let serial = solve(
        &global.system(),
        &mut expected,
        &global.b,
        params,
        &mut workspace,
        "T",
    )
    .map_err(text)?;
    let local = LocalMesh::new(mesh, d, comm.rank()).map_err(text)?;
    let part = Diffusion::assemble(local.mesh(), Some(&local));
    let (x, iterations, residual) = solve_part(comm, &local, &part, params).map_err(text)?;
    let (again, _, _) = solve_part(comm, &local, &part, params).map_err(text)?;
    if x.iter()
        .zip(&again)
        .any(|(a, b)| a.to_bits() != b.to_bits())
    {
        return Err("a second solve gave other bits".into());
    }
    if residual >= params.tolerance {
        return Err(format!("final residual {residual:e}"));
    }
    // The ranks' solutions in global numbering.
    let bytes: Vec<u8> = x.iter().flat_map(|v| v.to_le_bytes()).collect();
    let all = comm.all_gather(&bytes).map_err(text)?;
    let mut gathered = vec![Real::NAN; mesh.n_cells()];
    for (r, piece) in all.iter().enumerate() {
        for (&c, chunk) in d.cells_of(r).iter().zip(piece.chunks_exact(8)) {
            gathered[c] = Real::from_le_bytes(chunk.try_into().map_err(text)?);
        }
    }
    let margin = mesh
        .cell_volumes()
        .iter()
        .map(|v| v / DT)
        .fold(Real::INFINITY, Real::min);
    let bound = (global.residual_max(&gathered) + global.residual_max(&expected)) / margin + 1e-13;
    let difference = gathered
        .iter()
        .zip(&expected)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, Real::max);
    // One rank: the sub-domain is the global mesh, so the serial bits.
    if comm.size() == 1 && (difference != 0.0 || iterations != serial.iterations) {
        return Err(format!("one rank differs from serial by {difference:e}"));
    }
    if !(difference <= bound && bound < 1e-8) {
        return Err(format!(
            "differs from serial by {difference:e}, bound {bound:e}"
        ));
    }
    Ok(format!(
        "{iterations} iterations (serial {}), |x − serial| {difference:.1e} ≤ {bound:.1e}",
        serial.iterations
    ))
}

/// The rank given bad input in the error cases: the last.
fn bad_rank(comm: &MpiCommunicator) -> usize {
    comm.size() - 1
}

/// `outcome` on this rank is the bad rank's own error (`own` holds) or, elsewhere, `Comm`
/// from the bad rank.
fn refused_everywhere<T>(
    comm: &MpiCommunicator,
    outcome: CfdResult<T>,
    own: impl Fn(&CfdError) -> bool,
) -> Outcome {
    match outcome {
        Ok(_) => Err("no error".into()),
        Err(e) if comm.rank() == bad_rank(comm) && own(&e) => Ok(format!("refused here: {e}")),
        Err(CfdError::Comm(CommError::Remote { rank, message })) if rank == bad_rank(comm) => {
            Ok(format!("refused from rank {rank}: {message}"))
        }
        Err(e) => Err(format!("wrong error: {e}")),
    }
}

/// A field one value short on the last rank: the halo exchange and the solve fail on every
/// rank, and an exchange afterwards still works (all ranks took the same path).
fn wrong_length_refused(comm: &MpiCommunicator, mesh: &Mesh) -> Outcome {
    let n = comm.size();
    let d = CellDecomposition::simple(mesh, [1, n, 1]).map_err(text)?;
    let local = LocalMesh::new(mesh, &d, comm.rank()).map_err(text)?;
    let exchange = HaloExchange::new(&local, comm).map_err(text)?;
    let short = usize::from(comm.rank() == bad_rank(comm));
    let owned = vec![1.0; local.n_owned() - short];
    let mut halo = vec![0.0; local.halo_len()];
    let expected = local.n_owned();
    let is_short = |e: &CfdError| {
        matches!(e, CfdError::Core(CoreError::LengthMismatch { expected: x, .. }) if *x == expected)
            && e.to_string().contains("owned")
    };
    let first = refused_everywhere(comm, exchange.update(&owned, &mut halo), is_short)?;
    let owned = vec![1.0; local.n_owned()];
    exchange.update(&owned, &mut halo).map_err(text)?;
    if halo.iter().any(|&h| h != 1.0) {
        return Err("the exchange after the error brought wrong values".into());
    }
    let part = Diffusion::assemble(local.mesh(), Some(&local));
    let system = DecomposedSystem {
        local: part.system(),
        interfaces: &part.interfaces,
        halo: &exchange,
    };
    let mut x = vec![0.0; local.n_owned()];
    let b = &part.b[..part.b.len() - short];
    let params = params(
        SolverKind::Cg(Preconditioner::Incomplete),
        Preconditioner::None,
    );
    let solved = solve_decomposed(
        &system,
        comm,
        &mut x,
        b,
        &params,
        &mut SolverWorkspace::default(),
        "T",
    );
    let second = refused_everywhere(comm, solved, |e| {
        matches!(e, CfdError::Core(CoreError::LengthMismatch { .. }))
    })?;
    Ok(format!("{first}; {second}"))
}

/// A folder shared by the ranks: rank 0's process id names it.
fn shared_dir(comm: &MpiCommunicator, tag: &str) -> Result<PathBuf, String> {
    let all = comm
        .all_gather(&std::process::id().to_le_bytes())
        .map_err(text)?;
    let pid = u32::from_le_bytes(all[0].as_slice().try_into().map_err(text)?);
    Ok(std::env::temp_dir().join(format!("xdem-mpi-cfd-{tag}-{pid}")))
}

/// An output folder missing on the last rank only: every rank gets the error, the bad rank
/// its own naming its piece.
fn unwritable_output_refused(comm: &MpiCommunicator, mesh: &Mesh) -> Outcome {
    let d = CellDecomposition::bisection(mesh, comm.size()).map_err(text)?;
    let local = LocalMesh::new(mesh, &d, comm.rank()).map_err(text)?;
    let dir = std::env::temp_dir();
    let missing = shared_dir(comm, "missing")?.join("not-there");
    let target = if comm.rank() == bad_rank(comm) {
        &missing
    } else {
        &dir
    };
    let p = vec![0.0; local.n_owned()];
    let piece = format!("not-there/gas_{}.vtu", bad_rank(comm));
    let written = write_pvtu(comm, target, "gas", &local, &[("p", CellData::Scalar(&p))]);
    refused_everywhere(
        comm,
        written,
        |e| matches!(e, CfdError::Output { path, .. } if path.ends_with(&piece)),
    )
}

/// The parallel VTK written under MPI: each rank's piece is, byte for byte, what the serial
/// writer gives for that sub-domain (rank 0 writes the references), the `.pvtu` names every
/// piece and array, and a series' `.pvd` lists its outputs.
fn parallel_vtk(comm: &MpiCommunicator, mesh: &Mesh) -> Outcome {
    let n = comm.size();
    let d = CellDecomposition::hierarchical(mesh, [n, 1, 1], "xyz").map_err(text)?;
    let dir = shared_dir(comm, "vtk")?;
    let local = LocalMesh::new(mesh, &d, comm.rank()).map_err(text)?;
    let fields = |local: &LocalMesh| {
        let cells = local.cell_to_global();
        let id: Vec<Real> = cells.iter().map(|&c| c as Real).collect();
        let u: Vec<Vec3> = cells.iter().map(|&c| mesh.cell_centres()[c]).collect();
        (id, u)
    };
    let (id, u) = fields(&local);
    let arrays = [("id", CellData::Scalar(&id)), ("U", CellData::Vector(&u))];
    let mut series = ParallelVtuSeries::new(&dir, "gas", comm).map_err(text)?;
    series.write(comm, 0.0, &local, &arrays).map_err(text)?;
    let pvtu = series.write(comm, 0.5, &local, &arrays).map_err(text)?;
    if comm.rank() != 0 {
        return Ok("piece written".into());
    }
    let check = || -> Outcome {
        for r in 0..n {
            let other = LocalMesh::new(mesh, &d, r).map_err(text)?;
            let (id, u) = fields(&other);
            let reference = dir.join(format!("reference_{r}.vtu"));
            write_vtu(
                &reference,
                other.mesh(),
                &[("id", CellData::Scalar(&id)), ("U", CellData::Vector(&u))],
            )
            .map_err(text)?;
            let piece = dir.join(format!("gas_00001_{r}.vtu"));
            if std::fs::read(&piece).map_err(text)? != std::fs::read(&reference).map_err(text)? {
                return Err(format!(
                    "{} differs from the serial writer's",
                    piece.display()
                ));
            }
        }
        let joined = std::fs::read_to_string(&pvtu).map_err(text)?;
        for r in 0..n {
            if !joined.contains(&format!("<Piece Source=\"gas_00001_{r}.vtu\"/>")) {
                return Err(format!("{} does not name rank {r}'s piece", pvtu.display()));
            }
        }
        for name in ["id", "U", "cellVolume"] {
            if !joined.contains(&format!("Name=\"{name}\"")) {
                return Err(format!("{} does not declare {name}", pvtu.display()));
            }
        }
        let pvd = std::fs::read_to_string(series.pvd_path()).map_err(text)?;
        if !(pvd.contains("gas_00000.pvtu") && pvd.contains("gas_00001.pvtu")) {
            return Err(format!("{pvd} does not list both outputs"));
        }
        Ok(format!("{n} pieces as the serial writer's, .pvtu and .pvd"))
    };
    let outcome = check();
    let _ = std::fs::remove_dir_all(&dir);
    outcome
}

/// The Re = 100 cavity of `xdem-cfd/tests/parallel_ghia.rs` (32², its bounds and figures)
/// on the ranks of `d`, marched to the steady state; rank 0 gathers the velocity and checks
/// it against Ghia's table (within `GHIA_BOUND`) and against its own serial run (the same
/// steps, every cell within `SERIAL_BOUND`).
fn cavity_ghia(comm: &MpiCommunicator, d: &CellDecomposition) -> Outcome {
    use ghia_case::*;
    let global = mesh().map_err(text)?;
    let local = LocalMesh::new(&global, d, comm.rank()).map_err(text)?;
    let cells = local.cell_to_global()[..local.n_owned()].to_vec();
    let mut solver = PorousReactingSolver::decomposed(
        local,
        comm,
        mixture().map_err(text)?,
        initial(),
        boundaries(LID),
        params(),
        1e-3,
    )
    .map_err(text)?;
    let max = |x| Ok(comm.all_reduce_max(x)?);
    let steps = march(&mut solver, &max).map_err(text)??;
    let mine: Vec<(usize, [Real; 3])> = cells
        .iter()
        .zip(solver.state().velocity)
        .map(|(&c, u)| (c, [u.x, u.y, u.z]))
        .collect();
    let all = comm
        .all_gather(&encode(&mine, comm.rank()).map_err(text)?)
        .map_err(text)?;
    if comm.rank() != 0 {
        return Ok(format!("{steps} steps"));
    }
    let mut velocity = vec![Vec3::repeat(Real::NAN); global.n_cells()];
    for (rank, bytes) in all.iter().enumerate() {
        for (c, u) in decode::<Vec<(usize, [Real; 3])>>(bytes, rank).map_err(text)? {
            velocity[c] = Vec3::from(u);
        }
    }
    let ghia = compare(&global, &velocity, LID, RE100).map_err(text)?;
    let error = ghia_error(&ghia);
    if error >= GHIA_BOUND {
        return Err(format!("Ghia: max(|du|, |dv|) = {error:.5} ≥ {GHIA_BOUND}"));
    }
    let mut serial = PorousReactingSolver::new(
        Arc::new(global.clone()),
        mixture().map_err(text)?,
        initial(),
        boundaries(LID),
        params(),
        1e-3,
    )
    .map_err(text)?;
    let serial_steps = march(&mut serial, &Ok).map_err(text)??;
    let difference = cell_difference(&velocity, serial.state().velocity);
    if serial_steps != steps || difference >= SERIAL_BOUND {
        return Err(format!(
            "against serial: {steps} steps (serial {serial_steps}), |ΔU| {difference:e} m/s"
        ));
    }
    Ok(format!(
        "{steps} steps, Ghia {error:.5} < {GHIA_BOUND}, |U − serial| {difference:.1e} m/s"
    ))
}

fn main() {
    let comm = MpiCommunicator::initialize().expect("MPI initializes once");
    let n = comm.size();
    let mut cases: Vec<(String, Outcome)> = Vec::new();
    let meshes = block().and_then(|b| Ok((b, CylinderSector::paper_geometry_1().build()?)));
    let (mesh, sector) = match meshes {
        Ok(m) => m,
        Err(e) => {
            eprintln!("mpi_cfd: the meshes: {e}");
            std::process::exit(1);
        }
    };
    let decompositions = |mesh: &Mesh| -> Vec<(String, CfdResult<CellDecomposition>)> {
        vec![
            (
                format!("simple {n}x1x1"),
                CellDecomposition::simple(mesh, [n, 1, 1]),
            ),
            (
                format!("hierarchical 1x1x{n} zxy"),
                CellDecomposition::hierarchical(mesh, [1, 1, n], "zxy"),
            ),
            (
                format!("bisection {n}"),
                CellDecomposition::bisection(mesh, n),
            ),
        ]
    };
    for (what, m) in [("block", &mesh), ("cylinder sector", &sector)] {
        for (method, d) in decompositions(m) {
            let outcome = d.map_err(text).and_then(|d| halo_exact(&comm, m, &d));
            cases.push((format!("halo exchange, {what}, {method}"), outcome));
        }
    }
    let solvers = [
        (
            "CG+DIC",
            params(
                SolverKind::Cg(Preconditioner::Incomplete),
                Preconditioner::None,
            ),
        ),
        (
            "CG+GAMG",
            params(SolverKind::Cg(Preconditioner::Gamg), Preconditioner::None),
        ),
        (
            "BiCGStab+DILU",
            params(SolverKind::BiCgStab, Preconditioner::Incomplete),
        ),
    ];
    for (method, d) in decompositions(&mesh) {
        for (solver, p) in &solvers {
            let outcome = d
                .as_ref()
                .map_err(text)
                .and_then(|d| diffusion_matches_serial(&comm, &mesh, d, p));
            cases.push((format!("diffusion step, {method}, {solver}"), outcome));
        }
    }
    cases.push((
        "a field one short on one rank".into(),
        wrong_length_refused(&comm, &mesh),
    ));
    cases.push((
        "an output folder missing on one rank".into(),
        unwritable_output_refused(&comm, &mesh),
    ));
    cases.push(("parallel VTK".into(), parallel_vtk(&comm, &mesh)));
    match ghia_case::mesh() {
        Ok(cavity) => {
            for (method, d) in [
                (
                    format!("bisection {n}"),
                    CellDecomposition::bisection(&cavity, n),
                ),
                (
                    format!("simple 1x{n}x1"),
                    CellDecomposition::simple(&cavity, [1, n, 1]),
                ),
            ] {
                let outcome = d.map_err(text).and_then(|d| cavity_ghia(&comm, &d));
                cases.push((format!("Re = 100 cavity against Ghia, {method}"), outcome));
            }
        }
        Err(e) => cases.push(("Re = 100 cavity against Ghia".into(), Err(text(e)))),
    }

    let failed = report::agree_and_print(&comm, "mpi_cfd", &cases);
    drop(comm);
    if failed > 0 {
        std::process::exit(1);
    }
}
