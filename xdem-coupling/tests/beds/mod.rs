//! Static beds of the decomposed-coupling tests, shared by `decomposed_static_bed.rs`
//! (`LocalRanks`) and `xdem-mpi/tests/mpi_coupling.rs` (`mpirun`): each bed runs serially
//! (the reference) and as one rank's part of a decomposed run; the ranks' parts combine into
//! one [`Outcome`] per global cell and particle id.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::sync::Arc;
use xdem_cfd::fluid::FluidSolver;
use xdem_cfd::linear::{LinearSolverParams, Preconditioner, SolverKind};
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::mesh::cylinder::CylinderSector;
use xdem_cfd::mesh::{Mesh, PatchKind};
use xdem_cfd::parallel::{CellDecomposition, LocalMesh};
use xdem_cfd::reacting::{
    GasBoundary, InitialGas, KEpsilonParams, PorousReactingParams, PorousReactingSolver,
    TimeStepControl, TurbulenceModel,
};
use xdem_conversion::{
    CharKinetics, CharKineticsParams, ConversionModel, ConversionParams, NoReactions, ParticleInit,
    ReactionKinetics,
};
use xdem_core::comm::Communicator;
use xdem_core::{GasMixture, Real, SolidMaterial, Species, Vec3};
use xdem_coupling::domain::CouplingDomain;
use xdem_coupling::drag::Ergun;
use xdem_coupling::heat_transfer::{HeatTransferInput, RanzMarshall, heat_transfer_coefficient};
use xdem_coupling::void_fraction::{VoidFractionMethod, VoidFractionParams};
use xdem_coupling::{CoupledWorld, CoupledWorldBuilder, CouplingModels, CouplingParams};
use xdem_dynamics::{
    DemParams, DemWorld, HertzMindlin, InsertionRegion, Lattice, LatticeSpec, MaterialTable,
    lattice_spheres,
};

pub const PRESSURE: Real = 1.0e5;

/// The particles' conversion: inert (heat only) or burning char (C + ½O₂ → CO, Boudouard).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Particles {
    /// Low-Biot inert spheres of small heat capacity (the Schumann test's).
    Inert,
    /// Coke spheres of the paper's case 2 (char kinetics, inner surface 1e6 m²/m³).
    Char,
}

/// A static bed: the gas mesh and settings, the spheres and their conversion, the steps.
pub struct Bed {
    pub mesh: Mesh,
    pub dem: DemWorld<HertzMindlin>,
    pub diameter: Real,
    pub superficial: Real,
    pub porosity: Real,
    pub species: Vec<Species>,
    /// Initial gas and particle temperature, K.
    pub initial_temperature: Real,
    /// Inlet gas temperature, K.
    pub inlet_temperature: Real,
    pub particles: Particles,
    /// Axial conduction and diffusion in the gas (off for Schumann).
    pub gas_transport: bool,
    /// The inlet's gas velocity (m/s) and the gas's at the start.
    pub inlet_velocity: Vec3,
    pub initial_velocity: Vec3,
    /// k–ε turbulence and Courant sub-steps below 10 (the paper's case 2), else laminar.
    pub turbulent: bool,
    /// Absolute tolerances of the pressure and of the other solves.
    pub solver_tolerance: (Real, Real),
    pub coupling: CouplingParams,
    pub steps: usize,
}

/// What a run gives: per global cell the gas temperature and ε_f, per particle id its mean
/// temperature and mass, and per step the ledger's heat and carbon.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Outcome {
    pub gas_temperature: Vec<Real>,
    pub gas_volume_fraction: Vec<Real>,
    pub particle_temperature: BTreeMap<u64, Real>,
    pub particle_mass: BTreeMap<u64, Real>,
    /// Per step: heat from the particles, heat into them, contact heat scale (J), carbon
    /// released and carbon the gas received (kg).
    pub ledgers: Vec<[Real; 5]>,
}

impl Bed {
    fn mixture(&self) -> GasMixture {
        GasMixture::new(&self.species).unwrap()
    }

    /// Air in the bed's species.
    pub fn air(&self) -> Vec<Real> {
        self.mixture()
            .mass_fractions_of(&[(Species::O2, 0.233), (Species::N2, 0.767)])
            .unwrap()
    }

    fn gas_params(&self) -> PorousReactingParams {
        // Tight tolerances: the decomposed solves differ from the serial ones by round-off in
        // the order of the sums, so the solutions agree to about the tolerance.
        let p_solver = LinearSolverParams {
            kind: SolverKind::Cg(Preconditioner::Incomplete),
            tolerance: self.solver_tolerance.0,
            rel_tol: 0.0,
            ..LinearSolverParams::default()
        };
        let transport = LinearSolverParams {
            kind: SolverKind::BiCgStab,
            preconditioner: Preconditioner::Incomplete,
            tolerance: self.solver_tolerance.1,
            rel_tol: 0.0,
            ..LinearSolverParams::default()
        };
        let laminar = PorousReactingParams::default();
        PorousReactingParams {
            n_outer_correctors: 2,
            porous_resistance: false, // all resistance from the particles
            heat_conduction: self.gas_transport,
            species_diffusion: self.gas_transport,
            u_solver: transport,
            p_solver,
            p_final_solver: p_solver,
            scalar_solver: transport,
            turbulence: if self.turbulent {
                TurbulenceModel::KEpsilon(KEpsilonParams {
                    inlet_intensity: 0.03,
                    ..KEpsilonParams::default()
                })
            } else {
                laminar.turbulence
            },
            time_step: if self.turbulent {
                TimeStepControl::Courant { max_courant: 10.0 }
            } else {
                laminar.time_step
            },
            ..laminar
        }
    }

    fn initial(&self) -> InitialGas {
        InitialGas {
            pressure: PRESSURE,
            temperature: self.initial_temperature,
            velocity: self.initial_velocity,
            mass_fractions: self.air(),
        }
    }

    fn boundaries(&self) -> Vec<(&'static str, GasBoundary)> {
        [
            (
                "inlet",
                GasBoundary::VelocityInlet {
                    velocity: self.inlet_velocity,
                    temperature: self.inlet_temperature,
                    mass_fractions: self.air(),
                },
            ),
            ("outlet", GasBoundary::PressureOutlet { pressure: PRESSURE }),
            ("top", GasBoundary::PressureOutlet { pressure: PRESSURE }),
            ("sides", GasBoundary::SlipWall { temperature: None }),
            ("bottom", GasBoundary::Wall { temperature: None }),
            ("outer_wall", GasBoundary::Wall { temperature: None }),
        ]
        .into_iter()
        .filter(|(name, _)| {
            self.mesh.patch_index(name).is_some_and(|p| {
                !matches!(
                    self.mesh.patches()[p].kind,
                    PatchKind::Empty | PatchKind::Cyclic { .. }
                )
            })
        })
        .collect()
    }

    /// The serial gas solver.
    pub fn serial_gas(&self) -> PorousReactingSolver {
        PorousReactingSolver::new(
            Arc::new(self.mesh.clone()),
            self.mixture(),
            self.initial(),
            self.boundaries(),
            self.gas_params(),
            self.diameter,
        )
        .unwrap()
    }

    /// Rank `rank`'s gas solver of the bed's mesh decomposed by `decomposition`.
    pub fn decomposed_gas<'c, C: Communicator + ?Sized>(
        &self,
        decomposition: &CellDecomposition,
        rank: usize,
        comm: &'c C,
    ) -> PorousReactingSolver<
        xdem_cfd::reacting::ErgunResistance,
        xdem_cfd::reacting::DecomposedGas<'c, C>,
    > {
        let local = LocalMesh::new(&self.mesh, decomposition, rank).unwrap();
        PorousReactingSolver::decomposed(
            local,
            comm,
            self.mixture(),
            self.initial(),
            self.boundaries(),
            self.gas_params(),
            self.diameter,
        )
        .unwrap()
    }

    /// The builder of the bed's world with `fluid` and `kinetics` (one conversion state per
    /// sphere), a static bed.
    pub fn builder<F: FluidSolver, K: ReactionKinetics>(
        &self,
        fluid: F,
        kinetics: K,
    ) -> CoupledWorldBuilder<HertzMindlin, Ergun, RanzMarshall, K, F> {
        let mut params = ConversionParams {
            species: self.species.clone(),
            ..ConversionParams::default()
        };
        let (density, inner_surface) = match self.particles {
            Particles::Inert => {
                params.emissivity = 0.0;
                params.cells = 4;
                params.solid_phases[0].thermal_conductivity = 50.0;
                (12.0, 0.0)
            }
            Particles::Char => (1050.0, 1e6),
        };
        let model = ConversionModel::new(params, kinetics).unwrap();
        let mut states = model.new_states();
        let p = &self.dem.particles;
        for k in 0..p.len() {
            model
                .add_particle(
                    &mut states,
                    &ParticleInit {
                        id: p.ids()[k],
                        radius: p.radii()[k],
                        temperature: self.initial_temperature,
                        pressure: PRESSURE,
                        porosity: 0.2,
                        solid_density: vec![density],
                        gas_mass_fractions: self.air(),
                        inner_surface,
                    },
                )
                .unwrap();
        }
        CoupledWorld::builder(
            self.dem.clone(),
            fluid,
            CouplingModels {
                conversion: model,
                drag: Ergun,
                heat_transfer: RanzMarshall::default(),
            },
            self.coupling,
        )
        .static_bed()
        .with_conversion_states(states)
        .unwrap()
    }

    /// The char kinetics of the paper's case 2 (no steam, no moisture).
    pub fn char_kinetics(&self) -> CharKinetics {
        CharKinetics::new(
            &CharKineticsParams {
                steam_gasification: None,
                drying: None,
                ..Default::default()
            },
            &self.mixture(),
            &ConversionParams::default().solid_phases,
        )
        .unwrap()
    }
}

/// Steps `world` the bed's steps; returns its part of the [`Outcome`] (cells of `cells`).
pub fn advance<K, F, P>(
    world: &mut CoupledWorld<HertzMindlin, Ergun, RanzMarshall, K, F, P>,
    steps: usize,
    cells: &[usize],
    n_cells: usize,
) -> Outcome
where
    K: ReactionKinetics,
    F: FluidSolver,
    P: CouplingDomain,
{
    let mut ledgers = Vec::new();
    for step in 1..=steps {
        let l = world.step().unwrap().ledger;
        assert!(
            l.contact_heat_sum.abs() <= 1e-12 * l.contact_heat_scale.max(1e-300),
            "step {step}: pair heat does not cancel\n{l}"
        );
        let imbalance = l.heat_exchange_imbalance();
        assert!(
            imbalance < 1e-12,
            "step {step}: heat imbalance {imbalance:e}\n{l}"
        );
        ledgers.push([
            l.heat_from_particles,
            l.heat_into_particles,
            l.contact_heat_scale,
            l.elements_from_particles[0],
            l.elements_to_gas[0],
        ]);
    }
    let mut outcome = Outcome {
        gas_temperature: vec![Real::NAN; n_cells],
        gas_volume_fraction: vec![Real::NAN; n_cells],
        particle_temperature: BTreeMap::new(),
        particle_mass: BTreeMap::new(),
        ledgers,
    };
    let t = world.fluid.state().temperature;
    let e = &world.void_fraction().gas_volume_fraction;
    for (i, &c) in cells.iter().take(t.len()).enumerate() {
        outcome.gas_temperature[c] = t[i];
        outcome.gas_volume_fraction[c] = e[i];
    }
    for p in 0..world.conversion_states.len() {
        let id = world.conversion_states.id[p];
        let out = world.conversion.snapshot(&world.conversion_states, p);
        outcome
            .particle_temperature
            .insert(id, out.mean_temperature);
        outcome.particle_mass.insert(id, out.mass);
    }
    outcome
}

/// The bed run serially.
pub fn serial(bed: &Bed) -> Outcome {
    let cells: Vec<usize> = (0..bed.mesh.n_cells()).collect();
    let n = bed.mesh.n_cells();
    match bed.particles {
        Particles::Inert => {
            let mut world = bed.builder(bed.serial_gas(), NoReactions).build().unwrap();
            advance(&mut world, bed.steps, &cells, n)
        }
        Particles::Char => {
            let mut world = bed
                .builder(bed.serial_gas(), bed.char_kinetics())
                .build()
                .unwrap();
            advance(&mut world, bed.steps, &cells, n)
        }
    }
}

/// This rank's part of the bed run on `comm` decomposed by `decomposition`.
pub fn rank_part<C: Communicator + ?Sized>(
    bed: &Bed,
    decomposition: &CellDecomposition,
    comm: &C,
) -> Outcome {
    let gas = bed.decomposed_gas(decomposition, comm.rank(), comm);
    let n = bed.mesh.n_cells();
    macro_rules! run {
        ($kinetics:expr) => {{
            let mut world = bed
                .builder(gas, $kinetics)
                .build_decomposed(&bed.mesh, decomposition, comm)
                .unwrap();
            let cells = world.domain().local().cell_to_global().to_vec();
            advance(&mut world, bed.steps, &cells, n)
        }};
    }
    match bed.particles {
        Particles::Inert => run!(NoReactions),
        Particles::Char => run!(bed.char_kinetics()),
    }
}

/// The ranks' parts as one outcome: every rank has the run's ledger, every cell and particle
/// is on one rank.
pub fn combine(parts: Vec<Outcome>) -> Outcome {
    let mut whole = parts[0].clone();
    whole.particle_temperature.clear();
    whole.particle_mass.clear();
    for part in parts {
        assert_eq!(
            part.ledgers, whole.ledgers,
            "every rank has the run's ledger"
        );
        for (c, (&t, &e)) in part
            .gas_temperature
            .iter()
            .zip(&part.gas_volume_fraction)
            .enumerate()
        {
            if !t.is_nan() {
                whole.gas_temperature[c] = t;
                whole.gas_volume_fraction[c] = e;
            }
        }
        for (id, t) in part.particle_temperature {
            assert!(
                whole.particle_temperature.insert(id, t).is_none(),
                "particle {id} on two ranks"
            );
        }
        whole.particle_mass.extend(part.particle_mass);
    }
    assert!(
        whole.gas_temperature.iter().all(|t| !t.is_nan()),
        "a cell on no rank"
    );
    whole
}

/// Largest |a − b| / scale.
pub fn largest_difference(a: &[Real], b: &[Real], scale: Real) -> Real {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / scale)
        .fold(0.0, Real::max)
}

/// The figures of the acceptance: the largest particle temperature (K) and the mass loss
/// of the bed (fraction of the initial mass).
pub fn bed_figures(bed: &Bed, outcome: &Outcome) -> (Real, Real) {
    let initial: Real = bed.dem.particles.masses().iter().sum();
    let now: Real = outcome.particle_mass.values().sum();
    let hottest = outcome
        .particle_temperature
        .values()
        .copied()
        .fold(Real::NEG_INFINITY, Real::max);
    (hottest, (initial - now) / initial)
}

/// How close a decomposed run must be to the serial one.
#[derive(Debug, Clone, Copy)]
pub struct Tolerance {
    /// Gas and particle temperatures (over the inlet–initial difference), the ledger's heat and
    /// carbon (over each column's largest value), and ε_f where the particles shrink (inert
    /// ones: ε_f to 1e-13, round-off).
    pub fields: Real,
    /// The largest particle temperature and the bed's mass loss (relative).
    pub figures: Real,
}

impl Tolerance {
    /// The same bound for both.
    pub const fn all(bound: Real) -> Self {
        Self {
            fields: bound,
            figures: bound,
        }
    }
}

/// The decomposed run against the serial one (see [`Tolerance`]), every particle once.
/// Returns a line of the differences.
pub fn compare(
    bed: &Bed,
    serial: &Outcome,
    run: &Outcome,
    tolerance: Tolerance,
) -> Result<String, String> {
    let scale = (bed.inlet_temperature - bed.initial_temperature).abs();
    let eps = largest_difference(&serial.gas_volume_fraction, &run.gas_volume_fraction, 1.0);
    let gas = largest_difference(&serial.gas_temperature, &run.gas_temperature, scale);
    if serial
        .particle_temperature
        .keys()
        .ne(run.particle_temperature.keys())
    {
        return Err("the particles differ".into());
    }
    let values = |m: &BTreeMap<u64, Real>| m.values().copied().collect::<Vec<_>>();
    let solid = largest_difference(
        &values(&serial.particle_temperature),
        &values(&run.particle_temperature),
        scale,
    );
    // Each ledger column against its largest value over the steps (the first step's contact
    // heat is round-off: the bed starts at one temperature).
    let mut ledger: Real = 0.0;
    for column in 0..5 {
        let scale = serial
            .ledgers
            .iter()
            .map(|l| l[column].abs())
            .fold(0.0, Real::max);
        if scale == 0.0 {
            continue;
        }
        for (a, b) in serial.ledgers.iter().zip(&run.ledgers) {
            ledger = ledger.max((a[column] - b[column]).abs() / scale);
        }
    }
    let (t_serial, loss_serial) = bed_figures(bed, serial);
    let (t_run, loss_run) = bed_figures(bed, run);
    let hottest = (t_run - t_serial).abs() / t_serial;
    let loss = if loss_serial != 0.0 {
        (loss_run - loss_serial).abs() / loss_serial.abs()
    } else {
        (loss_run - loss_serial).abs()
    };
    let line = format!(
        "|Δε_f| {eps:.1e}, |ΔT_gas| {gas:.1e}, |ΔT_solid| {solid:.1e}, ledger {ledger:.1e}, \
         T_max {t_run:.6} K ({hottest:.1e}), mass loss {loss_run:.6e} ({loss:.1e})"
    );
    let eps_bound = match bed.particles {
        Particles::Inert => 1e-13,
        Particles::Char => tolerance.fields,
    };
    let checks = [
        ("ε_f", eps, eps_bound),
        ("gas temperature", gas, tolerance.fields),
        ("particle temperature", solid, tolerance.fields),
        ("ledger", ledger, tolerance.fields),
        ("largest particle temperature", hottest, tolerance.figures),
        ("mass loss", loss, tolerance.figures),
    ];
    match checks
        .iter()
        .find(|(_, value, bound)| value.is_nan() || value >= bound)
    {
        Some((name, value, bound)) => {
            Err(format!("{name} differs by {value:e} ≥ {bound:e}: {line}"))
        }
        None => Ok(line),
    }
}

// ---------------------------------------------------------------------------------------------
// Schumann's solution.

/// I₀(x) by its power series.
pub fn bessel_i0(x: Real) -> Real {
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
pub fn schumann_j(x: Real, y: Real) -> Real {
    let n = 4000;
    let h = x / n as Real;
    let f = |s: Real| (-y - s).exp() * bessel_i0(2.0 * (y * s).sqrt());
    let mut sum = f(0.0) + f(x);
    for i in 1..n {
        sum += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as Real * h);
    }
    1.0 - sum * h / 3.0
}

/// The Ranz–Marshall coefficient of the Schumann bed at its initial state, W/(m² K), and the
/// solid's inverse time constant h A / (m c), 1/s.
pub fn schumann_coefficients(bed: &Bed) -> (Real, Real) {
    let mixture = GasMixture::new(&bed.species).unwrap();
    let (t0, y) = (bed.initial_temperature, bed.air());
    let heat = heat_transfer_coefficient(
        &RanzMarshall::default(),
        &HeatTransferInput {
            diameter: bed.diameter,
            gas_volume_fraction: bed.porosity,
            slip_speed: bed.superficial / bed.porosity,
            gas_density: mixture.density(PRESSURE, t0, &y),
            gas_viscosity: mixture.viscosity(t0, &y),
            gas_conductivity: mixture.thermal_conductivity(t0, &y),
            gas_heat_capacity: mixture.cp_mass(t0, &y),
        },
    )
    .unwrap();
    // The DEM density is the solid's apparent density: one mass.
    let capacity =
        bed.dem.particles.masses()[0] * ConversionParams::default().solid_phases[0].heat_capacity;
    (heat.coefficient, heat.conductance / capacity)
}

/// Largest |θ − θ_Schumann| of gas and solid over four layers at the end of `run`.
pub fn schumann_error(bed: &Bed, run: &Outcome) -> Real {
    let mixture = GasMixture::new(&bed.species).unwrap();
    let (t0, t_in, y) = (bed.initial_temperature, bed.inlet_temperature, bed.air());
    let rho0 = mixture.density(PRESSURE, t0, &y);
    let interstitial = bed.superficial / bed.porosity;
    let (h, tau_per_second) = schumann_coefficients(bed);
    let a_v = std::f64::consts::PI / bed.diameter;
    let xi_per_metre = h * a_v / (rho0 * bed.superficial * mixture.cp_mass(t0, &y));
    let t = bed.steps as Real * bed.coupling.fluid_dt;
    let mut worst: Real = 0.0;
    for layer in [9usize, 24, 49, 63] {
        let z = (layer as Real + 0.5) * bed.diameter;
        let xi = xi_per_metre * z;
        let tau = tau_per_second * (t - z / interstitial);
        let theta_f = (run.gas_temperature[layer] - t0) / (t_in - t0);
        // The lattice is laid layer by layer: ids 9 layer .. 9 layer + 8.
        let solid: Real = (0..9)
            .map(|k| run.particle_temperature[&((layer * 9 + k) as u64)])
            .sum::<Real>()
            / 9.0;
        let theta_s = (solid - t0) / (t_in - t0);
        let (ef, es) = (schumann_j(xi, tau), 1.0 - schumann_j(tau, xi));
        worst = worst.max((theta_f - ef).abs()).max((theta_s - es).abs());
    }
    worst
}

// ---------------------------------------------------------------------------------------------
// The beds.

/// `side` × `side` × `layers` fixed spheres of diameter `d` on a simple cubic lattice of
/// pitch d (a hair apart) from `origin`, of density `density`.
fn lattice(origin: Vec3, counts: [usize; 3], d: Real, density: Real) -> DemWorld<HertzMindlin> {
    let materials = MaterialTable::single(SolidMaterial::coke_table1()).unwrap();
    let mut dem = DemWorld::new(HertzMindlin::default(), materials, DemParams::default()).unwrap();
    let size = Vec3::new(counts[0] as Real, counts[1] as Real, counts[2] as Real) * d;
    let specs = lattice_spheres(
        &InsertionRegion::Box {
            min: origin,
            max: origin + size,
        },
        &LatticeSpec {
            lattice: Lattice::SimpleCubic,
            diameter: d,
            clearance: 1e-9,
            density,
            fixed: true,
            ..LatticeSpec::default()
        },
    )
    .unwrap();
    assert_eq!(specs.len(), counts.iter().product::<usize>());
    dem.particles.add_spheres(&specs).unwrap();
    dem
}

/// The simple cubic porosity of spheres a hair smaller than the pitch.
fn cubic_porosity() -> Real {
    1.0 - std::f64::consts::PI / 6.0 * (1.0 - 1e-9f64).powi(3)
}

pub const SCHUMANN_LAYERS: usize = 64;

/// The Schumann test's bed (`schumann_bed.rs`): 3 × 3 × 64 inert spheres (d = 1 cm) in a
/// column of 64 cells, 0.5 m/s of air at 310 K into the bed at 300 K, semi-implicit exchange
/// at 0.2 s steps, no axial conduction. `steps` from the solid's time constant.
pub fn schumann_bed(steps: usize) -> Bed {
    let d = 0.01;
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
        dem: lattice(Vec3::zeros(), [3, 3, SCHUMANN_LAYERS], d, 12.0),
        diameter: d,
        superficial: 0.5,
        porosity: cubic_porosity(),
        species: vec![Species::O2, Species::N2],
        initial_temperature: 300.0,
        inlet_temperature: 310.0,
        particles: Particles::Inert,
        gas_transport: false,
        inlet_velocity: Vec3::new(0.0, 0.0, 0.5 / cubic_porosity()),
        initial_velocity: Vec3::new(0.0, 0.0, 0.5 / cubic_porosity()),
        turbulent: false,
        solver_tolerance: (1e-12, 1e-13),
        coupling: CouplingParams {
            fluid_dt: 0.2,
            contact_heat: false,
            semi_implicit_exchange: true,
            ..CouplingParams::default()
        },
        steps,
    }
}

/// A 4 × 4 × 8 box of 2 cm cells (inlet below, outlet above, slip walls around).
fn box_mesh() -> Mesh {
    let d = 0.01;
    let mut mesh = BoxMesh::column(2, 16.0 * d, [8.0 * d; 2], 8).unwrap();
    mesh.cells = [4, 4, 8];
    for side in 0..4 {
        mesh.sides[side] = ("sides".to_string(), PatchKind::Wall);
    }
    mesh.build().unwrap()
}

/// The void fraction of both box beds: divided, smoothed over 2 cm.
fn smoothed() -> VoidFractionParams {
    VoidFractionParams {
        method: VoidFractionMethod::divided(),
        smoothing_length: 0.02,
        ..VoidFractionParams::default()
    }
}

/// 7 × 7 × 12 inert spheres (d = 1 cm) offset by 3 mm from the 2 cm cells of [`box_mesh`], so
/// that every sphere straddles cell faces; 0.3 m/s of air at 310 K into the bed at 300 K;
/// semi-implicit heat at 0.05 s steps; contact heat between neighbours (through the gas lens:
/// the spheres are a hair apart), across the cuts too; 12 steps.
pub fn straddling_bed() -> Bed {
    let d = 0.01;
    let solid = 588.0 * std::f64::consts::PI / 6.0 / (8.0 * 8.0 * 16.0);
    Bed {
        mesh: box_mesh(),
        dem: lattice(Vec3::repeat(0.3 * d), [7, 7, 12], d, 12.0),
        diameter: d,
        superficial: 0.3,
        porosity: 1.0 - solid,
        species: vec![Species::O2, Species::N2],
        initial_temperature: 300.0,
        inlet_temperature: 310.0,
        particles: Particles::Inert,
        gas_transport: false,
        inlet_velocity: Vec3::new(0.0, 0.0, 0.3 / (1.0 - solid)),
        initial_velocity: Vec3::new(0.0, 0.0, 0.3 / (1.0 - solid)),
        turbulent: false,
        solver_tolerance: (1e-12, 1e-13),
        coupling: CouplingParams {
            fluid_dt: 0.05,
            contact_heat: true,
            semi_implicit_exchange: true,
            void_fraction: smoothed(),
            ..CouplingParams::default()
        },
        steps: 12,
    }
}

/// The paper's case 2 shortened: the straddling bed's spheres as coke (char kinetics,
/// ρ = 1050 kg/m³, inner surface 1e6 m²/m³) at 1000 K in air at 1000 K, with 1200 K air blown
/// in at 0.3 m/s; O₂, CO, CO₂, N₂ carried and diffusing, heat conducted; contact heat with
/// the radiation between neighbours; 10 steps of 0.05 s.
pub fn burning_bed() -> Bed {
    let d = 0.01;
    Bed {
        dem: lattice(Vec3::repeat(0.3 * d), [7, 7, 12], d, 1050.0),
        species: vec![Species::O2, Species::CO, Species::CO2, Species::N2],
        initial_temperature: 1000.0,
        inlet_temperature: 1200.0,
        particles: Particles::Char,
        gas_transport: true,
        steps: 10,
        ..straddling_bed()
    }
}

/// The straddling bed's lower half (7 × 7 × 5 spheres) under a freeboard: cut along the flow,
/// the upper ranks hold gas and no particle.
pub fn bed_under_freeboard() -> Bed {
    let d = 0.01;
    let solid = 245.0 * std::f64::consts::PI / 6.0 / (8.0 * 8.0 * 16.0);
    Bed {
        dem: lattice(Vec3::repeat(0.3 * d), [7, 7, 5], d, 12.0),
        porosity: 1.0 - solid,
        ..straddling_bed()
    }
}

/// The paper's case 2 on its geometry 1 (the quarter cylinder of `CylinderSector::
/// paper_geometry_1`, 3,168 cells, rotational cyclic sides, the inlet window on the outer wall
/// one cell above the bottom), shortened: 300 coke spheres of 20 mm on the lowest sites of a
/// simple cubic lattice (as `packed_bed_heatup --lattice`), air at 600 K, the jet of air at
/// 1200 K and 20 m/s, k–ε, Courant sub-steps, contact heat with radiation across the cyclic
/// seam, 10 steps of 0.01 s (the example's start-up steps).
pub fn case2_bed() -> Bed {
    let geometry = CylinderSector::paper_geometry_1();
    let d = 0.02;
    let materials = MaterialTable::single(SolidMaterial::coke_table1()).unwrap();
    let params = DemParams {
        boundaries: xdem_dynamics::Boundaries {
            cyclic: Some(xdem_dynamics::CyclicSector {
                angle: geometry.angle,
            }),
            ..xdem_dynamics::Boundaries::default()
        },
        ..DemParams::default()
    };
    let mut dem = DemWorld::new(HertzMindlin::default(), materials, params).unwrap();
    let mut sites = lattice_spheres(
        &InsertionRegion::Sector {
            radius: geometry.radius,
            angle: geometry.angle,
            z_min: 0.0,
            z_max: geometry.height,
        },
        &LatticeSpec {
            diameter: d,
            density: 1050.0,
            fixed: true,
            ..LatticeSpec::default()
        },
    )
    .unwrap();
    sites.sort_by(|a, b| a.position.z.total_cmp(&b.position.z));
    sites.truncate(300);
    dem.particles.add_spheres(&sites).unwrap();
    let solid = 300.0 * std::f64::consts::PI / 6.0 * d * d * d
        / (0.25 * std::f64::consts::PI * geometry.radius * geometry.radius * geometry.height);
    // The window faces the axis at 45°: the jet blows inwards.
    let inwards = -Vec3::new(1.0, 1.0, 0.0).normalize();
    Bed {
        mesh: geometry.build().unwrap(),
        dem,
        diameter: d,
        superficial: 0.0,
        porosity: 1.0 - solid,
        species: vec![Species::O2, Species::CO, Species::CO2, Species::N2],
        initial_temperature: 600.0,
        inlet_temperature: 1200.0,
        particles: Particles::Char,
        gas_transport: true,
        inlet_velocity: 20.0 * inwards,
        initial_velocity: Vec3::zeros(),
        turbulent: true,
        // The turbulent jet amplifies what the solvers leave: 100 times tighter than the
        // others' (decomposed_static_bed.rs measures it).
        solver_tolerance: (1e-14, 1e-15),
        coupling: CouplingParams {
            fluid_dt: 0.01,
            semi_implicit_exchange: true,
            ..CouplingParams::default()
        },
        steps: 10,
    }
}
