//! Robustness on the paper's case: geometry 1 (quarter cylinder with rotational cyclic sides),
//! air at 1200 K (Y_O2 = 0.21, Y_N2 = 0.79) blown at 20 m/s through the tuyere into a bed of
//! porosity 0.4 at 600 K, Ergun resistance of 20 mm spheres, standard k–ε with 3 % inlet
//! intensity, Courant-limited sub-steps. The run must stay bounded (600 K ≤ T ≤ 1200 K up to
//! the compression or expansion Δp/(ρ c_p) of the pressure work, no runaway velocity) and conserve mass, elements and energy every step.

use std::sync::Arc;
use xdem_cfd::fluid::{Exchange, FluidSolver};
use xdem_cfd::mesh::cylinder::CylinderSector;
use xdem_cfd::reacting::{
    GasBoundary, InitialGas, KEpsilonParams, PorousReactingParams, PorousReactingSolver,
    TimeStepControl, TurbulenceModel,
};
use xdem_core::{GasMixture, Species, Vec3};

#[test]
fn hot_jet_into_packed_bed_stays_bounded_and_conservative() {
    let sector = CylinderSector::paper_geometry_1();
    let mesh = Arc::new(sector.build().unwrap());
    let window = sector.inlet.unwrap();
    let inward = -Vec3::new(window.centre_angle.cos(), window.centre_angle.sin(), 0.0);
    let mixture = GasMixture::new(&[Species::O2, Species::N2]).unwrap();
    let air = vec![0.21, 0.79];
    let params = PorousReactingParams {
        n_outer_correctors: 2,
        time_step: TimeStepControl::Courant { max_courant: 2.0 },
        turbulence: TurbulenceModel::KEpsilon(KEpsilonParams {
            inlet_intensity: 0.03,
            inlet_mixing_length: 0.005,
            initial_k: 1.5 * (0.03 * 1.0f64).powi(2),
            initial_epsilon: 0.09f64.powf(0.75) * (1.5 * (0.03f64).powi(2)).powf(1.5) / 0.02,
            ..KEpsilonParams::default()
        }),
        ..PorousReactingParams::default()
    };
    let mut solver = PorousReactingSolver::new(
        Arc::clone(&mesh),
        mixture,
        InitialGas {
            pressure: 1.0e5,
            temperature: 600.0,
            velocity: Vec3::zeros(),
            mass_fractions: air.clone(),
        },
        vec![
            (
                "inlet",
                GasBoundary::VelocityInlet {
                    velocity: inward * 20.0,
                    temperature: 1200.0,
                    mass_fractions: air,
                },
            ),
            ("top", GasBoundary::PressureOutlet { pressure: 1.0e5 }),
            ("bottom", GasBoundary::Wall { temperature: None }),
            ("outer_wall", GasBoundary::Wall { temperature: None }),
        ],
        params,
        0.02,
    )
    .unwrap();
    let n = mesh.n_cells();
    let exchange = Exchange {
        gas_volume_fraction: vec![0.4; n],
        ..Exchange::default()
    };
    let mut entered = 0.0;
    let mut largest_swing: f64 = 0.0;
    for step in 0..5 {
        let report = solver.advance(0.01, &exchange).unwrap();
        println!("advance {step}: Courant {:.2}", report.max_courant);
        assert!(report.max_courant <= 2.5, "Courant {}", report.max_courant);
        let balance = solver.conservation();
        assert!(balance.worst_relative_imbalance() < 1e-8, "{balance:?}");
        entered -= balance.mass.outflow.min(0.0);
        let (t_min, t_max) = solver
            .state()
            .temperature
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &t| (a.min(t), b.max(t)));
        // Pressure work (Eq. 18) may compress or expand the gas by at most Δp/(ρ c_p).
        let (p_min, p_max) = solver
            .state()
            .pressure
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &p| (a.min(p), b.max(p)));
        let rho_min = solver
            .state()
            .density
            .iter()
            .copied()
            .fold(f64::MAX, f64::min);
        // The start-up pressure wave heats and cools parcels that keep their temperature.
        largest_swing = largest_swing.max(p_max - p_min);
        let margin = largest_swing / (rho_min * 1000.0) + 0.5;
        println!(
            "T in [{t_min:.2}, {t_max:.2}] K, p in [{p_min:.0}, {p_max:.0}] Pa, margin {margin:.2} K"
        );
        assert!(
            t_min > 600.0 - margin && t_max < 1200.0 + margin,
            "T in [{t_min}, {t_max}], margin {margin}"
        );
        let u_max = solver
            .state()
            .velocity
            .iter()
            .map(|u| u.norm())
            .fold(0.0, f64::max);
        assert!(u_max < 100.0, "runaway velocity {u_max} m/s");
    }
    let hot = solver
        .state()
        .temperature
        .iter()
        .filter(|&&t| t > 700.0)
        .count();
    assert!(hot > 0, "the jet must heat part of the bed");
    assert!(entered.is_finite());
}
