//! The command line every case shares.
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
//! A case adds its own options through [`CaseSpec::extra`] and a callback. Values may be given
//! as `--end-time 10` or `--end-time=10`; a value that is missing, not a number, not finite or
//! out of range is a typed [`OptionError`] naming the option and the value.

use std::ffi::OsString;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::str::FromStr;
use xdem_core::Real;

/// A command line that cannot be used; each variant names the option and the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptionError {
    /// An option the case does not know.
    #[error("unknown option `{option}` (see --help)")]
    Unknown {
        /// The option as given.
        option: String,
    },
    /// An option that needs a value came last.
    #[error("option `{option}` needs a value")]
    MissingValue {
        /// The option.
        option: String,
    },
    /// A value that does not parse or is out of range.
    #[error("invalid value `{value}` for `{option}`: {reason}")]
    InvalidValue {
        /// The option.
        option: String,
        /// The value as given.
        value: String,
        /// What was expected.
        reason: String,
    },
    /// A flag given a value (`--quick=yes`).
    #[error("option `{option}` takes no value, got `{value}`")]
    UnexpectedValue {
        /// The option.
        option: String,
        /// The value given.
        value: String,
    },
    /// A positional argument (the cases take none).
    #[error("unexpected argument `{argument}` (options start with --; see --help)")]
    UnexpectedArgument {
        /// The argument as given.
        argument: String,
    },
    /// The `--restart` file does not exist.
    #[error("option `--restart`: no file at `{path}`")]
    RestartNotFound {
        /// The path given.
        path: String,
    },
}

impl OptionError {
    fn invalid(option: &str, value: &str, reason: impl Into<String>) -> Self {
        OptionError::InvalidValue {
            option: option.to_string(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// A case-specific option, shown by `--help` and handed to the case's callback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExtraOption {
    /// Long name without the dashes (`settle-steps` for `--settle-steps`).
    pub name: &'static str,
    /// Name of its value in the help (`N`), or `None` for a flag.
    pub value: Option<&'static str>,
    /// One line of help.
    pub help: &'static str,
}

/// What a case is and its defaults, from which the options are parsed and `--help` is written.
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
    /// The case's own options.
    pub extra: &'static [ExtraOption],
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

/// The outcome of parsing: options to run with, or the help text that was asked for.
#[derive(Debug, Clone, PartialEq)]
pub enum Parsed {
    /// Run with these options.
    Run(RunOptions),
    /// `--help` was given: print this and stop.
    Help(String),
}

/// The value of a case-specific option, handed to the case's callback.
pub struct ExtraValue<'a> {
    parser: &'a mut lexopt::Parser,
    option: String,
}

impl ExtraValue<'_> {
    /// The option's name with dashes (`--settle-steps`).
    pub fn option(&self) -> &str {
        &self.option
    }

    /// The option's value as text.
    pub fn text(&mut self) -> Result<String, OptionError> {
        let raw = self.parser.value().map_err(|_| OptionError::MissingValue {
            option: self.option.clone(),
        })?;
        os_to_string(&self.option, raw)
    }

    /// The option's value parsed as `T`; a failure names the option and the value.
    pub fn parse<T>(&mut self) -> Result<T, OptionError>
    where
        T: FromStr,
        T::Err: std::fmt::Display,
    {
        let text = self.text()?;
        text.parse()
            .map_err(|e: T::Err| OptionError::invalid(&self.option, &text, e.to_string()))
    }
}

fn os_to_string(option: &str, raw: OsString) -> Result<String, OptionError> {
    raw.into_string()
        .map_err(|raw| OptionError::invalid(option, &raw.to_string_lossy(), "not valid UTF-8 text"))
}

/// Parses a duration in seconds that must be finite and > 0.
fn positive_seconds(option: &str, text: &str) -> Result<Real, OptionError> {
    let value: Real = text.trim().parse().map_err(|_| {
        OptionError::invalid(
            option,
            text,
            "expected a number of seconds, e.g. 0.5 or 1e-3",
        )
    })?;
    if !value.is_finite() || value <= 0.0 {
        return Err(OptionError::invalid(
            option,
            text,
            "expected a finite number of seconds > 0",
        ));
    }
    Ok(value)
}

impl CaseSpec {
    /// The `--help` text.
    pub fn help(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "{}\n\n{}\n", self.name, self.about);
        let _ = writeln!(
            s,
            "usage: cargo run --release --example {} -- [OPTIONS]\n\noptions:",
            self.name
        );
        let output = match self.default_output {
            Some(dir) => format!("output folder (default {dir})"),
            None => "output folder (default: no output)".to_string(),
        };
        let threads = match self.default_threads {
            Some(n) => format!("rayon threads (default {n}; results do not depend on it)"),
            None => "rayon threads (default: all cores; results do not depend on it)".into(),
        };
        let mut lines = vec![
            (
                "--end-time SECONDS".to_string(),
                format!(
                    "simulated time to stop at (default {} s, quick {} s)",
                    self.end_time, self.quick_end_time
                ),
            ),
            ("--output DIR".into(), output),
            (
                "--output-interval SECONDS".into(),
                format!(
                    "simulated time between outputs (default {} s, quick {} s)",
                    self.output_interval, self.quick_output_interval
                ),
            ),
            ("--threads N".into(), threads),
            (
                "--quick".into(),
                "the reduced variant that finishes in about a minute".into(),
            ),
            (
                "--checkpoint-interval SECONDS".into(),
                "simulated time between checkpoints (default: none)".into(),
            ),
            (
                "--restart FILE".into(),
                "continue from this checkpoint".into(),
            ),
        ];
        for extra in self.extra {
            let flag = match extra.value {
                Some(v) => format!("--{} {v}", extra.name),
                None => format!("--{}", extra.name),
            };
            lines.push((flag, extra.help.to_string()));
        }
        lines.push(("--help".into(), "print this text".into()));
        let width = lines.iter().map(|(f, _)| f.len()).max().unwrap_or(0);
        for (flag, help) in lines {
            let _ = writeln!(s, "  {flag:width$}  {help}");
        }
        s
    }
}

impl RunOptions {
    /// Parses `args` (without the program name) for `case`. Case-specific options listed in
    /// [`CaseSpec::extra`] go to `extra(name, value)`, with the name without dashes; the
    /// callback reads the value (if the option has one) through [`ExtraValue`].
    ///
    /// Explicit `--end-time`/`--output-interval` win over the `--quick` defaults, in any order.
    pub fn parse<I>(
        case: &CaseSpec,
        args: I,
        mut extra: impl FnMut(&str, &mut ExtraValue<'_>) -> Result<(), OptionError>,
    ) -> Result<Parsed, OptionError>
    where
        I: IntoIterator,
        I::Item: Into<OsString>,
    {
        use lexopt::Arg;
        let mut parser = lexopt::Parser::from_args(args);
        let mut end_time = None;
        let mut output = None;
        let mut output_interval = None;
        let mut threads = None;
        let mut quick = false;
        let mut checkpoint_interval = None;
        let mut restart = None;
        loop {
            let arg = match parser.next() {
                Ok(Some(arg)) => arg,
                Ok(None) => break,
                Err(e) => return Err(lexopt_error(e)),
            };
            let name = match arg {
                Arg::Long(name) => name.to_string(),
                Arg::Short(c) => {
                    if c == 'h' {
                        return Ok(Parsed::Help(case.help()));
                    }
                    return Err(OptionError::Unknown {
                        option: format!("-{c}"),
                    });
                }
                Arg::Value(v) => {
                    return Err(OptionError::UnexpectedArgument {
                        argument: v.to_string_lossy().into_owned(),
                    });
                }
            };
            let option = format!("--{name}");
            let mut value = || -> Result<String, OptionError> {
                let raw = parser.value().map_err(|_| OptionError::MissingValue {
                    option: option.clone(),
                })?;
                os_to_string(&option, raw)
            };
            match name.as_str() {
                "help" => return Ok(Parsed::Help(case.help())),
                "end-time" => end_time = Some(positive_seconds(&option, &value()?)?),
                "output-interval" => output_interval = Some(positive_seconds(&option, &value()?)?),
                "checkpoint-interval" => {
                    checkpoint_interval = Some(positive_seconds(&option, &value()?)?)
                }
                "output" => {
                    let text = value()?;
                    if text.is_empty() {
                        return Err(OptionError::invalid(&option, &text, "expected a folder"));
                    }
                    output = Some(PathBuf::from(text));
                }
                "restart" => {
                    let text = value()?;
                    if !std::path::Path::new(&text).is_file() {
                        return Err(OptionError::RestartNotFound { path: text });
                    }
                    restart = Some(PathBuf::from(text));
                }
                "threads" => {
                    let text = value()?;
                    let n: usize = text.trim().parse().map_err(|_| {
                        OptionError::invalid(&option, &text, "expected a whole number ≥ 1")
                    })?;
                    if n == 0 {
                        return Err(OptionError::invalid(&option, &text, "expected at least 1"));
                    }
                    threads = Some(n);
                }
                "quick" => quick = true,
                other => {
                    if !case.extra.iter().any(|e| e.name == other) {
                        return Err(OptionError::Unknown { option });
                    }
                    let mut handle = ExtraValue {
                        parser: &mut parser,
                        option,
                    };
                    extra(other, &mut handle)?;
                }
            }
        }
        let threads = threads.or(case.default_threads).unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        });
        let (default_end, default_interval) = if quick {
            (case.quick_end_time, case.quick_output_interval)
        } else {
            (case.end_time, case.output_interval)
        };
        Ok(Parsed::Run(RunOptions {
            end_time: end_time.unwrap_or(default_end),
            output: output.or_else(|| case.default_output.map(PathBuf::from)),
            output_interval: output_interval.unwrap_or(default_interval),
            threads,
            quick,
            checkpoint_interval,
            restart,
        }))
    }

    /// Parses the process's command line for a case without options of its own; on `--help`
    /// prints the help and exits with status 0, on a bad command line prints the error to
    /// stderr and exits with status 2 (the usual convention of command-line tools).
    pub fn from_env_or_exit(case: &CaseSpec) -> Self {
        Self::from_env_or_exit_with(case, |_, _| Ok(()))
    }

    /// As [`RunOptions::from_env_or_exit`], with a callback for the case's own options (see
    /// [`RunOptions::parse`]).
    pub fn from_env_or_exit_with(
        case: &CaseSpec,
        extra: impl FnMut(&str, &mut ExtraValue<'_>) -> Result<(), OptionError>,
    ) -> Self {
        match Self::parse(case, std::env::args_os().skip(1), extra) {
            Ok(Parsed::Run(options)) => options,
            Ok(Parsed::Help(text)) => {
                print!("{text}");
                std::process::exit(0)
            }
            Err(e) => {
                eprintln!("{}: {e}", case.name);
                std::process::exit(2)
            }
        }
    }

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

fn lexopt_error(e: lexopt::Error) -> OptionError {
    match e {
        lexopt::Error::MissingValue { option } => OptionError::MissingValue {
            option: option.unwrap_or_default(),
        },
        lexopt::Error::UnexpectedValue { option, value } => OptionError::UnexpectedValue {
            option,
            value: value.to_string_lossy().into_owned(),
        },
        lexopt::Error::UnexpectedOption(option) => OptionError::Unknown { option },
        lexopt::Error::UnexpectedArgument(argument) => OptionError::UnexpectedArgument {
            argument: argument.to_string_lossy().into_owned(),
        },
        other => OptionError::UnexpectedArgument {
            argument: other.to_string(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CASE: CaseSpec = CaseSpec {
        name: "test_case",
        about: "A test.",
        end_time: 800.0,
        quick_end_time: 40.0,
        output_interval: 100.0,
        quick_output_interval: 10.0,
        default_output: None,
        default_threads: Some(1),
        extra: &[ExtraOption {
            name: "settle-steps",
            value: Some("N"),
            help: "steps to settle",
        }],
    };

    fn run(args: &[&str]) -> Result<RunOptions, OptionError> {
        match RunOptions::parse(&CASE, args, |_, v| v.parse::<u64>().map(|_| ()))? {
            Parsed::Run(o) => Ok(o),
            Parsed::Help(_) => panic!("help"),
        }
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
    }

    #[test]
    fn help_lists_every_option() {
        let Parsed::Help(text) = RunOptions::parse(&CASE, ["--help"], |_, _| Ok(())).unwrap()
        else {
            panic!("no help")
        };
        for flag in [
            "--end-time",
            "--output ",
            "--output-interval",
            "--threads",
            "--quick",
            "--checkpoint-interval",
            "--restart",
            "--settle-steps N",
            "--help",
        ] {
            assert!(text.contains(flag), "{flag} missing from\n{text}");
        }
    }

    #[test]
    fn bad_values_name_option_and_value() {
        let e = run(&["--end-time", "abc"]).unwrap_err();
        assert!(
            matches!(&e, OptionError::InvalidValue { option, value, .. } if option == "--end-time" && value == "abc")
        );
        assert!(e.to_string().contains("--end-time") && e.to_string().contains("abc"));
        for bad in ["0", "-1", "inf", "NaN"] {
            assert!(matches!(
                run(&["--output-interval", bad]),
                Err(OptionError::InvalidValue { .. })
            ));
        }
        assert!(matches!(
            run(&["--threads", "0"]),
            Err(OptionError::InvalidValue { .. })
        ));
        assert!(matches!(
            run(&["--threads"]),
            Err(OptionError::MissingValue { option }) if option == "--threads"
        ));
        assert!(matches!(
            run(&["--frobnicate"]),
            Err(OptionError::Unknown { option }) if option == "--frobnicate"
        ));
        assert!(matches!(
            run(&["--quick=yes"]),
            Err(OptionError::UnexpectedValue { .. })
        ));
        assert!(matches!(
            run(&["stray"]),
            Err(OptionError::UnexpectedArgument { .. })
        ));
        assert!(matches!(
            run(&["--restart", "/nonexistent/xdem.ckpt"]),
            Err(OptionError::RestartNotFound { .. })
        ));
        assert!(matches!(
            run(&["--settle-steps", "many"]),
            Err(OptionError::InvalidValue { option, .. }) if option == "--settle-steps"
        ));
        assert!(run(&["--settle-steps", "7"]).is_ok());
    }
}
