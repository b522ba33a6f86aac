//! Where a driver loop stands — simulated time, output and checkpoint schedule — and the error a
//! failed run ends with.
//!
//! A driver (the bundled examples, or a user's own `main`) keeps a [`RunProgress`], asks it
//! whether output or a checkpoint is due, saves it as the `run` section of every checkpoint
//! next to the solvers' own sections, and on restart continues the same schedule. When a step
//! fails it reports a [`RunFailure`]: the solver's error (which names the particle or cell)
//! plus the checkpoint that holds the last good state.

use crate::Real;
use crate::checkpoint::{Checkpoint, CheckpointError};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Name of the driver's section in a checkpoint.
pub const RUN_SECTION: &str = "run";
/// Layout version of the driver's section written by this build.
pub const RUN_SECTION_VERSION: u32 = 1;

/// The schedule of a run: output every `output_interval` seconds of simulated time, a
/// checkpoint every `checkpoint_interval` seconds (0 = never), both counted from t = 0 so a
/// restarted run writes at the same instants as an uninterrupted one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunProgress {
    /// Simulated time reached, s.
    pub time: Real,
    /// Steps completed (of the driver's outermost step).
    pub step: u64,
    /// Interval between outputs, s (0 = output every step).
    pub output_interval: Real,
    /// Outputs written so far (the next one is number `outputs_written`).
    pub outputs_written: u64,
    /// Interval between checkpoints, s (0 = no periodic checkpoints).
    pub checkpoint_interval: Real,
    /// Checkpoints written so far.
    pub checkpoints_written: u64,
}

impl RunProgress {
    /// A run at t = 0 with the given intervals (s).
    ///
    /// # Errors
    /// [`crate::CoreError::InvalidParameter`] for a negative or non-finite interval.
    pub fn new(output_interval: Real, checkpoint_interval: Real) -> Result<Self, crate::CoreError> {
        crate::validate::non_negative("output interval", output_interval)?;
        crate::validate::non_negative("checkpoint interval", checkpoint_interval)?;
        Ok(Self {
            time: 0.0,
            step: 0,
            output_interval,
            outputs_written: 0,
            checkpoint_interval,
            checkpoints_written: 0,
        })
    }

    /// Records that a step ended at `time`.
    pub fn advance(&mut self, time: Real) {
        self.time = time;
        self.step += 1;
    }

    /// Time of output number `k`, s.
    fn output_time(&self, k: u64) -> Real {
        k as Real * self.output_interval
    }

    /// Whether the next output is due at the current time (within a relative 1e-9 of a step, so
    /// that 0.1 s after ten steps of 0.01 s counts).
    pub fn output_due(&self) -> bool {
        self.time >= self.output_time(self.outputs_written) * (1.0 - 1e-9) - 1e-12
    }

    /// Records that an output was written.
    pub fn output_written(&mut self) {
        self.outputs_written += 1;
        // Skip instants already passed (a step longer than the output interval).
        while self.output_interval > 0.0 && self.output_due() {
            self.outputs_written += 1;
        }
    }

    /// Whether a periodic checkpoint is due at the current time.
    pub fn checkpoint_due(&self) -> bool {
        self.checkpoint_interval > 0.0
            && self.time
                >= (self.checkpoints_written + 1) as Real * self.checkpoint_interval * (1.0 - 1e-9)
    }

    /// Records that a checkpoint was written.
    pub fn checkpoint_written(&mut self) {
        if self.checkpoint_interval > 0.0 {
            self.checkpoints_written =
                (self.time / self.checkpoint_interval * (1.0 + 1e-9)).floor() as u64;
        }
    }

    /// Stores this progress as section [`RUN_SECTION`] and the time as metadata `time`.
    ///
    /// # Errors
    /// [`CheckpointError::Encode`].
    pub fn save(&self, checkpoint: &mut Checkpoint) -> Result<(), CheckpointError> {
        checkpoint.insert(RUN_SECTION, RUN_SECTION_VERSION, self)?;
        checkpoint.set_metadata("time", format!("{:e}", self.time));
        checkpoint.set_metadata("step", self.step.to_string());
        Ok(())
    }

    /// The progress saved in `checkpoint`.
    ///
    /// # Errors
    /// [`CheckpointError::MissingSection`], [`CheckpointError::UnsupportedSection`] or
    /// [`CheckpointError::Decode`].
    pub fn load(checkpoint: &Checkpoint) -> Result<Self, CheckpointError> {
        checkpoint.get(RUN_SECTION, RUN_SECTION_VERSION)
    }
}

/// A run stopped by an error: the error itself (naming the particle or cell) and where the last
/// good state is.
#[derive(Debug, thiserror::Error)]
#[error("{error} (at t = {time} s; {})", saved_note(.saved))]
pub struct RunFailure<E: std::error::Error + 'static> {
    /// The error that stopped the run.
    #[source]
    pub error: E,
    /// Simulated time at which the failing step started, s.
    pub time: Real,
    /// The checkpoint holding the last good state, and the time it was taken, if any.
    pub saved: Option<(PathBuf, Real)>,
}

fn saved_note(saved: &Option<(PathBuf, Real)>) -> String {
    match saved {
        Some((path, time)) => format!(
            "the last good state, t = {time} s, is saved in {}",
            path.display()
        ),
        None => "no checkpoint had been written".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_and_checkpoint_instants_are_counted_from_zero() {
        let mut run = RunProgress::new(0.1, 0.25).unwrap();
        assert!(run.output_due(), "output at t = 0");
        run.output_written();
        let mut outputs = vec![];
        let mut checkpoints = vec![];
        for _ in 0..100 {
            let t = (run.step + 1) as Real * 0.01;
            run.advance(t);
            if run.output_due() {
                outputs.push(run.step);
                run.output_written();
            }
            if run.checkpoint_due() {
                checkpoints.push(run.step);
                run.checkpoint_written();
            }
        }
        assert_eq!(outputs, (1..=10).map(|k| 10 * k).collect::<Vec<_>>());
        assert_eq!(checkpoints, vec![25, 50, 75, 100]);
    }

    #[test]
    fn long_steps_skip_passed_output_instants() {
        let mut run = RunProgress::new(0.1, 0.0).unwrap();
        run.output_written();
        run.advance(0.35);
        assert!(run.output_due());
        run.output_written();
        assert_eq!(run.outputs_written, 4, "0.1, 0.2 and 0.3 are behind us");
        assert!(!run.checkpoint_due(), "interval 0: never");
    }

    #[test]
    fn saved_progress_round_trips() {
        let mut run = RunProgress::new(0.5, 1.0).unwrap();
        run.advance(0.75);
        let mut c = Checkpoint::new();
        run.save(&mut c).unwrap();
        let back = RunProgress::load(&Checkpoint::from_bytes(&c.to_bytes().unwrap()).unwrap());
        assert_eq!(back.unwrap(), run);
        assert_eq!(c.metadata("step"), Some("1"));
        assert!(RunProgress::new(-1.0, 0.0).is_err());
    }

    #[test]
    fn failure_names_the_saved_state() {
        let failure = RunFailure {
            error: crate::CoreError::NonFinite {
                quantity: "velocity".into(),
                value: Real::NAN,
                location: crate::Location::Particle(17),
            },
            time: 2.5,
            saved: Some((PathBuf::from("out/checkpoint.xdem"), 2.0)),
        };
        let text = failure.to_string();
        assert!(text.contains("17"), "{text}");
        assert!(text.contains("out/checkpoint.xdem"), "{text}");
        assert!(text.contains("t = 2 s"), "{text}");
    }
}
