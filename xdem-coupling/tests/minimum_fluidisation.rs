//! Minimum fluidisation through the coupled world: a poured bed of 300 sand grains (d = 1 mm,
//! DEM with periodic sides and a bottom wall) in air blown upwards by the porous compressible
//! gas solver of xdem-cfd (its own resistance off; all resistance from the per-particle Ergun
//! drag) stays down at 0.9 U_mf and lifts at 1.1 U_mf of Wen & Yu (1966): the onset lies within
//! 10 % of Wen–Yu.
//!
//! The grains are frictionless, so they pour into a dense random packing. With friction 0.1 the
//! poured bed is looser and, with the same Ergun drag, it did not lift at 1.1 U_mf(Wen–Yu) in
//! 0.2 s (rise 0.03 d): the onset of an Ergun-drag bed follows its packing, and Wen & Yu's
//! constants stand for a typical ε_mf.

use std::sync::Arc;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::mesh::{CyclicTransform, PatchKind};
use xdem_cfd::reacting::{GasBoundary, InitialGas, PorousReactingParams, PorousReactingSolver};
use xdem_conversion::{ConversionModel, ConversionParams, NoReactions};
use xdem_core::{GasMixture, SolidMaterial, Species, Vec3};
use xdem_coupling::drag::Ergun;
use xdem_coupling::fluidisation::{FluidisationCase, UmfCorrelation, umf_correlation};
use xdem_coupling::heat_transfer::RanzMarshall;
use xdem_coupling::{CoupledWorld, CouplingParams};
use xdem_dynamics::MaterialId;
use xdem_dynamics::{
    Boundaries, DemParams, DemWorld, HertzMindlin, InsertionRegion, InsertionSpec, InsertionTarget,
    MaterialTable, Rng, Wall, insert_random,
};

const D: f64 = 1e-3;
const RHO_P: f64 = 2650.0;
const WIDTH: f64 = 6.0 * D;
const HEIGHT: f64 = 40.0 * D;
const CELLS: usize = 40;
const PRESSURE: f64 = 1.0e5;
const T_GAS: f64 = 300.0;

type World = CoupledWorld<HertzMindlin, Ergun, RanzMarshall, NoReactions, PorousReactingSolver>;

fn poured_bed() -> DemWorld<HertzMindlin> {
    let material = SolidMaterial {
        density: RHO_P,
        youngs_modulus: 5e6,
        poisson_ratio: 0.3,
        friction: 0.0,
        rolling_friction: 0.0,
        restitution: 0.3,
        ..SolidMaterial::coke_table1()
    };
    let params = DemParams {
        dt: 1.5e-5,
        boundaries: Boundaries {
            periodic: [Some((0.0, WIDTH)), Some((0.0, WIDTH)), None],
            cyclic: None,
        },
        skin: 0.2 * D,
        ..DemParams::default()
    };
    let mut dem = DemWorld::new(
        HertzMindlin::default(),
        MaterialTable::single(material).unwrap(),
        params,
    )
    .unwrap();
    dem.walls
        .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
    let mut rng = Rng::seed_from_u64(7);
    insert_random(
        &mut dem.particles,
        &InsertionRegion::Box {
            min: Vec3::new(0.0, 0.0, 0.6 * D),
            max: Vec3::new(WIDTH, WIDTH, 25.0 * D),
        },
        InsertionTarget::Count(300),
        &InsertionSpec {
            radius_min: 0.5 * D,
            radius_max: 0.5 * D,
            density: RHO_P,
            ..InsertionSpec::default()
        },
        &mut rng,
    )
    .unwrap();
    dem.settle(1e-9, 5_000, 60_000, 500).unwrap();
    dem
}

fn mean_height(dem: &DemWorld<HertzMindlin>) -> f64 {
    dem.particles.positions().iter().map(|x| x.z).sum::<f64>() / dem.particles.len() as f64
}

fn gas(mass_flow: f64) -> PorousReactingSolver {
    let cyclic = |name: &str, partner: &str, shift: Vec3| {
        (
            name.to_string(),
            PatchKind::Cyclic {
                neighbour_patch: partner.to_string(),
                transform: CyclicTransform::Translation(shift),
            },
        )
    };
    let mesh = Arc::new(
        BoxMesh {
            origin: Vec3::zeros(),
            lengths: Vec3::new(WIDTH, WIDTH, HEIGHT),
            cells: [1, 1, CELLS],
            grading: [1.0; 3],
            sides: [
                cyclic("xmin", "xmax", Vec3::new(-WIDTH, 0.0, 0.0)),
                cyclic("xmax", "xmin", Vec3::new(WIDTH, 0.0, 0.0)),
                cyclic("ymin", "ymax", Vec3::new(0.0, -WIDTH, 0.0)),
                cyclic("ymax", "ymin", Vec3::new(0.0, WIDTH, 0.0)),
                ("inlet".to_string(), PatchKind::Patch),
                ("outlet".to_string(), PatchKind::Patch),
            ],
        }
        .build()
        .unwrap(),
    );
    let y = vec![0.233, 0.767];
    PorousReactingSolver::new(
        mesh,
        GasMixture::new(&[Species::O2, Species::N2]).unwrap(),
        InitialGas {
            pressure: PRESSURE,
            temperature: T_GAS,
            velocity: Vec3::zeros(),
            mass_fractions: y.clone(),
        },
        vec![
            (
                "inlet",
                GasBoundary::MassFlowInlet {
                    mass_flow,
                    temperature: T_GAS,
                    mass_fractions: y,
                },
            ),
            ("outlet", GasBoundary::PressureOutlet { pressure: PRESSURE }),
        ],
        PorousReactingParams {
            n_outer_correctors: 2,
            porous_resistance: false,
            heat_conduction: false,
            species_diffusion: false,
            ..PorousReactingParams::default()
        },
        D,
    )
    .unwrap()
}

fn coupled(bed: &DemWorld<HertzMindlin>, superficial: f64, rho: f64) -> World {
    let conversion = ConversionModel::new(
        ConversionParams {
            species: vec![Species::O2, Species::N2],
            ..ConversionParams::default()
        },
        NoReactions,
    )
    .unwrap();
    let states = conversion.new_states();
    CoupledWorld::builder(
        bed.clone(),
        gas(rho * superficial * WIDTH * WIDTH),
        xdem_coupling::CouplingModels {
            conversion,
            drag: Ergun,
            heat_transfer: RanzMarshall::default(),
        },
        CouplingParams {
            fluid_dt: 10.0 * bed.params.dt,
            contact_heat: false,
            ..CouplingParams::default()
        },
    )
    .without_conversion()
    .with_conversion_states(states)
    .and_then(|b| b.build())
    .unwrap()
}

/// Rise of the bed's mean height, in diameters, after 0.2 s at superficial velocity `u`.
fn rise(bed: &DemWorld<HertzMindlin>, u: f64, rho: f64) -> f64 {
    let mut world = coupled(bed, u, rho);
    let z0 = mean_height(&world.dem);
    let steps = (0.2 / world.params.fluid_dt).round() as usize;
    for _ in 0..steps {
        let report = world.step().unwrap();
        assert!(
            report.ledger.momentum_imbalance() < 1e-10,
            "{}",
            report.ledger
        );
    }
    (mean_height(&world.dem) - z0) / D
}

#[test]
fn bed_lifts_near_the_wen_yu_minimum_fluidisation_velocity() {
    let mixture = GasMixture::new(&[Species::O2, Species::N2]).unwrap();
    let y = [0.233, 0.767];
    let rho = mixture.density(PRESSURE, T_GAS, &y);
    let mu = mixture.viscosity(T_GAS, &y);
    let case = FluidisationCase {
        diameter: D,
        particle_density: RHO_P,
        gas_density: rho,
        gas_viscosity: mu,
        gravity: 9.80665,
        ..FluidisationCase::default()
    };
    let wen_yu = umf_correlation(&UmfCorrelation::WEN_YU, &case)
        .unwrap()
        .velocity;
    let bed = poured_bed();
    // Bed porosity from the void fraction of the cells well inside the bed.
    let probe = coupled(&bed, 0.1, rho);
    let top = bed
        .particles
        .positions()
        .iter()
        .map(|x| x.z)
        .fold(0.0, f64::max);
    let inside: Vec<f64> = probe
        .void_fraction()
        .gas_volume_fraction
        .iter()
        .zip(xdem_cfd::fluid::FluidSolver::mesh(&probe.fluid).cell_centres())
        .filter(|(_, c)| c.z > 2.0 * D && c.z < top - 2.0 * D)
        .map(|(e, _)| *e)
        .collect();
    let porosity = inside.iter().sum::<f64>() / inside.len() as f64;
    let bulk = 1.0 - bed.particles.solid_volume() / (WIDTH * WIDTH * (top + 0.5 * D));
    println!(
        "Wen-Yu U_mf = {wen_yu:.4} m/s; poured bed of height {:.2} d: interior porosity \
         {porosity:.3}, bulk porosity {bulk:.3}",
        (top + 0.5 * D) / D
    );
    let below = rise(&bed, 0.9 * wen_yu, rho);
    let above = rise(&bed, 1.1 * wen_yu, rho);
    println!("mean height rise in 0.2 s: {below:.3} d at 0.9 U_mf, {above:.3} d at 1.1 U_mf");
    assert!(below < 0.2, "the bed lifted below U_mf: {below} d");
    assert!(above > 0.3, "the bed did not lift above U_mf: {above} d");
}
