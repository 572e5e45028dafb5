//! The course of a fluidization run, step by step: settling with the aperture closed,
//! the switch-on of the injection (`t = 0`, optionally ramped), the ROI's void-fraction
//! profiles every `sample_every_s` written to `space_time.csv`, the fluidized height
//! followed as they come, and the stop (`run.duration_s` after `t = 0`, or earlier by
//! `until`). The coupled run loop asks it what the aperture's velocity is and whether to
//! stop; it never touches the lattice itself. Its state between two steps
//! ([`InjectionState`]) goes into the run's checkpoints.

use std::ops::Range;
use std::path::Path;

use protocol::messages::ParticleState;
use scene::fluid::ApertureSource;
use scene::fluidization::{FluidizationSection, Until};
use scene::Scene;
use serde::{Deserialize, Serialize};

use super::detect::{analyze, is_steady, Analysis, Detector, Regime};
use super::figure;
use super::record::{self, SpaceTimeWriter};
use super::roi::{Roi, Solids};
use crate::kernel::fluid::Fluid;
use crate::output::atomic::Appender;
use crate::output::atomic::WriteError;
use crate::run::Status;

/// An output of the fluidization analysis could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A data file.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// A picture.
    #[error("{}{}", .0, crate::output::atomic::figure_remedy(.0))]
    Figure(#[from] figures::FigureError),
}

/// Why a fluidization run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// `run.duration_s` after `t = 0` was reached.
    Duration,
    /// `until = "chimney"`: the fluidized zone reached the surface.
    Chimney,
    /// `until = "steady"`: the fluidized height was steady over the window.
    Steady,
    /// Interrupted (Ctrl-C, SIGTERM) before the end.
    Interrupted,
    /// A failure ended the run before its end (`error` in `summary.json`).
    Failed,
}

/// The fluidization part of `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct FluidizationSummary {
    /// The final state (`static`, `fluidized_cavity`, `fluidized_chimney`); null when
    /// the injection never started.
    pub regime: Option<Regime>,
    /// Bed height above the aperture at `t = 0`, m.
    pub h0_m: Option<f64>,
    /// Time at which the fluidized zone reached the surface, s after `t = 0`.
    pub t0_s: Option<f64>,
    /// Mean growth rate `H_0 / t_0` (paper Eq. 36), m/s.
    pub v0_m_s: Option<f64>,
    /// Final fluidized height (median over the last `steady_window_s`), m.
    pub fluidized_height_m: Option<f64>,
    /// Median void fraction of the bed in the ROI at `t = 0`.
    pub bulk_void_fraction: Option<f64>,
    /// Injection velocity `U`, m/s.
    pub injection_velocity_m_s: f64,
    /// The aperture `[from, to]` along the bottom, m.
    pub aperture_m: [f64; 2],
    /// Simulated time of the settling phase, s.
    pub settle_time_s: f64,
    /// Whether the bed met the settling criterion (false: `settle.max_duration_s` ran out).
    pub settled: bool,
    /// The grains' mean displacement over the last settling window, over `d` (null when
    /// no window was completed).
    pub settle_displacement_fraction: Option<f64>,
    /// Simulated time after `t = 0`, s.
    pub injection_time_s: f64,
    /// What `until` asked for.
    pub until: &'static str,
    /// Why the run stopped.
    pub stop_reason: StopReason,
    /// `run.duration_s` minus the simulated injection time when `until` stopped the run
    /// early, else 0, s.
    pub simulated_time_saved_s: f64,
    /// ROI profiles recorded.
    pub samples: usize,
}

/// The two phases of the run.
#[derive(Debug)]
enum Phase {
    Settling {
        window: Option<SettleWindow>,
    },
    Injecting {
        switch_step: u64,
        detector: Box<Detector>,
        roi: Roi,
        writer: Box<SpaceTimeWriter>,
        times: Vec<f64>,
        heights: Vec<f64>,
        profiles: Vec<Vec<f64>>,
    },
}

/// What an [`Injection`] carries from one step to the next, in full precision: the
/// phase, the switch-on step, the samples so far, the settling verdict and the stop.
/// The rest (the ROI's columns, the detector, the file) follows from the scene and these.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InjectionState {
    /// Steps of the settling phase (the switch-on step once injecting).
    pub settle_steps: u64,
    /// Whether the bed met the settling criterion.
    pub settled: bool,
    /// The stop decided so far.
    pub stop: Option<StopReason>,
    /// The current settling window (`None` once injecting or before the first check).
    #[serde(default)]
    pub settle_window: Option<SettleWindow>,
    /// The last window's mean displacement over `d`.
    #[serde(default)]
    pub settle_displacement: Option<f64>,
    /// `None` while settling.
    pub injecting: Option<InjectingState>,
}

/// The start of the settling phase's current window: the grains' centres then.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SettleWindow {
    /// The step the window began after.
    pub step: u64,
    /// The grains' centres `[x, y]` then, m.
    pub centres: Vec<[f64; 2]>,
}

impl SettleWindow {
    fn of(step: u64, states: &[ParticleState]) -> Self {
        SettleWindow {
            step,
            centres: states.iter().map(|p| [p.x, p.y]).collect(),
        }
    }

    /// The grains' mean displacement since the window began, m.
    fn mean_displacement(&self, states: &[ParticleState]) -> f64 {
        let sum: f64 = states
            .iter()
            .zip(&self.centres)
            .map(|(p, c)| (p.x - c[0]).hypot(p.y - c[1]))
            .sum();
        sum / states.len().max(1) as f64
    }
}

/// The injecting phase's part of [`InjectionState`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InjectingState {
    /// The step of `t = 0`.
    pub switch_step: u64,
    /// Rows of the ROI.
    pub roi_rows: usize,
    /// Sample times, s after `t = 0`.
    pub times: Vec<f64>,
    /// Fluidized heights of the samples, m.
    pub heights: Vec<f64>,
    /// Void-fraction profiles of the samples (the first one defines the detector).
    pub profiles: Vec<Vec<f64>>,
    /// Bytes of `space_time.csv` written.
    pub space_time_bytes: u64,
}

/// Why an [`InjectionState`] does not fit the scene.
#[derive(Debug, thiserror::Error)]
pub enum RestoreError {
    /// The state's samples are inconsistent.
    #[error("the checkpoint's fluidization state is damaged ({0})")]
    Damaged(&'static str),
    /// `space_time.csv` could not be reopened.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Drives a fluidization run; see the module doc.
#[derive(Debug)]
pub struct Injection {
    section: FluidizationSection,
    title: String,
    /// Aperture columns of the lattice.
    pub columns: Range<usize>,
    /// Lattice injection velocity `[ux, uy]` at full strength.
    pub velocity: [f64; 2],
    source: ApertureSource,
    u_si: f64,
    aperture_m: [f64; 2],
    dt: f64,
    h: f64,
    ny: usize,
    sample_steps: u64,
    duration_steps: u64,
    phase: Phase,
    settle_steps: u64,
    settled: bool,
    settle_displacement: Option<f64>,
    stop: Option<StopReason>,
}

fn steps_of(seconds: f64, dt: f64) -> u64 {
    ((seconds / dt).round() as u64).max(1)
}

impl Injection {
    /// The controller of `scene`, or `None` for a scene without `[fluidization]`.
    pub fn of_scene(scene: &Scene) -> Option<Self> {
        let section = scene.fluidization.clone()?;
        let fluid = scene.fluid.as_ref()?;
        let aperture = fluid.aperture()?;
        let units = fluid.units();
        let h = units.h;
        let first = ((aperture.from_m / h - 0.5).ceil().max(0.0)) as usize;
        let last = ((aperture.to_m / h - 0.5).floor() as usize).min(fluid.nodes_x - 1);
        let v = aperture.velocity_m_s;
        Some(Injection {
            sample_steps: steps_of(section.sample_every_s, units.dt),
            duration_steps: scene.run.total_steps(units.dt),
            section,
            title: scene.title.clone(),
            columns: first..last + 1,
            velocity: v.map(|c| units.velocity_to_lattice(c)),
            u_si: v[0].hypot(v[1]),
            aperture_m: [aperture.from_m, aperture.to_m],
            source: aperture.source,
            dt: units.dt,
            h,
            ny: fluid.nodes_y,
            phase: Phase::Settling { window: None },
            settle_steps: 0,
            settled: false,
            settle_displacement: None,
            stop: None,
        })
    }

    /// Upper bound of the run's steps (settling at its longest), for the progress bar.
    pub fn max_steps(&self) -> u64 {
        steps_of(self.section.settle.max_duration_s, self.dt) + self.duration_steps
    }

    /// The title and simulated time of a picture of the state after `done` steps: while the
    /// bed settles, `title (settling)` with the time since the start; once injecting, the
    /// time since the switch-on, which is the run's `t = 0` (Sec. III A of the paper counts
    /// from the start of the injection, as `space_time.csv` and `fluidized_height.csv` do).
    pub fn picture_clock(&self, title: &str, done: u64) -> (String, f64) {
        match &self.phase {
            Phase::Settling { .. } => (format!("{title} (settling)"), done as f64 * self.dt),
            Phase::Injecting { switch_step, .. } => (
                title.to_string(),
                done.saturating_sub(*switch_step) as f64 * self.dt,
            ),
        }
    }

    /// Share of the injection velocity applied in the step after `done` steps: 0 while
    /// settling, then the ramp up to 1.
    pub fn strength(&self, done: u64) -> f64 {
        match &self.phase {
            Phase::Settling { .. } => 0.0,
            Phase::Injecting { switch_step, .. } => {
                let ramp = self.section.ramp_s;
                if ramp <= 0.0 {
                    1.0
                } else {
                    (((done - switch_step + 1) as f64 * self.dt) / ramp).min(1.0)
                }
            }
        }
    }

    /// Sets the aperture's velocity for the step after `done` steps: the Zou–He velocity of
    /// the bottom patch, or the velocity of the inlet's nodes (periodic closure).
    pub fn apply(&self, done: u64, fluid: &mut Fluid) {
        let k = self.strength(done);
        let [ux, uy] = self.velocity.map(|c| k * c);
        // An inlet is vertical (`fluid.inlet` refuses a horizontal component).
        match self.source {
            ApertureSource::BottomPatch => fluid.set_bottom_velocity(self.columns.clone(), ux, uy),
            ApertureSource::Inlet(i) => {
                if let Some(inlet) = fluid.inlets.get_mut(i) {
                    inlet.u = uy;
                }
            }
        }
    }

    /// The state after the steps observed so far (for a checkpoint; flush the file with
    /// [`Injection::sync`] first).
    pub fn state(&self) -> InjectionState {
        InjectionState {
            settle_steps: self.settle_steps,
            settled: self.settled,
            stop: self.stop,
            settle_window: match &self.phase {
                Phase::Settling { window } => window.clone(),
                Phase::Injecting { .. } => None,
            },
            settle_displacement: self.settle_displacement,
            injecting: match &self.phase {
                Phase::Settling { .. } => None,
                Phase::Injecting {
                    switch_step,
                    roi,
                    writer,
                    times,
                    heights,
                    profiles,
                    ..
                } => Some(InjectingState {
                    switch_step: *switch_step,
                    roi_rows: roi.rows,
                    times: times.clone(),
                    heights: heights.clone(),
                    profiles: profiles.clone(),
                    space_time_bytes: writer.len(),
                }),
            },
        }
    }

    /// Syncs `space_time.csv` to disk.
    pub fn sync(&mut self) -> Result<(), WriteError> {
        match &mut self.phase {
            Phase::Settling { .. } => Ok(()),
            Phase::Injecting { writer, .. } => writer.sync(),
        }
    }

    /// Continues from `state` (of a checkpoint of a run of the same scene), reopening
    /// `out/space_time.csv` at its length then.
    pub fn restore(&mut self, state: &InjectionState, out: &Path) -> Result<(), RestoreError> {
        self.settle_steps = state.settle_steps;
        self.settled = state.settled;
        self.settle_displacement = state.settle_displacement;
        self.stop = state.stop;
        self.phase = match &state.injecting {
            // The checkpoint's manifest has already matched the particle count.
            None => Phase::Settling {
                window: state.settle_window.clone(),
            },
            Some(s) => {
                let first = s
                    .profiles
                    .first()
                    .ok_or(RestoreError::Damaged("no profile"))?;
                if s.times.len() != s.profiles.len() || s.heights.len() != s.profiles.len() {
                    return Err(RestoreError::Damaged("samples of unequal count"));
                }
                if first.len() != s.roi_rows || s.roi_rows > self.ny {
                    return Err(RestoreError::Damaged("ROI rows"));
                }
                let fz = &self.section;
                let (d, rise) = (fz.mean_diameter_m, fz.void_fraction_rise);
                let file = Appender::resume(&out.join(record::SPACE_TIME), s.space_time_bytes)?;
                Phase::Injecting {
                    switch_step: s.switch_step,
                    detector: Box::new(Detector::new(first, self.h, d, rise)),
                    roi: Roi {
                        columns: self.columns.clone(),
                        rows: s.roi_rows,
                    },
                    writer: Box::new(SpaceTimeWriter::resumed(file, s.roi_rows)),
                    times: s.times.clone(),
                    heights: s.heights.clone(),
                    profiles: s.profiles.clone(),
                }
            }
        };
        Ok(())
    }

    /// Whether the run should stop after `done` steps.
    pub fn stop_reason(&self) -> Option<StopReason> {
        self.stop
    }

    /// Called after each coupling step with the grains' solid fraction of that step and
    /// the particle states it used; settles, switches on, samples the ROI and decides on
    /// the stop.
    pub fn observe(
        &mut self,
        done: u64,
        solids: Solids,
        states: &[ParticleState],
        out: &Path,
    ) -> Result<(), WriteError> {
        let switch = match &mut self.phase {
            Phase::Settling { window } => {
                if !done.is_multiple_of(self.sample_steps) {
                    return Ok(());
                }
                let elapsed = done as f64 * self.dt;
                let s = &self.section.settle;
                let mut settled = false;
                match window {
                    Some(w) if done - w.step >= steps_of(s.window_s, self.dt) => {
                        let disp = w.mean_displacement(states) / self.section.mean_diameter_m;
                        self.settle_displacement = Some(disp);
                        let slow = s.mean_speed_m_s.is_none_or(|v| {
                            let sum: f64 = states.iter().map(|p| p.vx.hypot(p.vy)).sum();
                            sum / (states.len().max(1) as f64) < v
                        });
                        settled = elapsed >= s.min_duration_s
                            && disp < s.max_mean_displacement_fraction
                            && slow;
                        *w = SettleWindow::of(done, states);
                    }
                    Some(_) => {}
                    None => *window = Some(SettleWindow::of(done, states)),
                }
                (settled || elapsed >= s.max_duration_s).then_some(settled)
            }
            Phase::Injecting {
                switch_step,
                detector,
                roi,
                writer,
                times,
                heights,
                profiles,
            } => {
                let n = done - *switch_step;
                if n.is_multiple_of(self.sample_steps) {
                    let t = n as f64 * self.dt;
                    let p = roi.void_profile(solids);
                    writer.sample(t, &p)?;
                    let hf = detector.height(&p);
                    times.push(t);
                    heights.push(hf);
                    profiles.push(p);
                    let d = self.section.mean_diameter_m;
                    self.stop = match self.section.until {
                        Until::Chimney if detector.reached_surface(hf) => Some(StopReason::Chimney),
                        Until::Steady
                            if is_steady(times, heights, self.section.steady_window_s, d) =>
                        {
                            Some(StopReason::Steady)
                        }
                        _ => None,
                    };
                }
                if self.stop.is_none() && n >= self.duration_steps {
                    self.stop = Some(StopReason::Duration);
                }
                None
            }
        };
        if let Some(settled) = switch {
            self.settled = settled;
            self.switch_on(done, solids, out)?;
        }
        Ok(())
    }

    /// `t = 0`: measures the bed in the full-height column above the aperture, fixes the
    /// ROI, and records its first profile.
    fn switch_on(&mut self, done: u64, solids: Solids, out: &Path) -> Result<(), WriteError> {
        self.settle_steps = done;
        let full = Roi {
            columns: self.columns.clone(),
            rows: self.ny,
        }
        .void_profile(solids);
        let fz = &self.section;
        let (d, rise) = (fz.mean_diameter_m, fz.void_fraction_rise);
        let rows = Detector::new(&full, self.h, d, rise).roi_rows(fz.roi_height_factor);
        let roi = Roi {
            columns: self.columns.clone(),
            rows: if rows == 0 { self.ny } else { rows },
        };
        // H_0 and the reference profile from the stored rows, as `analyze` will see them.
        let first = full[..roi.rows].to_vec();
        let detector = Box::new(Detector::new(&first, self.h, d, rise));
        let mut writer = SpaceTimeWriter::create(out, roi.rows)?;
        writer.sample(0.0, &first)?;
        self.phase = Phase::Injecting {
            switch_step: done,
            detector,
            roi,
            writer: Box::new(writer),
            times: vec![0.0],
            heights: vec![0.0],
            profiles: vec![first],
        };
        Ok(())
    }

    /// Ends the run: closes `space_time.csv`, writes `fluidized_height.csv`, and returns
    /// the summary. `done` is the number of steps run, `status` how the run loop ended.
    pub fn finish(
        self,
        done: u64,
        status: Status,
        out: &Path,
    ) -> Result<FluidizationSummary, OutputError> {
        let stop = match (status, self.stop) {
            (Status::Interrupted, _) => StopReason::Interrupted,
            (Status::Completed | Status::Converged, Some(reason)) => reason,
            _ => StopReason::Failed,
        };
        let mut summary = FluidizationSummary {
            regime: None,
            h0_m: None,
            t0_s: None,
            v0_m_s: None,
            fluidized_height_m: None,
            bulk_void_fraction: None,
            injection_velocity_m_s: self.u_si,
            aperture_m: self.aperture_m,
            settle_time_s: done as f64 * self.dt,
            settled: self.settled,
            settle_displacement_fraction: self.settle_displacement,
            injection_time_s: 0.0,
            until: self.section.until.name(),
            stop_reason: stop,
            simulated_time_saved_s: 0.0,
            samples: 0,
        };
        if let Phase::Injecting {
            switch_step,
            detector,
            writer,
            times,
            profiles,
            ..
        } = self.phase
        {
            writer.finish()?;
            let a = analyze(&detector, &times, &profiles, self.section.steady_window_s);
            record::write_heights(out, &times, &a.fluidized_height_m)?;
            let title = format!("{}: space–time diagram", self.title);
            figure::write_space_time(out, &title, &times, &profiles, self.h, &a)?;
            let injected = (done - switch_step) as f64 * self.dt;
            summary.settle_time_s = switch_step as f64 * self.dt;
            summary.injection_time_s = injected;
            if matches!(stop, StopReason::Chimney | StopReason::Steady) {
                summary.simulated_time_saved_s =
                    (self.duration_steps as f64 * self.dt - injected).max(0.0);
            }
            summary.samples = times.len();
            summary.fill(&a);
        }
        Ok(summary)
    }
}

impl FluidizationSummary {
    /// Copies the analysis into the summary.
    pub fn fill(&mut self, a: &Analysis) {
        self.regime = Some(a.regime);
        self.h0_m = Some(a.h0_m);
        self.t0_s = a.t0_s;
        self.v0_m_s = a.v0_m_s;
        self.fluidized_height_m = Some(a.final_fluidized_height_m);
        self.bulk_void_fraction = Some(a.bulk_void_fraction);
    }
}
