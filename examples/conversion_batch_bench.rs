//! Benchmark of the resolved particle model: 100,000 coke particles × 10 radial cells stepped
//! as one batch (xdem-conversion, paper Eqs 1–12).
//!
//! Every particle (d = 20 mm as in the paper's bed, Table 1 coke: 1050 kg/m³, porosity 0.2,
//! inner surface 1e6 m²/m³ — an assumption) is heating up and burning in its own surroundings:
//! air diluted with CO₂ at 900–1300 K, α from Nu = 2–5, Sh = 2–5 with Stefan correction,
//! radiation to 1000 K, a small contact heat. Species O₂, N₂, CO, CO₂; reactions C + ½O₂ → CO and
//! C + CO₂ → 2CO (defaults of `CharKineticsParams`). Δt = 0.1 s (a typical coupling step).
//! One warm-up step, then `--steps` timed steps.
//!
//! ```text
//! cargo run --release --example conversion_batch_bench -- --threads 2
//! ```
//! Options: `--threads N` (default 1), `--particles N` (100000), `--steps N` (5).
//! The last line is `particle_steps_per_s=VALUE`.

use std::time::Instant;
use xdem::conversion::{
    CharKinetics, CharKineticsParams, ConversionModel, ConversionParams, MassTransfer,
    ParticleInit, ParticleOutputs, Surroundings,
};
use xdem::core::{GasMixture, Species};

const PRESSURE: f64 = 101_325.0;

/// Benchmark of the resolved particle model: a batch of coke particles stepped together.
#[derive(clap::Parser)]
#[command(name = "conversion_batch_bench")]
struct Cli {
    /// Rayon threads
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = xdem_app::options::at_least_one)]
    threads: usize,
    /// Particles in the batch
    #[arg(long, value_name = "N", default_value_t = 100_000)]
    particles: usize,
    /// Timed steps after the warm-up step
    #[arg(long, value_name = "N", default_value_t = 5)]
    steps: usize,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let Cli {
        threads,
        particles,
        steps,
    } = clap::Parser::parse();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;

    let params = ConversionParams {
        cells: 10,
        species: vec![Species::O2, Species::N2, Species::CO, Species::CO2],
        ..ConversionParams::default()
    };
    let mixture = GasMixture::new(&params.species)?;
    let kinetics = CharKinetics::new(
        &CharKineticsParams {
            steam_gasification: None,
            drying: None,
            ..Default::default()
        },
        &mixture,
        &params.solid_phases,
    )?;
    let model = ConversionModel::new(params, kinetics)?;
    let air = mixture.mass_fractions_of(&[(Species::O2, 0.233), (Species::N2, 0.767)])?;

    let mut states = model.new_states();
    let mut surroundings = Vec::with_capacity(particles);
    let diameter = 0.02;
    for k in 0..particles {
        // Deterministic spread of conditions over the batch.
        let f = ((k as f64) * 0.618_033_988_75).fract();
        model.add_particle(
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
        )?;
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
        s.contact_heat = 0.05 * (f - 0.5);
        surroundings.push(s);
    }
    let mut outputs = vec![ParticleOutputs::default(); particles];
    let dt = 0.1;

    pool.install(|| model.step(&mut states, &surroundings, dt, &mut outputs))?;
    let start = Instant::now();
    for _ in 0..steps {
        pool.install(|| model.step(&mut states, &surroundings, dt, &mut outputs))?;
    }
    let seconds = start.elapsed().as_secs_f64();

    let iterations: u64 = outputs.iter().map(|o| o.iterations as u64).sum();
    let substeps: u64 = outputs.iter().map(|o| o.substeps as u64).sum();
    let mean_t: f64 = outputs.iter().map(|o| o.mean_temperature).sum::<f64>() / particles as f64;
    println!(
        "particles={particles} cells=10 threads={threads} steps={steps} seconds={seconds:.3} \
         last-step iterations/particle={:.2} substeps/particle={:.2} mean T={mean_t:.1} K",
        iterations as f64 / particles as f64,
        substeps as f64 / particles as f64
    );
    println!(
        "particle_steps_per_s={:.1}",
        (particles * steps) as f64 / seconds
    );
    Ok(())
}
