//! Progress of a run (simulated time, wall time, ETA) and its end-of-run summary.
//!
//! The bar is drawn on stderr with `indicatif` only when stderr is a terminal, so CI logs and
//! redirected output stay clean; stdout is left to the case's own lines. Updating costs a
//! clock read and, at most ten times a second, a redraw; call [`Progress::step`] from the time
//! loop, not from inside a timed benchmark segment.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};
use xdem_core::Real;

/// Resolution of the bar: its position counts millionths of the simulated span.
const BAR_LENGTH: u64 = 1_000_000;
/// Minimum wall time between refreshes of the message.
const REFRESH: Duration = Duration::from_millis(100);

/// A progress bar over simulated time.
#[derive(Debug)]
pub struct Progress {
    name: String,
    bar: ProgressBar,
    start_wall: Instant,
    last_refresh: Option<Instant>,
    start_time: Real,
    end_time: Real,
    time: Real,
    steps: u64,
    notes: Vec<(String, String)>,
}

impl Progress {
    /// A bar for a run named `name` from simulated `start_time` to `end_time` (s); drawn on
    /// stderr if it is a terminal, hidden otherwise.
    pub fn new(name: impl Into<String>, start_time: Real, end_time: Real) -> Self {
        let target = if std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr_with_hz(10)
        } else {
            ProgressDrawTarget::hidden()
        };
        Self::with_target(name, start_time, end_time, target)
    }

    /// A bar that never draws (for tests and batch use); the summary still works.
    pub fn hidden(name: impl Into<String>, start_time: Real, end_time: Real) -> Self {
        Self::with_target(name, start_time, end_time, ProgressDrawTarget::hidden())
    }

    fn with_target(
        name: impl Into<String>,
        start_time: Real,
        end_time: Real,
        target: ProgressDrawTarget,
    ) -> Self {
        let bar = ProgressBar::with_draw_target(Some(BAR_LENGTH), target);
        // The template is a constant; should indicatif ever reject it, keep its default style.
        if let Ok(style) = ProgressStyle::with_template(
            "{prefix} [{elapsed_precise}] {wide_bar} {percent:>3}% {msg} ETA {eta}",
        ) {
            bar.set_style(style);
        }
        let name = name.into();
        bar.set_prefix(name.clone());
        Progress {
            name,
            bar,
            start_wall: Instant::now(),
            last_refresh: None,
            start_time,
            end_time,
            time: start_time,
            steps: 0,
            notes: Vec::new(),
        }
    }

    /// Records one step that reached simulated `time` (s).
    pub fn step(&mut self, time: Real) {
        self.steps += 1;
        self.set_time(time);
    }

    /// Records `steps` steps that reached simulated `time` (s).
    pub fn steps(&mut self, steps: u64, time: Real) {
        self.steps += steps;
        self.set_time(time);
    }

    /// Moves the bar to simulated `time` (s) without counting a step.
    pub fn set_time(&mut self, time: Real) {
        self.time = time;
        let now = Instant::now();
        if self
            .last_refresh
            .is_some_and(|last| now.duration_since(last) < REFRESH)
        {
            return;
        }
        self.last_refresh = Some(now);
        let span = self.end_time - self.start_time;
        let fraction = if span > 0.0 {
            ((time - self.start_time) / span).clamp(0.0, 1.0)
        } else {
            1.0
        };
        self.bar
            .set_position((fraction * BAR_LENGTH as Real) as u64);
        self.bar.set_message(format!(
            "t = {} / {} s",
            short_number(time),
            short_number(self.end_time)
        ));
    }

    /// Prints a line on stdout without breaking the bar.
    pub fn println(&self, line: impl AsRef<str>) {
        self.bar.suspend(|| println!("{}", line.as_ref()));
    }

    /// Adds a `name: value` line to the end-of-run summary (a figure the case reports).
    pub fn note(&mut self, name: impl Into<String>, value: impl Into<String>) {
        self.notes.push((name.into(), value.into()));
    }

    /// Simulated time reached (s).
    pub fn time(&self) -> Real {
        self.time
    }

    /// Wall time since the bar was made (s).
    pub fn wall_seconds(&self) -> Real {
        self.start_wall.elapsed().as_secs_f64()
    }

    /// Clears the bar and returns the summary.
    pub fn finish(self) -> RunSummary {
        self.bar.finish_and_clear();
        RunSummary {
            name: self.name,
            start_time: self.start_time,
            end_time: self.time,
            wall_seconds: self.start_wall.elapsed().as_secs_f64(),
            steps: self.steps,
            notes: self.notes,
        }
    }
}

/// What a run did, printed at its end.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Name of the run.
    pub name: String,
    /// Simulated time at the start (s).
    pub start_time: Real,
    /// Simulated time reached (s).
    pub end_time: Real,
    /// Wall time (s).
    pub wall_seconds: Real,
    /// Steps taken.
    pub steps: u64,
    /// Figures the case added with [`Progress::note`].
    pub notes: Vec<(String, String)>,
}

impl std::fmt::Display for RunSummary {
    /// Several lines, each starting with `summary:`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let simulated = self.end_time - self.start_time;
        write!(
            f,
            "summary: {} simulated {} s (t = {} → {} s) in {:.1} s wall, {} steps",
            self.name,
            short_number(simulated),
            short_number(self.start_time),
            short_number(self.end_time),
            self.wall_seconds,
            self.steps
        )?;
        if self.wall_seconds > 0.0 && self.steps > 0 {
            write!(
                f,
                ", {:.3} simulated s per wall s, {:.0} steps per wall s",
                simulated / self.wall_seconds,
                self.steps as Real / self.wall_seconds
            )?;
        }
        for (name, value) in &self.notes {
            write!(f, "\nsummary: {name}: {value}")?;
        }
        Ok(())
    }
}

/// A number with up to 4 significant digits, without trailing zeros (`0.25`, `800`, `1.5e-5`).
pub(crate) fn short_number(x: Real) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor();
    if !(-3.0..6.0).contains(&magnitude) {
        let s = format!("{x:.3e}");
        // 1.500e-5 → 1.5e-5
        if let Some((mantissa, exponent)) = s.split_once('e') {
            let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
            return format!("{mantissa}e{exponent}");
        }
        return s;
    }
    let decimals = (3.0 - magnitude).max(0.0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_numbers() {
        assert_eq!(short_number(800.0), "800");
        assert_eq!(short_number(0.25), "0.25");
        assert_eq!(short_number(1.0 / 3.0), "0.3333");
        assert_eq!(short_number(1.5e-5), "1.5e-5");
        assert_eq!(short_number(123456.0), "123456");
        assert_eq!(short_number(0.0), "0");
    }

    #[test]
    fn summary_counts_steps_and_notes() {
        let mut p = Progress::hidden("case", 10.0, 20.0);
        for k in 1..=4 {
            p.step(10.0 + 2.5 * k as Real);
        }
        p.steps(6, 20.0);
        p.note("max_temperature_K", "1234.5");
        let s = p.finish();
        assert_eq!(s.steps, 10);
        assert_eq!((s.start_time, s.end_time), (10.0, 20.0));
        let text = s.to_string();
        assert!(text.starts_with("summary: case simulated 10 s"));
        assert!(text.contains("summary: max_temperature_K: 1234.5"));
    }
}
