//! The coupled world on a decomposed gas (issue #20), on 1–3 [`LocalRanks`]: each rank holds
//! the gas cells of its sub-domain and the particles whose centre lies in them; the parts of a
//! particle in another rank's cells (its volume, its drag, heat and species) reach that rank.
//!
//! - Schumann's heat front (the serial test `schumann_bed.rs`, semi-implicit exchange at 0.2 s
//!   steps) on 2 and 3 ranks is within the serial bound of the analytic solution, and the
//!   decomposed temperatures are the serial ones to the linear solvers' tolerance.
//! - Ergun's packed column (the serial test `packed_column_ergun.rs` at Re = 100, drag only)
//!   cut along the flow on 2 and 3 ranks: the serial pressure gradient (1.5 % from Ergun's
//!   equation) to 1e-9.
//! - A bed whose spheres straddle the cells and the cuts (divided void fraction, smoothing across
//!   the processor faces, semi-implicit heat, contact heat between neighbours on two ranks)
//!   gives on 2 and 3 ranks the serial ε_f to
//!   round-off, the serial gas and particle temperatures to the solver tolerance, a ledger that
//!   closes as in serial and is the same on every rank, and the same bits when run again.
//! - What a decomposed world cannot do yet is refused on every rank, naming it.

mod common;
use std::collections::BTreeMap;
use std::sync::Arc;
use xdem_cfd::fluid::FluidSolver;
use xdem_cfd::linear::{LinearSolverParams, Preconditioner, SolverKind};
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::mesh::{Mesh, PatchKind};
use xdem_cfd::parallel::{CellDecomposition, LocalMesh};
use xdem_cfd::reacting::{GasBoundary, InitialGas, PorousReactingParams, PorousReactingSolver};
use xdem_conversion::{ConversionModel, ConversionParams, NoReactions, ParticleInit};
use xdem_core::comm::{Communicator, LocalRanks};
use xdem_core::{GasMixture, Real, SolidMaterial, Species, Vec3};
use xdem_coupling::domain::CouplingDomain;
use xdem_coupling::drag::Ergun;
use xdem_coupling::heat_transfer::RanzMarshall;
use xdem_coupling::interpolation::InterpolationMethod;
use xdem_coupling::void_fraction::{VoidFractionMethod, VoidFractionParams};
use xdem_coupling::{
    CoupledWorld, CoupledWorldBuilder, CouplingModels, CouplingParams, CouplingParts, StepLedger,
};
use xdem_dynamics::{
    DemParams, DemWorld, HertzMindlin, InsertionRegion, Lattice, LatticeSpec, MaterialTable,
    lattice_spheres,
};

const T0: Real = 300.0;
const T_IN: Real = 310.0;
const PRESSURE: Real = 1.0e5;

/// A static bed: the gas mesh and settings, the spheres, the steps.
struct Bed {
    mesh: Mesh,
    dem: DemWorld<HertzMindlin>,
    diameter: Real,
    superficial: Real,
    porosity: Real,
    coupling: CouplingParams,
    steps: usize,
}

type Builder<F> = CoupledWorldBuilder<HertzMindlin, Ergun, RanzMarshall, NoReactions, F>;

/// What a run gives: per global cell the gas temperature and ε_f, per particle id its mean
/// temperature, and the ledger of every step.
#[derive(Debug, Clone, PartialEq)]
struct Outcome {
    gas_temperature: Vec<Real>,
    gas_volume_fraction: Vec<Real>,
    particle_temperature: BTreeMap<u64, Real>,
    ledgers: Vec<StepLedger>,
}

fn species() -> [Species; 2] {
    [Species::O2, Species::N2]
}

fn air() -> Vec<Real> {
    vec![0.233, 0.767]
}

fn gas_params() -> PorousReactingParams {
    // Tight tolerances: the decomposed solves differ from the serial ones by round-off in the
    // order of the sums, so the solutions agree to about the tolerance.
    let p_solver = LinearSolverParams {
        kind: SolverKind::Cg(Preconditioner::Incomplete),
        tolerance: 1e-12,
        rel_tol: 0.0,
        ..LinearSolverParams::default()
    };
    let transport = LinearSolverParams {
        kind: SolverKind::BiCgStab,
        preconditioner: Preconditioner::Incomplete,
        tolerance: 1e-13,
        rel_tol: 0.0,
        ..LinearSolverParams::default()
    };
    PorousReactingParams {
        n_outer_correctors: 2,
        porous_resistance: false, // all resistance from the particles
        heat_conduction: false,   // Schumann: no axial conduction
        species_diffusion: false,
        u_solver: transport,
        p_solver,
        p_final_solver: p_solver,
        scalar_solver: transport,
        ..PorousReactingParams::default()
    }
}

fn initial(bed: &Bed) -> InitialGas {
    InitialGas {
        pressure: PRESSURE,
        temperature: T0,
        velocity: Vec3::new(0.0, 0.0, bed.superficial / bed.porosity),
        mass_fractions: air(),
    }
}

fn boundaries(bed: &Bed) -> Vec<(&'static str, GasBoundary)> {
    vec![
        (
            "inlet",
            GasBoundary::VelocityInlet {
                velocity: Vec3::new(0.0, 0.0, bed.superficial / bed.porosity),
                temperature: T_IN,
                mass_fractions: air(),
            },
        ),
        ("outlet", GasBoundary::PressureOutlet { pressure: PRESSURE }),
        ("sides", GasBoundary::SlipWall { temperature: None }),
    ]
    .into_iter()
    .filter(|(name, _)| {
        bed.mesh
            .patch_index(name)
            .is_some_and(|p| bed.mesh.patches()[p].kind != PatchKind::Empty)
    })
    .collect()
}

/// A builder of `bed` with `fluid`: low-Biot inert spheres of small heat capacity (the
/// Schumann test's), one conversion state per sphere.
fn builder<F: FluidSolver>(bed: &Bed, fluid: F) -> Builder<F> {
    let mut params = ConversionParams {
        species: species().to_vec(),
        emissivity: 0.0,
        cells: 4,
        ..ConversionParams::default()
    };
    params.solid_phases[0].thermal_conductivity = 50.0;
    let model = ConversionModel::new(params, NoReactions).unwrap();
    let mut states = model.new_states();
    let p = &bed.dem.particles;
    for k in 0..p.len() {
        model
            .add_particle(
                &mut states,
                &ParticleInit {
                    id: p.ids()[k],
                    radius: p.radii()[k],
                    temperature: T0,
                    pressure: PRESSURE,
                    porosity: 0.2,
                    solid_density: vec![12.0],
                    gas_mass_fractions: air(),
                    inner_surface: 0.0,
                },
            )
            .unwrap();
    }
    CoupledWorld::builder(
        bed.dem.clone(),
        fluid,
        CouplingModels {
            conversion: model,
            drag: Ergun,
            heat_transfer: RanzMarshall::default(),
        },
        bed.coupling,
    )
    .static_bed()
    .with_conversion_states(states)
    .unwrap()
}

/// Steps `world`; returns its particles' mean temperatures by id and the ledgers.
fn advance<F: FluidSolver, P: CouplingDomain>(
    world: &mut CoupledWorld<HertzMindlin, Ergun, RanzMarshall, NoReactions, F, P>,
    steps: usize,
) -> (BTreeMap<u64, Real>, Vec<StepLedger>) {
    let mut ledgers = Vec::new();
    for step in 1..=steps {
        let report = world.step().unwrap();
        let l = &report.ledger;
        assert!(
            l.contact_heat_sum.abs() <= 1e-12 * l.contact_heat_scale.max(1e-300),
            "step {step}: pair heat does not cancel\n{l}"
        );
        let imbalance = report.ledger.heat_exchange_imbalance();
        assert!(
            imbalance < 1e-12,
            "step {step}: heat imbalance {imbalance:e}\n{}",
            report.ledger
        );
        ledgers.push(report.ledger);
    }
    let temperatures = (0..world.conversion_states.len())
        .map(|p| {
            let id = world.conversion_states.id[p];
            let t = world
                .conversion
                .snapshot(&world.conversion_states, p)
                .mean_temperature;
            (id, t)
        })
        .collect();
    (temperatures, ledgers)
}

fn serial(bed: &Bed) -> Outcome {
    let gas = PorousReactingSolver::new(
        Arc::new(bed.mesh.clone()),
        GasMixture::new(&species()).unwrap(),
        initial(bed),
        boundaries(bed),
        gas_params(),
        bed.diameter,
    )
    .unwrap();
    let mut world = builder(bed, gas).build().unwrap();
    let (particle_temperature, ledgers) = advance(&mut world, bed.steps);
    Outcome {
        gas_temperature: world.fluid.state().temperature.to_vec(),
        gas_volume_fraction: world.void_fraction().gas_volume_fraction.clone(),
        particle_temperature,
        ledgers,
    }
}

fn decomposed(bed: &Bed, decomposition: &CellDecomposition) -> Outcome {
    let parts = LocalRanks::run(decomposition.ranks(), |comm| {
        let local = LocalMesh::new(&bed.mesh, decomposition, comm.rank()).unwrap();
        let gas = PorousReactingSolver::decomposed(
            local,
            comm,
            GasMixture::new(&species()).unwrap(),
            initial(bed),
            boundaries(bed),
            gas_params(),
            bed.diameter,
        )
        .unwrap();
        let mut world = builder(bed, gas)
            .build_decomposed(&bed.mesh, decomposition, comm)
            .unwrap();
        let (temperatures, ledgers) = advance(&mut world, bed.steps);
        let cells = world.domain().local().cell_to_global().to_vec();
        (
            cells,
            world.fluid.state().temperature.to_vec(),
            world.void_fraction().gas_volume_fraction.clone(),
            temperatures,
            ledgers,
        )
    })
    .unwrap();
    let n = bed.mesh.n_cells();
    let mut outcome = Outcome {
        gas_temperature: vec![Real::NAN; n],
        gas_volume_fraction: vec![Real::NAN; n],
        particle_temperature: BTreeMap::new(),
        ledgers: parts[0].4.clone(),
    };
    for (cells, t, e, particles, ledgers) in parts {
        assert_eq!(ledgers, outcome.ledgers, "every rank has the run's ledger");
        for (i, &c) in cells.iter().enumerate() {
            outcome.gas_temperature[c] = t[i];
            outcome.gas_volume_fraction[c] = e[i];
        }
        for (id, t) in particles {
            assert!(
                outcome.particle_temperature.insert(id, t).is_none(),
                "particle {id} on two ranks"
            );
        }
    }
    outcome
}

/// Largest relative difference of two slices (`scale`: the magnitude the difference is
/// measured against).
fn largest_difference(a: &[Real], b: &[Real], scale: Real) -> Real {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / scale)
        .fold(0.0, Real::max)
}

/// The decomposed run is the serial one: ε_f to round-off, temperatures (as rises over
/// T_IN − T0) to `tolerance`, every particle once, the ledgers' heat to `tolerance`.
fn assert_matches(name: &str, serial: &Outcome, run: &Outcome, tolerance: Real) {
    let eps = largest_difference(&serial.gas_volume_fraction, &run.gas_volume_fraction, 1.0);
    let gas = largest_difference(&serial.gas_temperature, &run.gas_temperature, T_IN - T0);
    assert_eq!(
        serial.particle_temperature.keys().collect::<Vec<_>>(),
        run.particle_temperature.keys().collect::<Vec<_>>(),
        "{name}: every particle once"
    );
    let solid = largest_difference(
        &serial
            .particle_temperature
            .values()
            .copied()
            .collect::<Vec<_>>(),
        &run.particle_temperature
            .values()
            .copied()
            .collect::<Vec<_>>(),
        T_IN - T0,
    );
    let heat = serial
        .ledgers
        .iter()
        .zip(&run.ledgers)
        .map(|(a, b)| {
            (a.heat_from_particles - b.heat_from_particles).abs()
                / a.heat_from_particles.abs().max(1e-300)
        })
        .fold(0.0, Real::max);
    println!(
        "{name}: |Δε_f| {eps:.2e}, |ΔT_gas|/ΔT {gas:.2e}, |ΔT_solid|/ΔT {solid:.2e}, ledger heat {heat:.2e}"
    );
    assert!(eps < 1e-13, "{name}: ε_f differs by {eps:e}");
    assert!(
        gas < tolerance,
        "{name}: gas temperature differs by {gas:e}"
    );
    assert!(
        solid < tolerance,
        "{name}: particle temperature differs by {solid:e}"
    );
    assert!(heat < tolerance, "{name}: ledger heat differs by {heat:e}");
}

// ---------------------------------------------------------------------------------------------
// Schumann's heat front.

const SCHUMANN_D: Real = 0.01;
const SCHUMANN_LAYERS: usize = 64;

fn schumann_bed() -> Bed {
    let d = SCHUMANN_D;
    Bed {
        mesh: BoxMesh::column(
            2,
            SCHUMANN_LAYERS as Real * d,
            [3.0 * d; 2],
            SCHUMANN_LAYERS,
        )
        .unwrap()
        .build()
        .unwrap(),
        dem: common::fixed_cubic_bed(3, SCHUMANN_LAYERS, d),
        diameter: d,
        superficial: 0.5,
        porosity: 1.0 - std::f64::consts::PI / 6.0 * (1.0 - 1e-9f64).powi(3),
        coupling: CouplingParams {
            fluid_dt: 0.2,
            contact_heat: false,
            semi_implicit_exchange: true,
            ..CouplingParams::default()
        },
        steps: 0, // set from the solid's time constant
    }
}

/// I₀(x) by its power series.
fn bessel_i0(x: Real) -> Real {
    let q = 0.25 * x * x;
    let (mut term, mut sum) = (1.0, 1.0);
    for k in 1..400 {
        term *= q / (k as Real * k as Real);
        sum += term;
        if term < 1e-17 * sum {
            break;
        }
    }
    sum
}

/// J(x, y) = 1 − ∫₀ˣ e^(−y−s) I₀(2√(y s)) ds (Simpson, 4000 intervals).
fn schumann_j(x: Real, y: Real) -> Real {
    let n = 4000;
    let h = x / n as Real;
    let f = |s: Real| (-y - s).exp() * bessel_i0(2.0 * (y * s).sqrt());
    let mut sum = f(0.0) + f(x);
    for i in 1..n {
        sum += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as Real * h);
    }
    1.0 - sum * h / 3.0
}

/// Largest |θ − θ_Schumann| of gas and solid over four layers at the end of `run`, with the
/// bed's Ranz–Marshall coefficient at the initial state (as the serial test).
fn schumann_error(bed: &Bed, run: &Outcome) -> Real {
    use xdem_coupling::heat_transfer::{HeatTransferInput, heat_transfer_coefficient};
    let d = bed.diameter;
    let mixture = GasMixture::new(&species()).unwrap();
    let y = air();
    let rho0 = mixture.density(PRESSURE, T0, &y);
    let interstitial = bed.superficial / bed.porosity;
    let heat = heat_transfer_coefficient(
        &RanzMarshall::default(),
        &HeatTransferInput {
            diameter: d,
            gas_volume_fraction: bed.porosity,
            slip_speed: interstitial,
            gas_density: rho0,
            gas_viscosity: mixture.viscosity(T0, &y),
            gas_conductivity: mixture.thermal_conductivity(T0, &y),
            gas_heat_capacity: mixture.cp_mass(T0, &y),
        },
    )
    .unwrap();
    let tau_per_second = schumann_tau_per_second(bed);
    let a_v = std::f64::consts::PI / d;
    let xi_per_metre = heat.coefficient * a_v / (rho0 * bed.superficial * mixture.cp_mass(T0, &y));
    let t = bed.steps as Real * bed.coupling.fluid_dt;
    let mut worst: Real = 0.0;
    for layer in [9usize, 24, 49, 63] {
        let z = (layer as Real + 0.5) * d;
        let xi = xi_per_metre * z;
        let tau = tau_per_second * (t - z / interstitial);
        let theta_f = (run.gas_temperature[layer] - T0) / (T_IN - T0);
        // The lattice is laid layer by layer: ids 9 layer .. 9 layer + 8.
        let solid: Real = (0..9)
            .map(|k| run.particle_temperature[&((layer * 9 + k) as u64)])
            .sum::<Real>()
            / 9.0;
        let theta_s = (solid - T0) / (T_IN - T0);
        let (ef, es) = (schumann_j(xi, tau), 1.0 - schumann_j(tau, xi));
        worst = worst.max((theta_f - ef).abs()).max((theta_s - es).abs());
    }
    worst
}

/// h A / (m c) of one sphere: the solid's inverse time constant, 1/s.
fn schumann_tau_per_second(bed: &Bed) -> Real {
    use xdem_coupling::heat_transfer::{HeatTransferInput, heat_transfer_coefficient};
    let world = builder(
        bed,
        xdem_coupling::PrescribedGas::uniform(Arc::new(bed.mesh.clone()), 1.0, 1.0, T0, PRESSURE),
    );
    let states = world.conversion_states();
    let mixture = GasMixture::new(&species()).unwrap();
    let y = air();
    let heat = heat_transfer_coefficient(
        &RanzMarshall::default(),
        &HeatTransferInput {
            diameter: bed.diameter,
            gas_volume_fraction: bed.porosity,
            slip_speed: bed.superficial / bed.porosity,
            gas_density: mixture.density(PRESSURE, T0, &y),
            gas_viscosity: mixture.viscosity(T0, &y),
            gas_conductivity: mixture.thermal_conductivity(T0, &y),
            gas_heat_capacity: mixture.cp_mass(T0, &y),
        },
    )
    .unwrap();
    let mut params = ConversionParams {
        species: species().to_vec(),
        cells: 4,
        ..ConversionParams::default()
    };
    params.solid_phases[0].thermal_conductivity = 50.0;
    let model = ConversionModel::new(params, NoReactions).unwrap();
    let capacity = model.solid_mass_of(states, 0, 0) * model.params().solid_phases[0].heat_capacity;
    heat.conductance / capacity
}

#[test]
fn schumann_front_on_two_and_three_ranks_is_the_serial_one() {
    let mut bed = schumann_bed();
    bed.steps = (5.0 / schumann_tau_per_second(&bed) / bed.coupling.fluid_dt).ceil() as usize;
    let reference = serial(&bed);
    let serial_error = schumann_error(&bed, &reference);
    println!(
        "serial: worst |Δθ| = {serial_error:.4} over {} steps",
        bed.steps
    );
    assert!(serial_error < 0.04, "serial worst |Δθ| = {serial_error}");
    for ranks in [1, 2, 3] {
        let decomposition = CellDecomposition::bisection(&bed.mesh, ranks).unwrap();
        let run = decomposed(&bed, &decomposition);
        let error = schumann_error(&bed, &run);
        println!("{ranks} ranks: worst |Δθ| = {error:.4}");
        assert!(error < 0.04, "{ranks} ranks: worst |Δθ| = {error}");
        assert_matches(
            &format!("Schumann on {ranks} ranks"),
            &reference,
            &run,
            1e-9,
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Spheres across the cells and the cuts.

const D: Real = 0.01;

/// 7 × 7 × 12 spheres (d = 1 cm, pitch d) offset by 0.3 d from the 2 d cells of a
/// 4 × 4 × 8 box, so that every sphere straddles cell faces; divided void fraction smoothed
/// over 2 cm; semi-implicit heat at 0.05 s steps; contact heat between neighbours (through
/// the gas lens: the spheres are a hair apart), across the cuts too.
fn straddling_bed() -> Bed {
    let mut mesh = BoxMesh::column(2, 16.0 * D, [8.0 * D; 2], 8).unwrap();
    mesh.cells = [4, 4, 8];
    for side in 0..4 {
        mesh.sides[side] = ("sides".to_string(), PatchKind::Wall);
    }
    let mesh = mesh.build().unwrap();
    let materials = MaterialTable::single(SolidMaterial::coke_table1()).unwrap();
    let mut dem = DemWorld::new(HertzMindlin::default(), materials, DemParams::default()).unwrap();
    let offset = Vec3::repeat(0.3 * D);
    let specs = lattice_spheres(
        &InsertionRegion::Box {
            min: offset,
            max: offset + Vec3::new(7.0 * D, 7.0 * D, 12.0 * D),
        },
        &LatticeSpec {
            lattice: Lattice::SimpleCubic,
            diameter: D,
            clearance: 1e-9,
            density: 12.0, // the conversion state's apparent density
            fixed: true,
            ..LatticeSpec::default()
        },
    )
    .unwrap();
    assert_eq!(specs.len(), 7 * 7 * 12);
    dem.particles.add_spheres(&specs).unwrap();
    let solid = 588.0 * std::f64::consts::PI / 6.0 * D * D * D / (8.0 * 8.0 * 16.0 * D * D * D);
    Bed {
        mesh,
        dem,
        diameter: D,
        superficial: 0.3,
        porosity: 1.0 - solid,
        coupling: CouplingParams {
            fluid_dt: 0.05,
            contact_heat: true,
            semi_implicit_exchange: true,
            void_fraction: VoidFractionParams {
                method: VoidFractionMethod::divided(),
                smoothing_length: 2.0 * D,
                ..VoidFractionParams::default()
            },
            ..CouplingParams::default()
        },
        steps: 12,
    }
}

#[test]
fn straddling_spheres_on_two_and_three_ranks_are_the_serial_bed() {
    let bed = straddling_bed();
    let reference = serial(&bed);
    // The bed is not uniform: the check below compares fields that vary.
    let (lo, hi) = reference
        .gas_volume_fraction
        .iter()
        .fold((1.0f64, 0.0f64), |(lo, hi), &e| (lo.min(e), hi.max(e)));
    println!("serial ε_f in [{lo:.4}, {hi:.4}]");
    assert!(hi - lo > 0.05, "ε_f in [{lo}, {hi}]");
    let contact: Real = reference.ledgers.iter().map(|l| l.contact_heat_scale).sum();
    let exchanged: Real = reference.ledgers.iter().map(|l| l.heat_into_particles.abs()).sum();
    println!("serial: contact heat {contact:.3e} J against {exchanged:.3e} J from the gas");
    assert!(contact > 1e-3 * exchanged, "the contact heat is negligible: {contact:e} J");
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
        assert_matches(name, &reference, &run, 1e-9);
    }
    // The same bits when run again on the same ranks.
    let again = decomposed(&bed, &cases[1].1);
    let first = decomposed(&bed, &cases[1].1);
    assert_eq!(again, first, "a second run on 3 ranks");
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
        let local = LocalMesh::new(&bed.mesh, gas_decomposition, comm.rank()).unwrap();
        let gas = PorousReactingSolver::decomposed(
            local,
            comm,
            GasMixture::new(&species()).unwrap(),
            initial(bed),
            boundaries(bed),
            gas_params(),
            bed.diameter,
        )
        .unwrap();
        let mut b = builder(bed, gas);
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
    let bed = straddling_bed();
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
    let mut sampled = straddling_bed();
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

// ---------------------------------------------------------------------------------------------
// Ergun's packed column.

/// The column of `packed_column_ergun.rs` (2,000 fixed spheres, d = 5 mm, drag only) at
/// Re = 100 on `ranks` ranks cut along the flow (`None`: serial): the steady pressure gradient
/// (Pa/m) and the gas's pressure per global cell.
fn ergun_column(ranks: Option<usize>) -> (Real, Vec<Real>) {
    const DE: Real = 5e-3;
    const LAYERS: usize = 20;
    let mesh = BoxMesh::column(2, LAYERS as Real * DE, [10.0 * DE; 2], LAYERS)
        .unwrap()
        .build()
        .unwrap();
    let porosity = 1.0 - std::f64::consts::PI / 6.0 * (1.0 - 1e-9f64).powi(3);
    let mixture = GasMixture::new(&species()).unwrap();
    let rho = mixture.density(PRESSURE, T0, &air());
    let superficial = 100.0 * mixture.viscosity(T0, &air()) / (rho * DE);
    let mut bed = Bed {
        mesh,
        dem: common::fixed_cubic_bed(10, LAYERS, DE),
        diameter: DE,
        superficial,
        porosity,
        coupling: CouplingParams {
            fluid_dt: 2.0 * DE / (superficial / porosity),
            contact_heat: false,
            ..CouplingParams::default()
        },
        steps: 0,
    };
    bed.coupling.semi_implicit_exchange = false;
    // Marches until the drag handed to the gas (the whole run's, the same on every rank)
    // settles, as the serial test marches until the pressure drop does.
    fn settle<F: FluidSolver, P: CouplingDomain>(
        world: &mut CoupledWorld<HertzMindlin, Ergun, RanzMarshall, NoReactions, F, P>,
    ) {
        let mut previous = Real::NAN;
        for _ in 0..400 {
            let report = world.step().unwrap();
            assert!(report.ledger.momentum_imbalance() < 1e-12, "{}", report.ledger);
            let drop = -report.ledger.impulse_on_gas.z;
            if ((drop - previous) / drop).abs() < 1e-10 {
                return;
            }
            previous = drop;
        }
        panic!("no steady state");
    }
    let build = |b: Builder<_>| b.without_conversion();
    let pressure = match ranks {
        None => {
            let gas = PorousReactingSolver::new(
                Arc::new(bed.mesh.clone()),
                mixture.clone(),
                initial(&bed),
                boundaries(&bed),
                gas_params(),
                DE,
            )
            .unwrap();
            let mut world = build(builder(&bed, gas)).build().unwrap();
            settle(&mut world);
            world.fluid.state().pressure.to_vec()
        }
        Some(ranks) => {
            let decomposition = CellDecomposition::bisection(&bed.mesh, ranks).unwrap();
            let parts = LocalRanks::run(ranks, |comm| {
                let local = LocalMesh::new(&bed.mesh, &decomposition, comm.rank()).unwrap();
                let gas = PorousReactingSolver::decomposed(
                    local,
                    comm,
                    mixture.clone(),
                    initial(&bed),
                    boundaries(&bed),
                    gas_params(),
                    DE,
                )
                .unwrap();
                let mut world = builder(&bed, gas)
                    .without_conversion()
                    .build_decomposed(&bed.mesh, &decomposition, comm)
                    .unwrap();
                settle(&mut world);
                (
                    world.domain().local().cell_to_global().to_vec(),
                    world.fluid.state().pressure.to_vec(),
                )
            })
            .unwrap();
            let mut global = vec![Real::NAN; LAYERS];
            for (cells, p) in parts {
                for (i, &c) in cells.iter().enumerate() {
                    global[c] = p[i];
                }
            }
            global
        }
    };
    let dz = (LAYERS - 1) as Real * DE;
    ((pressure[0] - pressure[LAYERS - 1]) / dz, pressure)
}

#[test]
fn ergun_column_on_two_and_three_ranks_is_the_serial_column() {
    let (serial_gradient, serial_pressure) = ergun_column(None);
    // Ergun's equation at the bed porosity and the inlet state (the pressure falls by 3e-4 of
    // itself over the column), Re = 100.
    let porosity = 1.0 - std::f64::consts::PI / 6.0 * (1.0 - 1e-9f64).powi(3);
    let mixture = GasMixture::new(&species()).unwrap();
    let (rho, mu) = (mixture.density(PRESSURE, T0, &air()), mixture.viscosity(T0, &air()));
    let d = 5e-3;
    let mass_flux = 100.0 * mu / d;
    let solid = 1.0 - porosity;
    let ergun = 150.0 * mu * solid * solid * mass_flux / (rho * porosity.powi(3) * d * d)
        + 1.75 * solid * mass_flux * mass_flux / (rho * porosity.powi(3) * d);
    let error = (serial_gradient - ergun).abs() / ergun;
    println!("serial: dp/dz = {serial_gradient:.6e} Pa/m, Ergun {ergun:.6e} Pa/m, error {error:.4}");
    assert!(error < 0.05, "serial: error {error} against Ergun");
    for ranks in [2, 3] {
        let (gradient, pressure) = ergun_column(Some(ranks));
        let difference = (gradient - serial_gradient).abs() / serial_gradient;
        let cells = largest_difference(&pressure, &serial_pressure, serial_gradient * 0.1);
        println!(
            "{ranks} ranks: dp/dz = {gradient:.9e} Pa/m (serial {serial_gradient:.9e}), relative {difference:.2e}, cells {cells:.2e}"
        );
        assert!(difference < 1e-9, "{ranks} ranks: gradient differs by {difference:e}");
        assert!(cells < 1e-9, "{ranks} ranks: pressures differ by {cells:e}");
    }
}
