//! A static bed of fixed low-Biot spheres heated by hot gas through the coupled world (porous
//! compressible gas of xdem-cfd, particle heat by conversion, heat exchange by Ranz–Marshall):
//! gas and particle temperatures follow Schumann's solution (validation-data §5) within 0.03 in
//! θ. Axial conduction in the gas is off and the temperature step is small (300 → 310 K) so the
//! properties stay constant, as the analytic solution assumes.
//!
//! With the explicit exchange the coupling step must stay below about twice the gas's thermal
//! relaxation time ε ρ c_p / (h a_v) = 0.060 s (5 ms here); the semi-implicit exchange
//! (`CouplingParams::semi_implicit_exchange`, heat the gas held back handed to the particles in
//! the next step) follows Schumann at 0.2 s, three relaxation times, where the explicit one
//! diverges. To keep the test short, the solid is given a small volumetric heat capacity (about ten
//! times the gas's), which makes the bed heat up in seconds; Schumann's solution holds for any
//! capacity ratio.

mod beds;
mod common;
use beds::schumann_j;
use std::sync::Arc;
use xdem_cfd::fluid::FluidSolver;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::reacting::{GasBoundary, InitialGas, PorousReactingParams, PorousReactingSolver};
use xdem_conversion::{ConversionModel, ConversionParams, NoReactions, ParticleInit};
use xdem_core::{GasMixture, Species, Vec3};
use xdem_coupling::drag::Ergun;
use xdem_coupling::heat_transfer::{HeatTransferInput, RanzMarshall, heat_transfer_coefficient};
use xdem_coupling::{CoupledWorld, CouplingParams};

const D: f64 = 0.01;
const SIDE: usize = 3;
const LAYERS: usize = 64;
const T0: f64 = 300.0;
const T_IN: f64 = 310.0;
const PRESSURE: f64 = 1.0e5;

#[test]
fn schumann_j_reproduces_the_reference_table() {
    // validation-data §5: θ_f = J(ξ, τ), θ_s = 1 − J(τ, ξ).
    for (xi, tau, f, s) in [
        (1.0, 0.5, 0.53013036, 0.18069003),
        (2.0, 5.0, 0.91393448, 0.83143109),
        (5.0, 5.0, 0.56391667, 0.43608333),
        (10.0, 5.0, 0.11979375, 0.074392015),
    ] {
        assert!((schumann_j(xi, tau) - f).abs() < 1e-7);
        assert!((1.0 - schumann_j(tau, xi) - s).abs() < 1e-7);
    }
}

#[test]
fn hot_gas_heats_a_static_bed_as_schumann() {
    let worst = schumann_bed(0.005, false);
    assert!(worst < 0.03, "worst |Δθ| = {worst}");
}

/// At 0.2 s, 3.3 gas relaxation times (the explicit exchange is stable below two), the
/// semi-implicit exchange stays within 0.04 (the steps are also 0.23 of the solid's time
/// constant: implicit Euler's first-order lag), while the explicit one diverges from Schumann.
#[test]
fn semi_implicit_exchange_follows_schumann_at_steps_beyond_the_relaxation_time() {
    let semi_implicit = schumann_bed(0.2, true);
    assert!(semi_implicit < 0.04, "worst |Δθ| = {semi_implicit}");
    let explicit = schumann_bed(0.2, false);
    assert!(explicit > 0.3, "explicit worst |Δθ| = {explicit}");
}

/// Runs the bed for five solid time constants at coupling step `fluid_dt` (s); returns the
/// largest |θ − θ_Schumann| of gas and solid over four layers at half time and at the end.
fn schumann_bed(fluid_dt: f64, semi_implicit_exchange: bool) -> f64 {
    let species = [Species::O2, Species::N2];
    let y = vec![0.233, 0.767];
    let mixture = GasMixture::new(&species).unwrap();
    let rho0 = mixture.density(PRESSURE, T0, &y);
    let mu0 = mixture.viscosity(T0, &y);
    let superficial = 0.5;
    let porosity = 1.0 - std::f64::consts::PI / 6.0 * (1.0 - 1e-9f64).powi(3);
    let interstitial = superficial / porosity;
    let mesh = Arc::new(
        BoxMesh::column(2, LAYERS as f64 * D, [SIDE as f64 * D; 2], LAYERS)
            .unwrap()
            .build()
            .unwrap(),
    );
    let gas = PorousReactingSolver::new(
        mesh,
        mixture.clone(),
        InitialGas {
            pressure: PRESSURE,
            temperature: T0,
            velocity: Vec3::new(0.0, 0.0, interstitial),
            mass_fractions: y.clone(),
        },
        vec![
            (
                "inlet",
                GasBoundary::VelocityInlet {
                    velocity: Vec3::new(0.0, 0.0, interstitial),
                    temperature: T_IN,
                    mass_fractions: y.clone(),
                },
            ),
            ("outlet", GasBoundary::PressureOutlet { pressure: PRESSURE }),
        ],
        PorousReactingParams {
            n_outer_correctors: 2,
            porous_resistance: false,
            heat_conduction: false, // Schumann: no axial conduction
            species_diffusion: false,
            ..PorousReactingParams::default()
        },
        D,
    )
    .unwrap();
    let dem = common::fixed_cubic_bed(SIDE, LAYERS, D);
    // Low Biot: a well-conducting solid (h r / k ≈ 3e-3).
    let mut params = ConversionParams {
        species: species.to_vec(),
        emissivity: 0.0,
        cells: 4,
        ..ConversionParams::default()
    };
    params.solid_phases[0].thermal_conductivity = 50.0;
    let model = ConversionModel::new(params, NoReactions).unwrap();
    let mut states = model.new_states();
    for &id in dem.particles.ids() {
        model
            .add_particle(
                &mut states,
                &ParticleInit {
                    id,
                    radius: 0.5 * D * (1.0 - 1e-9),
                    temperature: T0,
                    pressure: PRESSURE,
                    porosity: 0.2,
                    solid_density: vec![12.0],
                    gas_mass_fractions: y.clone(),
                    inner_surface: 0.0,
                },
            )
            .unwrap();
    }
    // h from the same correlation at the initial state (constant-property reference).
    let heat = heat_transfer_coefficient(
        &RanzMarshall::default(),
        &HeatTransferInput {
            diameter: D,
            gas_volume_fraction: porosity,
            slip_speed: interstitial,
            gas_density: rho0,
            gas_viscosity: mu0,
            gas_conductivity: mixture.thermal_conductivity(T0, &y),
            gas_heat_capacity: mixture.cp_mass(T0, &y),
        },
    )
    .unwrap();
    let phase = &model.params().solid_phases[0];
    let capacity = model.solid_mass_of(&states, 0, 0) * phase.heat_capacity;
    let tau_per_second = heat.conductance / capacity;
    let cp = mixture.cp_mass(T0, &y);
    let mass_flux = rho0 * superficial;
    let a_v = std::f64::consts::PI / D; // per layer: SIDE² spheres of area π d² in SIDE² d³
    let xi_per_metre = heat.coefficient * a_v / (mass_flux * cp);
    let coupling = CouplingParams {
        fluid_dt,
        contact_heat: false,
        semi_implicit_exchange,
        ..CouplingParams::default()
    };
    let mut world = CoupledWorld::builder(
        dem,
        gas,
        xdem_coupling::CouplingModels {
            conversion: model,
            drag: Ergun,
            heat_transfer: RanzMarshall::default(),
        },
        coupling,
    )
    .static_bed()
    .with_conversion_states(states)
    .and_then(|b| b.build())
    .unwrap();
    let mut worst: f64 = 0.0;
    let steps = (5.0 / tau_per_second / fluid_dt).ceil() as usize;
    let gas_relaxation = porosity * rho0 * cp / (heat.coefficient * a_v);
    println!(
        "tau per second {tau_per_second:.4}, xi per metre {xi_per_metre:.3}, {steps} steps, gas relaxation time {gas_relaxation:.4} s"
    );
    for step in 1..=steps {
        let report = world.step().unwrap();
        let imbalance = report.ledger.heat_exchange_imbalance();
        assert!(
            imbalance < 1e-12,
            "step {step}: heat imbalance {imbalance:e}\n{}",
            report.ledger
        );
        if step != steps / 2 && step != steps {
            continue;
        }
        let t = world.time;
        let gas_t = world.fluid.state().temperature;
        for layer in [9usize, 24, 49, 63] {
            let z = (layer as f64 + 0.5) * D;
            let xi = xi_per_metre * z;
            let tau = tau_per_second * (t - z / interstitial);
            let theta_f = (gas_t[layer] - T0) / (T_IN - T0);
            let solid: f64 = (0..SIDE * SIDE)
                .map(|k| {
                    let p = layer * SIDE * SIDE + k;
                    world
                        .conversion
                        .snapshot(&world.conversion_states, p)
                        .mean_temperature
                })
                .sum::<f64>()
                / (SIDE * SIDE) as f64;
            let theta_s = (solid - T0) / (T_IN - T0);
            let (ef, es) = (schumann_j(xi, tau), 1.0 - schumann_j(tau, xi));
            println!(
                "ξ = {xi:.3}, τ = {tau:.3}: θ_f = {theta_f:.4} (Schumann {ef:.4}), θ_s = {theta_s:.4} (Schumann {es:.4})"
            );
            worst = worst.max((theta_f - ef).abs()).max((theta_s - es).abs());
        }
    }
    println!("worst |Δθ| = {worst:.4}");
    worst
}
