//! The decomposed DEM under `mpirun -np N` (N = 1, 2, 3, …) — a settling box, a periodic bed, a
//! rotational-cyclic sector, spheres and bodies in an STL hopper, restarts across rank counts,
//! and bad input: every rank builds the same worlds,
//! runs them serially for reference, then decomposed over the N ranks; rank 0 compares the
//! gathered particles with the serial run bit for bit and prints one line per case, then the
//! closing `mpi_dem: N passed, N failed`. Bad input must reach every rank as an error.

mod report;

#[path = "../../xdem-dynamics/tests/worlds/mod.rs"]
mod worlds;

use worlds::{
    cyclic_sector, mixed_hopper, periodic_bed, sphere_box, state_bits, through_checkpoint,
};
use xdem_core::Vec3;
use xdem_core::comm::Communicator;
use xdem_dynamics::{ContactModel, Decomposition, DemError, DemWorld, DistributedDem, Region};
use xdem_mpi::MpiCommunicator;

/// Runs `make()` serially and over `counts` sub-domains of `domain`; `Ok` on rank 0 if the
/// gathered particles carry the serial bits and some migrated (other ranks: `Ok`).
fn same_bits<M>(
    comm: &MpiCommunicator,
    make: impl Fn() -> DemWorld<M>,
    domain: Region,
    counts: [usize; 3],
    steps: u64,
) -> Result<String, String>
where
    M: ContactModel,
    M::History: serde::Serialize + serde::de::DeserializeOwned,
{
    let mut serial = make();
    serial.run(steps).map_err(|e| e.to_string())?;
    let decomposition =
        Decomposition::grid(domain, counts, comm.size(), 0.011).map_err(|e| e.to_string())?;
    let mut dem = DistributedDem::new(comm, decomposition, make()).map_err(|e| e.to_string())?;
    dem.run(steps).map_err(|e| e.to_string())?;
    let migrated = comm
        .all_gather(&dem.stats().migrants_received.to_le_bytes())
        .map_err(|e| e.to_string())?
        .iter()
        .map(|b| u64::from_le_bytes(b.as_slice().try_into().unwrap_or([0; 8])))
        .sum::<u64>();
    // The energy ledger over the ranks: every particle and contact once, the serial sums to
    // rounding.
    let (ledger, energy) = (serial.energy(), dem.energy().map_err(|e| e.to_string())?);
    for (name, a, b) in [
        ("kinetic", ledger.kinetic, energy.kinetic),
        ("elastic", ledger.elastic, energy.elastic),
        ("potential", ledger.potential, energy.potential),
        ("dissipated", ledger.dissipated, energy.dissipated),
    ] {
        if (a - b).abs() > 1e-11 * a.abs().max(1e-9) {
            return Err(format!("{name} energy {b} J over the ranks, serial {a} J"));
        }
    }
    let Some(set) = dem.gather_particles().map_err(|e| e.to_string())? else {
        return Ok(String::new());
    };
    let (expected, got) = (state_bits(&serial.particles, None), state_bits(&set, None));
    if expected.len() != got.len() {
        return Err(format!(
            "{} particles gathered, {} expected",
            got.len(),
            expected.len()
        ));
    }
    if let Some(((id, _), _)) = expected.iter().zip(&got).find(|(a, b)| a != b) {
        return Err(format!("particle {id} left the serial trajectory"));
    }
    if comm.size() > 1 && migrated == 0 {
        return Err("no particle migrated".into());
    }
    Ok(format!(
        "{} particles on the serial bits, {migrated} migrations",
        got.len()
    ))
}

/// Rank 0's checkpoint bytes of `gathered`, read back on every rank of `comm`.
fn shared_world(
    comm: &MpiCommunicator,
    gathered: Option<DemWorld<worlds::PeriodicBedModel>>,
) -> Result<DemWorld<worlds::PeriodicBedModel>, String> {
    let bytes = match gathered {
        Some(world) => {
            let mut checkpoint = xdem_core::checkpoint::Checkpoint::new();
            world
                .save_checkpoint(&mut checkpoint)
                .map_err(|e| e.to_string())?;
            checkpoint.to_bytes().map_err(|e| e.to_string())?
        }
        None => Vec::new(),
    };
    let all = comm.all_gather(&bytes).map_err(|e| e.to_string())?;
    let checkpoint =
        xdem_core::checkpoint::Checkpoint::from_bytes(&all[0]).map_err(|e| e.to_string())?;
    DemWorld::from_checkpoint(&checkpoint).map_err(|e| e.to_string())
}

/// A periodic bed run serially, then from checkpoints on N − 1 ranks (a sub-communicator; 1 if
/// N = 1), on all N ranks, and on 1 rank: under `-np 3` the restarts 2 → 3 → 1 ranks. Rank 0
/// checks the bits against one uninterrupted serial run.
fn restarted_across_rank_counts(comm: &MpiCommunicator) -> Result<String, String> {
    let e = |e: DemError| e.to_string();
    let domain = Region {
        lo: Vec3::zeros(),
        hi: Vec3::new(0.1, 0.08, 0.2),
    };
    let steps = [700, 900, 800, 600];
    let mut uninterrupted = periodic_bed();
    uninterrupted.run(steps.iter().sum()).map_err(e)?;
    let mut world = periodic_bed();
    world.run(steps[0]).map_err(e)?;
    let world = through_checkpoint(&world);
    let n = comm.size();
    let m = (n - 1).max(1);
    // On m ranks (the others wait), from the serial checkpoint.
    let gathered = match comm.split((comm.rank() < m).then_some(0)) {
        Some(part) => {
            let decomposition = Decomposition::grid(domain, [1, m, 1], m, 0.011).map_err(e)?;
            let mut dem = DistributedDem::new(&part, decomposition, world).map_err(e)?;
            dem.run(steps[1]).map_err(e)?;
            dem.gather_world().map_err(e)?
        }
        None => None,
    };
    // On all n ranks, from the m ranks' checkpoint.
    let world = shared_world(comm, gathered)?;
    let decomposition = Decomposition::grid(domain, [n, 1, 1], n, 0.011).map_err(e)?;
    let mut dem = DistributedDem::new(comm, decomposition, world).map_err(e)?;
    dem.run(steps[2]).map_err(e)?;
    let world = shared_world(comm, dem.gather_world().map_err(e)?)?;
    // On rank 0 alone, from the n ranks' checkpoint.
    let Some(alone) = comm.split((comm.rank() == 0).then_some(0)) else {
        return Ok(format!("serial -> {m} -> {n} ranks, then rank 0 alone"));
    };
    let decomposition = Decomposition::grid(domain, [1, 1, 1], 1, 0.011).map_err(e)?;
    let mut dem = DistributedDem::new(&alone, decomposition, world).map_err(e)?;
    dem.run(steps[3]).map_err(e)?;
    let set = dem.gather_particles().map_err(e)?.ok_or("rank 0 gathers")?;
    if state_bits(&uninterrupted.particles, None) != state_bits(&set, None) {
        return Err(format!(
            "the run restarted serial -> {m} -> {n} -> 1 ranks left the serial bits"
        ));
    }
    Ok(format!(
        "serial -> {m} -> {n} -> 1 ranks on the uninterrupted bits"
    ))
}

/// Every rank must refuse a decomposition made for one rank more.
fn refused_everywhere(comm: &MpiCommunicator) -> Result<String, String> {
    let domain = Region {
        lo: Vec3::new(-0.06, -0.06, 0.0),
        hi: Vec3::new(0.06, 0.06, 0.2),
    };
    let ranks = comm.size() + 1;
    let decomposition =
        Decomposition::grid(domain, [ranks, 1, 1], ranks, 0.011).map_err(|e| e.to_string())?;
    match DistributedDem::new(comm, decomposition, sphere_box()) {
        Err(DemError::InvalidDecomposition { .. }) => Ok("refused on this rank".into()),
        Err(other) => Err(format!("wrong error: {other}")),
        Ok(_) => Err("accepted a decomposition for another rank count".into()),
    }
}

/// More sub-domains than cells of the cut-off fit: refused on every rank (each rank builds the
/// same decomposition, so none goes on alone).
fn too_many_subdomains_refused(comm: &MpiCommunicator) -> Result<String, String> {
    let narrow = Region {
        lo: Vec3::zeros(),
        hi: Vec3::new(0.03, 0.1, 0.1),
    };
    let n = comm.size() + 1;
    match Decomposition::grid(narrow, [n, 1, 1], n, 0.022) {
        Err(DemError::InvalidDecomposition { .. }) => Ok("refused on this rank".into()),
        Err(other) => Err(format!("wrong error: {other}")),
        Ok(_) => Err(format!(
            "{n} sub-domains of a 0.03 m box with a 0.022 m cut-off accepted"
        )),
    }
}

/// A checkpoint whose DEM section comes from another build (another layout version): every
/// rank reading it gets the typed error naming the versions.
fn foreign_checkpoint_refused(comm: &MpiCommunicator) -> Result<String, String> {
    let _ = comm;
    let mut checkpoint = xdem_core::checkpoint::Checkpoint::new();
    let future = xdem_dynamics::DYNAMICS_SECTION_VERSION + 1;
    checkpoint
        .insert(xdem_dynamics::DYNAMICS_SECTION, future, &"a later layout")
        .map_err(|e| e.to_string())?;
    let bytes = checkpoint.to_bytes().map_err(|e| e.to_string())?;
    let read = xdem_core::checkpoint::Checkpoint::from_bytes(&bytes).map_err(|e| e.to_string())?;
    match DemWorld::<xdem_dynamics::HertzMindlin>::from_checkpoint(&read) {
        Err(xdem_core::checkpoint::CheckpointError::UnsupportedSection { found, .. })
            if found == future =>
        {
            Ok("refused on this rank".into())
        }
        Err(other) => Err(format!("wrong error: {other}")),
        Ok(_) => Err("a checkpoint of another layout was read".into()),
    }
}

/// A particle leaving the domain mid-run stops every rank with the error.
fn stopped_everywhere(comm: &MpiCommunicator) -> Result<String, String> {
    let domain = Region {
        lo: Vec3::new(-0.06, -0.06, 0.0),
        hi: Vec3::new(0.06, 0.06, 0.041),
    };
    let decomposition = Decomposition::grid(domain, [1, 1, comm.size()], comm.size(), 0.011)
        .map_err(|e| e.to_string())?;
    let mut dem =
        DistributedDem::new(comm, decomposition, sphere_box()).map_err(|e| e.to_string())?;
    match dem.run(5000) {
        Err(e) if e.to_string().contains("outside the decomposed domain") => {
            Ok("stopped on this rank".into())
        }
        Err(other) => Err(format!("wrong error: {other}")),
        Ok(()) => Err("ran on with a particle outside the domain".into()),
    }
}

fn main() {
    let comm = MpiCommunicator::initialize().expect("MPI initializes once");
    let n = comm.size();
    let settling = Region {
        lo: Vec3::new(-0.06, -0.06, 0.0),
        hi: Vec3::new(0.06, 0.06, 0.08),
    };
    let periodic = Region {
        lo: Vec3::zeros(),
        hi: Vec3::new(0.1, 0.08, 0.2),
    };
    let sector = Region {
        lo: Vec3::zeros(),
        hi: Vec3::new(0.08, 0.08, 0.2),
    };
    let hopper = Region {
        lo: Vec3::new(-0.1, -0.1, 0.0),
        hi: Vec3::new(0.1, 0.1, 0.3),
    };
    let cases: Vec<(String, Result<String, String>)> = vec![
        (
            format!("settling box, {n}x1x1"),
            same_bits(&comm, sphere_box, settling, [n, 1, 1], 2500),
        ),
        (
            format!("settling box, 1x1x{n}"),
            same_bits(&comm, sphere_box, settling, [1, 1, n], 2500),
        ),
        (
            format!("periodic bed, {n}x1x1"),
            same_bits(&comm, periodic_bed, periodic, [n, 1, 1], 2500),
        ),
        (
            format!("cyclic sector, 1x{n}x1"),
            same_bits(&comm, cyclic_sector, sector, [1, n, 1], 2500),
        ),
        (
            format!("spheres and bodies in the STL hopper, 1x1x{n}"),
            same_bits(&comm, mixed_hopper, hopper, [1, 1, n], 10_000),
        ),
        (
            "restarts across rank counts".into(),
            restarted_across_rank_counts(&comm),
        ),
        (
            "more sub-domains than cells".into(),
            too_many_subdomains_refused(&comm),
        ),
        (
            "checkpoint from another build".into(),
            foreign_checkpoint_refused(&comm),
        ),
        (
            "decomposition for another rank count".into(),
            refused_everywhere(&comm),
        ),
        (
            "particle leaving the domain".into(),
            stopped_everywhere(&comm),
        ),
    ];
    let failed = report::agree_and_print(&comm, "mpi_dem", &cases);
    drop(comm);
    if failed > 0 {
        std::process::exit(1);
    }
}
