//! The porous reacting PIMPLE solver on a decomposed mesh (issue #20): the 3-D lid-driven
//! cavity of `examples/cfd_cavity3d_bench.rs` (small, laminar, constant properties) on 1–4
//! `LocalRanks`, decomposed `simple` and `bisection`. One rank gives the serial bits; more
//! ranks the serial solution within the linear solvers' tolerance, the same bits on every
//! repetition, and the same reports (residuals, Courant number, ledger) on every rank. What
//! does not run decomposed yet is refused on every rank, naming the feature.

use std::sync::Arc;
use xdem_cfd::CfdError;
use xdem_cfd::fluid::{Exchange, FluidSolver, SolveReport};
use xdem_cfd::fvc::GradScheme;
use xdem_cfd::fvm::{ConvectionScheme, DivScheme};
use xdem_cfd::linear::{LinearSolverParams, Preconditioner, SolverKind};
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::mesh::{Mesh, PatchKind};
use xdem_cfd::parallel::{CellDecomposition, LocalMesh};
use xdem_cfd::reacting::{
    ConstantGas, GasBoundary, InitialGas, KEpsilonParams, PorousReactingParams,
    PorousReactingSolver, StaticBedHeat, TimeStepControl, TurbulenceModel,
};
use xdem_core::comm::{Communicator, LocalRanks};
use xdem_core::{GasMixture, Real, Species, Vec3};

const SIDE: Real = 0.1;
const STEPS: usize = 5;
const DT: Real = 0.008;

fn cavity(n: usize) -> Mesh {
    let wall = || ("fixedWalls".to_string(), PatchKind::Wall);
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
    .build()
    .unwrap()
}

fn params() -> PorousReactingParams {
    let scheme = DivScheme {
        interpolation: ConvectionScheme::LimitedLinear(1.0),
        bounded: false,
        gradient: GradScheme::GaussLinear,
    };
    // Tight tolerances: the decomposed solves differ from the serial ones by round-off in the
    // order of the sums, so the solutions agree to about the tolerance.
    let p_solver = LinearSolverParams {
        kind: SolverKind::Cg(Preconditioner::Incomplete),
        tolerance: 1e-10,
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
        momentum_convection: scheme,
        scalar_convection: scheme,
        n_outer_correctors: 2,
        n_correctors: 2,
        momentum_predictor: true,
        u_solver: transport,
        p_solver,
        p_final_solver: p_solver,
        scalar_solver: transport,
        porous_resistance: false,
        non_orthogonal_correction: false,
        species_diffusion: false,
        constant_properties: Some(ConstantGas {
            molar_mass: 28.9e-3,
            heat_capacity: 1007.0,
            viscosity: 1.84e-5,
            prandtl: 0.7,
        }),
        turbulence: TurbulenceModel::Laminar,
        ..PorousReactingParams::default()
    }
}

fn initial() -> InitialGas {
    InitialGas {
        pressure: 1.0e5,
        temperature: 300.0,
        velocity: Vec3::zeros(),
        mass_fractions: vec![1.0],
    }
}

fn boundaries() -> Vec<(&'static str, GasBoundary)> {
    vec![
        (
            "movingWall",
            GasBoundary::MovingWall {
                velocity: Vec3::new(1.0, 0.0, 0.0),
                temperature: Some(320.0),
            },
        ),
        ("fixedWalls", GasBoundary::Wall { temperature: None }),
    ]
}

fn mixture() -> GasMixture {
    GasMixture::new(&[Species::N2]).unwrap()
}

/// A case: the gas, its initial state and boundaries, the controls, and an optional porous
/// zone (ε per global cell).
#[derive(Clone)]
struct Case {
    mixture: GasMixture,
    initial: InitialGas,
    boundaries: Vec<(&'static str, GasBoundary)>,
    params: PorousReactingParams,
    porosity: Option<Vec<Real>>,
    /// The particles' exchange of the given global cells, in their order.
    exchange: Option<fn(&Mesh, &[usize]) -> Exchange>,
    /// A static bed of the given global cells, in their order.
    bed: Option<fn(&Mesh, &[usize]) -> StaticBedHeat>,
}

fn cavity_case(params: PorousReactingParams) -> Case {
    Case {
        mixture: mixture(),
        initial: initial(),
        boundaries: boundaries(),
        params,
        porosity: None,
        exchange: None,
        bed: None,
    }
}

/// The cell fields compared: U, p, T and the first mass fraction per global cell, and the
/// reports of every step.
#[derive(Debug, Clone, PartialEq)]
struct Run {
    velocity: Vec<Vec3>,
    pressure: Vec<Real>,
    temperature: Vec<Real>,
    first_species: Vec<Real>,
    /// Per step: the gas mass and enthalpy in the domain after it (kg, J), from the ledger.
    ledger: Vec<[Real; 2]>,
    /// (Sub-)steps taken.
    steps: u64,
    reports: Vec<String>,
}

fn summary(report: &SolveReport, ledger: &xdem_cfd::reacting::ConservationReport) -> String {
    format!(
        "{:?} Co {:e} cont {:e} outer {} ledger {:?}",
        report.residuals,
        report.max_courant,
        report.continuity_error,
        report.outer_iterations,
        ledger
    )
}

fn serial(global: &Arc<Mesh>, case: &Case) -> Run {
    let mut solver = PorousReactingSolver::new(
        Arc::clone(global),
        case.mixture.clone(),
        case.initial.clone(),
        case.boundaries.clone(),
        case.params.clone(),
        1e-3,
    )
    .unwrap();
    if let Some(porosity) = &case.porosity {
        solver.set_porosity(porosity).unwrap();
    }
    let all: Vec<usize> = (0..global.n_cells()).collect();
    if let Some(bed) = case.bed {
        solver.set_static_bed(Some(bed(global, &all))).unwrap();
    }
    let exchange = case
        .exchange
        .map_or_else(Exchange::default, |f| f(global, &all));
    let mut reports = Vec::new();
    let mut ledger = Vec::new();
    for _ in 0..STEPS {
        let report = solver.advance(DT, &exchange).unwrap();
        reports.push(summary(&report, solver.conservation()));
        ledger.push(after(solver.conservation()));
    }
    let state = solver.state();
    Run {
        velocity: state.velocity.to_vec(),
        pressure: state.pressure.to_vec(),
        temperature: state.temperature.to_vec(),
        first_species: solver.cell_field_values(0),
        ledger,
        steps: solver.steps(),
        reports,
    }
}

fn after(ledger: &xdem_cfd::reacting::ConservationReport) -> [Real; 2] {
    [ledger.mass.after, ledger.energy.enthalpy.after]
}

/// The first species' mass fraction per cell.
trait FirstSpecies {
    fn cell_field_values(&self, i: usize) -> Vec<Real>;
}

impl<R: xdem_cfd::reacting::PorousResistance, D: xdem_cfd::reacting::GasDomain> FirstSpecies
    for PorousReactingSolver<R, D>
{
    fn cell_field_values(&self, i: usize) -> Vec<Real> {
        let name = self.mixture().species()[i].name();
        match self.cell_field(name).unwrap() {
            xdem_cfd::vtk::CellData::Scalar(values) => values.to_vec(),
            _ => panic!("a mass fraction is a scalar"),
        }
    }
}

/// The run on the ranks of `decomposition`: fields gathered to global order, and every rank's
/// reports (which must agree).
fn decomposed(global: &Mesh, decomposition: &CellDecomposition, case: &Case) -> Run {
    let parts = LocalRanks::run(decomposition.ranks(), |comm| {
        let local = LocalMesh::new(global, decomposition, comm.rank()).unwrap();
        let cells = local.cell_to_global()[..local.n_owned()].to_vec();
        let mut solver = PorousReactingSolver::decomposed(
            local,
            comm,
            case.mixture.clone(),
            case.initial.clone(),
            case.boundaries.clone(),
            case.params.clone(),
            1e-3,
        )
        .unwrap();
        if let Some(porosity) = &case.porosity {
            let mine: Vec<Real> = cells.iter().map(|&c| porosity[c]).collect();
            solver.set_porosity(&mine).unwrap();
        }
        if let Some(bed) = case.bed {
            solver.set_static_bed(Some(bed(global, &cells))).unwrap();
        }
        let exchange = case
            .exchange
            .map_or_else(Exchange::default, |f| f(global, &cells));
        let mut reports = Vec::new();
        let mut ledger = Vec::new();
        for _ in 0..STEPS {
            let report = solver.advance(DT, &exchange).unwrap();
            reports.push(summary(&report, solver.conservation()));
            ledger.push(after(solver.conservation()));
        }
        let state = solver.state();
        (
            cells,
            state.velocity.to_vec(),
            state.pressure.to_vec(),
            state.temperature.to_vec(),
            solver.cell_field_values(0),
            ledger,
            solver.steps(),
            reports,
        )
    })
    .unwrap();
    let n = global.n_cells();
    let mut run = Run {
        velocity: vec![Vec3::zeros(); n],
        pressure: vec![0.0; n],
        temperature: vec![0.0; n],
        first_species: vec![0.0; n],
        ledger: parts[0].5.clone(),
        steps: parts[0].6,
        reports: parts[0].7.clone(),
    };
    for (cells, u, p, t, y, ledger, steps, reports) in &parts {
        assert_eq!(*steps, run.steps, "every rank takes the same sub-steps");
        assert_eq!(ledger, &run.ledger, "every rank's ledger is the domain's");
        assert_eq!(reports, &run.reports, "every rank reports the same");
        for (i, &c) in cells.iter().enumerate() {
            run.velocity[c] = u[i];
            run.pressure[c] = p[i];
            run.temperature[c] = t[i];
            run.first_species[c] = y[i];
        }
    }
    run
}

fn decompositions(global: &Mesh) -> Vec<(String, CellDecomposition)> {
    vec![
        (
            "simple 2x1x1".into(),
            CellDecomposition::simple(global, [2, 1, 1]).unwrap(),
        ),
        (
            "simple 1x3x1".into(),
            CellDecomposition::simple(global, [1, 3, 1]).unwrap(),
        ),
        (
            "bisection 3".into(),
            CellDecomposition::bisection(global, 3).unwrap(),
        ),
        (
            "bisection 4".into(),
            CellDecomposition::bisection(global, 4).unwrap(),
        ),
    ]
}

#[test]
fn one_rank_is_the_serial_solver_to_the_bit() {
    let global = Arc::new(cavity(8));
    let case = cavity_case(params());
    let reference = serial(&global, &case);
    let d = CellDecomposition::simple(&global, [1, 1, 1]).unwrap();
    assert_eq!(decomposed(&global, &d, &case), reference);
}

/// With k–ε: the ϵ equation's wall cells are fixed by a penalty of 10¹⁰ × the diagonal, which
/// dominates the normalised residual of its solve, so the other cells' ϵ is only as accurate
/// as 10¹⁰ × the tolerance; the scalars are solved to 1e-16 (at 1e-13 the decomposed and
/// serial U differ by 2e-6 m/s, at 1e-16 by 2e-8: the difference is the solves' tolerance).
fn k_epsilon() -> PorousReactingParams {
    let base = params();
    let transport = LinearSolverParams {
        tolerance: 1e-16,
        ..base.scalar_solver
    };
    PorousReactingParams {
        u_solver: transport,
        scalar_solver: transport,
        turbulence: TurbulenceModel::KEpsilon(KEpsilonParams {
            initial_k: 0.00325,
            initial_epsilon: 0.000765,
            ..KEpsilonParams::default()
        }),
        ..base
    }
}

#[test]
fn one_rank_with_k_epsilon_is_the_serial_solver_to_the_bit() {
    let global = Arc::new(cavity(8));
    let case = cavity_case(k_epsilon());
    let reference = serial(&global, &case);
    let d = CellDecomposition::simple(&global, [1, 1, 1]).unwrap();
    assert_eq!(decomposed(&global, &d, &case), reference);
}

#[test]
fn cavity_on_two_to_four_ranks_is_the_serial_solution() {
    agrees_with_serial(&cavity(8), &cavity_case(params()), [2e-9, 2e-6, 1e-8, 0.0]);
}

#[test]
fn k_epsilon_cavity_on_two_to_four_ranks_is_the_serial_solution() {
    agrees_with_serial(
        &cavity(8),
        &cavity_case(k_epsilon()),
        [2e-7, 2e-5, 1e-4, 0.0],
    );
}

/// A porous channel: air enters at 350 K with half its mass O₂, leaves at 1 bar; the middle
/// third of the channel is a packed zone (ε = 0.4, Ergun's resistance for 1 mm particles).
fn channel() -> (Mesh, Case) {
    let wall = || ("walls".to_string(), PatchKind::Wall);
    let mesh = BoxMesh {
        origin: Vec3::zeros(),
        lengths: Vec3::new(0.3, 0.05, 0.05),
        cells: [12, 4, 4],
        grading: [1.0; 3],
        sides: [
            ("inlet".to_string(), PatchKind::Patch),
            ("outlet".to_string(), PatchKind::Patch),
            wall(),
            wall(),
            wall(),
            wall(),
        ],
    }
    .build()
    .unwrap();
    let porosity = mesh
        .cell_centres()
        .iter()
        .map(|x| if x.x > 0.1 && x.x < 0.2 { 0.4 } else { 1.0 })
        .collect();
    let case = Case {
        mixture: GasMixture::new(&[Species::O2, Species::N2]).unwrap(),
        initial: InitialGas {
            mass_fractions: vec![0.23, 0.77],
            ..initial()
        },
        boundaries: vec![
            (
                "inlet",
                GasBoundary::VelocityInlet {
                    velocity: Vec3::new(0.5, 0.0, 0.0),
                    temperature: 350.0,
                    mass_fractions: vec![0.5, 0.5],
                },
            ),
            ("outlet", GasBoundary::PressureOutlet { pressure: 1.0e5 }),
            ("walls", GasBoundary::Wall { temperature: None }),
        ],
        params: PorousReactingParams {
            porous_resistance: true,
            species_diffusion: true,
            constant_properties: None,
            ..params()
        },
        porosity: Some(porosity),
        exchange: None,
        bed: None,
    };
    (mesh, case)
}

/// A bed of particles in the channel's middle third, as the coupling hands it over: ε, ∂ε/∂t,
/// drag, a force, heat with its implicit part, O₂ consumed (and N₂ released) with film
/// transfer, per cell from its centre.
fn particle_exchange(mesh: &Mesh, cells: &[usize]) -> Exchange {
    let centres = mesh.cell_centres();
    let bed = |c: usize| {
        let x = centres[c].x;
        if x > 0.1 && x < 0.2 {
            (1.0 + (30.0 * x).sin() * centres[c].y * 10.0) * 0.5
        } else {
            0.0
        }
    };
    let per =
        |f: &dyn Fn(Real) -> Real| -> Vec<Real> { cells.iter().map(|&c| f(bed(c))).collect() };
    Exchange {
        gas_volume_fraction: per(&|b| 1.0 - 0.6 * b),
        gas_volume_fraction_rate: per(&|b| -0.01 * b),
        momentum_implicit: per(&|b| 50.0 * b),
        momentum_explicit: cells
            .iter()
            .map(|&c| Vec3::new(0.0, 2.0 * bed(c), -bed(c)))
            .collect(),
        heat_source: per(&|b| 2.0e5 * b),
        heat_implicit: per(&|b| 500.0 * b),
        species_mass_source: vec![per(&|b| -0.02 * b), per(&|b| 0.01 * b)],
        species_implicit: per(&|b| 0.05 * b),
    }
}

#[test]
fn porous_channel_with_species_on_two_to_four_ranks_is_the_serial_solution() {
    let (mesh, case) = channel();
    agrees_with_serial(&mesh, &case, [1e-8, 1e-5, 1e-7, 1e-9]);
}

#[test]
fn channel_with_particle_exchange_on_two_to_four_ranks_is_the_serial_solution() {
    let (mesh, mut case) = channel();
    case.porosity = None;
    case.exchange = Some(particle_exchange);
    agrees_with_serial(&mesh, &case, [1e-8, 1e-5, 1e-7, 1e-9]);
}

#[test]
fn mass_flow_inlet_on_two_to_four_ranks_is_the_serial_solution() {
    let (mesh, mut case) = channel();
    case.boundaries[0] = (
        "inlet",
        GasBoundary::MassFlowInlet {
            mass_flow: 1.2e-3,
            temperature: 350.0,
            mass_fractions: vec![0.5, 0.5],
        },
    );
    agrees_with_serial(&mesh, &case, [1e-8, 1e-5, 1e-7, 1e-9]);
}

/// A hot conducting bed (500–700 K along the channel) in the porous zone's cells; outside it a
/// thin solid that barely exchanges.
fn hot_bed(mesh: &Mesh, cells: &[usize]) -> StaticBedHeat {
    let centres = mesh.cell_centres();
    let inside = |c: usize| centres[c].x > 0.1 && centres[c].x < 0.2;
    StaticBedHeat {
        heat_transfer: cells
            .iter()
            .map(|&c| if inside(c) { 5.0e4 } else { 1.0 })
            .collect(),
        heat_capacity: cells.iter().map(|_| 1.5e6).collect(),
        temperature: cells
            .iter()
            .map(|&c| 500.0 + 200.0 * centres[c].x / 0.3)
            .collect(),
        conductivity: cells.iter().map(|&c| 2.0 + 10.0 * centres[c].y).collect(),
    }
}

#[test]
fn channel_with_a_conducting_static_bed_on_two_to_four_ranks_is_the_serial_solution() {
    let (mesh, mut case) = channel();
    case.bed = Some(hot_bed);
    // Faster and hotter than without the bed (2.5 m/s, up to 600 K): the same relative bounds.
    agrees_with_serial(&mesh, &case, [1e-7, 1e-5, 1e-5, 1e-9]);
}

#[test]
fn courant_sub_steps_on_two_to_four_ranks_are_the_serial_ones() {
    let (mesh, mut case) = channel();
    case.params.time_step = TimeStepControl::Courant { max_courant: 0.3 };
    // The reports (compared across ranks and, through the fields, with serial) carry the
    // sub-step decisions; the flow at 0.5 m/s needs several per step of 8 ms at 0.3.
    agrees_with_serial(&mesh, &case, [1e-8, 1e-5, 1e-7, 1e-9]);
    let steps = serial(&Arc::new(mesh), &case).steps;
    assert!(steps > STEPS as u64, "sub-steps taken: {steps}");
}

#[test]
fn packed_bed_conductivity_on_two_to_four_ranks_is_the_serial_solution() {
    let (mesh, mut case) = channel();
    case.params.bed_conductivity =
        xdem_cfd::reacting::BedConductivity::PackedBed(xdem_cfd::reacting::PackedBedConductivity {
            solid_conductivity: 1.0,
            particle_diameter: 1e-3,
            dispersion: Some(xdem_cfd::reacting::ThermalDispersion::default()),
        });
    // The hot bed heats the gas, so the conduction tensor matters.
    case.bed = Some(hot_bed);
    agrees_with_serial(&mesh, &case, [1e-7, 1e-5, 1e-5, 1e-9]);
}

#[test]
fn porous_channel_on_one_rank_is_the_serial_solver_to_the_bit() {
    let (mesh, case) = channel();
    let global = Arc::new(mesh);
    let reference = serial(&global, &case);
    let d = CellDecomposition::simple(&global, [1, 1, 1]).unwrap();
    assert_eq!(decomposed(&global, &d, &case), reference);
}

/// The decompositions against the serial run: |ΔU| (m/s), |Δp| (Pa), |ΔT| (K), |ΔY| of the
/// first species below `bounds` in every cell (the last bound 0: the species stay uniform).
fn agrees_with_serial(global: &Mesh, case: &Case, bounds: [Real; 4]) {
    let global = Arc::new(global.clone());
    let reference = serial(&global, case);
    let u_max = reference
        .velocity
        .iter()
        .map(|u| u.norm())
        .fold(0.0, Real::max);
    assert!(u_max > 2e-3, "the flow moves: max |U| = {u_max}");
    let dp = reference
        .pressure
        .iter()
        .fold(0.0 as Real, |m, p| m.max((p - 1e5).abs()));
    let max = |f: &dyn Fn(usize) -> Real| (0..global.n_cells()).map(f).fold(0.0, Real::max);
    for (name, d) in decompositions(&global) {
        let run = decomposed(&global, &d, case);
        let worst = max(&|c| (run.velocity[c] - reference.velocity[c]).norm());
        let worst_p = max(&|c| (run.pressure[c] - reference.pressure[c]).abs());
        let worst_t = max(&|c| (run.temperature[c] - reference.temperature[c]).abs());
        let worst_y = max(&|c| (run.first_species[c] - reference.first_species[c]).abs());
        eprintln!(
            "{name}: max |ΔU| = {worst:e} m/s (max |U| {u_max:e}), max |Δp| = {worst_p:e} Pa \
             (max |p − p₀| {dp:e}), max |ΔT| = {worst_t:e} K, max |ΔY| = {worst_y:e}"
        );
        assert_eq!(run.steps, reference.steps, "{name}: the serial sub-steps");
        assert_ne!(
            run.velocity, reference.velocity,
            "{name}: the ranks really couple"
        );
        for c in 0..global.n_cells() {
            let du = (run.velocity[c] - reference.velocity[c]).norm();
            assert!(du < bounds[0], "{name}: cell {c}: |ΔU| = {du:e} m/s");
            let dpc = (run.pressure[c] - reference.pressure[c]).abs();
            assert!(dpc < bounds[1], "{name}: cell {c}: |Δp| = {dpc:e} Pa");
            let dt = (run.temperature[c] - reference.temperature[c]).abs();
            assert!(dt < bounds[2], "{name}: cell {c}: |ΔT| = {dt:e} K");
            let dy = (run.first_species[c] - reference.first_species[c]).abs();
            assert!(dy <= bounds[3], "{name}: cell {c}: |ΔY| = {dy:e}");
        }
        for (step, (a, b)) in run.ledger.iter().zip(&reference.ledger).enumerate() {
            for k in 0..2 {
                let relative = (a[k] - b[k]).abs() / b[k].abs();
                assert!(
                    relative < 1e-8,
                    "{name}: step {step}: ledger {a:?} vs {b:?}"
                );
            }
        }
        // Reproducible: the same bits on every repetition.
        assert_eq!(decomposed(&global, &d, case), run, "{name}: repeated");
    }
}

#[test]
fn a_least_squares_pressure_gradient_on_several_ranks_is_refused_on_every_rank() {
    let global = cavity(4);
    let d = CellDecomposition::simple(&global, [2, 1, 1]).unwrap();
    let errors = LocalRanks::run(2, |comm| {
        let local = LocalMesh::new(&global, &d, comm.rank()).unwrap();
        PorousReactingSolver::decomposed(
            local,
            comm,
            mixture(),
            initial(),
            boundaries(),
            PorousReactingParams {
                pressure_gradient: GradScheme::LeastSquares,
                ..params()
            },
            1.0,
        )
        .err()
    })
    .unwrap();
    for error in errors {
        let error = error.expect("least squares is refused");
        assert!(
            matches!(&error, CfdError::NotDecomposed { feature, ranks: 2 } if feature.contains("least-squares")),
            "{error}"
        );
        assert!(error.to_string().contains("2 ranks"), "{error}");
    }
}

#[test]
fn a_bad_exchange_on_one_rank_fails_every_rank() {
    let global = cavity(4);
    let d = CellDecomposition::simple(&global, [2, 1, 1]).unwrap();
    let errors = LocalRanks::run(2, |comm| {
        let local = LocalMesh::new(&global, &d, comm.rank()).unwrap();
        let n = local.n_owned();
        let mut solver = PorousReactingSolver::decomposed(
            local,
            comm,
            mixture(),
            initial(),
            boundaries(),
            params(),
            1.0,
        )
        .unwrap();
        // Only rank 1 brings a non-finite heat source: rank 0 must fail too, not wait.
        let mut heat = vec![1.0; n];
        if comm.rank() == 1 {
            heat[3] = Real::NAN;
        }
        let exchange = Exchange {
            heat_source: heat,
            ..Exchange::default()
        };
        solver.advance(DT, &exchange).err()
    })
    .unwrap();
    let own = errors[1].as_ref().expect("rank 1 refuses");
    assert!(matches!(own, CfdError::Core(_)), "{own:?}");
    assert!(own.to_string().contains("heat_source"), "{own}");
    let other = errors[0].as_ref().expect("rank 0 fails too");
    assert!(matches!(other, CfdError::Comm(_)), "{other:?}");
    assert!(other.to_string().contains("heat_source"), "{other}");
}

#[test]
fn a_failing_sub_step_is_retried_and_refused_on_every_rank_alike() {
    let global = cavity(6);
    let d = CellDecomposition::bisection(&global, 3).unwrap();
    // Two pressure iterations cannot reach 1e-14: every attempt fails, on every rank.
    let mut p = params();
    p.p_solver.tolerance = 1e-14;
    p.p_solver.max_iterations = 2;
    p.p_final_solver = p.p_solver;
    p.sub_step_retries = 2;
    let errors = LocalRanks::run(d.ranks(), |comm| {
        let local = LocalMesh::new(&global, &d, comm.rank()).unwrap();
        let mut solver = PorousReactingSolver::decomposed(
            local,
            comm,
            mixture(),
            initial(),
            boundaries(),
            p.clone(),
            1.0,
        )
        .unwrap();
        let error = solver.advance(DT, &Exchange::default()).unwrap_err();
        (
            error.to_string(),
            matches!(error, CfdError::SubStepFailed { attempts: 3, .. }),
        )
    })
    .unwrap();
    for (message, retried) in &errors {
        assert!(retried, "{message}");
        assert!(message.contains("failed 3 times"), "{message}");
        assert_eq!(message, &errors[0].0, "every rank fails alike");
    }
}
