//! Fully coupled checkpoint and restart (issue #10): moving particles (DEM), burning particles
//! (conversion with char kinetics) and the porous compressible reacting gas all on. N coupling
//! steps, checkpoint of every section through the file image, restore into freshly built
//! parts, M more steps equals N + M uninterrupted steps bit for bit, on 1 and on 2 threads.

use std::sync::Arc;
use xdem_cfd::fluid::FluidSolver;
use xdem_cfd::mesh::PatchKind;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::reacting::{GasBoundary, InitialGas, PorousReactingParams, PorousReactingSolver};
use xdem_conversion::{
    CharKinetics, CharKineticsParams, ConversionModel, ConversionParams, ParticleInit,
};
use xdem_core::checkpoint::Checkpoint;
use xdem_core::{GasMixture, SolidMaterial, Species, Vec3};
use xdem_coupling::drag::DiFelice;
use xdem_coupling::heat_transfer::RanzMarshall;
use xdem_coupling::{CoupledWorld, CouplingParams};
use xdem_dynamics::MaterialId;
use xdem_dynamics::{DemParams, DemWorld, HertzMindlin, MaterialTable, SphereSpec, Wall};

type World = CoupledWorld<HertzMindlin, DiFelice, RanzMarshall, CharKinetics, PorousReactingSolver>;

const SPECIES: [Species; 4] = [Species::O2, Species::CO, Species::CO2, Species::N2];
const AIR: [f64; 4] = [0.233, 0.0, 0.0, 0.767];
const PRESSURE: f64 = 101_325.0;

fn gas() -> PorousReactingSolver {
    let side = |name: &str| (name.to_string(), PatchKind::Wall);
    let mesh = Arc::new(
        BoxMesh {
            origin: Vec3::zeros(),
            lengths: Vec3::new(0.06, 0.06, 0.12),
            cells: [3, 3, 6],
            grading: [1.0; 3],
            sides: [
                side("walls"),
                side("walls"),
                side("walls"),
                side("walls"),
                ("inlet".to_string(), PatchKind::Patch),
                ("outlet".to_string(), PatchKind::Patch),
            ],
        }
        .build()
        .unwrap(),
    );
    PorousReactingSolver::new(
        mesh,
        GasMixture::new(&SPECIES).unwrap(),
        InitialGas {
            pressure: PRESSURE,
            temperature: 900.0,
            velocity: Vec3::new(0.0, 0.0, 0.5),
            mass_fractions: AIR.to_vec(),
        },
        vec![
            (
                "inlet",
                GasBoundary::VelocityInlet {
                    velocity: Vec3::new(0.0, 0.0, 0.8),
                    temperature: 1200.0,
                    mass_fractions: AIR.to_vec(),
                },
            ),
            ("outlet", GasBoundary::PressureOutlet { pressure: PRESSURE }),
            ("walls", GasBoundary::Wall { temperature: None }),
        ],
        PorousReactingParams {
            porous_resistance: false,
            ..PorousReactingParams::default()
        },
        0.01,
    )
    .unwrap()
}

fn parts() -> (DemWorld<HertzMindlin>, ConversionModel<CharKinetics>) {
    let mut material = SolidMaterial::coke_table1();
    material.youngs_modulus = 5e6;
    let mut dem = DemWorld::new(
        HertzMindlin::default(),
        MaterialTable::single(material).unwrap(),
        DemParams {
            dt: 2e-5,
            gravity: Vec3::new(0.0, 0.0, -9.81),
            ..DemParams::default()
        },
    )
    .unwrap();
    for (point, normal) in [
        (Vec3::zeros(), Vec3::x()),
        (Vec3::new(0.06, 0.0, 0.0), -Vec3::x()),
        (Vec3::zeros(), Vec3::y()),
        (Vec3::new(0.0, 0.06, 0.0), -Vec3::y()),
        (Vec3::zeros(), Vec3::z()),
    ] {
        dem.walls
            .push(Wall::plane(point, normal, MaterialId::new(0)).unwrap());
    }
    let mut specs = Vec::new();
    for k in 0..4 {
        for j in 0..4 {
            for i in 0..4 {
                specs.push(SphereSpec {
                    position: Vec3::new(
                        0.008 + 0.0145 * i as f64,
                        0.008 + 0.0145 * j as f64,
                        0.01 + 0.013 * k as f64 + 0.001 * (i + j) as f64,
                    ),
                    radius: 0.005,
                    density: 1050.0,
                    velocity: Vec3::new(0.05 * (i as f64 - 1.5), 0.0, -0.2),
                    ..SphereSpec::default()
                });
            }
        }
    }
    dem.particles.add_spheres(&specs).unwrap();
    let params = ConversionParams {
        cells: 5,
        species: SPECIES.to_vec(),
        ..ConversionParams::default()
    };
    let mixture = GasMixture::new(&params.species).unwrap();
    let kinetics = CharKinetics::new(
        &CharKineticsParams {
            steam_gasification: None,
            drying: None,
            ..CharKineticsParams::default()
        },
        &mixture,
        &params.solid_phases,
    )
    .unwrap();
    (dem, ConversionModel::new(params, kinetics).unwrap())
}

fn world(semi_implicit_exchange: bool) -> World {
    let (dem, conversion) = parts();
    let mut states = conversion.new_states();
    let carbon = &conversion.params().solid_phases[0];
    for (k, &id) in dem.particles.ids().iter().enumerate() {
        conversion
            .add_particle(
                &mut states,
                &ParticleInit {
                    id,
                    radius: 0.005,
                    temperature: 900.0 + 10.0 * (k % 5) as f64,
                    pressure: PRESSURE,
                    porosity: 0.3,
                    solid_density: vec![0.7 * carbon.intrinsic_density],
                    gas_mass_fractions: AIR.to_vec(),
                    inner_surface: 1e6,
                },
            )
            .unwrap();
    }
    CoupledWorld::builder(
        dem,
        gas(),
        xdem_coupling::CouplingModels {
            conversion,
            drag: DiFelice::default(),
            heat_transfer: RanzMarshall::default(),
        },
        CouplingParams {
            fluid_dt: 1e-3,
            semi_implicit_exchange,
            ..CouplingParams::default()
        },
    )
    .with_conversion_states(states)
    .and_then(|b| b.build())
    .unwrap()
}

/// Every section through the file image, restored into freshly built parts.
fn restart(world: &World) -> World {
    let mut checkpoint = Checkpoint::new();
    world.dem.save_checkpoint(&mut checkpoint).unwrap();
    world
        .conversion
        .save_checkpoint(&world.conversion_states, &mut checkpoint)
        .unwrap();
    world.fluid.save_checkpoint(&mut checkpoint).unwrap();
    world.save_checkpoint(&mut checkpoint).unwrap();
    let read = Checkpoint::from_bytes(&checkpoint.to_bytes().unwrap()).unwrap();
    let dem = DemWorld::<HertzMindlin>::from_checkpoint(&read).unwrap();
    let (conversion, states) = ConversionModel::<CharKinetics>::from_checkpoint(&read).unwrap();
    let mut fluid = gas();
    fluid.restore_checkpoint(&read).unwrap();
    CoupledWorld::from_checkpoint(
        &read,
        dem,
        fluid,
        xdem_coupling::CouplingModels {
            conversion,
            drag: DiFelice::default(),
            heat_transfer: RanzMarshall::default(),
        },
        world.parts(),
        states,
    )
    .unwrap()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn vbits(v: &[Vec3]) -> Vec<u64> {
    v.iter()
        .flat_map(|x| x.iter().map(|c| c.to_bits()))
        .collect()
}

fn restart_is_exact(threads: usize, semi_implicit_exchange: bool) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let (n, m) = (6, 6);
        let mut straight = world(semi_implicit_exchange);
        for _ in 0..n + m {
            straight.step().unwrap();
        }
        let mut first = world(semi_implicit_exchange);
        for _ in 0..n {
            first.step().unwrap();
        }
        let mut resumed = restart(&first);
        drop(first);
        for _ in 0..m {
            resumed.step().unwrap();
        }
        let (a, b) = (&straight, &resumed);
        assert_eq!(a.time.to_bits(), b.time.to_bits());
        assert_eq!(a.dem.particles.ids(), b.dem.particles.ids());
        assert_eq!(
            vbits(a.dem.particles.positions()),
            vbits(b.dem.particles.positions())
        );
        assert_eq!(
            vbits(a.dem.particles.velocities()),
            vbits(b.dem.particles.velocities())
        );
        assert_eq!(
            bits(&a.conversion_states.temperature),
            bits(&b.conversion_states.temperature)
        );
        assert_eq!(
            bits(&a.conversion_states.solid_density),
            bits(&b.conversion_states.solid_density)
        );
        assert_eq!(
            vbits(a.fluid.state().velocity),
            vbits(b.fluid.state().velocity)
        );
        assert_eq!(
            bits(a.fluid.state().pressure),
            bits(b.fluid.state().pressure)
        );
        assert_eq!(
            bits(a.fluid.state().temperature),
            bits(b.fluid.state().temperature)
        );
        for s in 0..SPECIES.len() {
            assert_eq!(
                bits(a.fluid.state().mass_fraction(s).unwrap()),
                bits(b.fluid.state().mass_fraction(s).unwrap())
            );
        }
        // The heat the semi-implicit exchange owes the particles came through the checkpoint.
        assert_eq!(a.deferred_heat(), b.deferred_heat());
        assert_eq!(a.deferred_heat().is_empty(), !semi_implicit_exchange);
        // Something happened: the particles moved and exchanged heat with the gas.
        let start = world(semi_implicit_exchange);
        assert_ne!(
            vbits(start.dem.particles.positions()),
            vbits(a.dem.particles.positions())
        );
        assert_ne!(
            bits(start.fluid.state().temperature),
            bits(a.fluid.state().temperature)
        );
    });
}

#[test]
fn fully_coupled_restart_is_bitwise_exact_on_one_thread() {
    restart_is_exact(1, false);
}

#[test]
fn fully_coupled_restart_is_bitwise_exact_on_two_threads() {
    restart_is_exact(2, false);
}

#[test]
fn semi_implicit_exchange_restart_is_bitwise_exact_on_two_threads() {
    restart_is_exact(2, true);
}
