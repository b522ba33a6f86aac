//! One way to build a coupled world: a DEM particle and its conversion state cannot disagree
//! on id, radius or mass, and the conversion states follow the DEM when it re-sorts.

use std::sync::Arc;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_conversion::{ConversionModel, ConversionParams, NoReactions, ParticleInit};
use xdem_core::{SolidMaterial, Vec3};
use xdem_coupling::drag::DiFelice;
use xdem_coupling::heat_transfer::RanzMarshall;
use xdem_coupling::prescribed_gas::PrescribedGas;
use xdem_coupling::{
    CoupledWorld, CoupledWorldBuilder, CouplingError, CouplingModels, CouplingParams,
    InitialConversion,
};
use xdem_dynamics::{DemParams, DemWorld, HertzMindlin, MaterialTable, SphereSpec};

type Builder =
    CoupledWorldBuilder<HertzMindlin, DiFelice, RanzMarshall, NoReactions, PrescribedGas>;

fn dem() -> DemWorld<HertzMindlin> {
    let materials = MaterialTable::single(SolidMaterial::coke_table1()).unwrap();
    DemWorld::new(
        HertzMindlin::default(),
        materials,
        DemParams {
            dt: 2e-6,
            gravity: Vec3::new(0.0, 0.0, -9.81),
            ..DemParams::default()
        },
    )
    .unwrap()
}

fn builder(dem: DemWorld<HertzMindlin>, params: CouplingParams) -> Builder {
    let mesh = Arc::new(BoxMesh::default().build().unwrap()); // unit cube
    CoupledWorld::builder(
        dem,
        PrescribedGas::uniform(mesh, 1.2, 1.8e-5, 300.0, 101_325.0),
        CouplingModels {
            conversion: ConversionModel::new(ConversionParams::default(), NoReactions).unwrap(),
            drag: DiFelice::default(),
            heat_transfer: RanzMarshall::default(),
        },
        params,
    )
}

fn coke(solid_density: f64) -> InitialConversion {
    InitialConversion {
        temperature: 300.0,
        pressure: 101_325.0,
        porosity: 0.2,
        solid_density: vec![solid_density],
        gas_mass_fractions: vec![0.233, 0.767, 0.0, 0.0],
        inner_surface: 0.0,
    }
}

fn sphere(position: Vec3) -> SphereSpec {
    SphereSpec {
        position,
        radius: 0.01,
        density: 1050.0,
        ..SphereSpec::default()
    }
}

#[test]
fn add_particle_gives_the_state_the_spheres_id_and_radius() {
    let mut b = builder(dem(), CouplingParams::default());
    let id = b
        .add_particle(sphere(Vec3::new(0.5, 0.5, 0.5)), &coke(1050.0))
        .unwrap();
    assert_eq!(b.conversion_states().id, vec![id]);
    assert_eq!(b.conversion_states().radius, vec![0.01]);
    let world = b.build().unwrap();
    assert_eq!(world.dem.particles.ids(), world.conversion_states.id);
}

#[test]
fn add_particle_refuses_a_density_that_is_not_the_states_and_adds_nothing() {
    let mut b = builder(dem(), CouplingParams::default());
    let next = b.dem().particles.next_id();
    let err = b
        .add_particle(sphere(Vec3::new(0.5, 0.5, 0.5)), &coke(800.0))
        .unwrap_err();
    assert!(
        matches!(err, CouplingError::ParticleDisagreement { particle, quantity: "mass", .. }
            if particle == next),
        "{err}"
    );
    assert!(b.dem().particles.is_empty() && b.conversion_states().is_empty());
}

#[test]
fn a_state_of_twice_the_dem_radius_is_refused_naming_the_particle() {
    // The case of the issue: a DEM sphere of radius 10 mm with a conversion state of 20 mm.
    let mut dem = dem();
    let id = dem
        .particles
        .add_sphere(sphere(Vec3::new(0.5, 0.5, 0.5)))
        .unwrap();
    let b = builder(dem, CouplingParams::default());
    let model = ConversionModel::new(ConversionParams::default(), NoReactions).unwrap();
    let mut states = model.new_states();
    model
        .add_particle(&mut states, &coke(1050.0).for_particle(id, 0.02))
        .unwrap();
    let err = b.with_conversion_states(states).err().unwrap();
    assert!(
        matches!(err, CouplingError::ParticleDisagreement { particle, quantity: "radius", .. }
            if particle == id),
        "{err}"
    );
}

#[test]
fn states_from_a_filled_dem_check_the_mass() {
    let mut dem = dem();
    let id = dem
        .particles
        .add_sphere(sphere(Vec3::new(0.5, 0.5, 0.5)))
        .unwrap();
    let b = builder(dem.clone(), CouplingParams::default());
    let err = b.conversion_from_dem(|_, _| coke(800.0)).err().unwrap();
    assert!(
        matches!(err, CouplingError::ParticleDisagreement { particle, quantity: "mass", .. }
            if particle == id),
        "{err}"
    );
    let world = builder(dem, CouplingParams::default())
        .conversion_from_dem(|_, _| coke(1050.0))
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(world.conversion_states.id, vec![id]);
}

#[test]
fn a_world_without_the_states_of_its_dem_particles_is_refused() {
    let mut dem = dem();
    dem.particles
        .add_sphere(sphere(Vec3::new(0.5, 0.5, 0.5)))
        .unwrap();
    let mut b = builder(dem, CouplingParams::default());
    let err = b
        .add_particle(sphere(Vec3::new(0.3, 0.3, 0.3)), &coke(1050.0))
        .unwrap_err();
    assert!(
        matches!(err, CouplingError::ParticleMismatch { .. }),
        "{err}"
    );
    let err = b.build().err().unwrap();
    assert!(
        matches!(err, CouplingError::ParticleMismatch { .. }),
        "{err}"
    );
}

#[test]
fn conversion_states_follow_the_dems_re_sort() {
    // Particles added high to low and right to left: the DEM's first rebuild re-sorts them
    // by grid cell.
    let mut b = builder(
        dem(),
        CouplingParams {
            fluid_dt: 2e-5,
            ..CouplingParams::default()
        },
    );
    let mut initial_radius = std::collections::HashMap::new();
    for i in 0..4 {
        for j in 0..4 {
            let position = Vec3::new(0.9 - 0.2 * i as f64, 0.5, 0.9 - 0.2 * j as f64);
            let mut s = sphere(position);
            s.radius = 0.01 + 0.001 * (4 * i + j) as f64;
            let radius = s.radius;
            let id = b.add_particle(s, &coke(1050.0)).unwrap();
            initial_radius.insert(id, radius);
        }
    }
    let mut world = b.build().unwrap();
    let before = world.dem.particles.ids().to_vec();
    world.step().unwrap();
    assert_ne!(world.dem.particles.ids(), before, "the DEM re-sorted");
    for _ in 0..3 {
        world.step().unwrap();
        assert_eq!(world.dem.particles.ids(), world.conversion_states.id);
        for (k, id) in world.conversion_states.id.iter().enumerate() {
            assert_eq!(world.conversion_states.radius[k], initial_radius[id]);
            assert_eq!(world.dem.particles.radii()[k], initial_radius[id]);
        }
    }
}

#[test]
fn states_permute_checks_the_permutation() {
    let model = ConversionModel::new(ConversionParams::default(), NoReactions).unwrap();
    let mut states = model.new_states();
    for id in 0..3 {
        model
            .add_particle(
                &mut states,
                &ParticleInit {
                    temperature: 300.0 + id as f64,
                    ..coke(1050.0).for_particle(id, 0.01)
                },
            )
            .unwrap();
    }
    assert!(states.permute(&[0, 1]).is_err());
    assert!(states.permute(&[0, 1, 1]).is_err());
    assert!(states.permute(&[0, 1, 3]).is_err());
    assert_eq!(states.id, vec![0, 1, 2]);
    states.permute(&[2, 0, 1]).unwrap();
    assert_eq!(states.id, vec![2, 0, 1]);
    assert_eq!(states.temperature_of(0)[0], 302.0);
    assert_eq!(states.surface_temperature, vec![302.0, 300.0, 301.0]);
}
