//! Time-step bookkeeping shared by all solvers.

use crate::Real;
use crate::error::CoreError;
use crate::validate;

/// Where a solver is in time: the current time, the number of completed steps and the step size.
///
/// `time` is accumulated as `start + step * dt` rather than by repeated addition, so that long
/// runs and restarted runs land on the same bits.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TimeStep {
    /// Time at which the run (or the current constant-`dt` segment) started, s.
    pub start: Real,
    /// Number of completed steps since `start`.
    pub step: u64,
    /// Step size, s.
    pub dt: Real,
}

impl TimeStep {
    /// A clock at `start` seconds with step size `dt` seconds.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] if `dt` is not positive and finite, or `start` is not finite.
    pub fn new(start: Real, dt: Real) -> Result<Self, CoreError> {
        validate::finite("start time", start)?;
        validate::positive("dt", dt)?;
        Ok(Self { start, step: 0, dt })
    }

    /// Current simulated time, s.
    pub fn time(&self) -> Real {
        self.start + self.step as Real * self.dt
    }

    /// Advances by one step.
    pub fn advance(&mut self) {
        self.step += 1;
    }

    /// Changes the step size from now on (adaptive stepping). The current time becomes the new
    /// segment start and the step count restarts, keeping `time()` continuous.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] if `dt` is not positive and finite.
    pub fn set_dt(&mut self, dt: Real) -> Result<(), CoreError> {
        validate::positive("dt", dt)?;
        self.start = self.time();
        self.step = 0;
        self.dt = dt;
        Ok(())
    }

    /// Number of whole steps of the current size needed to reach `end` seconds (at least 0).
    pub fn steps_until(&self, end: Real) -> u64 {
        let remaining = (end - self.time()) / self.dt;
        if remaining <= 0.0 {
            0
        } else {
            // A step that lands within 1e-9 dt of `end` counts as reaching it.
            (remaining - 1e-9).ceil() as u64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_is_start_plus_steps_times_dt() {
        let mut clock = TimeStep::new(1.0, 0.1).unwrap();
        for _ in 0..10 {
            clock.advance();
        }
        assert_eq!(clock.step, 10);
        assert_eq!(clock.time(), 1.0 + 10.0 * 0.1);
        assert_eq!(clock.steps_until(2.0), 0);
        assert_eq!(clock.steps_until(2.25), 3);
    }

    #[test]
    fn changing_dt_keeps_time_continuous() {
        let mut clock = TimeStep::new(0.0, 0.5).unwrap();
        clock.advance();
        clock.set_dt(0.25).unwrap();
        assert_eq!(clock.time(), 0.5);
        clock.advance();
        assert_eq!(clock.time(), 0.75);
    }

    #[test]
    fn non_positive_dt_is_a_typed_error() {
        let err = TimeStep::new(0.0, -1.0).unwrap_err();
        assert!(
            matches!(err, CoreError::InvalidParameter { ref name, value, .. } if name == "dt" && value == -1.0)
        );
        assert!(TimeStep::new(0.0, Real::NAN).is_err());
    }
}
