//! Heat between particles through the coupled world, in vacuum (gas off) on a static bed's fixed
//! contact list:
//! - two touching spheres at different temperatures exchange heat at the Batchelor–O'Brien
//!   contact conductance H = 2 k a, their temperature difference decays as the lumped solution
//!   exp(−2 H t / C), and the total energy is conserved;
//! - a simple-cubic packed column in vacuum follows Fourier's law with the bed's effective
//!   conductivity k_eff = H / d: the slowest cosine mode decays at k_eff π² / (ρc L²).

mod common;

use common::{heat_capacity, heat_content, static_vacuum_bed};
use xdem_core::Vec3;

const RADIUS: f64 = 5e-3;

#[test]
fn two_particles_exchange_heat_at_the_contact_conductance_rate() {
    let overlap = 1e-2 * RADIUS;
    let distance = 2.0 * RADIUS - overlap;
    let centres = [Vec3::zeros(), Vec3::new(0.0, 0.0, distance)];
    let (t1, t2) = (900.0, 600.0);
    // Batchelor–O'Brien by hand: a from the intersection circle of equal spheres.
    let a = (RADIUS * RADIUS - 0.25 * distance * distance).sqrt();
    let probe = static_vacuum_bed(&centres, RADIUS, &[t1, t2], 1.0, 1);
    let k = probe.conversion.params().solid_phases[0].thermal_conductivity;
    let conductance = 2.0 * k * a;
    let capacity = heat_capacity(&probe, 0);
    let tau = capacity / (2.0 * conductance);
    let steps = 100;
    let dt = tau / steps as f64;
    let mut world = static_vacuum_bed(&centres, RADIUS, &[t1, t2], dt, 1);
    assert_eq!(world.fixed_pairs.len(), 1);
    let e0 = heat_content(&world);
    let mut exchanged = 0.0;
    for step in 0..steps {
        let report = world.step().unwrap();
        let ledger = report.ledger;
        assert_eq!(ledger.contact_heat_sum, 0.0);
        if step == 0 {
            // First step: the rate is H (T2 − T1) from the initial surface temperatures.
            let rate = 0.5 * ledger.contact_heat_scale / dt;
            assert!(
                (rate - conductance * (t1 - t2)).abs() < 1e-12 * rate,
                "{rate}"
            );
        }
        assert!(ledger.particle_energy_imbalance() < 1e-6, "{ledger}");
        exchanged += 0.5 * ledger.contact_heat_scale;
    }
    let mean = |p: usize| {
        world
            .conversion
            .snapshot(&world.conversion_states, p)
            .mean_temperature
    };
    let difference = mean(0) - mean(1);
    let expected = (t1 - t2) * (-1.0f64).exp();
    let error = (difference - expected).abs() / expected;
    let drift = (heat_content(&world) - e0).abs() / exchanged;
    println!(
        "H = {conductance:.4e} W/K, tau = {tau:.1} s: ΔT(τ) = {difference:.4} K, lumped {expected:.4} K, \
         error {:.3} %, energy drift {drift:.1e} of {exchanged:.3e} J exchanged",
        100.0 * error
    );
    assert!(error < 0.02, "error {error}");
    assert!(drift < 1e-6, "energy drift {drift}");
}

#[test]
fn packed_column_in_vacuum_follows_fourier_with_the_bed_conductivity() {
    let overlap = 1e-3 * RADIUS;
    let pitch = 2.0 * RADIUS - overlap;
    let (side, layers) = (3usize, 20usize);
    let mut centres = Vec::new();
    for l in 0..layers {
        for j in 0..side {
            for i in 0..side {
                centres.push(Vec3::new(
                    i as f64 * pitch,
                    j as f64 * pitch,
                    l as f64 * pitch,
                ));
            }
        }
    }
    let length = layers as f64 * pitch;
    // Slowest mode of an insulated column: cos(π z / L), z measured from the bottom face.
    let mode = |z: f64| (std::f64::consts::PI * (z + 0.5 * pitch) / length).cos();
    let temperatures: Vec<f64> = centres.iter().map(|c| 700.0 + 100.0 * mode(c.z)).collect();
    let probe = static_vacuum_bed(&centres, RADIUS, &temperatures, 1.0, 4);
    let a = (RADIUS * RADIUS - 0.25 * pitch * pitch).sqrt();
    let k = probe.conversion.params().solid_phases[0].thermal_conductivity;
    let conductance = 2.0 * k * a;
    // Simple cubic cell: one contact per pitch² of cross-section, one particle per pitch³.
    let k_eff = conductance / pitch;
    let rho_c = heat_capacity(&probe, 0) / pitch.powi(3);
    let decay_time = rho_c * length * length / (k_eff * std::f64::consts::PI.powi(2));
    let steps = 50;
    let dt = 0.5 * decay_time / steps as f64;
    let mut world = static_vacuum_bed(&centres, RADIUS, &temperatures, dt, 4);
    // 3×3 per layer: 12 in-layer and 9 between layers, per layer.
    assert_eq!(world.fixed_pairs.len(), layers * 12 + (layers - 1) * 9);
    let amplitude = |w: &common::StaticWorld| -> f64 {
        // Projection of the mean temperatures on the mode.
        let mut num = 0.0;
        let mut den = 0.0;
        for (p, c) in centres.iter().enumerate() {
            let t = w
                .conversion
                .snapshot(&w.conversion_states, p)
                .mean_temperature;
            num += (t - 700.0) * mode(c.z);
            den += mode(c.z) * mode(c.z);
        }
        num / den
    };
    let a0 = amplitude(&world);
    let e0 = heat_content(&world);
    for _ in 0..steps {
        world.step().unwrap();
    }
    let ratio = amplitude(&world) / a0;
    let expected = (-0.5f64).exp();
    let error = (ratio - expected).abs() / expected;
    let drift = (heat_content(&world) - e0).abs() / e0;
    println!(
        "k_eff = {k_eff:.4e} W/(m K), decay time {decay_time:.1} s: amplitude ratio {ratio:.5}, \
         Fourier {expected:.5}, error {:.3} %, relative energy drift {drift:.1e}",
        100.0 * error
    );
    assert!(error < 0.02, "error {error}");
    assert!(drift < 1e-9, "energy drift {drift}");
}
