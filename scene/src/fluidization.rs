//! `[fluidization]`: a localized-fluidization run (Ngoma et al. 2018, Sec. III–IV B). A
//! scene with this table is a coupled scene whose bottom side carries an injection
//! aperture: a `[[fluid.boundaries.patch]]` on `side = "bottom"` with a velocity
//! condition, whose velocity is the injection velocity `U`.
//!
//! The run has two phases. First the bed settles in the still fluid under its buoyant
//! weight with the aperture closed (its velocity held at zero), until the grains' centres
//! have moved by less than `settle.max_mean_displacement_fraction · d` on average over a
//! window of `settle.window_s` (the deposition's rest criterion, docs/dem.md), or
//! `settle.max_duration_s` has passed.
//! Then the aperture opens: its velocity rises to `U` linearly over `ramp_s` (0: a step),
//! and that switch is `t = 0`. `run.duration_s` (or `run.steps`) counts from `t = 0`.
//!
//! From `t = 0` on, every `sample_every_s`, the mean void fraction of each lattice row of
//! the region of interest (ROI) is recorded: the columns of the aperture, from the
//! bottom up to `roi_height_factor · H_0` (paper Fig. 13a). The fluidized height
//! `H_f(t)`, the time `t_0` with `H_f(t_0) = H_0` and the regime are derived from those
//! profiles (`lbm::fluidization`, docs/fluidization.md).

use serde::{Deserialize, Serialize};

use super::error::positive;
use super::SceneError;

/// When a fluidization run stops before `run.duration_s`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Until {
    /// Run the whole `run.duration_s` (default).
    #[default]
    Duration,
    /// Stop once the fluidized zone has reached the bed's surface (`t_0` known).
    Chimney,
    /// Stop once the fluidized height has been steady over `steady_window_s`.
    Steady,
}

impl Until {
    /// The name used in scenes and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Until::Duration => "duration",
            Until::Chimney => "chimney",
            Until::Steady => "steady",
        }
    }
}

/// The settling phase before the injection starts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settle {
    /// The bed counts as settled when its grains' centres have moved by less than this
    /// fraction of `mean_diameter_m`, on average, over one window: the rest criterion of
    /// the deposition (docs/dem.md). A displacement, not a speed, because the friction's
    /// kinetic-energy floor grows with the bed depth (S10's grains keep a mean speed
    /// near 1 mm/s while their centres move by under 0.01 d per 0.05 s).
    #[serde(default = "default_settle_displacement")]
    pub max_mean_displacement_fraction: f64,
    /// The window of the displacement criterion, s.
    #[serde(default = "default_settle_window")]
    pub window_s: f64,
    /// If given, the grains' mean speed at the end of the window must also be below this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_speed_m_s: Option<f64>,
    /// Settling lasts at least this long.
    #[serde(default = "default_settle_min")]
    pub min_duration_s: f64,
    /// Settling lasts at most this long; the injection then starts regardless, and the
    /// summary says that the bed had not settled.
    #[serde(default = "default_settle_max")]
    pub max_duration_s: f64,
}

fn default_settle_displacement() -> f64 {
    0.01
}
fn default_settle_window() -> f64 {
    0.05
}
fn default_settle_min() -> f64 {
    0.02
}
fn default_settle_max() -> f64 {
    0.5
}

impl Default for Settle {
    fn default() -> Self {
        Settle {
            max_mean_displacement_fraction: default_settle_displacement(),
            window_s: default_settle_window(),
            mean_speed_m_s: None,
            min_duration_s: default_settle_min(),
            max_duration_s: default_settle_max(),
        }
    }
}

/// The `[fluidization]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidizationSection {
    /// Mean grain diameter `d` of the bed: the analysis smooths the void-fraction profiles
    /// over `d` and measures heights against it.
    pub mean_diameter_m: f64,
    /// The settling phase.
    #[serde(default)]
    pub settle: Settle,
    /// Duration of the linear rise of the injection velocity from 0 to `U` after settling;
    /// 0 (default) switches it on in one step.
    #[serde(default)]
    pub ramp_s: f64,
    /// Interval between the ROI's void-fraction profiles (paper: about 0.01 s).
    #[serde(default = "default_sample_every")]
    pub sample_every_s: f64,
    /// Height of the ROI as a multiple of the bed height `H_0` above the aperture.
    #[serde(default = "default_roi_height")]
    pub roi_height_factor: f64,
    /// A row is fluidized where its smoothed void fraction exceeds its value at `t = 0`
    /// by at least this much.
    #[serde(default = "default_threshold")]
    pub void_fraction_rise: f64,
    /// When to stop before `run.duration_s`.
    #[serde(default)]
    pub until: Until,
    /// `until = "steady"`: the fluidized height must have stayed within one grain
    /// diameter over this window.
    #[serde(default = "default_steady_window")]
    pub steady_window_s: f64,
}

fn default_sample_every() -> f64 {
    0.01
}
fn default_roi_height() -> f64 {
    1.1
}
fn default_threshold() -> f64 {
    0.1
}
fn default_steady_window() -> f64 {
    1.0
}

impl FluidizationSection {
    /// A section with the defaults for grains of mean diameter `d`.
    pub fn with_diameter(d: f64) -> Self {
        FluidizationSection {
            mean_diameter_m: d,
            settle: Settle::default(),
            ramp_s: 0.0,
            sample_every_s: default_sample_every(),
            roi_height_factor: default_roi_height(),
            void_fraction_rise: default_threshold(),
            until: Until::default(),
            steady_window_s: default_steady_window(),
        }
    }

    /// Checks the section on its own (the aperture is checked with the fluid table).
    pub fn validate(&self) -> Result<(), SceneError> {
        positive("fluidization.mean_diameter_m", self.mean_diameter_m)?;
        let s = &self.settle;
        positive(
            "fluidization.settle.max_mean_displacement_fraction",
            s.max_mean_displacement_fraction,
        )?;
        positive("fluidization.settle.window_s", s.window_s)?;
        if let Some(v) = s.mean_speed_m_s {
            positive("fluidization.settle.mean_speed_m_s", v)?;
        }
        if !(s.min_duration_s.is_finite() && s.min_duration_s >= 0.0) {
            return Err(SceneError::invalid(
                "fluidization.settle.min_duration_s",
                s.min_duration_s,
                "must be zero or positive",
                "set `fluidization.settle.min_duration_s` to e.g. 0.02",
            ));
        }
        let floor = s.min_duration_s.max(s.window_s);
        if !(s.max_duration_s.is_finite() && s.max_duration_s >= floor) {
            return Err(SceneError::invalid(
                "fluidization.settle.max_duration_s",
                s.max_duration_s,
                format!("must be at least `settle.min_duration_s` and `settle.window_s` ({floor})"),
                "raise `fluidization.settle.max_duration_s` (default 0.5)",
            ));
        }
        if !(self.ramp_s.is_finite() && self.ramp_s >= 0.0) {
            return Err(SceneError::invalid(
                "fluidization.ramp_s",
                self.ramp_s,
                "must be zero (a step) or positive",
                "set `fluidization.ramp_s` to 0 or a short ramp such as 0.01",
            ));
        }
        positive("fluidization.sample_every_s", self.sample_every_s)?;
        if !(self.roi_height_factor.is_finite() && self.roi_height_factor >= 1.0) {
            return Err(SceneError::invalid(
                "fluidization.roi_height_factor",
                self.roi_height_factor,
                "must be at least 1: the ROI must reach the bed's surface",
                "set `fluidization.roi_height_factor` to 1.1 (the paper's ROI)",
            ));
        }
        let r = self.void_fraction_rise;
        if !(r.is_finite() && r > 0.0 && r < 1.0) {
            return Err(SceneError::invalid(
                "fluidization.void_fraction_rise",
                r,
                "must lie in (0, 1)",
                "set `fluidization.void_fraction_rise` to 0.1 (default)",
            ));
        }
        positive("fluidization.steady_window_s", self.steady_window_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        let ok = FluidizationSection::with_diameter(2e-3);
        assert!(ok.validate().is_ok());
        let cases: [(&str, FluidizationSection); 6] = [
            (
                "fluidization.mean_diameter_m",
                FluidizationSection::with_diameter(0.0),
            ),
            (
                "fluidization.roi_height_factor",
                FluidizationSection {
                    roi_height_factor: 0.9,
                    ..ok.clone()
                },
            ),
            (
                "fluidization.void_fraction_rise",
                FluidizationSection {
                    void_fraction_rise: 1.5,
                    ..ok.clone()
                },
            ),
            (
                "fluidization.settle.max_duration_s",
                FluidizationSection {
                    settle: Settle {
                        max_duration_s: 0.01,
                        ..Settle::default()
                    },
                    ..ok.clone()
                },
            ),
            (
                "fluidization.settle.window_s",
                FluidizationSection {
                    settle: Settle {
                        window_s: 0.0,
                        ..Settle::default()
                    },
                    ..ok.clone()
                },
            ),
            (
                "fluidization.settle.mean_speed_m_s",
                FluidizationSection {
                    settle: Settle {
                        mean_speed_m_s: Some(-1e-3),
                        ..Settle::default()
                    },
                    ..ok.clone()
                },
            ),
        ];
        for (key, section) in cases {
            let msg = section.validate().expect_err("refused").to_string();
            assert!(msg.contains(key), "{key}: {msg}");
        }
    }
}
