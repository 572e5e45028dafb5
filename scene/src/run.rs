//! `[run]`: how long a run lasts and when it may stop early.

use serde::{Deserialize, Serialize};

use super::error::positive;
use super::SceneError;

/// `[run]`: duration and stopping rules.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    /// Number of coupling (fluid) time steps. Exactly one of `steps`, `duration_s`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<u64>,
    /// Simulated time; converted to steps with the lattice time step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// Stop early when the flow is steady.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steady: Option<SteadyCriterion>,
}

/// A steady run stops when `max|u(t) − u(t − every)| / max|u(t)|` falls below `tolerance`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteadyCriterion {
    /// Relative change of the velocity field between checks.
    pub tolerance: f64,
    /// Steps between checks.
    pub check_every_steps: u64,
}

impl RunSection {
    /// Checks the section.
    pub fn validate(&self) -> Result<(), SceneError> {
        match (self.steps, self.duration_s) {
            (Some(0), _) => Err(SceneError::invalid(
                "run.steps",
                0,
                "must be at least 1",
                "set `run.steps` to a positive number of steps",
            )),
            (Some(_), None) => Ok(()),
            (None, Some(d)) => positive("run.duration_s", d),
            (Some(_), Some(_)) => Err(SceneError::invalid(
                "run",
                "both steps and duration_s",
                "give exactly one of `steps` and `duration_s`",
                "remove one of `run.steps` and `run.duration_s`",
            )),
            (None, None) => Err(SceneError::invalid(
                "run",
                "neither steps nor duration_s",
                "give exactly one of `steps` and `duration_s`",
                "add `steps = 1000` or `duration_s = 1.0` under [run]",
            )),
        }?;
        if let Some(s) = &self.steady {
            positive("run.steady.tolerance", s.tolerance)?;
            if s.check_every_steps == 0 {
                return Err(SceneError::invalid(
                    "run.steady.check_every_steps",
                    0,
                    "must be at least 1",
                    "set `run.steady.check_every_steps` to e.g. 1000",
                ));
            }
        }
        Ok(())
    }

    /// Number of steps for a time step `dt`.
    pub fn total_steps(&self, dt: f64) -> u64 {
        match (self.steps, self.duration_s) {
            (Some(n), _) => n,
            (None, Some(d)) => (d / dt).round().max(1.0) as u64,
            (None, None) => 0,
        }
    }
}
