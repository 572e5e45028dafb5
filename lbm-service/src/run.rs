//! Runs a fluid-only scene: steps the lattice, watches the guards and the steady
//! criterion, and writes the run directory (resolved scene, `series.csv`, `.vti` fields,
//! probes, PNG, `summary.json`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use scene::fluid::{Condition, FluidSection};
use scene::units::LatticeUnits;
use scene::Scene;
use serde::Serialize;

use crate::guard::{self, Divergence};
use crate::kernel::fluid::Fluid;
use crate::obstacle_loads::{self, ObstacleLoad};
use crate::output::atomic::{self, Appender, Reserved, WriteError};
use crate::output::pvd;
use crate::output::vti::{self, Field};
use crate::probe;

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The fluid diverged; outputs up to the last good state are kept.
    #[error(transparent)]
    Diverged(#[from] Divergence),
    /// An output file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The picture could not be drawn or written.
    #[error("{}{}", .0, crate::output::atomic::figure_remedy(.0))]
    Figure(#[from] figures::FigureError),
    /// The scene has no fluid to run.
    #[error("the scene has no [fluid] table; a fluid run needs one")]
    NoFluid,
    /// `[fluid.initial_field]` cannot be used.
    #[error(transparent)]
    InitialField(#[from] crate::initial_field::InitialFieldError),
}

impl Failure for RunError {
    /// A fluid-only run fails on the fluid service alone.
    fn failure(&self) -> (FailedSide, FailureReason) {
        let reason = match self {
            RunError::Diverged(_) => FailureReason::Diverged,
            RunError::Write(_) | RunError::Figure(_) => FailureReason::Output,
            RunError::NoFluid | RunError::InitialField(_) => FailureReason::Scene,
        };
        (FailedSide::FluidService, reason)
    }
}

/// What ended the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// All requested steps ran.
    Completed,
    /// The steady criterion was met.
    Converged,
    /// A guard stopped the run.
    Diverged,
    /// SIGINT/SIGTERM stopped the run; the outputs so far are kept.
    Interrupted,
    /// Another failure stopped the run (a peer died or hung, an output could not be
    /// written): `error` says which; the outputs so far are kept.
    Failed,
}

/// Which program a failed (or diverged) run failed on, `summary.json`'s `failed_side`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FailedSide {
    /// `lbm-service`: the fluid, its outputs, its scene or checkpoint.
    FluidService,
    /// The DEM adapter (`dem-adapter serve`, or another program speaking the protocol).
    DemAdapter,
}

/// Why a run failed, in one word of a fixed set: `summary.json`'s `reason` (its `error`
/// says it in a sentence, with the file or the peer it names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureReason {
    /// A guard stopped the fluid (status `diverged`).
    Diverged,
    /// An output file or picture could not be written (a full disk, a removed directory).
    Output,
    /// A checkpoint could not be written.
    Checkpoint,
    /// The checkpoint a run resumes from does not fit it (or the adapter was not given it).
    Resume,
    /// The scene cannot be run as it is (found only once the run started).
    Scene,
    /// The adapter's process ended without a stop (killed, crashed).
    Died,
    /// The spawned adapter exited before it connected.
    ExitedBeforeConnecting,
    /// Nothing connected within the handshake timeout.
    DidNotConnect,
    /// The peer's process is alive but sent nothing within `peer_timeout_s`.
    Hung,
    /// The peer closed its end without a stop.
    Disconnected,
    /// The handshake refused the adapter (another scene, other particles, version, …).
    Refused,
    /// The adapter stopped the run because of a failure on its side (a DEM blow-up, an
    /// unusable force, a checkpoint it could not write).
    Stopped,
    /// A message broke the protocol (out of order, wrong length, malformed).
    Protocol,
    /// The shared-memory transport itself failed.
    Transport,
    /// The adapter exited with a failure status after the run had ended.
    ExitStatus,
}

/// Contents of `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Scene title.
    pub title: String,
    /// What ended the run.
    pub status: Status,
    /// Steps run.
    pub steps: u64,
    /// Simulated time (s).
    pub simulated_time_s: f64,
    /// Wall time of the stepping loop (s).
    pub wall_time_s: f64,
    /// Million lattice-node updates per second of the stepping loop, outputs included.
    pub mlups: f64,
    /// Last relative velocity change of the steady criterion, if checked.
    pub final_residual: Option<f64>,
    /// Lattice spacing (m).
    pub h_m: f64,
    /// Time step (s).
    pub dt_s: f64,
    /// Relaxation time τ.
    pub tau: f64,
    /// Nodes along x and y.
    pub nodes: [usize; 2],
    /// Threads used.
    pub threads: usize,
    /// Lid speed (m/s), for cavity scenes (moving top wall, three static walls).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lid_speed_si: Option<f64>,
    /// Cavity side (m), for cavity scenes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub length_si: Option<f64>,
    /// Primary vortex of a cavity scene: centre `[x, y]` (m from the lower-left corner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vortex_center_m: Option<[f64; 2]>,
    /// Stream-function minimum of a cavity scene (m²/s per unit depth).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vortex_psi_m2_s: Option<f64>,
    /// Why the run did not complete: the guard's message when it diverged, the failure
    /// (with the file or the peer it names) when it failed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// For a failed or diverged run: the program it failed on.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failed_side: Option<FailedSide>,
    /// For a failed or diverged run: why, in one word ([`FailureReason`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<FailureReason>,
    /// The loads on the scene's obstacles in the last step, in their order.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<ObstacleLoad>,
}

impl Summary {
    /// The summary of `steps` steps of the fluid of `scene` that took `wall` seconds; the
    /// cavity, residual and error fields start empty.
    pub fn of_run(scene: &Scene, status: Status, steps: u64, wall: f64) -> Option<Self> {
        let fl = scene.fluid.as_ref()?;
        let units = fl.units();
        let nodes = (fl.nodes_x * fl.nodes_y) as f64;
        Some(Summary {
            title: scene.title.clone(),
            status,
            steps,
            simulated_time_s: steps as f64 * units.dt,
            wall_time_s: wall,
            mlups: nodes * steps as f64 / wall.max(1e-12) / 1e6,
            final_residual: None,
            h_m: units.h,
            dt_s: units.dt,
            tau: units.tau,
            nodes: [fl.nodes_x, fl.nodes_y],
            threads: rayon::current_num_threads(),
            lid_speed_si: None,
            length_si: None,
            vortex_center_m: None,
            vortex_psi_m2_s: None,
            error: None,
            failed_side: None,
            reason: None,
            obstacles: Vec::new(),
        })
    }

    /// This summary with `failure`'s message, side and reason (as it was for none).
    pub fn failing<E: Failure>(self, failure: Option<&E>) -> Self {
        match failure {
            Some(e) => {
                let (side, reason) = e.failure();
                Summary {
                    error: Some(e.to_string()),
                    failed_side: Some(side),
                    reason: Some(reason),
                    ..self
                }
            }
            None => self,
        }
    }
}

/// A failure that `summary.json` records: its message (`error`), the side it happened on
/// (`failed_side`) and its reason in one word (`reason`).
pub trait Failure: std::fmt::Display {
    /// The side and the reason.
    fn failure(&self) -> (FailedSide, FailureReason);
}

/// Options of a run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output directory (created).
    pub out: PathBuf,
    /// Show a progress bar on a terminal.
    pub progress: bool,
}

/// `(lid speed, side)` of a lid-driven cavity scene.
fn cavity(fluid: &FluidSection) -> Option<(f64, f64)> {
    let b = &fluid.boundaries;
    match (b.top, b.left, b.right, b.bottom) {
        (
            Condition::MovingWall { velocity_m_s },
            Condition::Wall,
            Condition::Wall,
            Condition::Wall,
        ) if b.patch.is_empty() => {
            Some((velocity_m_s[0].hypot(velocity_m_s[1]), fluid.size_m()[0]))
        }
        _ => None,
    }
}

/// Relative change `max|u − u_prev| / max|u|` since the last check; updates `prev`.
fn residual(fluid: &Fluid, prev: &mut [(f64, f64)]) -> f64 {
    let (change, speed) = velocity_change(fluid, prev);
    relative_change(change, speed)
}

/// `change / speed`, or `change` when nothing moves.
pub(crate) fn relative_change(change: f64, speed: f64) -> f64 {
    if speed > 0.0 {
        change / speed
    } else {
        change
    }
}

/// `(max|u − u_prev|, max|u|)` over the nodes since the last check, lattice units; updates
/// `prev`.
pub(crate) fn velocity_change(fluid: &Fluid, prev: &mut [(f64, f64)]) -> (f64, f64) {
    let nx = fluid.geo.nx;
    let (mut dmax, mut umax) = (0.0f64, 0.0f64);
    for (k, p) in prev.iter_mut().enumerate() {
        let s = fluid.node(k % nx, k / nx);
        dmax = dmax.max((s.ux - p.0).hypot(s.uy - p.1));
        umax = umax.max(s.ux.hypot(s.uy));
        *p = (s.ux, s.uy);
    }
    (dmax, umax)
}

/// Writes density and velocity (SI: kg/m³ and m/s), the static solid mask and, in coupled
/// runs, the particles' solid fraction of the current state as `.vti`.
pub fn write_fields(
    fluid: &Fluid,
    units: &LatticeUnits,
    solid_fraction: Option<&[f64]>,
    path: &Path,
) -> Result<(), WriteError> {
    let (nx, ny) = (fluid.geo.nx, fluid.geo.ny);
    let n = nx * ny;
    let (mut rho, mut ux, mut uy) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    fluid.fields(&mut rho, &mut ux, &mut uy);
    let density: Vec<f64> = rho.iter().map(|r| r * units.rho).collect();
    let mut velocity = vec![0.0; 3 * n];
    for k in 0..n {
        velocity[3 * k] = units.velocity_to_si(ux[k]);
        velocity[3 * k + 1] = units.velocity_to_si(uy[k]);
    }
    let solid: Vec<f64> = fluid.geo.solid.iter().map(|&s| s as u8 as f64).collect();
    let mut fields = vec![
        Field {
            name: "density",
            components: 1,
            data: &density,
        },
        Field {
            name: "velocity",
            components: 3,
            data: &velocity,
        },
        Field {
            name: "solid",
            components: 1,
            data: &solid,
        },
    ];
    if let Some(phi) = solid_fraction {
        fields.push(Field {
            name: "solid_fraction",
            components: 1,
            data: phi,
        });
    }
    vti::write(path, nx, ny, units.h, &fields)
}

/// Writes a picture of the velocity magnitude (m/s) of the fluid at `time_s` on the
/// lattice (`velocity.png`, the frames of a coupled run), axes in mm, wall nodes grey, with
/// `grains` drawn over it: outlines, or filled on their own colour bar `grains_bar`; the
/// fluid's colour bar runs from 0 to the largest speed.
pub fn write_picture(
    fluid: &Fluid,
    units: &LatticeUnits,
    grains: &[figures::Disk],
    grains_bar: Option<figures::ColourBar>,
    title: &str,
    time_s: f64,
    path: &Path,
) -> Result<(), figures::FigureError> {
    let (nx, ny) = (fluid.geo.nx, fluid.geo.ny);
    let speed: Vec<f64> = (0..nx * ny)
        .map(|k| {
            let s = fluid.node(k % nx, k / nx);
            units.velocity_to_si(s.ux.hypot(s.uy))
        })
        .collect();
    let max = speed.iter().copied().fold(0.0, f64::max);
    let mm = units.h * 1e3;
    figures::field_map(
        path,
        &figures::FieldMap {
            title,
            time_s: Some(time_s),
            nx,
            ny,
            cell_mm: mm,
            values: &speed,
            mask: &fluid.geo.solid,
            bar: figures::ColourBar {
                label: "velocity magnitude (m/s)",
                min: 0.0,
                max,
            },
            disks: grains,
            disks_bar: grains_bar,
            width_px: PICTURE_WIDTH_PX,
        },
    )
}

/// The fields of a run stopped by the guards, as they were found.
pub const DIVERGED_FIELDS: &str = "fluid_diverged.vti";

/// Width of `velocity.png` (pixels).
pub const PICTURE_WIDTH_PX: u32 = 1200;

pub(crate) fn write_probes(
    scene: &Scene,
    fluid: &Fluid,
    units: &LatticeUnits,
    dir: &Path,
) -> Result<(), WriteError> {
    if scene.probe.is_empty() {
        return Ok(());
    }
    std::fs::create_dir_all(dir).map_err(|source| WriteError {
        path: dir.to_path_buf(),
        source,
    })?;
    for p in &scene.probe {
        let lat = |q: [f64; 2]| q.map(|c| c / units.h);
        let samples = probe::sample_line(fluid, lat(p.from_m), lat(p.to_m), p.points);
        atomic::write(&dir.join(format!("{}.csv", p.name)), |w| {
            use std::io::Write;
            writeln!(w, "x,y,ux,uy,rho")?;
            for s in &samples {
                writeln!(
                    w,
                    "{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}",
                    s.x * units.h,
                    s.y * units.h,
                    units.velocity_to_si(s.state.ux),
                    units.velocity_to_si(s.state.uy),
                    s.state.rho * units.rho
                )?;
            }
            Ok(())
        })?;
    }
    Ok(())
}

/// Creates the run directory `out` and writes the resolved scene into it.
pub fn start_output(scene: &Scene, out: &Path) -> Result<(), WriteError> {
    std::fs::create_dir_all(out).map_err(|source| WriteError {
        path: out.to_path_buf(),
        source,
    })?;
    let resolved = toml::to_string_pretty(scene).unwrap_or_default();
    let path = out.join("scene.toml");
    // A run of a scene file kept in its own output directory (`fluidize`, a rerun) leaves
    // that file alone: it holds the same scene, and the DEM adapter reads it.
    let same = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| toml::from_str::<Scene>(&t).ok())
        .is_some_and(|s| &s == scene);
    if same {
        return Ok(());
    }
    atomic::write(&path, |w| std::io::Write::write_all(w, resolved.as_bytes()))
}

/// The node states of `[fluid.initial_field]`, if the scene has one, its path relative to
/// the working directory (`lbm-service` makes it absolute against the scene file's
/// directory when it loads the scene).
pub fn initial_states(
    fl: &scene::fluid::FluidSection,
) -> Result<Option<crate::initial_field::NodeStates>, crate::initial_field::InitialFieldError> {
    fl.initial_field
        .as_ref()
        .map(|f| crate::initial_field::read(f, fl, Path::new(".")))
        .transpose()
}

/// Runs the fluid of `scene` and writes its outputs into `opts.out`. SIGINT/SIGTERM, once
/// [`crate::interrupt::install`] ran, stop it after the step under way with its outputs
/// kept (status interrupted).
pub fn run_fluid(scene: &Scene, opts: &RunOptions) -> Result<Summary, RunError> {
    let fl = scene.fluid.as_ref().ok_or(RunError::NoFluid)?;
    let units = fl.units();
    let out = &opts.out;
    let initial = initial_states(fl)?;
    start_output(scene, out)?;
    let summary_file = reserve_summary(out)?;

    let mut fluid = Fluid::from_scene(fl);
    if let Some(states) = &initial {
        fluid.set_initial_states(states);
    }
    let total = scene.run.total_steps(units.dt);
    let out_cfg = &scene.output;
    let mut series = Appender::create(
        &out.join("series.csv"),
        &format!(
            "step,time_s,mass_kg_per_m,max_velocity_m_s,max_mach,residual{}",
            obstacle_loads::header(fl)
        ),
    )?;
    let n_nodes = fl.nodes_x * fl.nodes_y;
    let mut prev = vec![(0.0, 0.0); n_nodes];
    let mut last_residual: Option<f64> = None;
    let bar = progress_bar(opts.progress, total);
    let cell_mass = units.rho * units.h * units.h;
    let t0 = Instant::now();
    let mut status = Status::Completed;
    let mut step = 0;
    // The stepping loop; an error (a guard's stop, an output that cannot be written) ends
    // it, and the run still closes its files and writes its summary below.
    let stepped = (|| -> Result<(), RunError> {
        while step < total {
            fluid.step();
            step += 1;
            // Read once per step, so that the step that stops has its series row.
            let interrupted = crate::interrupt::requested();
            let is_series = step % out_cfg.series_every_steps == 0 || step == total || interrupted;
            let is_guard = step % fl.guards.check_every_steps == 0;
            let mut steady_now = false;
            if let Some(st) = &scene.run.steady {
                if step % st.check_every_steps == 0 {
                    let r = residual(&fluid, &mut prev);
                    last_residual = Some(r);
                    steady_now = r < st.tolerance && step > st.check_every_steps;
                }
            }
            if is_series || is_guard || steady_now {
                let scan = guard::scan(&fluid, step, fl.guards.max_mach)?;
                if is_series || steady_now {
                    series.line(&format!(
                        "{step},{:.9e},{:.12e},{:.9e},{:.6e},{}{}",
                        step as f64 * units.dt,
                        scan.mass * cell_mass,
                        units.velocity_to_si(scan.max_speed),
                        scan.max_speed * 3f64.sqrt(),
                        last_residual
                            .map(|r| format!("{r:.6e}"))
                            .unwrap_or_default(),
                        obstacle_loads::row(&obstacle_loads::loads(&fluid, fl)),
                    ))?;
                }
            }
            // A killed run keeps the rows up to its last guard check, and up to about a
            // second before its death: a system call per guard check, not per row.
            if is_guard {
                series.flush()?;
            } else {
                series.flush_if_due()?;
            }
            if out_cfg.vtk_every_steps > 0 && step % out_cfg.vtk_every_steps == 0 {
                write_fields(
                    &fluid,
                    &units,
                    None,
                    &out.join(format!("fluid_{step:09}.vti")),
                )?;
                pvd::write_collection(out, "fluid", "vti", units.dt)?;
            }
            if let Some(b) = &bar {
                b.set_position(step);
            }
            if steady_now {
                status = Status::Converged;
                break;
            }
            if interrupted {
                status = Status::Interrupted;
                break;
            }
        }
        Ok(())
    })();
    let wall = t0.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    // The first failure is the one reported; the rows written before it are kept.
    let mut failure = stepped.err();
    keep_first(&mut failure, series.finish());
    match &failure {
        None => {
            let finals = write_fields(&fluid, &units, None, &out.join("fluid_final.vti"))
                .and_then(|()| write_probes(scene, &fluid, &units, &out.join("probes")))
                .map_err(RunError::from)
                .and_then(|()| {
                    if !out_cfg.png {
                        return Ok(());
                    }
                    let time_s = step as f64 * units.dt;
                    let picture = out.join("velocity.png");
                    write_picture(&fluid, &units, &[], None, &scene.title, time_s, &picture)
                        .map_err(RunError::from)
                });
            keep_first(&mut failure, finals);
        }
        Some(RunError::Diverged(_)) => {
            status = Status::Diverged;
            // The fields as the guard found them, to locate the blow-up in ParaView.
            if let Err(e) = write_fields(&fluid, &units, None, &out.join(DIVERGED_FIELDS)) {
                eprintln!("warning: {e}");
            }
        }
        Some(_) => {}
    }
    if failure
        .as_ref()
        .is_some_and(|f| !matches!(f, RunError::Diverged(_)))
    {
        status = Status::Failed;
    }
    let cav = cavity(fl);
    let vortex =
        (cav.is_some() && failure.is_none()).then(|| crate::vortex::primary_vortex(&fluid));
    let summary = Summary {
        final_residual: last_residual,
        lid_speed_si: cav.map(|c| c.0),
        length_si: cav.map(|c| c.1),
        vortex_center_m: vortex.map(|v| [v.x * units.h, v.y * units.h]),
        vortex_psi_m2_s: vortex.map(|v| units.velocity_to_si(v.psi) * units.h),
        obstacles: obstacle_loads::loads(&fluid, fl),
        ..Summary::of_run(scene, status, step, wall)
            .ok_or(RunError::NoFluid)?
            .failing(failure.as_ref())
    };
    let written = write_summary(summary_file, &summary);
    match failure {
        Some(e) => {
            if let Err(w) = written {
                eprintln!("warning: {w}");
            }
            Err(e)
        }
        None => written.map(|()| summary).map_err(RunError::from),
    }
}

/// Records the error of `result` in `first` unless an earlier failure is there: what a run
/// reports is what stopped it, not what failed after it.
pub(crate) fn keep_first<E, F: Into<E>>(first: &mut Option<E>, result: Result<(), F>) {
    if let Err(e) = result {
        first.get_or_insert(e.into());
    }
}

/// Bytes held for `summary.json` from the start of a run ([`Reserved`]), so that a run
/// stopped by a full disk still records why: the largest summaries (a coupled
/// fluidization run) take about 3 KB.
pub const SUMMARY_RESERVE: usize = 16 * 1024;

/// Holds the space of `out/summary.json` ([`SUMMARY_RESERVE`]).
pub fn reserve_summary(out: &Path) -> Result<Reserved, WriteError> {
    Reserved::create(&out.join("summary.json"), SUMMARY_RESERVE)
}

/// Writes `summary` as JSON into its reserved file.
pub fn write_summary(file: Reserved, summary: &impl Serialize) -> Result<(), WriteError> {
    let json = serde_json::to_string_pretty(summary).unwrap_or_default();
    file.write(json.as_bytes())
}

/// Replaces `out/summary.json` of a run that has ended with `summary`, when what ended it
/// is known only afterwards (the spawned adapter's exit status).
pub fn rewrite_summary(out: &Path, summary: &impl Serialize) -> Result<(), WriteError> {
    let json = serde_json::to_string_pretty(summary).unwrap_or_default();
    atomic::write(&out.join("summary.json"), |w| {
        std::io::Write::write_all(w, json.as_bytes())
    })
}

/// Replaces the `error` of the run's `out/summary.json` with `message`, which says more
/// than the run could when it wrote the summary (the spawned adapter's exit status and its
/// last lines on stderr, known once the child has ended). A missing or unreadable summary
/// is left alone: there is nothing to amend.
pub fn amend_summary_error(out: &Path, message: &str) -> Result<(), WriteError> {
    let Ok(text) = std::fs::read_to_string(out.join("summary.json")) else {
        return Ok(());
    };
    let Ok(mut summary) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Ok(());
    };
    match summary.get_mut("error") {
        Some(error) => *error = serde_json::Value::String(message.to_string()),
        None => return Ok(()),
    }
    rewrite_summary(out, &summary)
}

pub(crate) fn progress_bar(enabled: bool, total: u64) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !enabled || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(total);
    let style = indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} steps  {per_sec}  elapsed {elapsed}  ETA {eta}",
    );
    if let Ok(style) = style {
        bar.set_style(style);
    }
    Some(bar)
}
