//! A single sphere settling in still gas through the whole coupled machinery (location, void
//! fraction, sampling, drag sub-stepping, exchange assembly) reaches the terminal velocity of its
//! drag law within 2 % at several Reynolds numbers; the drag impulse the gas receives is equal
//! and opposite to what the particle received, to round-off.
//!
//! The gas is a [`PrescribedGas`] at rest with the hydrostatic pressure gradient (so −V_p ∇p is
//! Archimedes' buoyancy and the balance is the one the analytic terminal velocity solves): an
//! isolated particle does not stir the gas, as the reference assumes.

use std::sync::Arc;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_conversion::{ConversionModel, ConversionParams, NoReactions};
use xdem_core::{SolidMaterial, Vec3};
use xdem_coupling::drag::{DiFelice, DragLaw, WenYu};
use xdem_coupling::heat_transfer::RanzMarshall;
use xdem_coupling::prescribed_gas::PrescribedGas;
use xdem_coupling::settling::{SettlingSphere, dallavalle_terminal_velocity, terminal_velocity};
use xdem_coupling::void_fraction::{VoidFractionMethod, VoidFractionParams};
use xdem_coupling::{CoupledWorld, CouplingParams};
use xdem_dynamics::{DemParams, DemWorld, HertzMindlin, MaterialTable, SphereSpec, TimeStepLimits};

const GAS_DENSITY: f64 = 1.2;
const GAS_VISCOSITY: f64 = 1.8e-5;
const G: f64 = 9.81;

/// Settles one sphere of diameter `d` (density 2500) with `law` and returns (simulated terminal
/// speed, worst momentum-ledger imbalance): coupling steps of the response time v_t/g over
/// `steps_per_response`, `substeps` DEM steps each, β `once_per_step` or at every sub-step.
fn settle<L: DragLaw>(
    law: L,
    d: f64,
    expected: f64,
    steps_per_response: f64,
    substeps: usize,
    once_per_step: bool,
) -> (f64, f64) {
    // Time to reach it: a few v_t / g (quadratic regime) or particle response times (Stokes).
    let response = expected / G;
    let run_time = 8.0 * response;
    let fall = expected * run_time;
    let height = fall + 1.0;
    let mesh = Arc::new(
        BoxMesh {
            origin: Vec3::new(-0.5, -0.5, 0.0),
            lengths: Vec3::new(1.0, 1.0, height),
            cells: [1, 1, 10],
            ..BoxMesh::default()
        }
        .build()
        .unwrap(),
    );
    let gravity = Vec3::new(0.0, 0.0, -G);
    let gas = PrescribedGas::uniform(mesh, GAS_DENSITY, GAS_VISCOSITY, 293.15, 101_325.0)
        .with_hydrostatic_gradient(gravity);
    let fluid_dt = response / steps_per_response;
    let dem_params = DemParams {
        dt: fluid_dt / substeps as f64,
        gravity,
        time_step_limits: TimeStepLimits {
            allow_unsafe: true, // a single particle never touches anything
            ..TimeStepLimits::default()
        },
        ..DemParams::default()
    };
    let materials = MaterialTable::single(SolidMaterial::coke_table1()).unwrap();
    let mut dem = DemWorld::new(HertzMindlin::default(), materials, dem_params).unwrap();
    dem.particles
        .add_sphere(SphereSpec {
            position: Vec3::new(0.0, 0.0, height - 0.5),
            radius: 0.5 * d,
            density: 2500.0,
            ..SphereSpec::default()
        })
        .unwrap();
    let conversion = ConversionModel::new(ConversionParams::default(), NoReactions).unwrap();
    let states = conversion.new_states();
    let params = CouplingParams {
        fluid_dt,
        contact_heat: false,
        void_fraction: VoidFractionParams {
            method: VoidFractionMethod::Centre,
            ..VoidFractionParams::default()
        },
        drag_coefficient_once_per_step: once_per_step,
        ..CouplingParams::default()
    };
    let mut world = CoupledWorld::builder(
        dem,
        gas,
        xdem_coupling::CouplingModels {
            conversion,
            drag: law,
            heat_transfer: RanzMarshall::default(),
        },
        params,
    )
    .without_conversion()
    .with_conversion_states(states)
    .and_then(|b| b.build())
    .unwrap();
    let steps = (run_time / fluid_dt).ceil() as usize;
    let mut worst = 0.0f64;
    for _ in 0..steps {
        let report = world.step().unwrap();
        assert_eq!(report.dem_substeps, substeps);
        worst = worst.max(report.ledger.momentum_imbalance());
    }
    (-world.dem.particles.velocities()[0].z, worst)
}

fn sphere(d: f64) -> SettlingSphere {
    SettlingSphere {
        diameter: d,
        particle_density: 2500.0,
        gas_density: GAS_DENSITY,
        gas_viscosity: GAS_VISCOSITY,
        gravity: G,
    }
}

#[test]
fn di_felice_terminal_velocity_at_several_reynolds_numbers() {
    for d in [5e-5, 3e-4, 1.5e-3] {
        let s = sphere(d);
        // Closed form of the Dallavalle curve (Di Felice at ε_f = 1), independent of the root
        // finder and of the coupled code.
        let expected = dallavalle_terminal_velocity(&s).unwrap();
        let (speed, imbalance) = settle(DiFelice::default(), d, expected, 50.0, 4, false);
        let error = (speed - expected).abs() / expected;
        println!(
            "Di Felice d = {d:e} m: Re_t = {:.3}, v = {speed:.6} m/s, expected {expected:.6} m/s, \
             error {:.3} %, momentum imbalance {imbalance:.1e}",
            s.reynolds(expected),
            100.0 * error
        );
        assert!(error < 0.02, "error {error}");
        assert!(imbalance < 1e-12, "momentum imbalance {imbalance}");
    }
}

#[test]
fn wen_yu_terminal_velocity_at_several_reynolds_numbers() {
    for d in [1e-4, 1e-3] {
        let s = sphere(d);
        let expected = terminal_velocity(&WenYu, &s).unwrap();
        let (speed, _) = settle(WenYu, d, expected, 50.0, 4, false);
        let error = (speed - expected).abs() / expected;
        println!(
            "Wen-Yu d = {d:e} m: Re_t = {:.3}, v = {speed:.6} m/s, expected {expected:.6} m/s, error {:.3} %",
            s.reynolds(expected),
            100.0 * error
        );
        assert!(error < 0.02, "error {error}");
    }
}

/// β once per coupling step, F = β (u_f − u_p) at each sub-step: with coupling steps of a tenth
/// of the particle response time v_t/g (100 DEM sub-steps each) the sphere settles at its
/// terminal velocity, with the impulse handed to the gas equal and opposite. (At steps of twice
/// the response time the lagged β of the quadratic regime, β ∝ |slip|, makes the speed swing
/// between steps instead: 12 % off at d = 1.5 mm after eight response times.)
#[test]
fn drag_coefficient_once_per_coupling_step_settles_at_the_terminal_velocity() {
    for d in [3e-4, 1.5e-3] {
        let s = sphere(d);
        let expected = dallavalle_terminal_velocity(&s).unwrap();
        let (speed, imbalance) = settle(DiFelice::default(), d, expected, 10.0, 100, true);
        let error = (speed - expected).abs() / expected;
        println!(
            "Di Felice, β once per step, d = {d:e} m: v = {speed:.6} m/s, expected {expected:.6} m/s, \
             error {:.3} %, momentum imbalance {imbalance:.1e}",
            100.0 * error
        );
        assert!(error < 0.02, "error {error}");
        assert!(imbalance < 1e-12, "momentum imbalance {imbalance}");
    }
}
