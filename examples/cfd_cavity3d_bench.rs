//! Gas-phase benchmark against OpenFOAM's rhoPimpleFoam (`shared/bench/README.md` §2): the 3-D
//! lid-driven cavity, a cube of side 0.1 m with N³ uniform hexahedra (N = 40), the lid (y = 0.1
//! m) moving at 1 m/s along x, the other walls at rest; air as a perfect gas with constant
//! properties (M = 28.9 g/mol, c_p = 1007 J/(kg K), μ = 1.84·10⁻⁵ Pa s, Pr = 0.7), initially
//! p = 10⁵ Pa, T = 300 K, at rest, k = 0.00325 m²/s², ϵ = 0.000765 m²/s³; standard k–ε with wall
//! functions; implicit Euler, Δt = 0.01 s, 20 steps; PIMPLE with 1 outer corrector, 2 pressure
//! correctors, momentum predictor; limited-linear convection; the linear tolerances of the
//! OpenFOAM case (p: 10⁻⁶ absolute, 0.01 relative, 0 on the final corrector; U, h, k, ϵ:
//! 10⁻⁵ absolute, relative 0 since the only outer iteration is the final one).
//!
//! Writes the centre-line profile u_x(y) at x = z = 0.05 m as CSV (`y,u`) and prints
//! `seconds_per_step=VALUE` last: the process's CPU time (all threads, set-up included) divided
//! by the 20 steps — the same measure as the `ExecutionTime` of OpenFOAM that
//! `openfoam-cavity3d.sh` reports, which stays meaningful on a loaded machine. The wall time of
//! the stepping loop is printed on the line before. For the comparison with the serial
//! OpenFOAM run use `RAYON_NUM_THREADS=1`.
//!
//! `--p-solver` picks the pressure solver of both correctors: `pcg` (DIC-preconditioned CG,
//! the default, as OpenFOAM's case), `gamg` (stand-alone algebraic multigrid, OpenFOAM's
//! `GAMG`) or `gamg-pcg` (CG preconditioned by one GAMG V-cycle); each step line ends with the
//! pressure solver's iterations (V-cycles for `gamg`) in that step.
//!
//! `--scalar-solver` picks the solver of U, h, k and ϵ: `bicgstab` (DILU-preconditioned
//! BiCGStab, the default) or `smooth` (OpenFOAM's `smoothSolver` with `symGaussSeidel`, the
//! residual checked every sweep: what the OpenFOAM case uses); same tolerances.
//!
//! The GAMG controls are options too, as in OpenFOAM's `fvSolution`: `--gamg-merge-passes`,
//! `--gamg-sweeps` (pre and post; `--gamg-pre-sweeps` sets the first alone), `--gamg-coarsest-cells` and `--gamg-k-cycle` (the K-cycle
//! instead of the V-cycle). `--dt` sets the time step (default 0.01 s, the case's); a size
//! series at a fixed Courant number scales it with the cell size, Δt = 0.01 s · 40 / N.
//!
//! **On MPI ranks** (built with the umbrella crate's feature `mpi`): `mpirun -np N
//! target/release/examples/cfd_cavity3d_bench 40` splits the mesh by recursive bisection into N
//! sub-domains and runs the decomposed solver (`PorousReactingSolver::decomposed`); rank 0
//! prints the steps, gathers the centre line and prints the same last lines (`ranks=N`; its
//! process's CPU time, as OpenFOAM's `-parallel` `ExecutionTime` is the master's). Compare with
//! `openfoam-cavity3d.sh WORKDIR 40 N`. Rank 0 also prints, per rank, the halo exchanges,
//! bytes sent and collectives per step and the share of the loop's wall time spent in them
//! (`communication_share`, waiting for the other ranks included), and the processor faces.
//!
//! Run: `cargo run --release --example cfd_cavity3d_bench [N] [CSV] [--p-solver pcg|gamg|gamg-pcg] [--scalar-solver bicgstab|smooth]`
//! (defaults 40, `output/cfd_cavity3d_centreline.csv`, `pcg` and `bicgstab`).

use std::sync::Arc;
use std::time::Instant;
use xdem_cfd::fluid::{Exchange, FluidSolver};
use xdem_cfd::fvc::GradScheme;
use xdem_cfd::fvm::{ConvectionScheme, DivScheme};
use xdem_cfd::linear::gamg::{Cycle, GamgParams};
use xdem_cfd::linear::smooth::Smoother;
use xdem_cfd::linear::{LinearSolverParams, Preconditioner, SolverKind};
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::mesh::{Mesh, PatchKind};
#[cfg(feature = "mpi")]
use xdem_cfd::parallel::{CellDecomposition, LocalMesh};
use xdem_cfd::reacting::{
    ConstantGas, ErgunResistance, GasBoundary, GasDomain, InitialGas, KEpsilonParams,
    PorousReactingParams, PorousReactingSolver, TurbulenceModel,
};
#[cfg(feature = "mpi")]
use xdem_core::comm::{Communicator, decode, encode};
use xdem_core::{GasMixture, Species, Vec3};

const SIDE: f64 = 0.1;

/// A communicator that counts what passes through it and the wall time spent in it (waiting
/// for the other ranks included): the communication share of a decomposed run.
#[cfg(feature = "mpi")]
mod counted {
    use std::cell::Cell;
    use std::time::Instant;
    use xdem_core::comm::{CommError, Communicator};

    /// Counts of one rank.
    #[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
    pub struct Counts {
        /// Point-to-point exchanges (halo swaps and the like).
        pub exchanges: u64,
        /// Bytes this rank sent in them.
        pub bytes: u64,
        /// Collectives: gathers, maxima, agreements (global sums and decisions).
        pub collectives: u64,
        /// Wall time inside the calls, s.
        pub seconds: f64,
    }

    /// `inner` with counts.
    pub struct Counted<'a, C: Communicator> {
        inner: &'a C,
        counts: Cell<Counts>,
    }

    impl<'a, C: Communicator> Counted<'a, C> {
        pub fn new(inner: &'a C) -> Self {
            Self {
                inner,
                counts: Cell::new(Counts::default()),
            }
        }

        pub fn counts(&self) -> Counts {
            self.counts.get()
        }

        /// Zeroes the counts (after the set-up).
        pub fn reset(&self) {
            self.counts.set(Counts::default());
        }

        fn timed<T>(&self, collective: bool, bytes: u64, call: impl FnOnce() -> T) -> T {
            let start = Instant::now();
            let out = call();
            let mut c = self.counts.get();
            if collective {
                c.collectives += 1;
            } else {
                c.exchanges += 1;
                c.bytes += bytes;
            }
            c.seconds += start.elapsed().as_secs_f64();
            self.counts.set(c);
            out
        }
    }

    impl<C: Communicator> Communicator for Counted<'_, C> {
        fn rank(&self) -> usize {
            self.inner.rank()
        }
        fn size(&self) -> usize {
            self.inner.size()
        }
        fn exchange(
            &self,
            outgoing: &[(usize, Vec<u8>)],
            sources: &[usize],
        ) -> Result<Vec<Vec<u8>>, CommError> {
            let bytes = outgoing.iter().map(|(_, b)| b.len() as u64).sum();
            self.timed(false, bytes, || self.inner.exchange(outgoing, sources))
        }
        fn all_gather(&self, bytes: &[u8]) -> Result<Vec<Vec<u8>>, CommError> {
            self.timed(true, 0, || self.inner.all_gather(bytes))
        }
        fn all_reduce_max(&self, value: f64) -> Result<f64, CommError> {
            self.timed(true, 0, || self.inner.all_reduce_max(value))
        }
        fn agree(&self, local: Result<(), String>) -> Result<(), CommError> {
            self.timed(true, 0, || self.inner.agree(local))
        }
    }
}

/// CPU time of this process so far (user + system, all threads), in seconds, from
/// `/proc/self/stat` (Linux; clock ticks of 1/100 s, the fixed user-space `USER_HZ`).
fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let user: f64 = fields.get(11)?.parse().ok()?;
    let system: f64 = fields.get(12)?.parse().ok()?;
    Some((user + system) / 100.0)
}
const STEPS: usize = 20;
/// The case's time step, s (at 40³ cells; `--dt` changes it).
const DT: f64 = 0.01;

/// Pressure solver of the benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum PressureSolver {
    /// CG with DIC (OpenFOAM's case).
    Pcg,
    /// Stand-alone GAMG.
    Gamg,
    /// CG preconditioned by a GAMG V-cycle.
    GamgPcg,
}

/// Solver of U, h, k and ϵ.
#[derive(Clone, Copy, clap::ValueEnum)]
enum TransportSolver {
    /// BiCGStab with DILU (the default).
    Bicgstab,
    /// OpenFOAM's smoothSolver with symmetric Gauss–Seidel, the residual checked every sweep
    /// (the OpenFOAM case's choice).
    Smooth,
}

/// Gas-phase benchmark: the 3-D lid-driven cavity against rhoPimpleFoam.
#[derive(clap::Parser)]
#[command(name = "cfd_cavity3d_bench")]
struct Cli {
    /// Cells along each side
    #[arg(default_value_t = 40, value_parser = xdem_app::options::at_least_one)]
    n: usize,
    /// Centre-line profile CSV
    #[arg(default_value = "output/cfd_cavity3d_centreline.csv")]
    csv: String,
    /// Pressure solver of both correctors
    #[arg(long, value_enum, default_value_t = PressureSolver::Pcg)]
    p_solver: PressureSolver,
    /// Solver of U, h, k and ϵ
    #[arg(long, value_enum, default_value_t = TransportSolver::Bicgstab)]
    scalar_solver: TransportSolver,
    /// Time step, s (the size series keeps the Courant number by Δt = 0.01 s · 40 / N)
    #[arg(long, default_value_t = DT, value_parser = xdem_app::options::positive_seconds)]
    dt: f64,
    /// GAMG: pairwise merge passes per level (OpenFOAM's `mergeLevels`)
    #[arg(long, default_value_t = GamgParams::default().merge_passes)]
    gamg_merge_passes: usize,
    /// GAMG: Gauss–Seidel sweeps before and after each coarse correction
    #[arg(long, default_value_t = GamgParams::default().pre_sweeps)]
    gamg_sweeps: usize,
    /// GAMG: sweeps before the coarse correction, if not `--gamg-sweeps`
    #[arg(long)]
    gamg_pre_sweeps: Option<usize>,
    /// GAMG: the K-cycle instead of the V-cycle
    #[arg(long)]
    gamg_k_cycle: bool,
    /// GAMG: cells on the coarsest level (OpenFOAM's `nCellsInCoarsestLevel`)
    #[arg(long, default_value_t = GamgParams::default().coarsest_cells)]
    gamg_coarsest_cells: usize,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let Cli {
        n,
        csv,
        p_solver,
        scalar_solver,
        gamg_merge_passes,
        gamg_sweeps,
        gamg_coarsest_cells,
        gamg_k_cycle,
        gamg_pre_sweeps,
        dt,
    } = clap::Parser::parse();
    let gamg = GamgParams {
        merge_passes: gamg_merge_passes,
        pre_sweeps: gamg_pre_sweeps.unwrap_or(gamg_sweeps),
        post_sweeps: gamg_sweeps,
        coarsest_cells: gamg_coarsest_cells,
        cycle: if gamg_k_cycle { Cycle::K } else { Cycle::V },
        ..GamgParams::default()
    };
    let wall = || ("fixedWalls".to_string(), PatchKind::Wall);
    let mesh = Arc::new(
        BoxMesh {
            origin: Vec3::zeros(),
            lengths: Vec3::new(SIDE, SIDE, SIDE),
            cells: [n, n, n],
            grading: [1.0; 3],
            sides: [
                wall(),
                wall(),
                wall(),
                ("movingWall".to_string(), PatchKind::Wall),
                wall(),
                wall(),
            ],
        }
        .build()?,
    );
    let scheme = DivScheme {
        interpolation: ConvectionScheme::LimitedLinear(1.0),
        bounded: false,
        gradient: GradScheme::GaussLinear,
    };
    let p_kind = match p_solver {
        PressureSolver::Pcg => SolverKind::Cg(Preconditioner::Incomplete),
        PressureSolver::Gamg => SolverKind::Gamg,
        PressureSolver::GamgPcg => SolverKind::Cg(Preconditioner::Gamg),
    };
    let p_solver = LinearSolverParams {
        kind: p_kind,
        tolerance: 1e-6,
        rel_tol: 0.01,
        gamg,
        ..LinearSolverParams::default()
    };
    let final_solver = LinearSolverParams {
        kind: match scalar_solver {
            TransportSolver::Bicgstab => SolverKind::BiCgStab,
            TransportSolver::Smooth => SolverKind::Smooth(Smoother::default()),
        },
        preconditioner: Preconditioner::Incomplete,
        tolerance: 1e-5,
        rel_tol: 0.0,
        ..LinearSolverParams::default()
    };
    let params = PorousReactingParams {
        momentum_convection: scheme,
        scalar_convection: scheme,
        n_outer_correctors: 1,
        n_correctors: 2,
        momentum_predictor: true,
        u_solver: final_solver,
        p_solver,
        p_final_solver: LinearSolverParams {
            rel_tol: 0.0,
            ..p_solver
        },
        scalar_solver: final_solver,
        porous_resistance: false,
        non_orthogonal_correction: false,
        species_diffusion: false,
        constant_properties: Some(ConstantGas {
            molar_mass: 28.9e-3,
            heat_capacity: 1007.0,
            viscosity: 1.84e-5,
            prandtl: 0.7,
        }),
        turbulence: TurbulenceModel::KEpsilon(KEpsilonParams {
            initial_k: 0.00325,
            initial_epsilon: 0.000765,
            ..KEpsilonParams::default()
        }),
        ..PorousReactingParams::default()
    };
    let mixture = GasMixture::new(&[Species::N2])?;
    let initial = InitialGas {
        pressure: 1.0e5,
        temperature: 300.0,
        velocity: Vec3::zeros(),
        mass_fractions: vec![1.0],
    };
    let boundaries = vec![
        (
            "movingWall",
            GasBoundary::MovingWall {
                velocity: Vec3::new(1.0, 0.0, 0.0),
                temperature: None,
            },
        ),
        ("fixedWalls", GasBoundary::Wall { temperature: None }),
    ];
    #[cfg(feature = "mpi")]
    {
        let world = xdem::mpi::MpiCommunicator::initialize()?;
        if world.size() > 1 {
            let comm = counted::Counted::new(&world);
            let decomposition = CellDecomposition::bisection(&mesh, comm.size())?;
            let local = LocalMesh::new(&mesh, &decomposition, comm.rank())?;
            let cells = local.cell_to_global()[..local.n_owned()].to_vec();
            let mut solver = PorousReactingSolver::decomposed(
                local, &comm, mixture, initial, boundaries, params, 1.0,
            )?;
            let leader = comm.rank() == 0;
            comm.reset();
            let timing = stepping(&mut solver, dt, leader)?;
            let counts = comm.counts();
            let every = world.all_gather(&encode(&counts, comm.rank())?)?;
            // The centre line from every rank's own cells, gathered on rank 0.
            let mine: Vec<(usize, f64)> = cells
                .iter()
                .zip(solver.state().velocity.iter())
                .map(|(&c, u)| (c, u.x))
                .collect();
            let all = comm.all_gather(&encode(&mine, comm.rank())?)?;
            if leader {
                let mut u = vec![0.0; mesh.n_cells()];
                for (rank, bytes) in all.iter().enumerate() {
                    for (c, ux) in decode::<Vec<(usize, f64)>>(bytes, rank)? {
                        u[c] = ux;
                    }
                }
                write_centre_line(&mesh, n, &u, &csv)?;
                // Per rank, over the 20 steps: the share of the loop's wall time spent in
                // communication (waiting for the others included) and the halo traffic.
                for (rank, bytes) in every.iter().enumerate() {
                    let c: counted::Counts = decode(bytes, rank)?;
                    println!(
                        "rank {rank}: exchanges_per_step={:.1} bytes_sent_per_step={:.0} collectives_per_step={:.1} communication_share={:.3}",
                        c.exchanges as f64 / STEPS as f64,
                        c.bytes as f64 / STEPS as f64,
                        c.collectives as f64 / STEPS as f64,
                        c.seconds / timing.0
                    );
                }
                println!("processor_faces={}", decomposition.processor_faces());
                report(&mesh, &csv, timing, &format!("ranks={}", comm.size()));
            }
            return Ok(());
        }
    }
    let mut solver =
        PorousReactingSolver::new(Arc::clone(&mesh), mixture, initial, boundaries, params, 1.0)?;
    let timing = stepping(&mut solver, dt, true)?;
    let u: Vec<f64> = solver.state().velocity.iter().map(|u| u.x).collect();
    write_centre_line(&mesh, n, &u, &csv)?;
    report(
        &mesh,
        &csv,
        timing,
        &format!("threads={}", rayon::current_num_threads()),
    );
    Ok(())
}

/// Runs the 20 steps (printing a line per step when `print`); returns the wall time of the
/// loop and the process's CPU time at its end, s.
fn stepping<D: GasDomain>(
    solver: &mut PorousReactingSolver<ErgunResistance, D>,
    dt: f64,
    print: bool,
) -> Result<(f64, f64), Box<dyn std::error::Error>> {
    let exchange = Exchange::default();
    let start = Instant::now();
    let mut p_iterations = 0;
    for step in 0..STEPS {
        let report = solver.advance(dt, &exchange)?;
        let total = solver.pressure_solver_iterations();
        if print {
            println!(
                "step {:>2}: t = {:.2} s, Co = {:.3}, continuity {:.2e}, residuals {}, p iterations {}",
                step + 1,
                report.time,
                report.max_courant,
                report.continuity_error,
                report
                    .residuals
                    .iter()
                    .map(|(name, r)| format!("{name} {r:.2e}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                total - p_iterations
            );
        }
        p_iterations = total;
    }
    let wall = start.elapsed().as_secs_f64();
    let cpu = process_cpu_seconds().ok_or("cannot read /proc/self/stat for the CPU time")?;
    Ok((wall, cpu))
}

/// Writes the centre line x = z = 0.05 m of `u_x` (per global cell): the average of the four
/// cells around it per layer in y.
fn write_centre_line(
    mesh: &Mesh,
    n: usize,
    u_x: &[f64],
    csv: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    let centres = mesh.cell_centres();
    let h = SIDE / n as f64;
    let mut profile: Vec<(f64, f64, usize)> = Vec::new();
    for (c, centre) in centres.iter().enumerate() {
        // Even N: the four cells touching the line; odd N: the one column on it.
        let reach = if n % 2 == 0 { 0.51 * h } else { 0.01 * h };
        if (centre.x - 0.5 * SIDE).abs() < reach && (centre.z - 0.5 * SIDE).abs() < reach {
            let u = u_x[c];
            match profile
                .iter_mut()
                .find(|(y, _, _)| (y - centre.y).abs() < 1e-9)
            {
                Some(entry) => {
                    entry.1 += u;
                    entry.2 += 1;
                }
                None => profile.push((centre.y, u, 1)),
            }
        }
    }
    profile.sort_by(|a, b| a.0.total_cmp(&b.0));
    if let Some(parent) = std::path::Path::new(csv).parent() {
        std::fs::create_dir_all(parent)?;
    }
    let mut text = String::from("y,u\n");
    for (y, sum, count) in &profile {
        text.push_str(&format!("{y:.6},{:.8}\n", sum / *count as f64));
    }
    std::fs::write(csv, text)?;
    Ok(())
}

/// The last lines: the case, the loop's wall time per step and the CPU time per step.
fn report(mesh: &Mesh, csv: &str, (wall, cpu): (f64, f64), parallelism: &str) {
    println!(
        "cells={} steps={STEPS} centre-line profile: {csv}",
        mesh.n_cells()
    );
    println!(
        "{parallelism} wall_seconds_per_step={:.4} (stepping loop only)",
        wall / STEPS as f64
    );
    println!("seconds_per_step={:.4}", cpu / STEPS as f64);
}
