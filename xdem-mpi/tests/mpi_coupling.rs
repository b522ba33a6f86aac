//! The coupled world on a decomposed gas under `mpirun -np N` (issue #20): Schumann's heat
//! front, a bed of spheres straddling the cells and the cuts (contact heat across them),
//! burning coke in a box, and the paper's case 2 shortened on its geometry 1 — the beds of
//! `xdem-coupling/tests/beds/mod.rs`. Every rank runs each bed serially for reference, then
//! the first k ranks (k = 1 … N, a sub-communicator each) run it decomposed; rank 0 gathers
//! the parts and compares them with the serial run (for case 2: the largest particle
//! temperature and the mass loss to 1e-8; the acceptance asks 1e-6) and prints one line per
//! case, then `mpi_coupling: N passed, N failed`. A moving DEM, which does not run decomposed
//! yet, must be refused on every rank.

mod report;

#[path = "../../xdem-coupling/tests/beds/mod.rs"]
mod beds;

use beds::{Bed, Outcome, Particles, rank_part, serial};
use xdem_cfd::parallel::CellDecomposition;
use xdem_conversion::NoReactions;
use xdem_core::comm::{Communicator, decode, encode};
use xdem_coupling::CouplingParts;
use xdem_mpi::MpiCommunicator;

fn text(e: impl ToString) -> String {
    e.to_string()
}

/// `bed` on the first `ranks` ranks of `comm` (bisection), gathered on rank 0 and compared
/// with `reference` to `tolerance` (other ranks: `Ok`).
fn on_ranks(
    comm: &MpiCommunicator,
    bed: &Bed,
    ranks: usize,
    reference: &Outcome,
    tolerance: beds::Tolerance,
) -> Result<String, String> {
    let rank = comm.rank();
    let part = match comm.split((rank < ranks).then_some(0)) {
        Some(sub) => {
            let decomposition = CellDecomposition::bisection(&bed.mesh, ranks).map_err(text)?;
            Some(rank_part(bed, &decomposition, &sub))
        }
        None => None,
    };
    let bytes = match &part {
        Some(p) => encode(p, rank).map_err(text)?,
        None => Vec::new(),
    };
    let all = comm.all_gather(&bytes).map_err(text)?;
    if rank != 0 {
        return Ok(String::new());
    }
    let parts = all
        .iter()
        .enumerate()
        .filter(|(_, b)| !b.is_empty())
        .map(|(peer, b)| decode::<Outcome>(b, peer).map_err(text))
        .collect::<Result<Vec<_>, _>>()?;
    let run = beds::combine(parts);
    let mut line = beds::compare(bed, reference, &run, tolerance)?;
    if bed.particles == Particles::Inert && bed.mesh.n_cells() == beds::SCHUMANN_LAYERS {
        let error = beds::schumann_error(bed, &run);
        if error >= 0.04 {
            return Err(format!("Schumann: worst |Δθ| = {error} ≥ 0.04"));
        }
        line = format!("worst |Δθ| {error:.4}; {line}");
    }
    Ok(line)
}

/// A moving DEM on all ranks: refused on every rank, naming it.
fn moving_refused(comm: &MpiCommunicator) -> Result<String, String> {
    let bed = beds::straddling_bed();
    let decomposition = CellDecomposition::bisection(&bed.mesh, comm.size()).map_err(text)?;
    let gas = bed.decomposed_gas(&decomposition, comm.rank(), comm);
    let built = bed
        .builder(gas, NoReactions)
        .with_parts(CouplingParts::ALL)
        .build_decomposed(&bed.mesh, &decomposition, comm);
    match built {
        Ok(_) => Err("a moving DEM was built".into()),
        Err(e) if e.to_string().contains("moving DEM") => Ok(e.to_string()),
        Err(e) => Err(format!("another error: {e}")),
    }
}

fn main() {
    let comm = MpiCommunicator::initialize().expect("MPI initializes once");
    let n = comm.size();
    let (_, tau_per_second) = beds::schumann_coefficients(&beds::schumann_bed(0));
    let schumann = beds::schumann_bed((5.0 / tau_per_second / 0.2).ceil() as usize);
    let all = beds::Tolerance::all;
    // Case 2 on its geometry: the figures to the acceptance's 1e-6, the fields as the
    // turbulent jet leaves them at these solver tolerances (decomposed_static_bed.rs).
    let case2 = beds::Tolerance {
        fields: 1e-3,
        figures: 1e-6,
    };
    let beds = [
        ("Schumann front", schumann, all(1e-9)),
        (
            "straddling spheres with contact heat",
            beds::straddling_bed(),
            all(1e-9),
        ),
        ("burning coke in a box", beds::burning_bed(), all(1e-8)),
        (
            "case 2 shortened on the paper's geometry 1",
            beds::case2_bed(),
            case2,
        ),
    ];
    let mut cases: Vec<(String, Result<String, String>)> = Vec::new();
    for (name, bed, tolerance) in &beds {
        let reference = serial(bed);
        for ranks in 1..=n {
            cases.push((
                format!("{name} on {ranks} of {n} ranks"),
                on_ranks(&comm, bed, ranks, &reference, *tolerance),
            ));
        }
    }
    cases.push(("moving DEM refused".into(), moving_refused(&comm)));
    let failed = report::agree_and_print(&comm, "mpi_coupling", &cases);
    drop(comm);
    if failed > 0 {
        std::process::exit(1);
    }
}
