//! Compressible consistency: a closed, adiabatic box of air heated uniformly conserves its gas
//! mass to round-off, its pressure follows the ideal-gas law p = ρ R T, and its internal
//! energy rises by exactly the heat supplied: u(T) − u(T₀) = q t / ρ₀ with u = h − R T
//! (NASA-7 thermo), solved here by bisection.

mod closed_box;

use closed_box::closed_air_box;
use xdem_cfd::fluid::{Exchange, FluidSolver};
use xdem_cfd::reacting::{PorousReactingParams, PorousReactingSolver};
use xdem_core::{GasMixture, Species};

const HEAT: f64 = 2.0e5; // W/m³
const DT: f64 = 0.01;
const STEPS: usize = 20;

fn air() -> (GasMixture, Vec<f64>) {
    (
        GasMixture::new(&[Species::O2, Species::N2]).unwrap(),
        vec![0.23, 0.77],
    )
}

fn box_solver(porosity: f64) -> PorousReactingSolver {
    let params = PorousReactingParams {
        n_outer_correctors: 15,
        ..PorousReactingParams::default()
    };
    let (_, y) = air();
    closed_air_box(4, 300.0, y[0], porosity, params)
}

fn internal_energy(mixture: &GasMixture, y: &[f64], t: f64) -> f64 {
    mixture.enthalpy_mass(t, y) - mixture.gas_constant(y) * t
}

#[test]
fn heated_closed_box_conserves_mass_and_follows_ideal_gas_law() {
    for porosity in [1.0, 0.45] {
        let mut solver = box_solver(porosity);
        let n = solver.mesh().n_cells();
        let mass0 = solver.total_mass();
        let rho0 = solver.state().density[0];
        let exchange = Exchange {
            heat_source: vec![HEAT * porosity; n],
            ..Exchange::default()
        };
        for _ in 0..STEPS {
            solver.advance(DT, &exchange).unwrap();
            let report = solver.conservation();
            assert!(
                report.worst_relative_imbalance() < 1e-9,
                "balances do not close: {report:?}"
            );
        }
        let mass = solver.total_mass();
        assert!(
            ((mass - mass0) / mass0).abs() < 1e-13,
            "mass {mass} vs {mass0}"
        );

        // Analytic end state: heat per gas volume q/ε raises u by q t/(ε ρ₀)·ε = HEAT t/ρ₀.
        let (mixture, y) = air();
        let target = internal_energy(&mixture, &y, 300.0) + HEAT * DT * STEPS as f64 / rho0;
        let (mut lo, mut hi) = (300.0, 2000.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if internal_energy(&mixture, &y, mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let t_exact = 0.5 * (lo + hi);
        let p_exact = rho0 * mixture.gas_constant(&y) * t_exact;
        for c in 0..n {
            let t = solver.state().temperature[c];
            let p = solver.state().pressure[c];
            let rho = solver.state().density[c];
            let ideal = rho * mixture.gas_constant(&y) * t;
            assert!(
                ((p - ideal) / p).abs() < 1e-6,
                "cell {c}: p {p} vs ρRT {ideal}"
            );
            assert!(
                (t - t_exact).abs() < 1e-3 * (t_exact - 300.0),
                "cell {c}: T {t} vs {t_exact}"
            );
            assert!(
                ((p - p_exact) / (p_exact - 1e5)).abs() < 1e-3,
                "cell {c}: p {p} vs {p_exact}"
            );
            assert!(solver.state().velocity[c].norm() < 1e-8);
        }
        assert!(
            t_exact > 310.0,
            "the test must heat noticeably ({t_exact} K)"
        );
    }
}
