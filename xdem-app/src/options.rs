//! The command line every case shares, on clap with derived options.
//!
//! | option | meaning |
//! |---|---|
//! | `--end-time SECONDS` | simulated time to stop at (default: the case's; with `--quick`, the quick variant's) |
//! | `--output DIR` | folder for VTK, CSV and PNG output (default: the case's, or none) |
//! | `--output-interval SECONDS` | simulated time between outputs |
//! | `--threads N` | size of the rayon pool the run is installed in (results do not depend on it) |
//! | `--quick` | the case's reduced variant, finishing in about a minute |
//! | `--checkpoint-interval SECONDS` | simulated time between checkpoints |
//! | `--restart FILE` | continue from a checkpoint file |
//! | `--help` | the usage text |
//!
//! A case `#[command(flatten)]`s [`RunArgs`] into its own `#[derive(Parser)]` struct with its
//! extra options, and parses it through [`CaseSpec::parse_or_exit`], which writes the case's
//! defaults into the help. Values may be given as `--end-time 10` or `--end-time=10`; a value
//! that is not a number, not finite or out of range is refused by clap with the option and the
//! value named, and the reason an [`OptionError`].
//!
//! ```
//! use clap::Parser;
//! use xdem_app::{CaseSpec, RunArgs};
//!
//! #[derive(Debug, Parser)]
//! struct Cli {
//!     #[command(flatten)]
//!     run: RunArgs,
//!     /// Steps to settle first.
//!     #[arg(long, value_name = "N")]
//!     settle_steps: Option<u64>,
//! }
//!
//! const CASE: CaseSpec = CaseSpec {
//!     name: "my_case",
//!     about: "A bed of my own.",
//!     end_time: 10.0,
//!     quick_end_time: 1.0,
//!     output_interval: 1.0,
//!     quick_output_interval: 0.1,
//!     default_output: None,
//!     default_threads: Some(1),
//! };
//!
//! let cli: Cli = CASE.try_parse_from(["my_case", "--quick", "--settle-steps", "7"]).unwrap();
//! let options = cli.run.resolve(&CASE);
//! assert_eq!((options.end_time, options.output_interval), (1.0, 0.1));
//! assert_eq!(cli.settle_steps, Some(7));
//! let error = CASE.try_parse_from::<Cli, _, _>(["my_case", "--end-time", "-1"]).unwrap_err();
//! assert!(error.to_string().contains("'-1' for '--end-time <SECONDS>'"));
//! ```

use clap::{Args, CommandFactory, Parser};
use std::ffi::OsString;
use std::path::PathBuf;
use xdem_core::Real;

/// Why a value given on the command line was refused; clap names the option and the value
/// in front of it (`invalid value '0' for '--end-time <SECONDS>': …`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum OptionError {
    /// Not a number of seconds.
    #[error("expected a number of seconds, e.g. 0.5 or 1e-3")]
    NotSeconds,
    /// A number of seconds that is not finite or not > 0.
    #[error("expected a finite number of seconds > 0")]
    NotPositiveSeconds,
    /// Not a whole number.
    #[error("expected a whole number ≥ 1")]
    NotWholeNumber,
    /// A count of 0 where at least 1 is needed.
    #[error("expected at least 1")]
    Zero,
    /// An empty folder name.
    #[error("expected a folder")]
    EmptyFolder,
    /// The `--restart` file does not exist.
    #[error("no file at that path")]
    NoSuchFile,
}

/// Parses a duration in seconds that must be finite and > 0 (a clap value parser; cases use it
/// for their own time options too).
pub fn positive_seconds(text: &str) -> Result<Real, OptionError> {
    let value: Real = text.trim().parse().map_err(|_| OptionError::NotSeconds)?;
    if !value.is_finite() || value <= 0.0 {
        return Err(OptionError::NotPositiveSeconds);
    }
    Ok(value)
}

/// Parses a whole number ≥ 1 (a clap value parser: thread counts, cell counts, …).
pub fn at_least_one(text: &str) -> Result<usize, OptionError> {
    let n: usize = text
        .trim()
        .parse()
        .map_err(|_| OptionError::NotWholeNumber)?;
    if n == 0 {
        return Err(OptionError::Zero);
    }
    Ok(n)
}

fn folder(text: &str) -> Result<PathBuf, OptionError> {
    if text.is_empty() {
        return Err(OptionError::EmptyFolder);
    }
    Ok(PathBuf::from(text))
}

fn existing_file(text: &str) -> Result<PathBuf, OptionError> {
    if !std::path::Path::new(text).is_file() {
        return Err(OptionError::NoSuchFile);
    }
    Ok(PathBuf::from(text))
}

/// The options every case shares, as given on the command line (`None` = not given: the
/// case's default applies, see [`RunArgs::resolve`]). Flatten it into a case's own parser with
/// `#[command(flatten)]`.
#[derive(Debug, Clone, Default, PartialEq, Args)]
pub struct RunArgs {
    /// Simulated time to stop at (s).
    #[arg(long, value_name = "SECONDS", value_parser = positive_seconds, allow_negative_numbers = true)]
    pub end_time: Option<Real>,
    /// Output folder.
    #[arg(long, value_name = "DIR", value_parser = folder)]
    pub output: Option<PathBuf>,
    /// Simulated time between outputs (s).
    #[arg(long, value_name = "SECONDS", value_parser = positive_seconds, allow_negative_numbers = true)]
    pub output_interval: Option<Real>,
    /// Rayon threads (results do not depend on it).
    #[arg(long, value_name = "N", value_parser = at_least_one, allow_negative_numbers = true)]
    pub threads: Option<usize>,
    /// The reduced variant that finishes in about a minute.
    #[arg(long)]
    pub quick: bool,
    /// Simulated time between checkpoints (default: none).
    #[arg(long, value_name = "SECONDS", value_parser = positive_seconds, allow_negative_numbers = true)]
    pub checkpoint_interval: Option<Real>,
    /// Continue from this checkpoint.
    #[arg(long, value_name = "FILE", value_parser = existing_file)]
    pub restart: Option<PathBuf>,
}

/// What a case is and its defaults, from which the options are resolved and `--help` is
/// written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaseSpec {
    /// Name (the example's name).
    pub name: &'static str,
    /// One paragraph saying what the case runs.
    pub about: &'static str,
    /// Default end time of the full case (s).
    pub end_time: Real,
    /// Default end time with `--quick` (s).
    pub quick_end_time: Real,
    /// Default output interval of the full case (s).
    pub output_interval: Real,
    /// Default output interval with `--quick` (s).
    pub quick_output_interval: Real,
    /// Output folder when `--output` is not given; `None` = no output unless asked.
    pub default_output: Option<&'static str>,
    /// Threads when `--threads` is not given; `None` = the machine's available parallelism.
    pub default_threads: Option<usize>,
}

/// The resolved options of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// Simulated time to stop at (s), > 0.
    pub end_time: Real,
    /// Output folder, if any output is to be written.
    pub output: Option<PathBuf>,
    /// Simulated time between outputs (s), > 0.
    pub output_interval: Real,
    /// Threads of the rayon pool, ≥ 1.
    pub threads: usize,
    /// Whether the reduced variant was asked for.
    pub quick: bool,
    /// Simulated time between checkpoints (s), if checkpoints are wanted.
    pub checkpoint_interval: Option<Real>,
    /// Checkpoint to continue from.
    pub restart: Option<PathBuf>,
}

impl CaseSpec {
    /// The clap command of parser `P` (which flattens [`RunArgs`]) named after the case, with
    /// its description and the case's defaults in the help of the shared options.
    pub fn command<P: CommandFactory>(&self) -> clap::Command {
        let output = match self.default_output {
            Some(dir) => format!("Output folder (default {dir})"),
            None => "Output folder (default: no output)".to_string(),
        };
        let threads = match self.default_threads {
            Some(n) => format!("Rayon threads (default {n}; results do not depend on it)"),
            None => "Rayon threads (default: all cores; results do not depend on it)".into(),
        };
        let end_time = format!(
            "Simulated time to stop at (default {} s, quick {} s)",
            self.end_time, self.quick_end_time
        );
        let interval = format!(
            "Simulated time between outputs (default {} s, quick {} s)",
            self.output_interval, self.quick_output_interval
        );
        P::command()
            .name(self.name)
            .bin_name(self.name)
            .about(self.about)
            .mut_arg("end_time", |a| a.help(end_time))
            .mut_arg("output", |a| a.help(output))
            .mut_arg("output_interval", |a| a.help(interval))
            .mut_arg("threads", |a| a.help(threads))
    }

    /// Parses `args` (the first is the program name) into `P`; `--help` and a bad command line
    /// are errors in clap's usual shape (`error.exit()` prints them with the usual status).
    pub fn try_parse_from<P, I, T>(&self, args: I) -> Result<P, clap::Error>
    where
        P: Parser,
        I: IntoIterator<Item = T>,
        T: Into<OsString> + Clone,
    {
        let mut command = self.command::<P>();
        let matches = command.try_get_matches_from_mut(args)?;
        P::from_arg_matches(&matches).map_err(|e| e.format(&mut command))
    }

    /// Parses the process's command line into `P`; on `--help` prints the help and exits with
    /// status 0, on a bad command line prints the error to stderr and exits with status 2.
    pub fn parse_or_exit<P: Parser>(&self) -> P {
        self.try_parse_from(std::env::args_os())
            .unwrap_or_else(|e| e.exit())
    }
}

impl RunArgs {
    /// The options of a run of `case`: what was given, else the case's defaults (the quick
    /// ones with `--quick`). Explicit `--end-time`/`--output-interval` win over `--quick`.
    pub fn resolve(&self, case: &CaseSpec) -> RunOptions {
        let threads = self.threads.or(case.default_threads).unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        });
        let (default_end, default_interval) = if self.quick {
            (case.quick_end_time, case.quick_output_interval)
        } else {
            (case.end_time, case.output_interval)
        };
        RunOptions {
            end_time: self.end_time.unwrap_or(default_end),
            output: self
                .output
                .clone()
                .or_else(|| case.default_output.map(PathBuf::from)),
            output_interval: self.output_interval.unwrap_or(default_interval),
            threads,
            quick: self.quick,
            checkpoint_interval: self.checkpoint_interval,
            restart: self.restart.clone(),
        }
    }
}

impl RunOptions {
    /// A rayon pool of exactly [`RunOptions::threads`] threads. Run the case inside
    /// `pool.install(...)`; the solvers' parallel loops then use this pool, and their results
    /// do not depend on its size.
    pub fn thread_pool(&self) -> Result<rayon::ThreadPool, crate::RunError> {
        rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads)
            .build()
            .map_err(|e| crate::RunError::ThreadPool {
                threads: self.threads,
                reason: e.to_string(),
            })
    }

    /// The output folder joined with `file`, if there is an output folder.
    pub fn output_path(&self, file: impl AsRef<std::path::Path>) -> Option<PathBuf> {
        self.output.as_ref().map(|dir| dir.join(file))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::error::{ContextKind, ContextValue, ErrorKind};

    const CASE: CaseSpec = CaseSpec {
        name: "test_case",
        about: "A test.",
        end_time: 800.0,
        quick_end_time: 40.0,
        output_interval: 100.0,
        quick_output_interval: 10.0,
        default_output: None,
        default_threads: Some(1),
    };

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        run: RunArgs,
        /// Steps to settle.
        #[arg(long, value_name = "N")]
        settle_steps: Option<u64>,
    }

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        CASE.try_parse_from(std::iter::once("test_case").chain(args.iter().copied()))
    }

    fn run(args: &[&str]) -> Result<RunOptions, clap::Error> {
        parse(args).map(|cli| cli.run.resolve(&CASE))
    }

    /// The option and the value clap names in a refused command line.
    fn named(e: &clap::Error) -> (String, String) {
        let text = |kind| match e.get(kind) {
            Some(ContextValue::String(s)) => s.clone(),
            Some(other) => other.to_string(),
            None => String::new(),
        };
        (
            text(ContextKind::InvalidArg),
            text(ContextKind::InvalidValue),
        )
    }

    #[test]
    fn defaults_quick_and_explicit_values() {
        let o = run(&[]).unwrap();
        assert_eq!(
            (o.end_time, o.output_interval, o.threads),
            (800.0, 100.0, 1)
        );
        assert!(o.output.is_none() && !o.quick && o.restart.is_none());
        let o = run(&["--end-time", "5", "--quick"]).unwrap();
        assert_eq!((o.end_time, o.output_interval), (5.0, 10.0));
        let o = run(&["--quick", "--output-interval=2", "--threads", "2"]).unwrap();
        assert_eq!((o.end_time, o.output_interval, o.threads), (40.0, 2.0, 2));
        let o = run(&["--checkpoint-interval", "60", "--output", "out"]).unwrap();
        assert_eq!(o.checkpoint_interval, Some(60.0));
        assert_eq!(o.output_path("a.csv"), Some(PathBuf::from("out/a.csv")));
        assert_eq!(
            parse(&["--settle-steps", "7"]).unwrap().settle_steps,
            Some(7)
        );
    }

    #[test]
    fn help_lists_every_option_with_the_case_defaults() {
        let e = parse(&["--help"]).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::DisplayHelp);
        let text = e.to_string();
        for flag in [
            "--end-time <SECONDS>",
            "--output <DIR>",
            "--output-interval <SECONDS>",
            "--threads <N>",
            "--quick",
            "--checkpoint-interval <SECONDS>",
            "--restart <FILE>",
            "--settle-steps <N>",
            "--help",
            "default 800 s, quick 40 s",
            "default 100 s, quick 10 s",
            "Usage: test_case [OPTIONS]",
            "A test.",
        ] {
            assert!(text.contains(flag), "{flag} missing from\n{text}");
        }
        assert!(!text.contains('\\'), "stray backslash in\n{text}");
    }

    #[test]
    fn bad_values_name_option_and_value() {
        let e = run(&["--end-time", "abc"]).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::ValueValidation);
        assert_eq!(
            named(&e),
            ("--end-time <SECONDS>".to_string(), "abc".to_string())
        );
        assert!(e.to_string().contains("--end-time") && e.to_string().contains("abc"));
        for bad in ["0", "-1", "inf", "NaN"] {
            let e = run(&["--output-interval", bad]).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::ValueValidation, "{bad}");
            assert_eq!(named(&e).1, bad);
            assert!(e.to_string().contains("--output-interval"));
        }
        let e = run(&["--threads", "0"]).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::ValueValidation);
        assert!(e.to_string().contains("'0' for '--threads <N>'"), "{e}");
        let e = run(&["--threads"]).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::InvalidValue);
        assert!(e.to_string().contains("--threads"), "{e}");
        let e = run(&["--frobnicate"]).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::UnknownArgument);
        assert!(e.to_string().contains("--frobnicate"), "{e}");
        let e = run(&["--quick=yes"]).unwrap_err();
        assert!(e.to_string().contains("--quick"), "{e}");
        let e = run(&["stray"]).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::UnknownArgument);
        assert!(e.to_string().contains("stray"), "{e}");
        let e = run(&["--restart", "/nonexistent/xdem.ckpt"]).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::ValueValidation);
        assert_eq!(named(&e).1, "/nonexistent/xdem.ckpt");
        assert!(e.to_string().contains("--restart"), "{e}");
        let e = parse(&["--settle-steps", "many"]).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::ValueValidation);
        assert_eq!(
            named(&e),
            ("--settle-steps <N>".to_string(), "many".to_string())
        );
    }
}
