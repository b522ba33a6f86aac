//! Fully developed turbulent channel flow at Re_τ = u_τ δ/ν ≈ 500 with standard k–ε and wall
//! functions: a half channel (wall at y = 0, symmetry at y = δ), periodic in the flow
//! direction, driven by a body force ρ u_τ²/δ so that the wall shear is known exactly. In the
//! log region (30 ≤ y⁺ ≤ 0.3 δ⁺) the velocity must follow u⁺ = ln(E y⁺)/κ (κ = 0.41,
//! E = 9.8) within 5 % (u_τ is the imposed one: at the steady state the wall shear balances
//! the force).

use std::sync::Arc;
use xdem_cfd::fluid::{Exchange, FluidSolver};
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::mesh::{CyclicTransform, PatchKind};
use xdem_cfd::reacting::{
    GasBoundary, InitialGas, KEpsilonParams, PorousReactingParams, PorousReactingSolver,
    TurbulenceModel,
};
use xdem_core::{GasMixture, Species, Vec3};

const HALF_HEIGHT: f64 = 0.05; // δ, m
const LENGTH: f64 = 0.05;
const CELLS: usize = 20;
const RE_TAU: f64 = 500.0;

#[test]
fn log_law_holds_at_re_tau_500() {
    let side = |name: &str, kind: PatchKind| (name.to_string(), kind);
    let mesh = Arc::new(
        BoxMesh {
            origin: Vec3::zeros(),
            lengths: Vec3::new(LENGTH, HALF_HEIGHT, 0.01),
            cells: [1, CELLS, 1],
            grading: [1.0; 3],
            sides: [
                side(
                    "left",
                    PatchKind::Cyclic {
                        neighbour_patch: "right".into(),
                        transform: CyclicTransform::Translation(Vec3::new(-LENGTH, 0.0, 0.0)),
                    },
                ),
                side(
                    "right",
                    PatchKind::Cyclic {
                        neighbour_patch: "left".into(),
                        transform: CyclicTransform::Translation(Vec3::new(LENGTH, 0.0, 0.0)),
                    },
                ),
                side("wall", PatchKind::Wall),
                side("centre", PatchKind::Symmetry),
                side("frontAndBack", PatchKind::Empty),
                side("frontAndBack", PatchKind::Empty),
            ],
        }
        .build()
        .unwrap(),
    );
    let mixture = GasMixture::new(&[Species::N2]).unwrap();
    let (p0, t0) = (1.0e5, 300.0);
    let rho = mixture.density(p0, t0, &[1.0]);
    let mu = mixture.viscosity(t0, &[1.0]);
    let nu = mu / rho;
    let u_tau = RE_TAU * nu / HALF_HEIGHT;
    // Start from 5 % intensity of the bulk speed and a mixing length of 0.1 δ.
    let k0: f64 = 1.5 * (0.05 * 18.0 * u_tau).powi(2);
    let turbulence = KEpsilonParams {
        initial_k: k0,
        initial_epsilon: 0.09f64.powf(0.75) * k0.powf(1.5) / (0.1 * HALF_HEIGHT),
        ..KEpsilonParams::default()
    };
    let params = PorousReactingParams {
        n_outer_correctors: 1,
        porous_resistance: false,
        turbulence: TurbulenceModel::KEpsilon(turbulence),
        ..PorousReactingParams::default()
    };
    let mut solver = PorousReactingSolver::new(
        mesh,
        mixture,
        InitialGas {
            pressure: p0,
            temperature: t0,
            velocity: Vec3::new(18.0 * u_tau, 0.0, 0.0),
            mass_fractions: vec![1.0],
        },
        vec![("wall", GasBoundary::Wall { temperature: None })],
        params,
        0.01,
    )
    .unwrap();
    let n = solver.mesh().n_cells();
    let force = rho * u_tau * u_tau / HALF_HEIGHT;
    let exchange = Exchange {
        momentum_explicit: vec![Vec3::new(force, 0.0, 0.0); n],
        ..Exchange::default()
    };
    let dt = 0.05 * HALF_HEIGHT / u_tau;
    let mut previous = 0.0;
    let mut steady = false;
    for _ in 0..3000 {
        solver.advance(dt, &exchange).unwrap();
        let u_centre = solver.state().velocity[n - 1].x;
        if ((u_centre - previous) / u_centre).abs() < 1e-9 {
            steady = true;
            break;
        }
        previous = u_centre;
    }
    assert!(steady, "no steady state");
    let kappa = 0.41;
    let e = 9.8;
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for c in 0..n {
        let y = solver.mesh().cell_centres()[c].y;
        let y_plus = y * u_tau / nu;
        let u_plus = solver.state().velocity[c].x / u_tau;
        let log_law = (e * y_plus).ln() / kappa;
        println!("y+ {y_plus:7.1}  u+ {u_plus:6.3}  log law {log_law:6.3}");
        if (30.0..=0.3 * RE_TAU).contains(&y_plus) {
            worst = worst.max((u_plus - log_law).abs() / log_law);
            checked += 1;
        }
    }
    println!("largest relative departure from the log law: {worst:.4}");
    assert!(checked >= 3, "too few cells in the log region");
    assert!(worst < 0.05, "log law missed by {worst}");
}
