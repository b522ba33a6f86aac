//! The semi-implicit particle exchange (`Exchange::heat_implicit`, `Exchange::species_implicit`)
//! in a closed, adiabatic box of gas at rest with constant properties and no pressure work:
//! the gas then obeys ε ρ c_p dT/dt = G (T_s − T) and ε ρ dY/dt = M (Y_s − Y), whose implicit
//! Euler steps are T_{n+1} = (T_n + a T_s)/(1 + a), a = G Δt/(ε ρ c_p) (and the same for Y).
//! At steps twenty times the relaxation time the semi-implicit exchange follows that recurrence,
//! stays between the start and T_s and closes its balances; the same heat handed over
//! explicitly overshoots T_s in the first step.

mod closed_box;

use closed_box::closed_air_box;
use xdem_cfd::fluid::{Exchange, FluidSolver};
use xdem_cfd::reacting::{ConstantGas, PorousReactingParams, PorousReactingSolver};

const START_TEMPERATURE: f64 = 600.0;
/// The particles' surface temperature and O₂ mass fraction the gas relaxes to.
const SURFACE_TEMPERATURE: f64 = 1000.0;
const SURFACE_O2: f64 = 0.05;
const HEAT_CAPACITY: f64 = 1100.0;
/// Heat and mass conductances per unit volume, W/(m³ K) and kg/(m³ s).
const HEAT_CONDUCTANCE: f64 = 4.0e4;
const MASS_CONDUCTANCE: f64 = 40.0;
const STEPS: usize = 5;

fn closed_box(porosity: f64) -> PorousReactingSolver {
    let params = PorousReactingParams {
        // Two outer iterations: the second linearises about a state away from T⁰ and Y⁰.
        n_outer_correctors: 2,
        pressure_work: false,
        constant_properties: Some(ConstantGas {
            molar_mass: 0.029,
            heat_capacity: HEAT_CAPACITY,
            viscosity: 3e-5,
            prandtl: 0.7,
        }),
        ..PorousReactingParams::default()
    };
    closed_air_box(3, START_TEMPERATURE, 0.23, porosity, params)
}

/// The exchange particles at T_s and Y_s hand over when the gas is at `temperature` and `o2`:
/// the flows at that state, and (semi-implicit) their conductances.
fn exchange(n: usize, temperature: f64, o2: f64, semi_implicit: bool) -> Exchange {
    let oxygen = MASS_CONDUCTANCE * (SURFACE_O2 - o2);
    Exchange {
        heat_source: vec![HEAT_CONDUCTANCE * (SURFACE_TEMPERATURE - temperature); n],
        heat_implicit: if semi_implicit {
            vec![HEAT_CONDUCTANCE; n]
        } else {
            Vec::new()
        },
        // N₂ the other way: no net gas mass is exchanged.
        species_mass_source: vec![vec![oxygen; n], vec![-oxygen; n]],
        species_implicit: if semi_implicit {
            vec![MASS_CONDUCTANCE; n]
        } else {
            Vec::new()
        },
        ..Exchange::default()
    }
}

#[test]
fn semi_implicit_exchange_follows_implicit_euler_far_beyond_the_relaxation_time() {
    for porosity in [1.0, 0.4] {
        let mut solver = closed_box(porosity);
        let n = solver.mesh().n_cells();
        let mass0 = solver.total_mass();
        let content = porosity * solver.state().density[0];
        let heat_time = content * HEAT_CAPACITY / HEAT_CONDUCTANCE;
        let mass_time = content / MASS_CONDUCTANCE;
        let dt = 20.0 * heat_time.max(mass_time);
        let (a_heat, a_mass) = (dt / heat_time, dt / mass_time);
        assert!(a_heat >= 20.0 && a_mass >= 20.0);
        let (mut t_exact, mut y_exact) = (START_TEMPERATURE, 0.23);
        for step in 0..STEPS {
            let (t0, y0) = (
                solver.state().temperature[0],
                solver.state().mass_fraction(0).unwrap()[0],
            );
            solver.advance(dt, &exchange(n, t0, y0, true)).unwrap();
            t_exact = (t_exact + a_heat * SURFACE_TEMPERATURE) / (1.0 + a_heat);
            y_exact = (y_exact + a_mass * SURFACE_O2) / (1.0 + a_mass);
            for c in 0..n {
                let t = solver.state().temperature[c];
                let y = solver.state().mass_fraction(0).unwrap()[c];
                assert!(
                    (t - t_exact).abs() < 1e-8 * (SURFACE_TEMPERATURE - START_TEMPERATURE),
                    "ε {porosity}, step {step}, cell {c}: T {t} vs {t_exact}"
                );
                assert!(
                    (y - y_exact).abs() < 1e-8 * (0.23 - SURFACE_O2),
                    "ε {porosity}, step {step}, cell {c}: Y_O2 {y} vs {y_exact}"
                );
                assert!(t > t0 && t < SURFACE_TEMPERATURE, "T {t} left [{t0}, T_s]");
                // At rest to the pressure solver's tolerance.
                let u = solver.state().velocity[c].norm();
                assert!(u < 1e-6, "ε {porosity}, step {step}, cell {c}: u {u}");
            }
            let report = solver.conservation();
            assert!(
                report.worst_relative_imbalance() < 1e-9,
                "balances do not close: {report:?}"
            );
        }
        let mass = solver.total_mass();
        assert!(
            ((mass - mass0) / mass0).abs() < 1e-12,
            "mass {mass} vs {mass0}"
        );
    }
}

#[test]
fn the_same_exchange_handed_over_explicitly_overshoots() {
    let mut solver = closed_box(1.0);
    let n = solver.mesh().n_cells();
    let heat_time = solver.state().density[0] * HEAT_CAPACITY / HEAT_CONDUCTANCE;
    let dt = 20.0 * heat_time;
    solver
        .advance(dt, &exchange(n, START_TEMPERATURE, 0.23, false))
        .unwrap();
    // Explicit Euler: T_1 = T_0 + a (T_s − T_0) with a = 20.
    let explicit = START_TEMPERATURE + 20.0 * (SURFACE_TEMPERATURE - START_TEMPERATURE);
    let t = solver.state().temperature[0];
    assert!(
        (t - explicit).abs() < 1e-6 * explicit,
        "T {t} vs explicit {explicit}"
    );
    assert!(t > SURFACE_TEMPERATURE);
}
