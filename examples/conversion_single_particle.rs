//! The paper's Fig. 5 case: char spheres of 10 mm and 15 mm diameter exposed to 773 K,
//! converted with the resolved particle model (xdem-conversion, paper Eqs 1–12).
//!
//! The paper compares its prediction with measurements of Schäffer & Wyrsch that were not
//! available to us (validation-data §8: not found), so this example reports the model's own
//! prediction only. Conditions the paper does not give are **assumptions**, stated here:
//! - the particles start at 300 K in air (Y_O2 = 0.233) at 773 K and 1 atm, stagnant
//!   (Nu = Sh = 2, Stefan correction on), radiation exchange with surroundings at 773 K;
//! - char = carbon of the paper's Table 1 coke: apparent density 1050 kg/m³, porosity 0.2,
//!   tortuosity 1; initial specific inner surface 1e6 m²/m³;
//! - kinetics: C + ½O₂ → CO with the cited defaults of [`CharKineticsParams`] (Boudouard on;
//!   no steam, no moisture);
//! - 20 radial cells, Δt = 1 s.
//!
//! Writes `conversion_single_particle.csv` (time, mass fraction and equivalent radius of both
//! particles, [`ParticleOutputs::equivalent_radius`], one row per output interval, written as
//! the run goes) and `conversion_single_particle.png` (upper panel: mass fraction, lower panel:
//! radius over initial radius, both against time) into the output directory (default
//! `output/conversion_single_particle`).
//!
//! ```text
//! cargo run --release --example conversion_single_particle -- --end-time 3000 --output out
//! ```
//! Options (see `--help`): `--end-time` (default 3000 s; `--quick` 600 s), `--output`,
//! `--output-interval` (default 1 s = every step), `--threads`, `--checkpoint-interval
//! SECONDS` (the particle states in `OUTPUT/checkpoint.xdem`), `--restart FILE` (continue from
//! a checkpoint, bit for bit; the CSV keeps its rows up to the checkpoint's time).
//! The last line is `mass_fraction_10mm=VALUE mass_fraction_15mm=VALUE`.

use xdem::conversion::{
    CharKinetics, CharKineticsParams, ConversionModel, ConversionParams, MassTransfer,
    ParticleInit, ParticleOutputs, Surroundings,
};
use xdem::core::checkpoint::Checkpoint;
use xdem::core::{GasMixture, RunFailure, RunProgress, Species};
use xdem_app::csv::CsvSeries;
use xdem_app::plot::{LinePlot, write_png};
use xdem_app::{CaseSpec, Progress, RunArgs, RunOptions};

const PRESSURE: f64 = 101_325.0;
const GAS_TEMPERATURE: f64 = 773.0;

const CASE: CaseSpec = CaseSpec {
    name: "conversion_single_particle",
    about: "The paper's Fig. 5 case: char spheres of 10 mm and 15 mm at 773 K in air, converted \
            with the resolved particle model; writes the mass fraction and radius against time.",
    end_time: 3000.0,
    quick_end_time: 600.0,
    output_interval: 1.0,
    quick_output_interval: 1.0,
    default_output: Some("output/conversion_single_particle"),
    default_threads: None,
};

/// The command line: the shared options only.
#[derive(clap::Parser)]
struct Cli {
    #[command(flatten)]
    run: RunArgs,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let options = CASE.parse_or_exit::<Cli>().run.resolve(&CASE);
    let end_time = options.end_time;
    let output = options
        .output
        .clone()
        .unwrap_or_else(|| "output/conversion_single_particle".into());
    let pool = options.thread_pool()?;
    pool.install(|| run(&options, end_time, &output))
        .map_err(|e| e as Box<dyn std::error::Error>)
}

fn run(
    options: &RunOptions,
    end_time: f64,
    output: &std::path::Path,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let params = ConversionParams {
        cells: 20,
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
    let mut model = ConversionModel::new(params, kinetics)?;
    let air = mixture.mass_fractions_of(&[(Species::O2, 0.233), (Species::N2, 0.767)])?;

    let diameters = [0.010, 0.015];
    let mut states = model.new_states();
    let mut surroundings = Vec::new();
    for (id, &d) in diameters.iter().enumerate() {
        model.add_particle(
            &mut states,
            &ParticleInit {
                id: id as u64,
                radius: 0.5 * d,
                temperature: 300.0,
                pressure: PRESSURE,
                porosity: 0.2,
                solid_density: vec![1050.0],
                gas_mass_fractions: air.clone(),
                inner_surface: 1e6,
            },
        )?;
        let mut s = Surroundings::quiescent(GAS_TEMPERATURE, PRESSURE, &air);
        s.heat_transfer_coefficient = 2.0 * mixture.thermal_conductivity(GAS_TEMPERATURE, &air) / d;
        s.mass_transfer = MassTransfer::Sherwood {
            sherwood: 2.0,
            stefan_correction: true,
        };
        surroundings.push(s);
    }

    let dt = 1.0;
    let steps = (end_time / dt).ceil() as usize;
    let columns = [
        "time_s",
        "mass_fraction_10mm",
        "radius_10mm_m",
        "mass_fraction_15mm",
        "radius_15mm_m",
    ];
    let csv_path = output.join("conversion_single_particle.csv");
    let checkpoint_path = output.join("checkpoint.xdem");
    // A restart continues the saved particle states (all radial fields, radius) and progress;
    // the CSV keeps its rows up to the checkpoint's time.
    let mut run = RunProgress::default();
    let (mut csv, mut rows) = if let Some(restart) = &options.restart {
        let saved = Checkpoint::read(restart)?;
        (model, states) = ConversionModel::from_checkpoint(&saved)?;
        run = RunProgress::load(&saved)?;
        println!(
            "restarting from {} at t = {} s",
            restart.display(),
            run.time
        );
        let csv = CsvSeries::resume(&csv_path, &columns, run.time)?;
        (csv, read_rows(&csv_path)?)
    } else {
        let mut csv = CsvSeries::create(&csv_path, &columns)?;
        let first = [0.0, 1.0, 0.5 * diameters[0], 1.0, 0.5 * diameters[1]];
        csv.push(&first)?;
        (csv, vec![first])
    };
    let mut outputs: Vec<ParticleOutputs> = (0..states.len())
        .map(|p| model.snapshot(&states, p))
        .collect();
    let mut progress = Progress::new(CASE.name, run.time, end_time);
    let mut next_output = options.output_interval;
    while next_output <= run.time + 0.5 * dt {
        next_output += options.output_interval;
    }
    let mut next_checkpoint = options.checkpoint_interval.map(|interval| {
        let mut at = interval;
        while at <= run.time + 0.5 * dt {
            at += interval;
        }
        at
    });
    for step in run.step as usize + 1..=steps {
        let h = dt.min(end_time - (step - 1) as f64 * dt);
        // Nu = 2 follows the shrinking diameter (Sh = 2 is applied inside the model).
        for (s, &r) in surroundings.iter_mut().zip(&states.radius) {
            s.heat_transfer_coefficient =
                2.0 * mixture.thermal_conductivity(GAS_TEMPERATURE, &air) / (2.0 * r);
        }
        if let Err(error) = model.step(&mut states, &surroundings, h, &mut outputs) {
            let saved = (run.checkpoints_written > 0).then(|| (checkpoint_path.clone(), run.time));
            return Err(Box::new(RunFailure {
                error,
                time: run.time,
                saved,
            }));
        }
        let time = (step - 1) as f64 * dt + h;
        run.advance(time);
        progress.step(time);
        // Output times are hit within half a step; the last step is always written.
        if time >= next_output - 0.5 * dt || step == steps {
            let row = [
                time,
                outputs[0].mass_fraction,
                outputs[0].equivalent_radius,
                outputs[1].mass_fraction,
                outputs[1].equivalent_radius,
            ];
            csv.push(&row)?;
            rows.push(row);
            while next_output <= time + 0.5 * dt {
                next_output += options.output_interval;
            }
        }
        if let Some(at) = next_checkpoint.as_mut()
            && time >= *at - 0.5 * dt
        {
            run.checkpoints_written += 1;
            let mut checkpoint = Checkpoint::new();
            checkpoint.set_metadata("program", CASE.name);
            run.save(&mut checkpoint)?;
            model.save_checkpoint(&states, &mut checkpoint)?;
            // Temporary file, flush, rename: a kill leaves the previous checkpoint or this one.
            checkpoint.write_atomic(&checkpoint_path)?;
            *at += options.checkpoint_interval.unwrap_or(f64::INFINITY);
        }
    }

    let png_path = output.join("conversion_single_particle.png");
    plot(&png_path, &rows, end_time, &diameters)?;
    progress.note("csv", csv_path.display().to_string());
    progress.note("plot", png_path.display().to_string());
    progress.note(
        "final mass fractions (10 mm, 15 mm)",
        format!(
            "{:.6}, {:.6}",
            outputs[0].mass_fraction, outputs[1].mass_fraction
        ),
    );
    println!("{}", progress.finish());
    println!("wrote {} and {}", csv_path.display(), png_path.display());
    println!(
        "mass_fraction_10mm={:.6} mass_fraction_15mm={:.6}",
        outputs[0].mass_fraction, outputs[1].mass_fraction
    );
    Ok(())
}

/// The rows of the CSV written so far (a restarted run plots the whole history).
fn read_rows(
    path: &std::path::Path,
) -> Result<Vec<[f64; 5]>, Box<dyn std::error::Error + Send + Sync>> {
    let text = std::fs::read_to_string(path)?;
    let mut rows = Vec::new();
    for line in text.lines().skip(1) {
        let mut row = [0.0; 5];
        for (value, cell) in row.iter_mut().zip(line.split(',')) {
            *value = cell.parse()?;
        }
        rows.push(row);
    }
    Ok(rows)
}

/// Two panels: mass fraction (top) and R/R₀ (bottom) against time, both on [0, 1.05] ×
/// [0, end time].
fn plot(
    path: &std::path::Path,
    rows: &[[f64; 5]],
    end_time: f64,
    diameters: &[f64; 2],
) -> Result<(), xdem_app::RunError> {
    let curve = |column: usize, scale: f64| -> Vec<(f64, f64)> {
        rows.iter().map(|r| (r[0], r[column] / scale)).collect()
    };
    let labels = diameters.map(|d| format!("d0 = {} mm", d * 1e3));
    let mass = LinePlot::new("particle mass / initial mass", "time (s)", "m / m0")
        .line(&labels[0], curve(1, 1.0))
        .line(&labels[1], curve(3, 1.0))
        .x_range(0.0, end_time)
        .y_range(0.0, 1.05);
    let radius = LinePlot::new("equivalent radius / initial radius", "time (s)", "R / R0")
        .line(&labels[0], curve(2, 0.5 * diameters[0]))
        .line(&labels[1], curve(4, 0.5 * diameters[1]))
        .x_range(0.0, end_time)
        .y_range(0.0, 1.05);
    write_png(path, &[mass, radius], 900, 900)?;
    Ok(())
}
