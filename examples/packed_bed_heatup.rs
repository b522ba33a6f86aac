//! The paper's first case (geometry 1, Fig. 3 and Fig. 6): a static bed of coke heated and
//! burnt by hot air blown in through an inlet on the outer wall.
//!
//! - Quarter cylinder, 300 mm high, radius 225 mm, cyclic side walls
//!   ([`CylinderSector::paper_geometry_1`]: 3,168 cells, the paper's 3,176), the inlet on the
//!   outer wall one cell above the bottom; outlet (fixed pressure) at the top.
//! - 300 coke spheres of 20 mm (Table 1), packed by pouring (random insertion) and settling
//!   under gravity with the DEM, then held fixed (dynamics off, the paper's static mode); a
//!   thin rod on the axis (DEM only) keeps particle centres off the sector's axis.
//! - Air at 1200 K, Y_O2 = 0.21, 20 m/s through the inlet, standard k–ε with 3 % inlet
//!   turbulence; gas and particles initially at 600 K; conversion and gas on; 800 s simulated.
//!
//! **Contact law**: the paper's linear spring–dashpot for the packing
//! ([`LinearSpringDashpot::hertz_equivalent`]: the spring that gives the largest Hertz overlap
//! at 1 m/s; restitution 0.5, friction 1 of Table 1, no rolling friction).
//! **Assumptions** where the paper gives no value: the DEM packing uses a softened Young's
//! modulus (5e7 Pa, packing only: k_n = 2.0e4 N/m); char kinetics C + ½O₂ → CO with Boudouard as in
//! [`CharKineticsParams`] (no steam, no moisture); initial specific inner surface 1e6 m²/m³;
//! porosity 0.2; upwind convection of enthalpy and species (bounded); Di Felice drag, Wakao–Kaguei heat transfer.
//!
//! Writes particle (`particles.pvd`) and gas (`gas.pvd`) VTK series at t = 0, 120, 400, 800 s
//! (those not beyond `--end-time`, plus the end), a CSV time series every `--output-interval`
//! (maximum particle surface temperature, mass loss of the particles in front of the inlet,
//! maximum and outlet-mean CO mass fraction) and its PNG plot, into `--output` (default
//! `output/packed_bed_heatup`). "In front of the inlet" = particle centres within three
//! diameters of the inlet centre along its axis and within its half width plus one radius of
//! the axis ([`particles_in_front_of_inlet`]).
//!
//! ```text
//! cargo run --release --example packed_bed_heatup -- --quick
//! ```
//!
//! **Time steps.** The heat-up takes minutes while the gas settles in a fraction of a second,
//! so the coupling step is long: a start-up second at 10 ms steps (gas Courant number ≤ 10)
//! while the jet pushes into the still gas, then `--coupling-dt` (default 0.1 s, gas Courant
//! number ≤ 100: the implicit PIMPLE sub-steps where the jet is fast). What makes the long step
//! stable is the semi-implicit particle–gas exchange
//! ([`CouplingParams::semi_implicit_exchange`]): the cells are smaller than the particles (12.5 mm
//! layers, 20 mm spheres), so a cell holds little gas next to much particle surface, and an
//! explicit exchange overshoots there once the step exceeds its relaxation time (a few ms; the
//! first cell to fail was at the axis on the bottom); the heat the gas held back as its temperature moved goes
//! back to the particles in the next step, so no energy is lost. The long step changes the
//! answer little: at 4 s the hottest particle is at 866.95, 867.41 and 867.43 K with
//! `--coupling-dt` 0.1, 0.01 and 0.002 s, the mass loss in front of the inlet 0.1538, 0.1533
//! and 0.1532 % (`--end-time 4`).
//! `--quick` simulates the first 20 s (about 40 s of wall time).
//!
//! **Bed size** (for the cost-against-size series of BENCHMARKS.md): `--particles N` puts N
//! spheres of 20 mm × (300/N)^(1/3) in the same container (the same solid volume) and refines
//! every cell count of the mesh, and the inlet window, by (N/300)^(1/3); `--lattice` places the
//! spheres on the lowest sites of a simple cubic lattice instead of pouring and settling them
//! (pouring 30,000 spheres takes long). The default is the paper's bed, unchanged.
//! `--p-solver gamg-pcg` solves the pressure with CG preconditioned by a GAMG V-cycle instead
//! of DIC, `gamg-k-pcg` by a GAMG K-cycle (same tolerances; see BENCHMARKS.md for what they
//! buy on the refined beds).
//!
//! The species are ordered O2, CO, CO2, N2: the gas solver closes the last species as
//! 1 − Σ Y_i, and with CO2 last its round-off (−6e-10) was refused by the particle model.
//! The last line is `max_particle_temperature_K=VALUE inlet_mass_loss_fraction=VALUE`.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;
use xdem::analysis::raceway::{InletGeometry, mass_loss_fraction, particles_in_front_of_inlet};
use xdem::cfd::fluid::FluidSolver;
use xdem::cfd::fvm::{ConvectionScheme, DivScheme};
use xdem::cfd::linear::gamg::{Cycle, GamgParams};
use xdem::cfd::linear::{LinearSolverParams, Preconditioner, SolverKind};
use xdem::cfd::mesh::Mesh;
use xdem::cfd::mesh::cylinder::CylinderSector;
use xdem::cfd::reacting::{
    GasBoundary, InitialGas, KEpsilonParams, PorousReactingParams, PorousReactingSolver,
    TimeStepControl, TurbulenceModel,
};
use xdem::conversion::{
    CharKinetics, CharKineticsParams, ConversionModel, ConversionParams, ParticleInit,
};
use xdem::core::checkpoint::Checkpoint;
use xdem::core::{GasMixture, Real, SolidMaterial, Species, Vec3};
use xdem::coupling::drag::DiFelice;
use xdem::coupling::heat_transfer::WakaoKaguei;
use xdem::coupling::{CoupledWorld, CouplingModels, CouplingParams};
use xdem::dynamics::MaterialId;
use xdem::dynamics::boundary::{Boundaries, CyclicSector};
use xdem::dynamics::insertion::{InsertionRegion, InsertionSpec, InsertionTarget, insert_random};
use xdem::dynamics::walls::CylinderSide;
use xdem::dynamics::{
    DemParams, DemWorld, LatticeSpec, LinearSpringDashpot, MaterialTable, Rng, Wall,
    lattice_spheres,
};
use xdem_app::checkpoint::{PorousCoupledWorld, restore_coupled, save_coupled_sections};
use xdem_app::csv::CsvSeries;
use xdem_app::driver::{Case, CaseError, Driver, When};
use xdem_app::options::{at_least_one, positive_seconds};
use xdem_app::plot::{LinePlot, write_png};
use xdem_app::vtk::{GasSeries, ParticleSeries};
use xdem_app::{CaseSpec, ParticleFrame, Progress, RunArgs, RunOptions, RunSummary};

const PRESSURE: Real = 101_325.0;
const INITIAL_TEMPERATURE: Real = 600.0;
const INLET_TEMPERATURE: Real = 1200.0;
const INLET_SPEED: Real = 20.0;
const DIAMETER: Real = 0.020;
const PARTICLES: usize = 300;
/// Default coupling (gas) step after the start-up (s).
const COUPLING_DT: Real = 0.1;
/// Gas Courant limit after the start-up.
const COURANT: Real = 100.0;
/// The start-up: its length, coupling step and gas Courant limit (s, s, –).
const STARTUP_TIME: Real = 1.0;
const STARTUP_DT: Real = 0.01;
const STARTUP_COURANT: Real = 10.0;
/// The paper's output times (s).
const PAPER_TIMES: [Real; 4] = [0.0, 120.0, 400.0, 800.0];
/// The CSV's columns.
const COLUMNS: [&str; 5] = [
    "time_s",
    "max_particle_temperature_K",
    "inlet_mass_loss_fraction",
    "max_co_mass_fraction",
    "outlet_co_mass_fraction",
];
/// The gas fields in the VTK series.
const GAS_FIELDS: [&str; 10] = [
    "T", "U", "p", "rho", "porosity", "k", "epsilon", "O2", "CO", "CO2",
];

const CASE: CaseSpec = CaseSpec {
    name: "packed_bed_heatup",
    about: "The paper's geometry 1: 300 coke spheres in a quarter cylinder heated by air at \
            1200 K blown in at 20 m/s (static bed, conversion and gas on, k-epsilon).",
    end_time: 800.0,
    quick_end_time: 20.0,
    output_interval: 10.0,
    quick_output_interval: 1.0,
    default_output: Some("output/packed_bed_heatup"),
    default_threads: None,
};

/// The command line: the shared options and the case's own.
#[derive(clap::Parser)]
struct Cli {
    #[command(flatten)]
    run: RunArgs,
    /// Coupling (gas) time step after the first second (default 0.1 s)
    #[arg(long, value_name = "SECONDS", value_parser = positive_seconds, allow_negative_numbers = true)]
    coupling_dt: Option<Real>,
    /// Bed size for cost-against-size runs: N spheres of 20 mm × (300/N)^(1/3) in the same
    /// container, the mesh refined by (N/300)^(1/3) in every direction (default 300, the paper's)
    #[arg(long, value_name = "N", value_parser = at_least_one)]
    particles: Option<usize>,
    /// Place the spheres on a simple cubic lattice at the bottom instead of pouring and
    /// settling them (quick set-up of large beds)
    #[arg(long)]
    lattice: bool,
    /// Pressure solver of both correctors: CG with DIC (default) or CG preconditioned by a
    /// GAMG V-cycle
    #[arg(long, value_enum, default_value_t = PressureSolver::Pcg)]
    p_solver: PressureSolver,
}

/// Pressure solver of the gas.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum PressureSolver {
    /// CG with DIC (the solver's default).
    Pcg,
    /// CG preconditioned by one GAMG V-cycle.
    GamgPcg,
    /// CG preconditioned by one GAMG K-cycle.
    GamgKPcg,
}

fn main() -> Result<(), xdem_app::DriverError> {
    let cli: Cli = CASE.parse_or_exit();
    let coupling_dt = cli.coupling_dt.unwrap_or(COUPLING_DT);
    let bed = BedSize::new(cli.particles.unwrap_or(PARTICLES), cli.lattice);
    let p_solver = cli.p_solver;
    let options = cli.run.resolve(&CASE);
    // The paper's times not beyond the end (the driver writes the end too).
    let vtk_times: Vec<Real> = PAPER_TIMES
        .iter()
        .copied()
        .filter(|&t| t < options.end_time)
        .collect();
    let every = options.output_interval;
    Driver::new(&CASE, options)
        .output("vtk", When::At(vtk_times))
        .output("csv", When::Every(every))
        .run(|options, restart| PackedBed::set_up(options, restart, coupling_dt, &bed, p_solver))?;
    Ok(())
}

type World = PorousCoupledWorld<LinearSpringDashpot, DiFelice, WakaoKaguei, CharKinetics>;

/// The coupled bed and what its outputs need.
struct PackedBed {
    world: World,
    mesh: Arc<Mesh>,
    /// Coupling step after the start-up (s).
    coupling_dt: Real,
    output: PathBuf,
    /// The particles in front of the inlet (DEM indices; the bed does not move).
    front: Vec<usize>,
    /// Conversion index of each DEM particle.
    dem_to_conversion: Vec<usize>,
    /// Mass of each DEM particle at t = 0 (kg).
    initial_mass: Vec<Real>,
    /// Index of CO among the gas species.
    co: usize,
    /// The cells next to the outlet.
    outlet_cells: Vec<usize>,
    particle_series: ParticleSeries,
    gas_series: GasSeries,
    csv: CsvSeries,
    rows: Vec<[Real; 5]>,
}

/// The bed's size: the paper's 300 spheres of 20 mm, or N spheres scaled to fill the same
/// volume, with the mesh refined alike (for the cost-against-size series of BENCHMARKS.md).
struct BedSize {
    /// Number of spheres.
    particles: usize,
    /// Sphere diameter (m).
    diameter: Real,
    /// Linear refinement against the paper's bed, (N/300)^(1/3).
    refinement: Real,
    /// Lattice placement instead of pouring.
    lattice: bool,
}

impl BedSize {
    fn new(particles: usize, lattice: bool) -> Self {
        // The paper's bed keeps its exact numbers (no round-off from the scaling).
        let refinement = if particles == PARTICLES {
            1.0
        } else {
            (particles as Real / PARTICLES as Real).cbrt()
        };
        BedSize {
            particles,
            diameter: DIAMETER / refinement,
            refinement,
            lattice,
        }
    }

    /// Geometry 1 with every cell count (and the inlet window) refined alike.
    fn geometry(&self) -> CylinderSector {
        let paper = CylinderSector::paper_geometry_1();
        if self.particles == PARTICLES {
            return paper;
        }
        let scaled = |n: usize| ((n as Real * self.refinement).round() as usize).max(1);
        let mut geometry = CylinderSector {
            core_cells: scaled(paper.core_cells),
            radial_cells: scaled(paper.radial_cells),
            axial_cells: scaled(paper.axial_cells),
            ..paper
        };
        if let Some(window) = geometry.inlet.as_mut() {
            window.first_layer = scaled(window.first_layer);
            window.layers = scaled(window.layers);
            window.arc_cells = scaled(window.arc_cells);
        }
        geometry
    }
}

/// Pours the spheres into the quarter cylinder and lets them settle (or places them on a
/// lattice); returns the DEM world with the particles at rest.
fn packed_bed(
    geometry: &CylinderSector,
    bed: &BedSize,
) -> Result<DemWorld<LinearSpringDashpot>, CaseError> {
    let mut material = SolidMaterial::coke_table1();
    material.youngs_modulus = 5e7; // packing only: the bed is static afterwards
    let density = material.density;
    // The packing's time step follows the sphere size (mass ∝ d³, the spring ∝ d).
    let size = bed.diameter / DIAMETER;
    let params = DemParams {
        dt: 2e-5 * size,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        boundaries: Boundaries {
            cyclic: Some(CyclicSector {
                angle: geometry.angle,
            }),
            ..Boundaries::default()
        },
        ..DemParams::default()
    };
    // The paper's linear spring–dashpot, its spring matching Hertz's largest overlap at 1 m/s.
    let law = LinearSpringDashpot::hertz_equivalent(&material, 0.5 * bed.diameter, 1.0)?;
    let mut dem = DemWorld::new(law, MaterialTable::single(material)?, params)?;
    dem.walls
        .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0))?);
    dem.walls.push(Wall::cylinder(
        Vec3::zeros(),
        Vec3::z(),
        geometry.radius,
        CylinderSide::Inside,
        None,
        MaterialId::new(0),
    )?);
    // A thin rod on the axis, r_p (√2 − 1): a particle centre stays r_p √2 from the axis, so it
    // never overlaps its own cyclic images nor slips into the next quadrant (as in `raceway`).
    dem.walls.push(Wall::cylinder(
        Vec3::zeros(),
        Vec3::z(),
        0.5 * bed.diameter * (std::f64::consts::SQRT_2 - 1.0) * 1.01,
        CylinderSide::Outside,
        None,
        MaterialId::new(0),
    )?);
    if bed.lattice {
        // The lowest N sites of a simple cubic lattice filling the sector (ties by site order).
        let mut sites = lattice_spheres(
            &InsertionRegion::Sector {
                radius: geometry.radius,
                angle: geometry.angle,
                z_min: 0.0,
                z_max: geometry.height,
            },
            &LatticeSpec {
                diameter: bed.diameter,
                density,
                ..LatticeSpec::default()
            },
        )?;
        if sites.len() < bed.particles {
            return Err(format!(
                "a lattice of {} mm spheres holds only {} of the {} asked for",
                bed.diameter * 1e3,
                sites.len(),
                bed.particles
            )
            .into());
        }
        sites.sort_by(|a, b| a.position.z.total_cmp(&b.position.z));
        sites.truncate(bed.particles);
        dem.particles.add_spheres(&sites)?;
        return Ok(dem);
    }
    let mut rng = Rng::seed_from_u64(20_260_214);
    insert_random(
        &mut dem.particles,
        &InsertionRegion::Sector {
            radius: geometry.radius,
            angle: geometry.angle,
            z_min: 0.0,
            z_max: geometry.height,
        },
        InsertionTarget::Count(bed.particles),
        &InsertionSpec {
            radius_min: 0.5 * bed.diameter,
            radius_max: 0.5 * bed.diameter,
            density,
            ..InsertionSpec::default()
        },
        &mut rng,
    )?;
    // Settle until the kinetic energy per particle is below 1e-9 J (mm/s speeds) for 20 mm
    // spheres, scaled with the mass; step counts follow the time step.
    if bed.particles == PARTICLES {
        dem.settle(1e-9 * PARTICLES as Real, 20_000, 200_000, 1_000)?;
    } else {
        let steps = |n: Real| (n / size).ceil() as u64;
        dem.settle(
            1e-9 * size.powi(3) * bed.particles as Real,
            steps(20_000.0),
            steps(200_000.0),
            1_000,
        )?;
    }
    for v in dem.particles.velocities_mut().iter_mut() {
        *v = Vec3::zeros();
    }
    for w in dem.particles.angular_velocities_mut().iter_mut() {
        *w = Vec3::zeros();
    }
    Ok(dem)
}

/// The porous reacting gas of the case: air at 600 K at rest, the jet at the inlet.
fn gas_solver(
    mesh: &Arc<Mesh>,
    mixture: &GasMixture,
    air: &[Real],
    inlet: &InletGeometry,
    diameter: Real,
    p_solver: PressureSolver,
) -> Result<PorousReactingSolver, CaseError> {
    let defaults = PorousReactingParams::default();
    let pressure = |solver: LinearSolverParams| match p_solver {
        PressureSolver::Pcg => solver,
        PressureSolver::GamgPcg => LinearSolverParams {
            kind: SolverKind::Cg(Preconditioner::Gamg),
            ..solver
        },
        PressureSolver::GamgKPcg => LinearSolverParams {
            kind: SolverKind::Cg(Preconditioner::Gamg),
            gamg: GamgParams {
                cycle: Cycle::K,
                ..solver.gamg
            },
            ..solver
        },
    };
    Ok(PorousReactingSolver::new(
        mesh.clone(),
        mixture.clone(),
        InitialGas {
            pressure: PRESSURE,
            temperature: INITIAL_TEMPERATURE,
            velocity: Vec3::zeros(),
            mass_fractions: air.to_vec(),
        },
        vec![
            (
                "inlet",
                GasBoundary::VelocityInlet {
                    velocity: inlet.direction * INLET_SPEED,
                    temperature: INLET_TEMPERATURE,
                    mass_fractions: air.to_vec(),
                },
            ),
            ("top", GasBoundary::PressureOutlet { pressure: PRESSURE }),
            ("bottom", GasBoundary::Wall { temperature: None }),
            ("outer_wall", GasBoundary::Wall { temperature: None }),
        ],
        PorousReactingParams {
            porous_resistance: false, // the particles' drag carries the bed resistance
            // Sub-steps keep the jet's Courant number bounded when the coupling step is long.
            time_step: TimeStepControl::Courant {
                max_courant: STARTUP_COURANT,
            },
            // Upwind species and enthalpy: bounded, so no mass fraction undershoots below 0
            // (the particle model refuses negative surroundings).
            scalar_solver: LinearSolverParams {
                kind: SolverKind::BiCgStab,
                preconditioner: Preconditioner::Incomplete,
                ..PorousReactingParams::default().scalar_solver
            },
            scalar_convection: DivScheme {
                interpolation: ConvectionScheme::Upwind,
                ..PorousReactingParams::default().scalar_convection
            },
            turbulence: TurbulenceModel::KEpsilon(KEpsilonParams {
                inlet_intensity: 0.03,
                ..KEpsilonParams::default()
            }),
            p_solver: pressure(defaults.p_solver),
            p_final_solver: pressure(defaults.p_final_solver),
            ..defaults
        },
        diameter,
    )?)
}

impl PackedBed {
    /// The bed poured and settled (or restored from `restart`), with the gas, the particle
    /// model and the output series.
    fn set_up(
        options: &RunOptions,
        restart: Option<&Checkpoint>,
        coupling_dt: Real,
        bed: &BedSize,
        p_solver: PressureSolver,
    ) -> Result<Self, CaseError> {
        let output = options
            .output
            .clone()
            .unwrap_or_else(|| "output/packed_bed_heatup".into());
        let geometry = bed.geometry();
        let mesh = Arc::new(geometry.build()?);
        let inlet = InletGeometry::from_patch(&mesh, "inlet")?;
        // N2 last: the gas solver gives the last species 1 − Σ Y_i (the inert carrier).
        let species = [Species::O2, Species::CO, Species::CO2, Species::N2];
        let mixture = GasMixture::new(&species)?;
        let air = mixture.mass_fractions_of(&[(Species::O2, 0.21), (Species::N2, 0.79)])?;

        // A restart takes the bed from the checkpoint; a fresh run pours and settles it.
        let dem = match restart {
            Some(checkpoint) => DemWorld::from_checkpoint(checkpoint)?,
            None => packed_bed(&geometry, bed)?,
        };
        let top = dem
            .particles
            .positions()
            .iter()
            .map(|p| p.z)
            .fold(0.0, Real::max);
        println!(
            "packed {} spheres, bed top at {:.0} mm, {} cells",
            dem.particles.len(),
            top * 1e3,
            mesh.n_cells()
        );
        let gas = gas_solver(&mesh, &mixture, &air, &inlet, bed.diameter, p_solver)?;
        let params = ConversionParams {
            species: species.to_vec(),
            ..ConversionParams::default()
        };
        let kinetics = CharKinetics::new(
            &CharKineticsParams {
                steam_gasification: None,
                drying: None,
                ..Default::default()
            },
            &mixture,
            &params.solid_phases,
        )?;
        let model = ConversionModel::new(params, kinetics)?;
        let mut states = model.new_states();
        for &id in dem.particles.ids() {
            model.add_particle(
                &mut states,
                &ParticleInit {
                    id,
                    radius: 0.5 * bed.diameter,
                    temperature: INITIAL_TEMPERATURE,
                    pressure: PRESSURE,
                    porosity: 0.2,
                    solid_density: vec![1050.0],
                    gas_mass_fractions: air.clone(),
                    inner_surface: 1e6,
                },
            )?;
        }
        // Masses at t = 0 (the reference of the mass loss), also for a restarted run.
        let initial_mass_by_id: HashMap<u64, Real> = states
            .id
            .iter()
            .enumerate()
            .map(|(k, &id)| (id, model.snapshot(&states, k).mass))
            .collect();
        let world = match restart {
            Some(checkpoint) => {
                restore_coupled(checkpoint, gas, DiFelice::default(), WakaoKaguei::default())?.world
            }
            None => CoupledWorld::builder(
                dem,
                gas,
                CouplingModels {
                    conversion: model,
                    drag: DiFelice::default(),
                    heat_transfer: WakaoKaguei::default(),
                },
                CouplingParams {
                    fluid_dt: STARTUP_DT,
                    semi_implicit_exchange: true,
                    ..CouplingParams::default()
                },
            )
            .static_bed()
            .with_conversion_states(states)
            .and_then(|b| b.build())?,
        };

        let front = particles_in_front_of_inlet(
            &inlet,
            world.dem.particles.positions(),
            3.0 * bed.diameter,
            inlet.half_width + 0.5 * bed.diameter,
        )?;
        println!("{} particles in front of the inlet", front.len());
        let conversion_index: HashMap<u64, usize> = world
            .conversion_states
            .id
            .iter()
            .enumerate()
            .map(|(k, &id)| (id, k))
            .collect();
        let ids = world.dem.particles.ids();
        let dem_to_conversion = ids.iter().map(|id| conversion_index[id]).collect();
        let initial_mass = ids.iter().map(|id| initial_mass_by_id[id]).collect();
        let co = world
            .fluid
            .state()
            .species_names
            .iter()
            .position(|s| s == "CO")
            .ok_or("the gas carries no CO")?;
        let top_patch = &mesh.patches()[mesh.patch_index("top").ok_or("no top patch")?];
        let outlet_cells = top_patch.faces().map(|f| mesh.owner()[f]).collect();

        // A restart continues the series: what was written up to the checkpoint stays.
        let csv_path = output.join("packed_bed_heatup.csv");
        let (particle_series, gas_series, csv, rows) = match restart {
            Some(_) => {
                let t = world.time;
                (
                    ParticleSeries::resume(&output, "particles", t)?,
                    GasSeries::resume(&output, "gas", t)?,
                    CsvSeries::resume(&csv_path, &COLUMNS, t)?,
                    xdem_app::csv::read_rows_of(&csv_path)?,
                )
            }
            None => (
                ParticleSeries::new(&output, "particles")?,
                GasSeries::new(&output, "gas")?,
                CsvSeries::create(&csv_path, &COLUMNS)?,
                Vec::new(),
            ),
        };
        Ok(PackedBed {
            world,
            mesh,
            coupling_dt,
            output,
            front,
            dem_to_conversion,
            initial_mass,
            co,
            outlet_cells,
            particle_series,
            gas_series,
            csv,
            rows,
        })
    }

    /// The coupling step and gas Courant limit at time `t` (s): the start-up, then long steps.
    fn step_at(&self, t: Real) -> (Real, Real) {
        if t < STARTUP_TIME - 1e-9 {
            (STARTUP_DT, STARTUP_COURANT)
        } else {
            (self.coupling_dt, COURANT)
        }
    }

    /// The step that reached time `t` (s).
    fn last_step_to(&self, t: Real) -> Real {
        if t <= STARTUP_TIME + 1e-9 {
            STARTUP_DT
        } else {
            self.coupling_dt
        }
    }
}

impl Case for PackedBed {
    fn time(&self) -> Real {
        self.world.time
    }

    /// The start-up or the long step; the last one lands on the end time, unless it is a whole
    /// step but for round-off (then a run stopped there continues on the bits of one that
    /// never stopped).
    fn next_step(&self, end_time: Real, _next_output: Option<Real>) -> Option<Real> {
        let time = self.world.time;
        if time >= end_time - 1e-9 * self.last_step_to(time) {
            return None;
        }
        let (step, _) = self.step_at(time);
        let remaining = end_time - time;
        Some(if remaining < step * (1.0 - 1e-9) {
            remaining
        } else {
            step
        })
    }

    fn advance(&mut self, dt: Real, _log: &Progress) -> Result<(), CaseError> {
        let (_, courant) = self.step_at(self.world.time);
        self.world.params.fluid_dt = dt;
        self.world.fluid.params.time_step = TimeStepControl::Courant {
            max_courant: courant,
        };
        self.world.step()?;
        Ok(())
    }

    fn write(&mut self, output: &str, log: &Progress) -> Result<(), CaseError> {
        let world = &self.world;
        let time = world.time;
        let frame = ParticleFrame::from_dem_and_conversion(
            &world.dem.particles,
            &world.conversion,
            &world.conversion_states,
        )?;
        if output == "vtk" {
            self.particle_series.write(time, &frame.fields())?;
            let mut fields = Vec::new();
            for name in GAS_FIELDS {
                fields.push((name, world.fluid.cell_field(name)?));
            }
            self.gas_series.write(time, &self.mesh, &fields)?;
            log.println(format!("t = {time:.3} s: wrote VTK"));
        } else {
            let mass: Vec<Real> = self
                .dem_to_conversion
                .iter()
                .map(|&k| world.conversion_outputs[k].mass)
                .collect();
            let loss = mass_loss_fraction(&self.initial_mass, &mass, &self.front)?;
            let max_temperature = frame.max_surface_temperature().map_or(0.0, |(t, _)| t);
            let y_co = world
                .fluid
                .state()
                .mass_fraction(self.co)
                .ok_or("no CO field")?;
            let max_co = y_co.iter().copied().fold(0.0, Real::max);
            let outlet_co = self.outlet_cells.iter().map(|&c| y_co[c]).sum::<Real>()
                / self.outlet_cells.len() as Real;
            let row = [time, max_temperature, loss, max_co, outlet_co];
            self.csv.push(&row)?;
            self.rows.push(row);
        }
        Ok(())
    }

    fn save(&self, checkpoint: &mut Checkpoint) -> Result<(), CaseError> {
        save_coupled_sections(&self.world, checkpoint)?;
        Ok(())
    }

    fn finish(&mut self, summary: &mut RunSummary) -> Result<String, CaseError> {
        let rows = &self.rows;
        let png = self.output.join("packed_bed_heatup.png");
        let column = |k: usize, scale: Real| -> Vec<(Real, Real)> {
            rows.iter().map(|r| (r[0], r[k] * scale)).collect()
        };
        write_png(
            &png,
            &[
                LinePlot::new("maximum particle temperature", "time (s)", "T (K)")
                    .line("surface", column(1, 1.0)),
                LinePlot::new("mass loss in front of the inlet", "time (s)", "percent")
                    .line("particles in front of the inlet", column(2, 100.0)),
                LinePlot::new("CO in the gas", "time (s)", "mass fraction")
                    .line("maximum", column(3, 1.0))
                    .line("outlet mean", column(4, 1.0)),
            ],
            900,
            1100,
        )?;
        let mut note = |name: &str, value: String| summary.notes.push((name.into(), value));
        note(
            "particles",
            self.particle_series.pvd_path().display().to_string(),
        );
        note("gas", self.gas_series.pvd_path().display().to_string());
        note(
            "time series",
            format!("{} and {}", self.csv.path().display(), png.display()),
        );
        let last = rows.last().copied().unwrap_or_default();
        note(
            "CO mass fraction at the end (max, outlet mean)",
            format!("{:.4e}, {:.4e}", last[3], last[4]),
        );
        Ok(format!(
            "max_particle_temperature_K={:.2} inlet_mass_loss_fraction={:.6}",
            last[1], last[2]
        ))
    }
}
