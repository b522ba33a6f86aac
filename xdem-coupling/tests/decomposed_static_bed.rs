//! The coupled world on a decomposed gas (issue #20), on 1–3 [`LocalRanks`]: each rank holds
//! the gas cells of its sub-domain and the particles whose centre lies in them; the parts of a
//! particle in another rank's cells (its volume, its drag, heat and species) reach that rank.
//! The beds are in `beds/mod.rs`, which `xdem-mpi/tests/mpi_coupling.rs` runs under mpirun.
//!
//! - Schumann's heat front (the serial test `schumann_bed.rs`, semi-implicit exchange at 0.2 s
//!   steps) on 1, 2 and 3 ranks is within the serial bound of the analytic solution, and the
//!   decomposed temperatures are the serial ones to the linear solvers' tolerance.
//! - Ergun's packed column (the serial test `packed_column_ergun.rs` at Re = 100, drag only)
//!   cut along the flow on 2 and 3 ranks: the serial pressure gradient (1.5 % from Ergun's
//!   equation) to 1e-9.
//! - A bed whose spheres straddle the cells and the cuts (divided void fraction, smoothing across
//!   the processor faces, semi-implicit heat, contact heat between neighbours on two ranks)
//!   gives on 2 and 3 ranks, cut two ways, the serial ε_f to round-off, the serial gas and
//!   particle temperatures to the solver tolerance, a ledger that closes as in serial and is
//!   the same on every rank, and the same bits when run again.
//! - The paper's case 2 shortened (coke burning in hot air, char kinetics, species and heat
//!   across the cuts) gives on 1, 2 and 3 ranks the serial largest particle temperature and
//!   mass loss to 1e-8 (measured 3e-13 and 1e-11; the acceptance asks 1e-6).
//! - What a decomposed world cannot do yet is refused on every rank, naming it.

mod beds;
mod common;
use beds::{Bed, Outcome, Tolerance, compare, rank_part, serial};
use xdem_cfd::fluid::FluidSolver;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::parallel::CellDecomposition;
use xdem_conversion::NoReactions;
use xdem_core::comm::{Communicator, LocalRanks};
use xdem_core::{GasMixture, Real, Species, Vec3};
use xdem_coupling::domain::CouplingDomain;
use xdem_coupling::drag::Ergun;
use xdem_coupling::heat_transfer::RanzMarshall;
use xdem_coupling::interpolation::InterpolationMethod;
use xdem_coupling::{CoupledWorld, CouplingParams, CouplingParts};
use xdem_dynamics::HertzMindlin;

const PRESSURE: Real = beds::PRESSURE;

/// The bed on the ranks of `decomposition` (`LocalRanks`), combined.
fn decomposed(bed: &Bed, decomposition: &CellDecomposition) -> Outcome {
    let parts = LocalRanks::run(decomposition.ranks(), |comm| {
        rank_part(bed, decomposition, comm)
    })
    .unwrap();
    beds::combine(parts)
}

fn check(name: &str, bed: &Bed, reference: &Outcome, run: &Outcome, tolerance: Tolerance) {
    match compare(bed, reference, run, tolerance) {
        Ok(line) => println!("{name}: {line}"),
        Err(e) => panic!("{name}: {e}"),
    }
}

// ---------------------------------------------------------------------------------------------
// Schumann's heat front.

#[test]
fn schumann_front_on_one_to_three_ranks_is_the_serial_one() {
    let (_, tau_per_second) = beds::schumann_coefficients(&beds::schumann_bed(0));
    let bed = beds::schumann_bed((5.0 / tau_per_second / 0.2).ceil() as usize);
    let reference = serial(&bed);
    let serial_error = beds::schumann_error(&bed, &reference);
    println!(
        "serial: worst |Δθ| = {serial_error:.4} over {} steps",
        bed.steps
    );
    assert!(serial_error < 0.04, "serial worst |Δθ| = {serial_error}");
    for ranks in [1, 2, 3] {
        let decomposition = CellDecomposition::bisection(&bed.mesh, ranks).unwrap();
        let run = decomposed(&bed, &decomposition);
        let error = beds::schumann_error(&bed, &run);
        println!("{ranks} ranks: worst |Δθ| = {error:.4}");
        assert!(error < 0.04, "{ranks} ranks: worst |Δθ| = {error}");
        check(
            &format!("Schumann on {ranks} ranks"),
            &bed,
            &reference,
            &run,
            Tolerance::all(1e-9),
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Spheres across the cells and the cuts; the paper's case 2 shortened.

#[test]
fn straddling_spheres_on_two_and_three_ranks_are_the_serial_bed() {
    let bed = beds::straddling_bed();
    let reference = serial(&bed);
    // The bed is not uniform, and the contact heat is not negligible: the checks compare
    // fields that vary.
    let (lo, hi) = reference
        .gas_volume_fraction
        .iter()
        .fold((1.0f64, 0.0f64), |(lo, hi), &e| (lo.min(e), hi.max(e)));
    println!("serial ε_f in [{lo:.4}, {hi:.4}]");
    assert!(hi - lo > 0.05, "ε_f in [{lo}, {hi}]");
    let contact: Real = reference.ledgers.iter().map(|l| l[2]).sum();
    let exchanged: Real = reference.ledgers.iter().map(|l| l[1].abs()).sum();
    println!("serial: contact heat {contact:.3e} J against {exchanged:.3e} J from the gas");
    assert!(
        contact > 1e-3 * exchanged,
        "the contact heat is negligible: {contact:e} J"
    );
    let cases = [
        (
            "bisection 2",
            CellDecomposition::bisection(&bed.mesh, 2).unwrap(),
        ),
        (
            "bisection 3",
            CellDecomposition::bisection(&bed.mesh, 3).unwrap(),
        ),
        (
            "simple 2 × 1 × 1",
            CellDecomposition::simple(&bed.mesh, [2, 1, 1]).unwrap(),
        ),
        (
            "simple 1 × 3 × 1",
            CellDecomposition::simple(&bed.mesh, [1, 3, 1]).unwrap(),
        ),
    ];
    for (name, decomposition) in &cases {
        let run = decomposed(&bed, decomposition);
        check(name, &bed, &reference, &run, Tolerance::all(1e-9));
    }
    // The same bits when run again on the same ranks.
    let first = decomposed(&bed, &cases[1].1);
    let again = decomposed(&bed, &cases[1].1);
    assert_eq!(again, first, "a second run on 3 ranks");
}

#[test]
fn burning_bed_on_one_to_three_ranks_gives_the_serial_temperature_and_mass_loss() {
    let bed = beds::burning_bed();
    let reference = serial(&bed);
    let (hottest, loss) = beds::bed_figures(&bed, &reference);
    println!("serial: largest particle temperature {hottest:.4} K, mass loss {loss:.4e}");
    // The coke heats (the hot gas and its burning) and loses carbon, which the gas receives.
    assert!(
        hottest > bed.initial_temperature + 1.0,
        "T_max = {hottest} K"
    );
    assert!(loss > 1e-5, "mass loss {loss}");
    let released: Real = reference.ledgers.iter().map(|l| l[3]).sum();
    let received: Real = reference.ledgers.iter().map(|l| l[4]).sum();
    assert!(
        (released - received).abs() < 1e-12 * released,
        "carbon {released} vs {received}"
    );
    for ranks in [1, 2, 3] {
        let decomposition = CellDecomposition::bisection(&bed.mesh, ranks).unwrap();
        let run = decomposed(&bed, &decomposition);
        // The gas temperatures differ by up to 1.1e-9 of the 200 K rise (the solvers' absolute
        // tolerances at 1,000 K); T_max and the mass loss by 3e-13 and 1e-11.
        let name = format!("case 2 shortened on {ranks} ranks");
        check(&name, &bed, &reference, &run, Tolerance::all(1e-8));
    }
}

#[test]
fn case_2_on_the_papers_geometry_on_one_to_three_ranks_is_the_serial_run() {
    // The quarter cylinder with its cyclic sides cut by the decomposition, the lateral jet.
    let bed = beds::case2_bed();
    let reference = serial(&bed);
    let (hottest, loss) = beds::bed_figures(&bed, &reference);
    println!("serial: largest particle temperature {hottest:.4} K, mass loss {loss:.4e}");
    assert!(hottest > bed.initial_temperature, "T_max = {hottest} K");
    assert!(loss > 0.0, "mass loss {loss}");
    for ranks in [2, 3] {
        let decomposition = CellDecomposition::bisection(&bed.mesh, ranks).unwrap();
        assert!(decomposition.processor_faces() > 0);
        let run = decomposed(&bed, &decomposition);
        // The acceptance's figures to 1e-6 (measured 1.4e-12 and 1e-8 on 3 ranks). The fields
        // differ by up to 1e-5 of the 600 K rise: the turbulent jet amplifies the round-off
        // the solvers leave, as their tolerance shows — at tolerances 100 times looser (the
        // other beds') 3.9e-3, at 100 times tighter 8.9e-7 (measured on 3 ranks) — so it is
        // the solvers', not the decomposition's (a laminar jet agrees to 1e-11).
        let name = format!("case 2 on geometry 1, {ranks} ranks");
        let tolerance = Tolerance {
            fields: 1e-4,
            figures: 1e-6,
        };
        check(&name, &bed, &reference, &run, tolerance);
    }
}

#[test]
fn ranks_without_particles_take_part() {
    // Three cuts along the flow: the two upper sub-domains are freeboard. Inert spheres, and
    // burning coke (species and reactions on the ranks that have particles).
    let inert = beds::bed_under_freeboard();
    let mut burning = beds::burning_bed();
    let low: Vec<bool> = burning
        .dem
        .particles
        .positions()
        .iter()
        .map(|x| x.z < 0.053)
        .collect();
    burning.dem.retain_particles(&low).unwrap();
    for (name, bed, tolerance) in [("inert", inert, 1e-9), ("burning", burning, 1e-8)] {
        let tolerance = Tolerance::all(tolerance);
        let reference = serial(&bed);
        let decomposition = CellDecomposition::simple(&bed.mesh, [1, 1, 4]).unwrap();
        let parts = LocalRanks::run(4, |comm| rank_part(&bed, &decomposition, comm)).unwrap();
        let empty = parts
            .iter()
            .filter(|p| p.particle_temperature.is_empty())
            .count();
        assert_eq!(empty, 2, "{name}: two ranks hold no particle");
        let run = beds::combine(parts);
        check(
            &format!("{name} bed under a freeboard on 4 ranks"),
            &bed,
            &reference,
            &run,
            tolerance,
        );
    }
}

// ---------------------------------------------------------------------------------------------
// What is refused, on every rank.

/// Builds `bed`'s world on 2 ranks decomposed by bisection (the gas solver's sub-domains
/// from `gas_decomposition`, all parts if `moving`); returns every rank's outcome as text.
fn build_on_two_ranks(
    bed: &Bed,
    gas_decomposition: &CellDecomposition,
    moving: bool,
) -> Vec<String> {
    let decomposition = CellDecomposition::bisection(&bed.mesh, 2).unwrap();
    LocalRanks::run(2, |comm| {
        let gas = bed.decomposed_gas(gas_decomposition, comm.rank(), comm);
        let mut b = bed.builder(gas, NoReactions);
        if moving {
            b = b.with_parts(CouplingParts::ALL);
        }
        match b.build_decomposed(&bed.mesh, &decomposition, comm) {
            Ok(_) => "built".to_string(),
            Err(e) => e.to_string(),
        }
    })
    .unwrap()
}

#[test]
fn what_does_not_run_decomposed_is_refused_on_every_rank() {
    let bed = beds::straddling_bed();
    let bisection = CellDecomposition::bisection(&bed.mesh, 2).unwrap();
    assert_eq!(
        build_on_two_ranks(&bed, &bisection, false),
        ["built", "built"]
    );
    let expect = |outcome: Vec<String>, text: &str| {
        assert_eq!(outcome.len(), 2);
        for (rank, message) in outcome.iter().enumerate() {
            assert!(message.contains(text), "rank {rank}: {message}");
        }
    };
    expect(build_on_two_ranks(&bed, &bisection, true), "a moving DEM");
    let mut sampled = beds::straddling_bed();
    sampled.coupling.interpolation = InterpolationMethod::GradientCorrected;
    expect(
        build_on_two_ranks(&sampled, &bisection, false),
        "gradient-corrected",
    );
    // The gas on other sub-domains than the coupling's: named on the rank where they differ,
    // reported on the other.
    let other = CellDecomposition::simple(&bed.mesh, [2, 1, 1]).unwrap();
    let outcome = build_on_two_ranks(&bed, &other, false);
    assert!(
        outcome
            .iter()
            .any(|m| m.contains("not the") && m.contains("sub-domain")),
        "{outcome:?}"
    );
    assert!(outcome.iter().all(|m| m != "built"), "{outcome:?}");
}

#[test]
fn a_particle_removed_on_one_rank_stops_every_rank_with_an_error() {
    let bed = beds::straddling_bed();
    let decomposition = CellDecomposition::bisection(&bed.mesh, 2).unwrap();
    let outcome = LocalRanks::run(2, |comm| {
        let gas = bed.decomposed_gas(&decomposition, comm.rank(), comm);
        let mut world = bed
            .builder(gas, NoReactions)
            .build_decomposed(&bed.mesh, &decomposition, comm)
            .unwrap();
        world.step().unwrap();
        if comm.rank() == 1 {
            // The DEM is public: drop this rank's first particle (its state stays).
            let mut keep = vec![true; world.dem.particles.len()];
            keep[0] = false;
            world.dem.retain_particles(&keep).unwrap();
        }
        world.step().map(|_| ()).map_err(|e| e.to_string())
    })
    .unwrap();
    assert!(
        outcome[1]
            .as_ref()
            .is_err_and(|e| e.contains("conversion states")),
        "{outcome:?}"
    );
    assert!(
        outcome[0].as_ref().is_err_and(|e| e.contains("rank 1")),
        "{outcome:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// Ergun's packed column.

const ERGUN_D: Real = 5e-3;
const ERGUN_LAYERS: usize = 20;

/// The column of `packed_column_ergun.rs`: 2,000 fixed spheres (d = 5 mm) in 20 cells, drag
/// only (no conversion), air at Re = 100.
fn ergun_bed() -> Bed {
    let d = ERGUN_D;
    let porosity = 1.0 - std::f64::consts::PI / 6.0 * (1.0 - 1e-9f64).powi(3);
    let species = vec![Species::O2, Species::N2];
    let mixture = GasMixture::new(&species).unwrap();
    let y = [0.233, 0.767];
    let rho = mixture.density(PRESSURE, 300.0, &y);
    let superficial = 100.0 * mixture.viscosity(300.0, &y) / (rho * d);
    Bed {
        mesh: BoxMesh::column(2, ERGUN_LAYERS as Real * d, [10.0 * d; 2], ERGUN_LAYERS)
            .unwrap()
            .build()
            .unwrap(),
        dem: common::fixed_cubic_bed(10, ERGUN_LAYERS, d),
        diameter: d,
        superficial,
        porosity,
        species,
        initial_temperature: 300.0,
        inlet_temperature: 300.0,
        particles: beds::Particles::Inert,
        gas_transport: false,
        solver_tolerance: (1e-12, 1e-13),
        inlet_velocity: Vec3::new(0.0, 0.0, superficial / porosity),
        initial_velocity: Vec3::new(0.0, 0.0, superficial / porosity),
        turbulent: false,
        coupling: CouplingParams {
            fluid_dt: 2.0 * d / (superficial / porosity),
            contact_heat: false,
            ..CouplingParams::default()
        },
        steps: 0,
    }
}

/// Marches until the drag handed to the gas (the whole run's, the same on every rank)
/// settles, as the serial test marches until the pressure drop does; returns the pressure
/// per cell of the world's mesh.
fn settle<F: FluidSolver, P: CouplingDomain>(
    world: &mut CoupledWorld<HertzMindlin, Ergun, RanzMarshall, NoReactions, F, P>,
) -> Vec<Real> {
    let mut previous = Real::NAN;
    for _ in 0..400 {
        let report = world.step().unwrap();
        assert!(
            report.ledger.momentum_imbalance() < 1e-12,
            "{}",
            report.ledger
        );
        let drop = -report.ledger.impulse_on_gas.z;
        if ((drop - previous) / drop).abs() < 1e-10 {
            return world.fluid.state().pressure.to_vec();
        }
        previous = drop;
    }
    panic!("no steady state");
}

/// The steady pressure per global cell of the column on `ranks` ranks cut along the flow
/// (`None`: serial).
fn ergun_pressure(bed: &Bed, ranks: Option<usize>) -> Vec<Real> {
    let Some(ranks) = ranks else {
        let mut world = bed
            .builder(bed.serial_gas(), NoReactions)
            .without_conversion()
            .build()
            .unwrap();
        return settle(&mut world);
    };
    let decomposition = CellDecomposition::bisection(&bed.mesh, ranks).unwrap();
    let parts = LocalRanks::run(ranks, |comm| {
        let gas = bed.decomposed_gas(&decomposition, comm.rank(), comm);
        let mut world = bed
            .builder(gas, NoReactions)
            .without_conversion()
            .build_decomposed(&bed.mesh, &decomposition, comm)
            .unwrap();
        let p = settle(&mut world);
        (world.domain().local().cell_to_global().to_vec(), p)
    })
    .unwrap();
    let mut global = vec![Real::NAN; ERGUN_LAYERS];
    for (cells, p) in parts {
        for (i, &c) in cells.iter().enumerate() {
            global[c] = p[i];
        }
    }
    global
}

#[test]
fn ergun_column_on_two_and_three_ranks_is_the_serial_column() {
    let bed = ergun_bed();
    let gradient =
        |p: &[Real]| (p[0] - p[ERGUN_LAYERS - 1]) / ((ERGUN_LAYERS - 1) as Real * ERGUN_D);
    let serial_pressure = ergun_pressure(&bed, None);
    let serial_gradient = gradient(&serial_pressure);
    // Ergun's equation at the bed porosity and the inlet state (the pressure falls by 3e-4 of
    // itself over the column), Re = 100.
    let mixture = GasMixture::new(&bed.species).unwrap();
    let y = bed.air();
    let (rho, mu) = (
        mixture.density(PRESSURE, 300.0, &y),
        mixture.viscosity(300.0, &y),
    );
    let (d, porosity) = (ERGUN_D, bed.porosity);
    let mass_flux = rho * bed.superficial;
    let solid = 1.0 - porosity;
    let ergun = 150.0 * mu * solid * solid * mass_flux / (rho * porosity.powi(3) * d * d)
        + 1.75 * solid * mass_flux * mass_flux / (rho * porosity.powi(3) * d);
    let error = (serial_gradient - ergun).abs() / ergun;
    println!(
        "serial: dp/dz = {serial_gradient:.6e} Pa/m, Ergun {ergun:.6e} Pa/m, error {error:.4}"
    );
    assert!(error < 0.05, "serial: error {error} against Ergun");
    for ranks in [2, 3] {
        let pressure = ergun_pressure(&bed, Some(ranks));
        let difference = (gradient(&pressure) - serial_gradient).abs() / serial_gradient;
        let cells = beds::largest_difference(&pressure, &serial_pressure, serial_gradient * 0.1);
        println!("{ranks} ranks: dp/dz relative difference {difference:.2e}, cells {cells:.2e}");
        assert!(
            difference < 1e-9,
            "{ranks} ranks: gradient differs by {difference:e}"
        );
        assert!(cells < 1e-9, "{ranks} ranks: pressures differ by {cells:e}");
    }
}
