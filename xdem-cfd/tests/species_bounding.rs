//! Mass fractions are bounded at zero after their solution (`ConservationReport::species_bounding`).
//!
//! A closed box of air at rest loses, in one step, one and a half times its oxygen to an
//! explicit sink (and gains the same mass of N₂, so the gas mass does not change). Unbounded,
//! Y_O₂ would end at 0.23 − 1.5 × 0.23 = −0.115; bounded, it is 0 and N₂ is 1, the report says
//! that the bounding gave O₂ 0.115 of the gas mass and took it from N₂, and the oxygen balance
//! is off by exactly that. A sink the oxygen can bear leaves the bounding at zero.

mod closed_box;

use closed_box::closed_air_box;
use xdem_cfd::fluid::{Exchange, FluidSolver};
use xdem_cfd::reacting::{ConstantGas, PorousReactingParams, PorousReactingSolver};

const START_O2: f64 = 0.23;
const POROSITY: f64 = 0.4;

fn closed_box() -> PorousReactingSolver {
    let params = PorousReactingParams {
        pressure_work: false,
        constant_properties: Some(ConstantGas {
            molar_mass: 0.029,
            heat_capacity: 1100.0,
            viscosity: 3e-5,
            prandtl: 0.7,
        }),
        ..PorousReactingParams::default()
    };
    closed_air_box(3, 900.0, START_O2, POROSITY, params)
}

/// Takes `fraction` of the box's oxygen in one step of `dt` (and gives the same N₂ mass back).
fn oxygen_sink(solver: &PorousReactingSolver, fraction: f64, dt: f64) -> Exchange {
    let n = solver.mesh().n_cells();
    let sink = fraction * POROSITY * solver.state().density[0] * START_O2 / dt;
    Exchange {
        species_mass_source: vec![vec![-sink; n], vec![sink; n]],
        ..Exchange::default()
    }
}

#[test]
fn an_oxygen_sink_beyond_the_oxygen_present_is_bounded_and_reported() {
    let mut solver = closed_box();
    let gas_mass = solver.total_mass();
    let dt = 1e-3;
    let exchange = oxygen_sink(&solver, 1.5, dt);
    solver.advance(dt, &exchange).unwrap();
    for c in 0..solver.mesh().n_cells() {
        let o2 = solver.state().mass_fraction(0).unwrap()[c];
        let n2 = solver.state().mass_fraction(1).unwrap()[c];
        assert_eq!(o2, 0.0, "cell {c}: Y_O2 {o2}");
        assert!((n2 - 1.0).abs() < 1e-12, "cell {c}: Y_N2 {n2}");
    }
    let report = solver.conservation();
    let expected = 0.5 * START_O2 * gas_mass;
    let bounding = &report.species_bounding;
    assert!(
        (bounding[0] - expected).abs() < 1e-9 * expected,
        "O2 bounding {} vs {expected}",
        bounding[0]
    );
    assert!(
        (bounding[0] + bounding[1]).abs() < 1e-12 * expected,
        "bounding moves mass between species: {bounding:?}"
    );
    // The oxygen balance is off by what the bounding gave it, the gas mass balance closes.
    let o2 = report.species[0];
    assert!(
        (o2.imbalance() - bounding[0]).abs() < 1e-9 * expected,
        "O2 imbalance {} vs bounding {}",
        o2.imbalance(),
        bounding[0]
    );
    assert!(
        report.mass.relative_imbalance() < 1e-12,
        "mass: {:?}",
        report.mass
    );
}

#[test]
fn a_sink_the_oxygen_can_bear_needs_no_bounding() {
    let mut solver = closed_box();
    let dt = 1e-3;
    let exchange = oxygen_sink(&solver, 0.5, dt);
    solver.advance(dt, &exchange).unwrap();
    let o2 = solver.state().mass_fraction(0).unwrap()[0];
    assert!(
        (o2 - 0.5 * START_O2).abs() < 1e-9,
        "Y_O2 {o2} vs {}",
        0.5 * START_O2
    );
    let report = solver.conservation();
    assert!(report.species_bounding.iter().all(|&b| b == 0.0));
    assert!(
        report.worst_relative_imbalance() < 1e-9,
        "balances do not close: {report:?}"
    );
}
