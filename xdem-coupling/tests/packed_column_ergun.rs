//! A packed column of 2,000 fixed spheres (simple cubic, 10 × 10 × 20, d = 5 mm) in the
//! compressible porous gas solver of xdem-cfd with its own Ergun resistance switched off: the
//! whole resistance comes from the particles through the coupling (void fraction by the divided
//! method, drag sampled at the particles with the per-particle Ergun law, β handed back to the gas
//! implicitly). The simulated steady pressure gradient matches Ergun's equation at the bed
//! porosity within 5 % over superficial velocities from Re = 1 to 300, and the drag impulses
//! balance to round-off.

mod common;
use std::sync::Arc;
use xdem_cfd::fluid::FluidSolver;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::reacting::{GasBoundary, InitialGas, PorousReactingParams, PorousReactingSolver};
use xdem_conversion::{ConversionModel, ConversionParams, NoReactions};
use xdem_core::{GasMixture, Species, Vec3};
use xdem_coupling::drag::Ergun;
use xdem_coupling::heat_transfer::RanzMarshall;
use xdem_coupling::{CoupledWorld, CouplingParams};
use xdem_dynamics::HertzMindlin;

const D: f64 = 5e-3;
const SIDE: usize = 10;
const LAYERS: usize = 20;
const PRESSURE: f64 = 1.0e5;

fn column(
    interstitial: f64,
) -> CoupledWorld<HertzMindlin, Ergun, RanzMarshall, NoReactions, PorousReactingSolver> {
    let mesh = Arc::new(
        BoxMesh::column(2, LAYERS as f64 * D, [SIDE as f64 * D; 2], LAYERS)
            .unwrap()
            .build()
            .unwrap(),
    );
    let species = [Species::O2, Species::N2];
    let y = vec![0.23, 0.77];
    let gas = PorousReactingSolver::new(
        mesh,
        GasMixture::new(&species).unwrap(),
        InitialGas {
            pressure: PRESSURE,
            temperature: 300.0,
            velocity: Vec3::new(0.0, 0.0, interstitial),
            mass_fractions: y.clone(),
        },
        vec![
            (
                "inlet",
                GasBoundary::VelocityInlet {
                    velocity: Vec3::new(0.0, 0.0, interstitial),
                    temperature: 300.0,
                    mass_fractions: y,
                },
            ),
            ("outlet", GasBoundary::PressureOutlet { pressure: PRESSURE }),
        ],
        PorousReactingParams {
            n_outer_correctors: 2,
            porous_resistance: false, // all resistance from the particles
            ..PorousReactingParams::default()
        },
        D,
    )
    .unwrap();
    let dem = common::fixed_cubic_bed(SIDE, LAYERS, D);
    let conversion = ConversionModel::new(
        ConversionParams {
            species: species.to_vec(),
            ..ConversionParams::default()
        },
        NoReactions,
    )
    .unwrap();
    let states = conversion.new_states();
    let params = CouplingParams {
        fluid_dt: 1.0, // replaced per case below
        contact_heat: false,
        ..CouplingParams::default()
    };
    CoupledWorld::builder(
        dem,
        gas,
        xdem_coupling::CouplingModels {
            conversion,
            drag: Ergun,
            heat_transfer: RanzMarshall::default(),
        },
        params,
    )
    .static_bed()
    .without_conversion()
    .with_conversion_states(states)
    .and_then(|b| b.build())
    .unwrap()
}

#[test]
fn pressure_drop_matches_ergun() {
    // Simple cubic packing: 1 − π/6 (the spheres are 1e-9 smaller than the pitch, so they touch
    // without overlapping).
    let porosity = 1.0 - std::f64::consts::PI / 6.0 * (1.0 - 1e-9f64).powi(3);
    let mixture = GasMixture::new(&[Species::O2, Species::N2]).unwrap();
    let y = [0.23, 0.77];
    let rho_inlet = mixture.density(PRESSURE, 300.0, &y);
    let mu = mixture.viscosity(300.0, &y);
    for reynolds in [1.0, 10.0, 100.0, 300.0] {
        let superficial = reynolds * mu / (rho_inlet * D);
        let interstitial = superficial / porosity;
        let mut world = column(interstitial);
        assert_eq!(world.dem.particles.len(), 2000);
        let field = world.void_fraction();
        for &e in &field.gas_volume_fraction {
            assert!((e - porosity).abs() < 1e-12, "ε_f = {e}");
        }
        world.params.fluid_dt = 2.0 * D / interstitial;
        let mut previous = f64::NAN;
        let mut converged = false;
        for _ in 0..400 {
            let report = world.step().unwrap();
            assert!(
                report.ledger.momentum_imbalance() < 1e-12,
                "{}",
                report.ledger
            );
            let p = world.fluid.state().pressure;
            let drop = p[0] - p[LAYERS - 1];
            if ((drop - previous) / drop).abs() < 1e-9 {
                converged = true;
                break;
            }
            previous = drop;
        }
        assert!(converged, "Re = {reynolds}: no steady state");
        let solver = &world.fluid;
        let p = solver.state().pressure;
        let centres = solver.mesh().cell_centres();
        let gradient = (p[0] - p[LAYERS - 1]) / (centres[LAYERS - 1].z - centres[0].z);
        let n = LAYERS as f64;
        let rho = solver.state().density.iter().sum::<f64>() / n;
        let mu_mean = solver.state().viscosity.iter().sum::<f64>() / n;
        let area = (SIDE as f64 * D).powi(2);
        let inlet = solver.mesh().patches()[solver.mesh().patch_index("inlet").unwrap()].start;
        let mass_flux = -solver.flux()[inlet] / area;
        let solid = 1.0 - porosity;
        let ergun = 150.0 * mu_mean * solid * solid * mass_flux / (rho * porosity.powi(3) * D * D)
            + 1.75 * solid * mass_flux * mass_flux / (rho * porosity.powi(3) * D);
        let error = (gradient - ergun).abs() / ergun;
        println!(
            "Re = {reynolds}: U = {superficial:.4} m/s, dp/dz = {gradient:.6e} Pa/m, Ergun {ergun:.6e} Pa/m, error {:.3} %",
            100.0 * error
        );
        assert!(error < 0.05, "Re = {reynolds}: error {error}");
    }
}

#[test]
fn same_bits_on_one_and_two_threads() {
    let run = |threads: usize| -> (Vec<f64>, Vec<f64>) {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut world = column(0.2);
            world.params.fluid_dt = 0.05;
            for _ in 0..5 {
                world.step().unwrap();
            }
            (
                world.fluid.state().pressure.to_vec(),
                world.void_fraction().solid_volume.clone(),
            )
        })
    };
    let (p1, s1) = run(1);
    let (p2, s2) = run(2);
    assert!(p1.iter().zip(&p2).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(s1.iter().zip(&s2).all(|(a, b)| a.to_bits() == b.to_bits()));
}
