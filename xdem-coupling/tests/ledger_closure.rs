//! The conservation ledger of the coupled step closes for a reacting static bed in hot air:
//! momentum exchanged to round-off, element masses released by the particles and received by
//! the gas to 1e-10 relative (and the particles' own carbon inventory agrees with what they
//! released), heat to the gas to round-off, and the particles' surface energy (contacts,
//! convection, radiation) to 1e-6.

use std::sync::Arc;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_conversion::{
    CharKinetics, CharKineticsParams, ConversionModel, ConversionParams, ParticleInit,
};
use xdem_core::species::Element;
use xdem_core::{GasMixture, SolidMaterial, Vec3};
use xdem_coupling::drag::DiFelice;
use xdem_coupling::heat_transfer::WakaoKaguei;
use xdem_coupling::prescribed_gas::PrescribedGas;
use xdem_coupling::{CoupledWorld, CouplingParams};
use xdem_dynamics::{DemParams, DemWorld, HertzMindlin, MaterialTable, SphereSpec};

#[test]
fn ledgers_close_for_a_reacting_bed() {
    let radius = 5e-3;
    let pitch = 2.0 * radius - 1e-5;
    let mesh = Arc::new(
        BoxMesh {
            origin: Vec3::repeat(-radius),
            lengths: Vec3::repeat(2.0 * pitch + 2.0 * radius),
            cells: [3, 3, 3],
            ..BoxMesh::default()
        }
        .build()
        .unwrap(),
    );
    // Air at 1200 K blowing upwards through the bed (the gas field is prescribed).
    let mut gas = PrescribedGas::uniform(mesh, 0.29, 4.6e-5, 1200.0, 101_325.0)
        .with_species(&["O2", "N2", "CO", "CO2"], &[0.233, 0.767, 0.0, 0.0]);
    for u in gas.velocity.iter_mut() {
        *u = Vec3::new(0.3, 0.0, 2.0);
    }
    let materials = MaterialTable::single(SolidMaterial::coke_table1()).unwrap();
    let mut dem = DemWorld::new(HertzMindlin::default(), materials, DemParams::default()).unwrap();
    dem.particles.overlap_tolerance = 1e-4;
    for k in 0..3 {
        for j in 0..3 {
            for i in 0..3 {
                dem.particles
                    .add_sphere(SphereSpec {
                        position: Vec3::new(i as f64, j as f64, k as f64) * pitch,
                        radius,
                        density: 1050.0,
                        fixed: true,
                        ..SphereSpec::default()
                    })
                    .unwrap();
            }
        }
    }
    let params = ConversionParams::default();
    let kinetics = CharKinetics::new(
        &CharKineticsParams {
            boudouard: None,
            steam_gasification: None,
            drying: None,
            ..CharKineticsParams::default()
        },
        &GasMixture::new(&params.species).unwrap(),
        &params.solid_phases,
    )
    .unwrap();
    let model = ConversionModel::new(params, kinetics).unwrap();
    let mut states = model.new_states();
    for (k, &id) in dem.particles.ids().iter().enumerate() {
        model
            .add_particle(
                &mut states,
                &ParticleInit {
                    id,
                    radius,
                    temperature: 1000.0 + 20.0 * k as f64,
                    pressure: 101_325.0,
                    porosity: 0.2,
                    solid_density: vec![1050.0],
                    gas_mass_fractions: vec![0.233, 0.767, 0.0, 0.0],
                    inner_surface: 1e5,
                },
            )
            .unwrap();
    }
    let coupling = CouplingParams {
        fluid_dt: 0.05,
        static_neighbour_gap: 1e-4,
        ..CouplingParams::default()
    };
    let mut world = CoupledWorld::builder(
        dem,
        gas,
        xdem_coupling::CouplingModels {
            conversion: model,
            drag: DiFelice::default(),
            heat_transfer: WakaoKaguei::default(),
        },
        coupling,
    )
    .static_bed()
    .with_conversion_states(states)
    .and_then(|b| b.build())
    .unwrap();
    let carbon_inventory = |w: &CoupledWorld<_, _, _, _, PrescribedGas>| -> f64 {
        (0..w.conversion_states.len())
            .map(|p| {
                w.conversion.solid_mass_of(&w.conversion_states, p, 0)
                    + w.conversion
                        .gas_element_mass(&w.conversion_states, p, Element::C)
            })
            .sum()
    };
    let mut released_carbon = 0.0;
    let c0 = carbon_inventory(&world);
    for step in 0..10 {
        let report = world.step().unwrap();
        let ledger = report.ledger;
        if step == 0 {
            println!("{ledger}");
        }
        assert!(ledger.momentum_imbalance() < 1e-12, "{ledger}");
        assert!(ledger.heat_exchange_imbalance() < 1e-12, "{ledger}");
        assert!(ledger.element_imbalance() < 1e-10, "{ledger}");
        assert!(ledger.particle_energy_imbalance() < 1e-6, "{ledger}");
        assert!(ledger.contact_heat_sum.abs() <= 1e-12 * ledger.contact_heat_scale);
        assert!(ledger.contact_heat_scale > 0.0);
        assert!(
            ledger.elements_from_particles[0] > 0.0,
            "carbon leaves as CO"
        );
        released_carbon += ledger.elements_from_particles[0];
        // The exchange reached the gas: species sources of the four gas species.
        let exchange = &world.fluid.last_exchange;
        assert_eq!(exchange.species_mass_source.len(), 4);
        assert!(exchange.momentum_implicit.iter().any(|&b| b > 0.0));
        // The volume freed by shrinking reaches the gas as ∂ε_f/∂t: Σ_c V_c ∂ε_f/∂t Δt.
        let volumes = world.fluid.mesh.cell_volumes();
        let opened: f64 = exchange
            .gas_volume_fraction_rate
            .iter()
            .zip(volumes)
            .map(|(r, v)| r * v * 0.05)
            .sum();
        assert!(report.solid_volume_freed > 0.0);
        let error = (opened - report.solid_volume_freed).abs() / report.solid_volume_freed;
        assert!(
            error < 1e-6,
            "freed {} vs opened {opened}: {error}",
            report.solid_volume_freed
        );
    }
    let lost = c0 - carbon_inventory(&world);
    let error = (lost - released_carbon).abs() / released_carbon;
    println!(
        "carbon: particles lost {lost:.6e} kg, released to the gas {released_carbon:.6e} kg, relative difference {error:.1e}"
    );
    assert!(error < 1e-10, "carbon inventory error {error}");
}
