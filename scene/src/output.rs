//! `[output]`: what a run writes and how often — series, fields, pictures, tracks,
//! frames and checkpoints.

use serde::{Deserialize, Serialize};

use super::SceneError;

/// `[output]`: what a run writes and how often (0 = only at the end).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Steps between `series.csv` rows.
    #[serde(default = "default_series_every")]
    pub series_every_steps: u64,
    /// Steps between VTK files; 0 writes only the final state.
    #[serde(default)]
    pub vtk_every_steps: u64,
    /// Write PNG pictures of the final state.
    #[serde(default = "default_true")]
    pub png: bool,
    /// Ids of particles whose state and hydrodynamic force a coupled run writes to
    /// `tracks.csv` (`step,time_s,id,x,y,vx,vy,omega,fx,fy,torque`, SI) over the run.
    /// Empty (default): no `tracks.csv`. Ids are checked against the packing at start.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub track_particles: Vec<usize>,
    /// Steps between `tracks.csv` rows; 0 (default) = `series_every_steps`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub track_every_steps: u64,
    /// Coupled runs: steps between the pictures `frames/frame_<step>.png` (fluid speed,
    /// grains coloured by speed), gathered into `animation.gif` at the end; 0 (default):
    /// none.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub frame_every_steps: u64,
    /// Coupled runs: a checkpoint every this many coupling steps (`DIR/checkpoints/`,
    /// resumed with `lbm-service resume DIR`); absent or 0: none by step count.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_every_steps: Option<u64>,
    /// Coupled runs: a checkpoint whenever this many wall-clock minutes have passed since
    /// the last one; absent: [`DEFAULT_CHECKPOINT_MINUTES`]; 0: none by time. With both
    /// keys 0 the run writes no checkpoint at all, not even on Ctrl-C or at its end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_every_minutes: Option<f64>,
}

/// Wall-clock minutes between checkpoints when `output.checkpoint_every_minutes` is absent:
/// a run of hours loses at most this much work to a crash, and a checkpoint of the paper's
/// lattice (about 82 MB) costs well under a second of it.
pub const DEFAULT_CHECKPOINT_MINUTES: f64 = 30.0;

fn is_zero(v: &u64) -> bool {
    *v == 0
}

fn default_series_every() -> u64 {
    100
}
fn default_true() -> bool {
    true
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            series_every_steps: default_series_every(),
            vtk_every_steps: 0,
            png: true,
            track_particles: Vec::new(),
            track_every_steps: 0,
            frame_every_steps: 0,
            checkpoint_every_steps: None,
            checkpoint_every_minutes: None,
        }
    }
}

impl OutputSection {
    /// Checks the section.
    pub fn validate(&self) -> Result<(), SceneError> {
        if self.series_every_steps == 0 {
            return Err(SceneError::invalid(
                "output.series_every_steps",
                0,
                "must be at least 1",
                "set `output.series_every_steps` to e.g. 100",
            ));
        }
        for (k, id) in self.track_particles.iter().enumerate() {
            if self.track_particles[..k].contains(id) {
                return Err(SceneError::invalid(
                    "output.track_particles",
                    id,
                    "lists this particle id twice",
                    "list each particle id once in `output.track_particles`",
                ));
            }
        }
        if let Some(m) = self.checkpoint_every_minutes {
            if !(m.is_finite() && m >= 0.0) {
                return Err(SceneError::invalid(
                    "output.checkpoint_every_minutes",
                    m,
                    "must be a number of minutes ≥ 0 (0: no checkpoints by time)",
                    "set `output.checkpoint_every_minutes` to e.g. 30, or remove it for the default",
                ));
            }
        }
        Ok(())
    }

    /// Checks what depends on the run's particle count, known once the packing is loaded:
    /// `track_particles` must list particles the run has (ids `0..count`). Both programs'
    /// `check` call it, so that they refuse what the run would.
    pub fn validate_particles(&self, count: usize) -> Result<(), SceneError> {
        match self.track_particles.iter().find(|&&id| id >= count) {
            Some(id) => Err(SceneError::invalid(
                "output.track_particles",
                id,
                format!("the run has {count} particles (ids 0..{count})"),
                "list ids of the packing's particles in `output.track_particles`",
            )),
            None => Ok(()),
        }
    }

    /// Coupling steps between checkpoints, if checkpoints are made by step count.
    pub fn checkpoint_steps(&self) -> Option<u64> {
        self.checkpoint_every_steps.filter(|&n| n > 0)
    }

    /// Wall-clock interval between checkpoints, if checkpoints are made by time.
    pub fn checkpoint_interval(&self) -> Option<std::time::Duration> {
        let m = self
            .checkpoint_every_minutes
            .unwrap_or(DEFAULT_CHECKPOINT_MINUTES);
        (m > 0.0).then(|| std::time::Duration::from_secs_f64(m * 60.0))
    }

    /// Whether a coupled run writes checkpoints at all (by steps, by time, on Ctrl-C and
    /// at its end): unless both keys are 0.
    pub fn checkpoints_enabled(&self) -> bool {
        self.checkpoint_steps().is_some() || self.checkpoint_interval().is_some()
    }

    /// Whether the scene itself asks for checkpoints (sets either key to a non-zero
    /// value): then a DEM adapter that cannot write them is refused. With the keys absent
    /// checkpoints are made when the adapter can (a spawned one always can).
    pub fn checkpoints_requested(&self) -> bool {
        self.checkpoint_steps().is_some() || self.checkpoint_every_minutes.is_some_and(|m| m > 0.0)
    }

    /// Steps between `tracks.csv` rows.
    pub fn track_every(&self) -> u64 {
        if self.track_every_steps == 0 {
            self.series_every_steps
        } else {
            self.track_every_steps
        }
    }
}
