//! Benchmark: the settled bed of `dem_settled_bed` (`shared/bench/README.md` §1) decomposed
//! over MPI ranks, against `mpirun -np N lmp -in lammps-settled-bed-timed.in`.
//!
//! ```text
//! cargo run --release --example dem_settled_bed -- --checkpoint-interval 0.6 --output out/bed
//! cargo build --release --features mpi --example dem_settled_bed_mpi
//! mpirun -np 2 target/release/examples/dem_settled_bed_mpi --restart out/bed/checkpoint.xdem
//! ```
//! Every rank reads the checkpoint of the settled bed, keeps the particles of its sub-domain
//! (a grid split in x and y only, like LAMMPS' `processors * * 1` in the timed deck: the bed
//! fills the bottom of its box) and the timed segment runs: `--timed-steps N` (5,000) steps,
//! orientations not integrated (like `fix nve/sphere`). Options: `--grid AxBxC` (sub-domains
//! per axis; default N×1×1), `--threads N` per rank (1), `--output DIR` (the particles at the
//! end as a parallel VTK file: a `.vtp` piece per rank, `DIR/particles_00000.pvtp` joining them,
//! `DIR/particles.pvd` for ParaView).
//! Rank 0 prints the ghosts and the bytes each rank sent per step (the ghost layer against
//! the owned particles' state), then the last line `particle_steps_per_s=VALUE`.

use std::time::Instant;
use xdem::core::checkpoint::Checkpoint;
use xdem::core::comm::Communicator;
use xdem::core::{Real, Vec3};
use xdem::dynamics::{Decomposition, DemWorld, DistributedDem, HertzMindlin, Region};
use xdem::mpi::MpiCommunicator;
use xdem_app::vtk::ParticleFields;
use xdem_app::vtk_parallel::ParallelParticleSeries;

/// The command line.
#[derive(clap::Parser)]
#[command(about = "The settled bed on MPI ranks (run under mpirun); prints particle_steps_per_s")]
struct Cli {
    /// Checkpoint of the settled bed (dem_settled_bed --checkpoint-interval … --output DIR)
    #[arg(long, value_name = "FILE")]
    restart: std::path::PathBuf,
    /// Steps in the timed segment
    #[arg(long, value_name = "N", default_value_t = 5000)]
    timed_steps: u64,
    /// Sub-domains along x, y and z, as AxBxC (their product is the number of ranks;
    /// default N×1×1)
    #[arg(long, value_name = "AxBxC")]
    grid: Option<String>,
    /// Threads per rank
    #[arg(long, value_name = "N", default_value_t = 1)]
    threads: usize,
    /// Write the particles at the end as a parallel VTK series in DIR
    #[arg(long, value_name = "DIR")]
    output: Option<std::path::PathBuf>,
}

/// What a rank reports at the end.
#[derive(serde::Serialize, serde::Deserialize)]
struct RankReport {
    owned: usize,
    ghosts: usize,
    bytes_per_step: f64,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cli: Cli = clap::Parser::parse();
    let comm = MpiCommunicator::initialize()?;
    rayon::ThreadPoolBuilder::new()
        .num_threads(cli.threads.max(1))
        .build_global()?;
    let ranks = comm.size();
    let counts = match &cli.grid {
        None => [ranks, 1, 1],
        Some(text) => parse_grid(text)?,
    };
    let mut world: DemWorld<HertzMindlin> =
        DemWorld::from_checkpoint(&Checkpoint::read(&cli.restart)?)?;
    world.params.integrate_orientation = false;
    // The bed's box: from the floor to well above the bed, the walls' extent in x and y.
    let (mut lo, mut hi) = (
        Vec3::repeat(Real::INFINITY),
        Vec3::repeat(Real::NEG_INFINITY),
    );
    for (x, r) in world
        .particles
        .positions()
        .iter()
        .zip(world.particles.radii())
    {
        lo = lo.inf(&x.add_scalar(-r));
        hi = hi.sup(&x.add_scalar(*r));
    }
    let domain = Region {
        lo: Vec3::new(lo.x.min(0.0), lo.y.min(0.0), 0.0),
        hi: Vec3::new(hi.x, hi.y, hi.z.max(0.0) * 2.0 + 0.1),
    };
    let particles = world.particles.len();
    let decomposition = Decomposition::grid(domain, counts, ranks, 0.022)?;
    let mut dem = DistributedDem::new(&comm, decomposition, world)?;
    // The first step after the restart is warm-up (allocation of the exchange buffers).
    dem.run(1)?;
    let sent_before = dem.stats().bytes_sent;
    comm.barrier()?;
    let start = Instant::now();
    dem.run(cli.timed_steps)?;
    comm.barrier()?;
    let seconds = start.elapsed().as_secs_f64();
    let stats = dem.stats();
    let report = RankReport {
        owned: dem.owned_count(),
        ghosts: stats.ghosts,
        bytes_per_step: (stats.bytes_sent - sent_before) as f64 / cli.timed_steps as f64,
    };
    let written = match &cli.output {
        Some(dir) => {
            let mut series = ParallelParticleSeries::new(dir, "particles", &comm)?;
            let owned = dem.owned_particles();
            let time = dem.world().clock.time();
            Some(series.write(&comm, time, &ParticleFields::from_particles(&owned))?)
        }
        None => None,
    };
    let all = comm.all_gather(&xdem::core::comm::encode(&report, comm.rank())?)?;
    if comm.rank() == 0 {
        println!(
            "ranks={ranks} grid={}x{}x{} particles={particles} timed_steps={} threads_per_rank={}",
            counts[0], counts[1], counts[2], cli.timed_steps, cli.threads
        );
        for (rank, bytes) in all.iter().enumerate() {
            let r: RankReport = xdem::core::comm::decode(bytes, rank)?;
            // 13 f64 of moving state per owned particle: what the ghost layer is set against.
            println!(
                "rank {rank}: owned {} ghosts {} sent {:.0} bytes/step ({:.3} of the owned state)",
                r.owned,
                r.ghosts,
                r.bytes_per_step,
                r.bytes_per_step / (r.owned as f64 * 13.0 * 8.0).max(1.0)
            );
        }
        if let Some(path) = written {
            println!("particles: {}", path.display());
        }
        println!("seconds={seconds:.3}");
        println!(
            "particle_steps_per_s={:.0}",
            particles as f64 * cli.timed_steps as f64 / seconds
        );
    }
    Ok(())
}

/// `AxBxC` as three counts.
fn parse_grid(text: &str) -> Result<[usize; 3], String> {
    let parts: Vec<usize> = text
        .split('x')
        .map(|p| p.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("--grid {text}: {e} (expected AxBxC, e.g. 2x1x1)"))?;
    match parts[..] {
        [a, b, c] => Ok([a, b, c]),
        _ => Err(format!("--grid {text}: expected three counts AxBxC")),
    }
}
