//! Bad input to the coupled world is a typed error naming it: a particle outside the mesh at
//! the start, mismatched species sets between conversion and gas, DEM particles without a
//! conversion state, a coupling step that is not a whole multiple of the DEM step, a
//! non-spherical body.

use std::sync::Arc;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_conversion::{ConversionModel, ConversionParams, NoReactions, ParticleStates};
use xdem_core::{SolidMaterial, Vec3};
use xdem_coupling::drag::DiFelice;
use xdem_coupling::heat_transfer::RanzMarshall;
use xdem_coupling::prescribed_gas::PrescribedGas;
use xdem_coupling::{CoupledWorld, CouplingError, CouplingParams, CouplingParts, Motion};
use xdem_dynamics::{DemParams, DemWorld, HertzMindlin, MaterialTable, SphereSpec};

fn parts(
    position: Vec3,
) -> (
    DemWorld<HertzMindlin>,
    ConversionModel<NoReactions>,
    ParticleStates,
    PrescribedGas,
) {
    let mesh = Arc::new(BoxMesh::default().build().unwrap()); // unit cube
    let gas = PrescribedGas::uniform(mesh, 1.2, 1.8e-5, 300.0, 101_325.0);
    let materials = MaterialTable::single(SolidMaterial::coke_table1()).unwrap();
    let mut dem = DemWorld::new(HertzMindlin::default(), materials, DemParams::default()).unwrap();
    dem.particles
        .add_sphere(SphereSpec {
            position,
            radius: 0.01,
            density: 1050.0,
            ..SphereSpec::default()
        })
        .unwrap();
    let model = ConversionModel::new(ConversionParams::default(), NoReactions).unwrap();
    let states = model.new_states();
    (dem, model, states, gas)
}

/// The coupled world of these tests.
type World = CoupledWorld<HertzMindlin, DiFelice, RanzMarshall, NoReactions, PrescribedGas>;

/// Couples `parts` (as made by [`parts`], perhaps changed) with Di Felice drag and
/// Ranz–Marshall heat transfer, with the given parameters and parts.
fn couple(
    (dem, model, states, gas): (
        DemWorld<HertzMindlin>,
        ConversionModel<NoReactions>,
        ParticleStates,
        PrescribedGas,
    ),
    (params, modes): (CouplingParams, CouplingParts),
) -> Result<World, CouplingError> {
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
    .with_parts(modes)
    .with_conversion_states(states)
    .and_then(|b| b.build())
}

/// The default parameters, without the conversion part.
fn off() -> (CouplingParams, CouplingParts) {
    (
        CouplingParams::default(),
        CouplingParts {
            conversion: false,
            ..CouplingParts::ALL
        },
    )
}

#[test]
fn particle_outside_the_mesh_at_start() {
    let (dem, model, states, gas) = parts(Vec3::new(0.5, 0.5, 1.5));
    let id = dem.particles.ids()[0];
    let err = couple((dem, model, states, gas), off()).err().unwrap();
    assert!(
        matches!(err, CouplingError::ParticleOutsideMesh { particle, .. } if particle == id),
        "{err}"
    );
}

#[test]
fn species_sets_must_agree() {
    let (dem, model, states, gas) = parts(Vec3::new(0.5, 0.5, 0.5));
    let gas = gas.with_species(&["O2", "N2", "H2O"], &[0.2, 0.7, 0.1]);
    let err = couple((dem, model, states, gas), off()).err().unwrap();
    assert!(
        matches!(err, CouplingError::SpeciesMismatch { .. }),
        "{err}"
    );
    println!("{err}");
}

#[test]
fn every_dem_particle_needs_a_conversion_state() {
    let (dem, model, states, gas) = parts(Vec3::new(0.5, 0.5, 0.5));
    let err = couple(
        (dem, model, states, gas),
        (CouplingParams::default(), CouplingParts::ALL),
    )
    .err()
    .unwrap();
    assert!(
        matches!(err, CouplingError::ParticleMismatch { .. }),
        "{err}"
    );
}

#[test]
fn coupling_step_must_be_a_whole_number_of_dem_steps() {
    let (dem, model, states, gas) = parts(Vec3::new(0.5, 0.5, 0.5));
    let params = (
        CouplingParams {
            fluid_dt: 2.5e-5, // DEM dt is 1e-5
            ..CouplingParams::default()
        },
        off().1,
    );
    let mut world = couple((dem, model, states, gas), params).unwrap();
    let err = world.step().unwrap_err();
    assert!(matches!(err, CouplingError::Core(_)), "{err}");
    assert!(err.to_string().contains("fluid_dt"), "{err}");
}

#[test]
fn removing_a_conversion_state_mid_run_is_an_error_not_a_panic() {
    let (dem, model, mut states, gas) = parts(Vec3::new(0.5, 0.5, 0.5));
    model
        .add_particle(
            &mut states,
            &xdem_conversion::ParticleInit {
                id: dem.particles.ids()[0],
                radius: 0.01,
                temperature: 300.0,
                pressure: 101_325.0,
                porosity: 0.2,
                solid_density: vec![800.0],
                gas_mass_fractions: vec![0.233, 0.767, 0.0, 0.0],
                inner_surface: 0.0,
            },
        )
        .unwrap();
    let params = (
        CouplingParams {
            fluid_dt: 1e-2,
            ..CouplingParams::default()
        },
        CouplingParts {
            motion: Motion::StaticBed,
            ..CouplingParts::ALL
        },
    );
    let mut world = couple((dem, model, states, gas), params).unwrap();
    world.step().unwrap();
    world.conversion_states.swap_remove(0);
    let err = world.step().unwrap_err();
    assert!(
        matches!(err, CouplingError::ParticleMismatch { .. }),
        "{err}"
    );
}

#[test]
fn a_non_spherical_body_is_refused_naming_it() {
    let (mut dem, model, states, gas) = parts(Vec3::new(0.5, 0.5, 0.5));
    let shape = dem
        .particles
        .add_shape(&xdem_dynamics::Shape::ellipsoid(0.01, 0.008, 0.006).unwrap())
        .unwrap();
    let id = dem
        .particles
        .add_body(xdem_dynamics::BodySpec {
            shape,
            position: Vec3::new(0.3, 0.3, 0.3),
            density: 1050.0,
            ..Default::default()
        })
        .unwrap();
    let err = couple((dem, model, states, gas), off())
        .err()
        .expect("refused");
    assert!(
        matches!(err, CouplingError::NonSphericalParticle { particle } if particle == id),
        "{err}"
    );
}
