//! Steady advection–diffusion–reaction of a trace species with a first-order sink through a
//! porous column, against the analytic profile.
//!
//! CO at Y₀ = 10⁻³ enters with N₂; a first-order reaction turns CO into N₂ mass for mass
//! (sources −λ ε ρ Y and +λ ε ρ Y), so the mass flux G stays uniform. With u = G/(ε ρ) and
//! D the CO diffusivity, `u Y' − D Y'' = −λ Y`, `Y(0) = Y₀`, `Y'(L) = 0`:
//! `Y = A e^{m₁ x} + B e^{m₂ x}`, `m₁,₂ = (u ± √(u² + 4 D λ))/(2D)`.
//! The source is handed over explicitly each step through the [`Exchange`], as the particles
//! do; at the steady state it is consistent.

use std::sync::Arc;
use xdem_cfd::fluid::{Exchange, FluidSolver};
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::reacting::{GasBoundary, InitialGas, PorousReactingParams, PorousReactingSolver};
use xdem_core::{GasMixture, Species, Vec3};

const LENGTH: f64 = 0.05; // m
const CELLS: usize = 100;
const POROSITY: f64 = 0.5;
const SPEED: f64 = 0.01; // m/s, interstitial
const RATE: f64 = 0.6; // λ, 1/s
const Y0: f64 = 1e-3;

#[test]
fn first_order_sink_matches_analytic_profile() {
    let mesh = Arc::new(
        BoxMesh::column(0, LENGTH, [0.01, 0.01], CELLS)
            .unwrap()
            .build()
            .unwrap(),
    );
    let mixture = GasMixture::new(&[Species::CO, Species::N2]).unwrap();
    let inlet = vec![Y0, 1.0 - Y0];
    let params = PorousReactingParams {
        n_outer_correctors: 2,
        ..PorousReactingParams::default()
    };
    let mut solver = PorousReactingSolver::new(
        mesh,
        mixture.clone(),
        InitialGas {
            pressure: 1.0e5,
            temperature: 300.0,
            velocity: Vec3::new(SPEED, 0.0, 0.0),
            mass_fractions: vec![0.0, 1.0],
        },
        vec![
            (
                "inlet",
                GasBoundary::VelocityInlet {
                    velocity: Vec3::new(SPEED, 0.0, 0.0),
                    temperature: 300.0,
                    mass_fractions: inlet.clone(),
                },
            ),
            ("outlet", GasBoundary::PressureOutlet { pressure: 1.0e5 }),
        ],
        params,
        0.005,
    )
    .unwrap();
    let n = solver.mesh().n_cells();
    solver.set_porosity(&vec![POROSITY; n]).unwrap();
    let dt = 0.5;
    let mut previous = vec![0.0; n];
    let mut steady = false;
    for _ in 0..2000 {
        let sink: Vec<f64> = (0..n)
            .map(|c| {
                -RATE
                    * POROSITY
                    * solver.state().density[c]
                    * solver.state().mass_fraction(0).unwrap()[c]
            })
            .collect();
        let exchange = Exchange {
            gas_volume_fraction: vec![POROSITY; n],
            species_mass_source: vec![sink.clone(), sink.iter().map(|s| -s).collect()],
            ..Exchange::default()
        };
        solver.advance(dt, &exchange).unwrap();
        let report = solver.conservation();
        assert!(report.worst_relative_imbalance() < 1e-8, "{report:?}");
        let y = solver.state().mass_fraction(0).unwrap();
        let change = y
            .iter()
            .zip(&previous)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        previous.copy_from_slice(y);
        // The pressure solver's relative tolerance leaves a noise floor near 1e-8 Y₀.
        if change < 1e-7 * Y0 {
            steady = true;
            break;
        }
    }
    assert!(steady, "no steady state");

    let mut diffusivity = [0.0; 2];
    let rho = solver.state().density[n / 2];
    let y_mid = [
        solver.state().mass_fraction(0).unwrap()[n / 2],
        solver.state().mass_fraction(1).unwrap()[n / 2],
    ];
    mixture.diffusivities(
        solver.state().temperature[n / 2],
        1.0e5,
        &y_mid,
        &mut diffusivity,
    );
    let d = diffusivity[0];
    let inlet_face = solver.mesh().patches()[solver.mesh().patch_index("inlet").unwrap()].start;
    let mass_flux = -solver.flux()[inlet_face] / (0.01 * 0.01); // G, kg/(m² s)
    let u = mass_flux / (POROSITY * rho);
    let root = (u * u + 4.0 * d * RATE).sqrt();
    let (m1, m2) = ((u + root) / (2.0 * d), (u - root) / (2.0 * d));
    // A + B = Y₀, A m₁ e^{m₁L} + B m₂ e^{m₂L} = 0 (written with e^{m₁L} factored out).
    let ratio = -m2 / m1 * ((m2 - m1) * LENGTH).exp();
    let b = Y0 / (1.0 + ratio);
    let a = Y0 - b;
    let exact = |x: f64| a * (m1 * x).exp() + b * (m2 * x).exp();
    let mut worst: f64 = 0.0;
    for c in 0..n {
        let x = solver.mesh().cell_centres()[c].x;
        let error = (solver.state().mass_fraction(0).unwrap()[c] - exact(x)).abs() / Y0;
        worst = worst.max(error);
    }
    let outlet = exact(LENGTH) / Y0;
    println!(
        "Péclet {:.1}, outlet Y/Y0 {outlet:.4}, largest error / Y0 = {worst:.2e}",
        u * LENGTH / d
    );
    assert!(outlet < 0.1, "the sink must act strongly ({outlet})");
    assert!(worst < 1e-3, "largest error {worst} of Y0");
}
