//! # xdem-app
//!
//! Support for running cases: what every bundled example of xdem uses, and what a user building
//! a case of their own needs around the solvers. It is a crate of its own so that a crate
//! depending on `xdem` (or its solver crates) for the physics builds no command-line parser,
//! progress bar or plotting stack; the analysis of results (the raceway cavity) lives in
//! `xdem::analysis`.
//!
//! | module | what it does |
//! |---|---|
//! | [`options`] | the shared command line on clap ([`RunArgs`]: `--end-time`, `--output`, `--output-interval`, `--threads`, `--quick`, `--checkpoint-interval`, `--restart`, `--help`), flattened into each case's own parser; the case's defaults from a [`CaseSpec`] |
//! | [`progress`] | a progress bar with simulated time, wall time and ETA (stderr, terminals only) and an end-of-run [`RunSummary`] |
//! | [`schedule`] | output and checkpoint times: every interval, or at listed times, robust to rounding and restarts |
//! | [`frame`] | per-particle output gathered from the DEM and the conversion model (matched by id) |
//! | [`vtk`] | ParaView output: particles as point polydata (`.vtp`), the gas through [`xdem_cfd::vtk`] (`.vtu`), one `.pvd` collection per series |
//! | [`csv`] | time series as CSV, one row per output time, flushed as it goes |
//! | [`plot`] | PNG line plots (plotters, labelled with a built-in bitmap font: no system fonts needed) |
//! | [`checkpoint`] | checkpoints of a coupled run with the porous gas (every part's section plus the run progress), written atomically, and their restoration |
//!
//! Every file is written to a temporary name in the same folder and renamed into place, so a run
//! that fails or is killed never leaves a half-written file behind and never loses what was
//! written before ([`atomic_write`]).
//!
//! A minimal case loop:
//!
//! ```no_run
//! use clap::Parser;
//! use xdem_app::{CaseSpec, Progress, RunArgs};
//!
//! /// The case's command line: the shared options and its own.
//! #[derive(Parser)]
//! struct Cli {
//!     #[command(flatten)]
//!     run: RunArgs,
//!     /// Time step of the case (s).
//!     #[arg(long, value_name = "SECONDS", value_parser = xdem_app::options::positive_seconds)]
//!     dt: Option<f64>,
//! }
//!
//! const CASE: CaseSpec = CaseSpec {
//!     name: "my_case",
//!     about: "A bed of my own.",
//!     end_time: 10.0,
//!     quick_end_time: 1.0,
//!     output_interval: 1.0,
//!     quick_output_interval: 0.1,
//!     default_output: Some("output/my_case"),
//!     default_threads: None,
//! };
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let cli: Cli = CASE.parse_or_exit();
//! let options = cli.run.resolve(&CASE);
//! let pool = options.thread_pool()?;
//! let mut progress = Progress::new(CASE.name, 0.0, options.end_time);
//! let (mut time, dt) = (0.0, cli.dt.unwrap_or(0.01));
//! pool.install(|| {
//!     while time < options.end_time {
//!         time += dt; // advance the solvers here
//!         progress.step(time);
//!     }
//! });
//! println!("{}", progress.finish());
//! # Ok(())
//! # }
//! ```

pub mod checkpoint;
pub mod csv;
mod error;
mod files;
pub mod frame;
pub mod options;
pub mod plot;
pub mod progress;
pub mod schedule;
pub mod vtk;

pub use error::RunError;
pub use files::atomic_write;
pub use frame::ParticleFrame;
pub use options::{CaseSpec, OptionError, RunArgs, RunOptions};
pub use progress::{Progress, RunSummary};
pub use schedule::OutputSchedule;
