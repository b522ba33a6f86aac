//! Checkpoint and restart of the coupled world (issue #10, the coupling's own section): N steps,
//! checkpoint (dynamics + conversion + coupling sections, through the file image), restart,
//! M more steps equals N + M uninterrupted steps bit for bit — particles falling onto a wall
//! through gas with conversion on, and a static bed with its fixed contact list.

mod common;

use std::sync::Arc;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_conversion::{ConversionModel, ConversionParams, NoReactions, ParticleInit};
use xdem_core::checkpoint::Checkpoint;
use xdem_core::{SolidMaterial, Vec3};
use xdem_coupling::drag::DiFelice;
use xdem_coupling::heat_transfer::RanzMarshall;
use xdem_coupling::prescribed_gas::PrescribedGas;
use xdem_coupling::{CoupledWorld, CouplingError, CouplingParams, CouplingParts, Motion};
use xdem_dynamics::MaterialId;
use xdem_dynamics::{DemParams, DemWorld, HertzMindlin, MaterialTable, SphereSpec, Wall};

type World = CoupledWorld<HertzMindlin, DiFelice, RanzMarshall, NoReactions, PrescribedGas>;

fn falling_world() -> World {
    let mesh = Arc::new(
        BoxMesh {
            origin: Vec3::new(-0.05, -0.05, 0.0),
            lengths: Vec3::new(0.1, 0.1, 0.1),
            cells: [4, 4, 4],
            ..BoxMesh::default()
        }
        .build()
        .unwrap(),
    );
    let gravity = Vec3::new(0.0, 0.0, -9.81);
    let mut gas = PrescribedGas::uniform(mesh, 0.6, 3e-5, 600.0, 101_325.0)
        .with_hydrostatic_gradient(gravity)
        .with_species(&["O2", "N2", "CO", "CO2"], &[0.233, 0.767, 0.0, 0.0]);
    for u in gas.velocity.iter_mut() {
        *u = Vec3::new(0.2, 0.0, 0.5);
    }
    let mut material = SolidMaterial::coke_table1();
    material.youngs_modulus = 5e6;
    let dem_params = DemParams {
        dt: 2e-5,
        gravity,
        ..DemParams::default()
    };
    let mut dem = DemWorld::new(
        HertzMindlin::default(),
        MaterialTable::single(material).unwrap(),
        dem_params,
    )
    .unwrap();
    dem.walls
        .push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
    for k in 0..8 {
        let a = k as f64 * 0.8;
        dem.particles
            .add_sphere(SphereSpec {
                position: Vec3::new(0.02 * a.cos(), 0.02 * a.sin(), 0.006 + 0.011 * k as f64),
                radius: 0.005,
                density: 1050.0,
                ..SphereSpec::default()
            })
            .unwrap();
    }
    let model = ConversionModel::new(ConversionParams::default(), NoReactions).unwrap();
    let mut states = model.new_states();
    for (k, &id) in dem.particles.ids().iter().enumerate() {
        model
            .add_particle(
                &mut states,
                &ParticleInit {
                    id,
                    radius: 0.005,
                    temperature: 500.0 + 30.0 * k as f64,
                    pressure: 101_325.0,
                    porosity: 0.2,
                    solid_density: vec![800.0],
                    gas_mass_fractions: vec![0.233, 0.767, 0.0, 0.0],
                    inner_surface: 0.0,
                },
            )
            .unwrap();
    }
    let params = CouplingParams {
        fluid_dt: 2e-4,
        ..CouplingParams::default()
    };
    CoupledWorld::builder(
        dem,
        gas,
        xdem_coupling::CouplingModels {
            conversion: model,
            drag: DiFelice::default(),
            heat_transfer: RanzMarshall::default(),
        },
        params,
    )
    .with_conversion_states(states)
    .and_then(|b| b.build())
    .unwrap()
}

fn restart(world: &World) -> World {
    let mut checkpoint = Checkpoint::new();
    world.dem.save_checkpoint(&mut checkpoint).unwrap();
    world
        .conversion
        .save_checkpoint(&world.conversion_states, &mut checkpoint)
        .unwrap();
    world.save_checkpoint(&mut checkpoint).unwrap();
    let bytes = checkpoint.to_bytes().unwrap();
    let read = Checkpoint::from_bytes(&bytes).unwrap();
    let dem = DemWorld::<HertzMindlin>::from_checkpoint(&read).unwrap();
    let (model, states) = ConversionModel::<NoReactions>::from_checkpoint(&read).unwrap();
    // The prescribed gas has no state of its own to save.
    CoupledWorld::from_checkpoint(
        &read,
        dem,
        world.fluid.clone(),
        xdem_coupling::CouplingModels {
            conversion: model,
            drag: DiFelice::default(),
            heat_transfer: RanzMarshall::default(),
        },
        world.parts(),
        states,
    )
    .unwrap()
}

fn same_bits(a: &World, b: &World) {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let vbits = |v: &[Vec3]| {
        v.iter()
            .flat_map(|x| x.iter().map(|c| c.to_bits()))
            .collect::<Vec<_>>()
    };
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
        bits(&a.void_fraction().gas_volume_fraction),
        bits(&b.void_fraction().gas_volume_fraction)
    );
    assert_eq!(
        bits(&a.fluid.last_exchange.heat_source),
        bits(&b.fluid.last_exchange.heat_source)
    );
    assert_eq!(
        vbits(&a.fluid.last_exchange.momentum_explicit),
        vbits(&b.fluid.last_exchange.momentum_explicit)
    );
}

#[test]
fn falling_particles_continue_bit_for_bit() {
    let mut straight = falling_world();
    let mut interrupted = falling_world();
    for _ in 0..40 {
        straight.step().unwrap();
        interrupted.step().unwrap();
    }
    let mut resumed = restart(&interrupted);
    drop(interrupted);
    for _ in 0..40 {
        straight.step().unwrap();
        resumed.step().unwrap();
    }
    // The particles did move and touch the wall or each other during the run.
    assert!(
        straight
            .dem
            .particles
            .positions()
            .iter()
            .any(|x| x.z < 0.0055)
    );
    same_bits(&straight, &resumed);
}

#[test]
fn static_bed_continues_bit_for_bit() {
    let centres: Vec<Vec3> = (0..6)
        .map(|k| Vec3::new(0.0, 0.0, k as f64 * 0.00999))
        .collect();
    let temperatures: Vec<f64> = (0..6).map(|k| 500.0 + 50.0 * k as f64).collect();
    let mut straight = common::static_vacuum_bed(&centres, 0.005, &temperatures, 5.0, 2);
    let mut interrupted = common::static_vacuum_bed(&centres, 0.005, &temperatures, 5.0, 2);
    for _ in 0..10 {
        straight.step().unwrap();
        interrupted.step().unwrap();
    }
    let mut checkpoint = Checkpoint::new();
    interrupted.dem.save_checkpoint(&mut checkpoint).unwrap();
    interrupted
        .conversion
        .save_checkpoint(&interrupted.conversion_states, &mut checkpoint)
        .unwrap();
    interrupted.save_checkpoint(&mut checkpoint).unwrap();
    let read = Checkpoint::from_bytes(&checkpoint.to_bytes().unwrap()).unwrap();
    // The checkpoint says the mode: a static bed without gas.
    assert_eq!(
        xdem_coupling::checkpoint::saved_parts(&read).unwrap(),
        CouplingParts {
            motion: Motion::StaticBed,
            conversion: true,
            gas: false,
        }
    );
    let (model, states) = ConversionModel::<NoReactions>::from_checkpoint(&read).unwrap();
    let mut resumed = CoupledWorld::from_checkpoint(
        &read,
        DemWorld::<HertzMindlin>::from_checkpoint(&read).unwrap(),
        interrupted.fluid.clone(),
        xdem_coupling::CouplingModels {
            conversion: model,
            drag: DiFelice::default(),
            heat_transfer: RanzMarshall::default(),
        },
        interrupted.parts(),
        states,
    )
    .unwrap();
    assert_eq!(resumed.fixed_pairs, interrupted.fixed_pairs);
    for _ in 0..10 {
        straight.step().unwrap();
        resumed.step().unwrap();
    }
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(
        bits(&straight.conversion_states.temperature),
        bits(&resumed.conversion_states.temperature)
    );
    assert_eq!(straight.time.to_bits(), resumed.time.to_bits());
}

#[test]
fn restart_in_another_mode_is_refused() {
    let world = falling_world();
    let mut checkpoint = Checkpoint::new();
    world.dem.save_checkpoint(&mut checkpoint).unwrap();
    world
        .conversion
        .save_checkpoint(&world.conversion_states, &mut checkpoint)
        .unwrap();
    world.save_checkpoint(&mut checkpoint).unwrap();
    let read = Checkpoint::from_bytes(&checkpoint.to_bytes().unwrap()).unwrap();
    let (model, states) = ConversionModel::<NoReactions>::from_checkpoint(&read).unwrap();
    let static_bed = CouplingParts {
        motion: Motion::StaticBed,
        ..CouplingParts::ALL
    };
    let err = CoupledWorld::from_checkpoint(
        &read,
        DemWorld::<HertzMindlin>::from_checkpoint(&read).unwrap(),
        world.fluid.clone(),
        xdem_coupling::CouplingModels {
            conversion: model,
            drag: DiFelice::default(),
            heat_transfer: RanzMarshall::default(),
        },
        static_bed,
        states,
    )
    .err()
    .expect("a moving world's checkpoint restored as a static bed");
    assert_eq!(
        err,
        CouplingError::ModeMismatch {
            checkpoint: CouplingParts::ALL,
            world: static_bed,
        }
    );
    let message = err.to_string();
    assert!(
        message.contains("moving DEM") && message.contains("static bed"),
        "{message}"
    );
}
