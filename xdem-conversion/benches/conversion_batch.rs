//! A conversion batch step: 2,000 char particles × 10 radial cells in air at 900–1300 K, one
//! coupling step of 0.1 s each (C + ½O₂ → CO and Boudouard), on the current rayon pool:
//! `cargo bench -p xdem-conversion --bench conversion_batch`. The example
//! `conversion_batch_bench` (100,000 particles) gives the headline figure.

// criterion_group! defines an undocumented public `benches` function.
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use xdem_conversion::{
    CharKinetics, CharKineticsParams, ConversionModel, ConversionParams, MassTransfer,
    ParticleInit, ParticleOutputs, Surroundings,
};
use xdem_core::{GasMixture, Species};

const PRESSURE: f64 = 101_325.0;

fn conversion_batch(c: &mut Criterion) {
    let params = ConversionParams {
        cells: 10,
        species: vec![Species::O2, Species::N2, Species::CO, Species::CO2],
        ..ConversionParams::default()
    };
    let mixture = GasMixture::new(&params.species).expect("known species");
    let kinetics = CharKinetics::new(
        &CharKineticsParams::default(),
        &mixture,
        &params.solid_phases,
    )
    .expect("the default kinetics fit the default model");
    let model = ConversionModel::new(params, kinetics).expect("a valid model");
    let air = mixture
        .mass_fractions_of(&[(Species::O2, 0.233), (Species::N2, 0.767)])
        .expect("air");
    let particles = 2_000;
    let diameter = 0.02;
    let mut states = model.new_states();
    let mut surroundings = Vec::with_capacity(particles);
    for k in 0..particles {
        // A deterministic spread of conditions over the batch.
        let f = ((k as f64) * 0.618_033_988_75).fract();
        model
            .add_particle(
                &mut states,
                &ParticleInit {
                    id: k as u64,
                    radius: 0.5 * diameter,
                    temperature: 600.0 + 300.0 * f,
                    pressure: PRESSURE,
                    porosity: 0.2,
                    solid_density: vec![1050.0],
                    gas_mass_fractions: air.clone(),
                    inner_surface: 1e6,
                },
            )
            .expect("a valid particle");
        let t_gas = 900.0 + 400.0 * f;
        let co2 = 0.1 * f;
        let y = [0.233 * (1.0 - co2), 0.767 * (1.0 - co2), 0.0, co2];
        let mut s = Surroundings::quiescent(t_gas, PRESSURE, &y);
        s.heat_transfer_coefficient =
            (2.0 + 3.0 * f) * mixture.thermal_conductivity(t_gas, &y) / diameter;
        s.mass_transfer = MassTransfer::Sherwood {
            sherwood: 2.0 + 3.0 * f,
            stefan_correction: true,
        };
        s.radiation_temperature = 1000.0;
        surroundings.push(s);
    }
    let mut outputs = vec![ParticleOutputs::default(); particles];
    let start = states.clone();
    c.bench_function("conversion_batch_2000x10_dt0.1", |b| {
        b.iter(|| {
            states.clone_from(&start);
            model
                .step(&mut states, &surroundings, 0.1, &mut outputs)
                .expect("the step converges");
            black_box(&outputs);
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = conversion_batch
}
criterion_main!(benches);
