//! Runs a coupled scene from the fluid side: handshake with the DEM adapter, then per
//! coupling step receive `ParticleState[n]`, map the disks, run the fluid step with the
//! partially saturated coupling (`psm`) or the interpolated bounce-back (`ibb`, `[coupling]
//! method = "bouzidi"`), and send `HydroForce[n]` (see `protocol::coupling` for the state
//! machine). The transport is a type parameter: iceoryx2 between processes, or the
//! in-process one in tests.
//!
//! Checkpoints (`crate::checkpoint`): with an adapter that can write its half, the run asks
//! for one every `output.checkpoint_every_steps` steps, every
//! `output.checkpoint_every_minutes`, at its end, and on SIGINT/SIGTERM, which then finish
//! the step under way and stop after its checkpoint. [`run_coupled_from`] continues a run
//! from a checkpoint, appending to its files from where they were at the checkpoint. With
//! the interpolated coupling a resumed run rebuilds the grains' nodes from the first
//! states it receives: the nodes the grains uncover in that first step then start from the
//! checkpoint's rest populations of solid nodes instead of the refill, so a resumed run
//! is close to, not bit for bit, the uninterrupted one.

use std::time::Instant;

use protocol::coupling::{
    despite_termination, Expected, Incoming, ServiceSide, StepError, Timeouts,
};
use protocol::messages::{HydroForce, ParticleState};
use protocol::transport::{ServiceRole, Transport, TransportError};
use scene::coupling::CouplingSection;
use scene::units::LatticeUnits;
use scene::Scene;

use crate::checkpoint::{Restart, Schedule, ServiceState, WallTimes};
pub use crate::coupled_error::CoupledError;
use crate::coupled_output::{
    animate_frames, picture_clock, records, write_particles_csv, write_state_picture,
};
use crate::coupled_summary::Samples;
pub use crate::coupled_summary::{CoupledSummary, StepBreakdown};
use crate::fluidization::control::Injection;
use crate::fluidization::roi::Solids;
use crate::guard;
use crate::kernel::coverage::SolidFraction;
use crate::kernel::fluid::Fluid;
use crate::kernel::ibb::GrainWalls;
use crate::kernel::momentum_balance::body_force_input;
use crate::kernel::psm::{Disk, ParticleMap, Weighting};
use crate::obstacle_loads;
use crate::output::atomic::{Appender, Reserved, WriteError};
use crate::output::pvd;
use crate::output::vtp;
use crate::run::{
    keep_first, progress_bar, reserve_summary, start_output, write_fields, write_probes,
    write_summary, RunOptions, Status, Summary,
};

/// The kernel's solid-fraction method for the scene's `[coupling] solid_fraction`.
pub fn solid_fraction(method: scene::coupling::SolidFraction) -> SolidFraction {
    match method {
        scene::coupling::SolidFraction::Exact => SolidFraction::Exact,
        scene::coupling::SolidFraction::CellCentre => SolidFraction::CellCentre,
    }
}

/// The kernel's solid weighting for the scene's `[coupling] solid_weight`.
pub fn weighting(rule: scene::coupling::SolidWeight) -> Weighting {
    match rule {
        scene::coupling::SolidWeight::NobleTorczynski => Weighting::NobleTorczynski,
        scene::coupling::SolidWeight::Fraction => Weighting::Fraction,
    }
}

/// `[run] steady`'s measure in a coupled run: the largest change of a node's or a
/// particle's velocity since the last check over the largest speed of either (lattice
/// units, `crate::run::velocity_change`); updates `prev_fluid` and `prev_particles`.
fn residual(
    fluid: &Fluid,
    prev_fluid: &mut [(f64, f64)],
    disks: &[Disk],
    prev_particles: &mut [[f64; 2]],
) -> f64 {
    let (mut change, mut speed) = crate::run::velocity_change(fluid, prev_fluid);
    for (d, p) in disks.iter().zip(prev_particles.iter_mut()) {
        change = change.max((d.vx - p[0]).hypot(d.vy - p[1]));
        speed = speed.max(d.vx.hypot(d.vy));
        *p = [d.vx, d.vy];
    }
    crate::run::relative_change(change, speed)
}

/// The solid fraction of every node: the partially saturated cells', or the interpolated
/// coupling's grain nodes.
fn solid_fraction_field(
    map: &ParticleMap,
    walls: &Option<GrainWalls>,
    fluid: &Fluid,
    n_nodes: usize,
) -> Vec<f64> {
    match walls {
        Some(w) => w.solid_fraction(&fluid.geo),
        None => map.solid_fraction(fluid.geo.nx, n_nodes),
    }
}

/// The disks as the fluid sees them (lattice units, hydraulic radius).
pub fn disks_of(
    states: &[ParticleState],
    units: &LatticeUnits,
    coupling: &CouplingSection,
    disks: &mut Vec<Disk>,
) {
    disks.clear();
    disks.extend(states.iter().map(|s| Disk {
        x: s.x / units.h,
        y: s.y / units.h,
        vx: units.velocity_to_lattice(s.vx),
        vy: units.velocity_to_lattice(s.vy),
        omega: s.omega * units.dt,
        radius: coupling.hydraulic_radius_factor * s.radius / units.h,
    }));
}

/// Total momentum per unit depth (kg·m/s per m) of the fluid, `ρ_f h² c Σ c_i f_i`, plus
/// the free particles, `Σ ρ_s π R² v` (fixed particles, held by the DEM, excluded).
pub fn total_momentum(
    fluid: &Fluid,
    states: &[ParticleState],
    units: &LatticeUnits,
    rho_s: f64,
) -> [f64; 2] {
    let f = fluid.momentum();
    let scale = units.rho * units.h * units.h * units.c;
    let mut p = [f[0] * scale, f[1] * scale];
    for s in states.iter().filter(|s| !s.is_fixed()) {
        let m = rho_s * std::f64::consts::PI * s.radius * s.radius;
        p[0] += m * s.vx;
        p[1] += m * s.vy;
    }
    p
}

/// Runs the coupled scene over `svc`, writing into `opts.out`. `scene_hash` is the hash
/// of the scene file's bytes, `particles` the particle count and the particle hash
/// ([`protocol::messages::particles_hash`] of the packing file's disks) the service
/// expects of the adapter.
pub fn run_coupled<T: Transport<Role = ServiceRole>>(
    scene: &Scene,
    scene_hash: u64,
    particles: (usize, u64),
    svc: &mut ServiceSide<T>,
    opts: &RunOptions,
) -> Result<CoupledSummary, CoupledError> {
    run_coupled_from(scene, scene_hash, particles, svc, opts, None)
}

/// [`run_coupled`], continuing from `restart` if given (the run directory's scene and
/// its newest checkpoint, see [`crate::checkpoint::load_newest`]; the adapter must have
/// been started from the same checkpoint).
pub fn run_coupled_from<T: Transport<Role = ServiceRole>>(
    scene: &Scene,
    scene_hash: u64,
    particles: (usize, u64),
    svc: &mut ServiceSide<T>,
    opts: &RunOptions,
    restart: Option<Restart>,
) -> Result<CoupledSummary, CoupledError> {
    if scene.fluid.is_none() || scene.dem.is_none() {
        return Err(CoupledError::NotCoupled);
    }
    if restart.is_none() {
        start_output(scene, &opts.out)?;
    }
    let mut summary_file = Some(reserve_summary(&opts.out)?);
    let start = restart.as_ref().map_or(0, |r| r.state.step);
    let result = run_reserved(
        scene,
        scene_hash,
        particles,
        svc,
        opts,
        restart,
        &mut summary_file,
    );
    // A run that failed before its summary was written (a refused or vanished adapter at
    // the handshake, a checkpoint that does not fit) still says so in summary.json, and so
    // does one interrupted before the exchange started (status interrupted, no error).
    let before_start = match &result {
        Err(CoupledError::Interrupted) => interrupted_before_start(scene, start),
        Err(e) => Summary::of_run(scene, Status::Failed, start, 0.0).map(|s| s.failing(Some(e))),
        Ok(_) => None,
    };
    if let (Some(file), Some(summary)) = (summary_file.take(), before_start) {
        if let Err(w) = write_summary(file, &summary) {
            eprintln!("warning: {w}");
        }
    }
    result
}

/// The summary of a run of `scene` from step `start` interrupted before its exchange
/// started ([`CoupledError::Interrupted`]): status `interrupted`, no step run, no error.
pub fn interrupted_before_start(scene: &Scene, start: u64) -> Option<Summary> {
    Summary::of_run(scene, Status::Interrupted, start, 0.0)
}

/// [`run_coupled_from`] once `summary.json` is reserved; `summary_file` is taken when the
/// summary is written.
fn run_reserved<T: Transport<Role = ServiceRole>>(
    scene: &Scene,
    scene_hash: u64,
    (particle_count, particles_hash): (usize, u64),
    svc: &mut ServiceSide<T>,
    opts: &RunOptions,
    restart: Option<Restart>,
    summary_file: &mut Option<Reserved>,
) -> Result<CoupledSummary, CoupledError> {
    let fl = scene.fluid.as_ref().ok_or(CoupledError::NotCoupled)?;
    let coupling = scene.coupling_or_default();
    let units = fl.units();
    let out = &opts.out;
    // Checkpoints record the run directory's scene file, which a resume loads.
    let run_scene_hash =
        protocol::messages::scene_file_hash(&out.join("scene.toml")).map_err(|source| {
            WriteError {
                path: out.join("scene.toml"),
                source,
            }
        })?;

    let initial = match restart {
        None => crate::run::initial_states(fl)?,
        Some(_) => None,
    };
    scene.output.validate_particles(particle_count)?;
    let peer = svc.handshake(&Expected {
        particle_count,
        scene_hash,
        particles_hash,
        checkpoints: scene.output.checkpoints_requested(),
    })?;
    let mut schedule = (scene.output.checkpoints_enabled() && peer.can_checkpoint).then(|| {
        Schedule::new(
            out.join(protocol::checkpoint::FOLDER),
            scene.output.checkpoint_steps(),
            scene.output.checkpoint_interval(),
        )
    });
    if scene.output.checkpoints_enabled() && !peer.can_checkpoint {
        eprintln!(
            "no checkpoints: the DEM adapter cannot write them (start it with \
             `--checkpoint-dir {}`)",
            out.join(protocol::checkpoint::FOLDER).display()
        );
    }
    let mut fluid = Fluid::from_scene(fl);
    fluid.weighting = weighting(coupling.solid_weight);
    if let Some(states) = &initial {
        fluid.set_initial_states(states);
    }
    let n_nodes = fl.nodes_x * fl.nodes_y;
    let mut injection = Injection::of_scene(scene);
    let mut map = ParticleMap::default();
    // The interpolated coupling's grains (`[coupling] method = "bouzidi"`); the partially
    // saturated map stays empty then.
    let mut grain_walls = (coupling.method == scene::coupling::Method::Bouzidi)
        .then(|| GrainWalls::new(&fluid.geo, particle_count));
    let start = restart.as_ref().map_or(0, |r| r.state.step);
    let mut resumed_from = Vec::new();
    let mut last_checkpoint = None;
    if let Some(r) = &restart {
        // The grains' nodes first: where the in-place array keeps a population depends on
        // which nodes are solid.
        match grain_walls.as_mut() {
            Some(walls) => walls.restore(&mut fluid, &r.footprints),
            None => {
                map = ParticleMap::new(
                    &fluid.geo,
                    &r.footprints,
                    solid_fraction(coupling.solid_fraction),
                )
            }
        }
        if !fluid.restore_stored_values(&r.populations) {
            return Err(CoupledError::Populations {
                found: r.populations.len(),
                expected: fluid.geo.nx * fluid.geo.ny * crate::kernel::lattice::Q,
            });
        }
        if let (Some(inj), Some(state)) = (injection.as_mut(), &r.state.injection) {
            inj.restore(state, out)?;
        }
        resumed_from.clone_from(&r.state.resumed_from);
        resumed_from.push(start);
    }
    // The earlier parts' wall times, up to the checkpoint this part resumes from.
    let before = restart
        .as_ref()
        .map_or(WallTimes::default(), |r| r.state.wall);
    let output_len = |name: &str| restart.as_ref().and_then(|r| r.state.output_len(name));
    // Without `[fluidization]` the run lasts `run`'s steps; with it, the controller decides.
    let total = scene.run.total_steps(units.dt);
    // ... or until `[run] steady` finds fluid and particles at rest (`steady`).
    let is_last = |done: u64, injection: &Option<Injection>, steady: bool| {
        steady
            || match injection {
                Some(inj) => inj.stop_reason().is_some(),
                None => done == total,
            }
    };
    let mut steady = false;
    let mut last_residual = None;
    let mut prev_fluid = vec![(0.0, 0.0); fl.nodes_x * fl.nodes_y];
    let mut prev_particles = vec![[0.0; 2]; particle_count];
    let mut states = vec![ParticleState::default(); particle_count];
    let mut forces = vec![HydroForce::default(); particle_count];
    let mut lattice_forces = vec![[0.0; 3]; particle_count];
    let mut disks = Vec::with_capacity(particle_count);
    let open = |name: &str, header: &str| match output_len(name) {
        Some(len) => Appender::resume(&out.join(name), len),
        None => Appender::create(&out.join(name), header),
    };
    let mut series = open(
        "series.csv",
        &format!(
            "step,time_s,mass_kg_per_m,max_velocity_m_s,max_mach,hydro_force_x_n_m,\
             hydro_force_y_n_m,momentum_x_kg_m_s_per_m,momentum_y_kg_m_s_per_m,body_force_x_n_m,\
             body_force_y_n_m,wall_force_x_n_m,wall_force_y_n_m{}",
            obstacle_loads::header(fl)
        ),
    )?;
    let mut tracks = if scene.output.track_particles.is_empty() {
        None
    } else {
        Some(open(
            "tracks.csv",
            "step,time_s,id,x,y,vx,vy,omega,fx,fy,torque",
        )?)
    };
    let bar = progress_bar(
        opts.progress,
        injection.as_ref().map_or(total, Injection::max_steps),
    );
    if let Some(b) = &bar {
        b.set_position(start);
    }
    let cell_mass = units.rho * units.h * units.h;
    let mut samples = Samples::default();
    let t0 = Instant::now();
    let mut status = Status::Completed;
    let mut failure: Option<CoupledError> = None;
    let mut done = start;
    let mut wait_start = Instant::now();
    let mut step_start = Instant::now();
    let mut pending_row: Option<String> = None;
    // The columns of the pending row after the momentum.
    let mut pending_balance = String::new();
    let particle_density = scene.dem.as_ref().map(|d| d.density_kg_m3).unwrap_or(0.0);
    let timeouts = svc.timeouts();
    // The states after a checkpoint come once the adapter has written its half.
    let slow = Timeouts {
        step: timeouts.handshake.max(timeouts.step),
        ..timeouts
    };
    // SIGINT/SIGTERM with checkpoints: finish the step under way, checkpoint, stop.
    let mut interrupting = false;
    // The exchange; an error that ends it (an output that cannot be written, a failed
    // send) still lets the run close its files and write its summary below.
    let exchanged = (|| -> Result<(), CoupledError> {
        loop {
            // The first states follow the accepted hello at once: an interrupt that came
            // during the handshake waits for them, so that the run ends with the adapter's
            // particles, not with none.
            let received = if interrupting || done == start {
                despite_termination(slow.step, || svc.recv_states(&mut states))
            } else {
                svc.recv_states(&mut states)
            };
            svc.set_timeouts(timeouts);
            let info = match received {
                Ok(Incoming::Step(s)) => s,
                Ok(Incoming::Stopped(stop)) if stop.error => {
                    failure = Some(CoupledError::AdapterStopped(stop));
                    break;
                }
                // Without an error the adapter stops only when interrupted and this
                // service did not end the run in time: an interrupt, without checkpoint.
                Ok(Incoming::Stopped(stop)) => {
                    eprintln!(
                        "the DEM adapter stopped the run at step {}: {}",
                        stop.step, stop.reason
                    );
                    status = Status::Interrupted;
                    break;
                }
                Err(StepError::Transport(TransportError::TerminationRequested))
                    if schedule.is_some() && !interrupting =>
                {
                    interrupting = true;
                    continue;
                }
                Err(StepError::Transport(TransportError::TerminationRequested)) => {
                    let _ = svc.stop(
                        done,
                        done as f64 * units.dt,
                        false,
                        "interrupted (SIGINT/SIGTERM)",
                    );
                    status = Status::Interrupted;
                    break;
                }
                Err(e) => {
                    failure = Some(e.into());
                    break;
                }
            };
            if info.step != done {
                let e = CoupledError::StartStep {
                    expected: done,
                    found: info.step,
                };
                let _ = svc.stop(info.step, info.time, true, &e.to_string());
                failure = Some(e);
                break;
            }
            // On the first step of a resumed run the rows of step `done` are written already.
            if done > start {
                samples.wait.push(wait_start.elapsed().as_secs_f64());
                samples.step.push(step_start.elapsed().as_secs_f64());
                if let Some(row) = pending_row.take() {
                    // Fluid after `done` steps and particles after `done` DEM coupling steps.
                    let p = total_momentum(&fluid, &states, &units, particle_density);
                    series.line(&format!("{row},{:e},{:e},{pending_balance}", p[0], p[1]))?;
                }
                if let Some(tr) = tracks.as_mut() {
                    if done.is_multiple_of(scene.output.track_every())
                        || is_last(done, &injection, steady)
                    {
                        // Particles after `done` DEM coupling steps, moved by `forces`.
                        for &id in &scene.output.track_particles {
                            let (s, f) = (&states[id], &forces[id]);
                            tr.line(&format!(
                                "{done},{:e},{id},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
                                done as f64 * units.dt,
                                s.x,
                                s.y,
                                s.vx,
                                s.vy,
                                s.omega,
                                f.fx,
                                f.fy,
                                f.torque
                            ))?;
                        }
                    }
                }
            }
            if info.interrupt && !interrupting {
                // SIGINT/SIGTERM reached the adapter (alone, or with this process): the
                // same end as an interrupt of this process.
                eprintln!("the DEM adapter was interrupted (SIGINT/SIGTERM): stopping the run");
            }
            interrupting |= info.interrupt && schedule.is_some();
            if schedule.is_none() && (info.interrupt || crate::interrupt::requested()) {
                let _ = svc.stop(done, info.time, false, "interrupted (SIGINT/SIGTERM)");
                status = Status::Interrupted;
                break;
            }
            if let Some(sch) = schedule.as_mut().filter(|s| s.pending == Some(done)) {
                // Both halves after `done` steps: the adapter's is on disk (it sent the
                // states after writing it), the fluid has not moved since.
                let writing = Instant::now();
                series.sync()?;
                if let Some(tr) = tracks.as_mut() {
                    tr.sync()?;
                }
                if let Some(inj) = injection.as_mut() {
                    inj.sync()?;
                }
                let mut outputs = vec![("series.csv".to_string(), series.len())];
                if let Some(tr) = &tracks {
                    outputs.push(("tracks.csv".to_string(), tr.len()));
                }
                let state = ServiceState {
                    version: crate::checkpoint::RECORD_VERSION,
                    step: done,
                    nodes: [fl.nodes_x, fl.nodes_y],
                    particles: particle_count,
                    injection: injection.as_ref().map(Injection::state),
                    outputs,
                    resumed_from: resumed_from.clone(),
                    finished: is_last(done, &injection, steady),
                    wall: WallTimes {
                        run_s: before.run_s + t0.elapsed().as_secs_f64(),
                        analysis_s: before.analysis_s + samples.analysis,
                        pictures_s: before.pictures_s + samples.pictures,
                        // Up to this record's own writing, which only this part's summary counts.
                        checkpoints_s: before.checkpoints_s + samples.checkpoints,
                    },
                };
                let coupled = match &grain_walls {
                    Some(walls) => walls.disks(),
                    None => map.footprint_disks(),
                };
                let written =
                    sch.complete(&state, &fluid.stored_values(), &coupled, run_scene_hash);
                samples.checkpoints += writing.elapsed().as_secs_f64();
                match written {
                    Ok(dir) => {
                        last_checkpoint =
                            dir.strip_prefix(out).ok().map(|p| p.display().to_string());
                    }
                    Err(e) => {
                        let _ = svc.stop(info.step, info.time, true, &e.to_string());
                        failure = Some(e.into());
                        break;
                    }
                }
                if interrupting {
                    let _ = svc.stop(
                        done,
                        info.time,
                        false,
                        "interrupted (SIGINT/SIGTERM), checkpoint written",
                    );
                    status = Status::Interrupted;
                    break;
                }
            }
            step_start = Instant::now();
            if done > start && is_last(done, &injection, steady) {
                let why = if steady { "steady" } else { "end of run" };
                svc.stop(info.step, info.time, false, why)?;
                if steady {
                    status = Status::Converged;
                }
                break;
            }
            disks_of(&states, &units, &coupling, &mut disks);
            let t = Instant::now();
            match grain_walls.as_mut() {
                None => {
                    map.update(
                        &fluid.geo,
                        &disks,
                        solid_fraction(coupling.solid_fraction),
                        coupling.remap_tolerance_cells,
                    );
                    samples.remapped.push(map.remapped);
                    samples.relisted.push(map.relisted);
                }
                Some(walls) => {
                    walls.update(&mut fluid, &disks);
                    samples.remapped.push(walls.record.remapped);
                    samples.relisted.push(0);
                }
            }
            samples.map.push(t.elapsed().as_secs_f64());
            if let Some(inj) = &injection {
                inj.apply(done, &mut fluid);
            }
            // The interpolated coupling's exchange is that of the step about to be taken,
            // from the populations before it.
            let mut sum_s = 0.0;
            if let Some(walls) = grain_walls.as_mut() {
                let t = Instant::now();
                walls.forces(&fluid, &disks, &mut lattice_forces);
                sum_s = t.elapsed().as_secs_f64();
            }
            let t = Instant::now();
            match grain_walls {
                None => fluid.collide_with_particles(&map, &disks),
                Some(_) => fluid.step(),
            }
            samples.kernel.push(t.elapsed().as_secs_f64());
            done += 1;
            if let Some(inj) = injection.as_mut() {
                let t = Instant::now();
                let solids = match grain_walls {
                    Some(_) => Solids::Nodes(&fluid.geo),
                    None => Solids::Cells {
                        map: &map,
                        nx: fluid.geo.nx,
                    },
                };
                inj.observe(done, solids, &states, out)?;
                samples.analysis += t.elapsed().as_secs_f64();
            }
            if let Some(st) = scene
                .run
                .steady
                .filter(|st| done.is_multiple_of(st.check_every_steps))
            {
                let r = residual(&fluid, &mut prev_fluid, &disks, &mut prev_particles);
                last_residual = Some(r);
                // The first check compares with rest; the second is the first that can pass.
                steady = r < st.tolerance && done >= start + 2 * st.check_every_steps;
            }
            let is_series = done.is_multiple_of(scene.output.series_every_steps)
                || is_last(done, &injection, steady);
            let is_check = is_series || done.is_multiple_of(fl.guards.check_every_steps);
            let is_vtk = scene.output.vtk_every_steps > 0
                && done.is_multiple_of(scene.output.vtk_every_steps);
            if !is_check && !is_vtk {
                // The adapter's wake-up then overlaps the summation and the conversion; on steps
                // that also scan the lattice or write fields the forces come too late for it.
                svc.forces_soon()?;
            }
            if grain_walls.is_none() {
                let t = Instant::now();
                fluid.particle_forces(&map, &mut lattice_forces);
                sum_s = t.elapsed().as_secs_f64();
            }
            samples.sum.push(sum_s);
            for (f, l) in forces.iter_mut().zip(&lattice_forces) {
                *f = HydroForce {
                    fx: units.force_to_si(l[0]),
                    fy: units.force_to_si(l[1]),
                    torque: units.torque_to_si(l[2]),
                };
            }
            if is_check {
                match guard::scan(&fluid, done, fl.guards.max_mach) {
                    Ok(scan) if is_series => {
                        let (fx, fy) = forces
                            .iter()
                            .fold((0.0, 0.0), |a, f| (a.0 + f.fx, a.1 + f.fy));
                        pending_row = Some(format!(
                            "{done},{:.9e},{:.12e},{:.9e},{:.6e},{fx:.9e},{fy:.9e}",
                            done as f64 * units.dt,
                            scan.mass * cell_mass,
                            units.velocity_to_si(scan.max_speed),
                            scan.max_speed * 3f64.sqrt(),
                        ));
                        // Body-force input and wall force of the step (`momentum_balance`), N/m.
                        let g =
                            body_force_input(&fluid.geo, fluid.force, &map, fluid.solid_weight());
                        let w = fluid.wall_force();
                        let [gx, gy, wx, wy] =
                            [g[0], g[1], w[0], w[1]].map(|v| units.force_to_si(v));
                        pending_balance = format!(
                            "{gx:.9e},{gy:.9e},{wx:.9e},{wy:.9e}{}",
                            obstacle_loads::row(&obstacle_loads::loads(&fluid, fl))
                        );
                    }
                    Ok(_) => {}
                    Err(d) => {
                        let _ = svc.stop(info.step, info.time, true, &d.to_string());
                        failure = Some(d.into());
                        break;
                    }
                }
            }
            // A killed run keeps the rows up to its last guard check, and up to about a second
            // before its death: a system call per guard check, not per row.
            if done.is_multiple_of(fl.guards.check_every_steps) {
                series.flush()?;
            } else {
                series.flush_if_due()?;
            }
            if let Some(tr) = tracks.as_mut() {
                tr.flush_if_due()?;
            }
            let frame_every = scene.output.frame_every_steps;
            if frame_every > 0 && done.is_multiple_of(frame_every) {
                let t = Instant::now();
                let dir = out.join("frames");
                std::fs::create_dir_all(&dir).map_err(|source| WriteError {
                    path: dir.clone(),
                    source,
                })?;
                let path = dir.join(format!("frame_{done:09}.png"));
                let (title, time_s) = picture_clock(&injection, &scene.title, done, units.dt);
                write_state_picture(&fluid, &units, &states, &title, time_s, &path)?;
                samples.pictures += t.elapsed().as_secs_f64();
            }
            if is_vtk {
                let phi = solid_fraction_field(&map, &grain_walls, &fluid, n_nodes);
                write_fields(
                    &fluid,
                    &units,
                    Some(&phi),
                    &out.join(format!("fluid_{done:09}.vti")),
                )?;
                vtp::write(
                    &out.join(format!("particles_{done:09}.vtp")),
                    &records(&states, &forces),
                )?;
                pvd::write_collection(out, "fluid", "vti", units.dt)?;
                pvd::write_collection(out, "particles", "vtp", units.dt)?;
            }
            // A checkpoint after `done` steps: on SIGINT/SIGTERM, at the end, or when due.
            let mut checkpoint = false;
            if let Some(sch) = schedule.as_mut() {
                interrupting |= svc.termination_requested() || crate::interrupt::requested();
                if interrupting || is_last(done, &injection, steady) || sch.due(done) {
                    if let Err(e) = sch.begin(done) {
                        let _ = svc.stop(info.step, info.time, true, &e.to_string());
                        failure = Some(e.into());
                        break;
                    }
                    checkpoint = true;
                    svc.set_timeouts(slow);
                }
            }
            wait_start = Instant::now();
            svc.send_forces_with(info.step, info.time, &forces, checkpoint)?;
            if let Some(b) = &bar {
                b.set_position(done);
            }
        }
        Ok(())
    })();
    if let Err(e) = exchanged {
        let _ = svc.stop(done, done as f64 * units.dt, true, &e.to_string());
        failure = Some(e);
    }
    // A checkpoint the adapter was writing when the run ended (it failed, died or stopped
    // the run) is not completed: remove its partial directory.
    if let Some(Err(e)) = schedule.as_mut().map(Schedule::discard_pending) {
        eprintln!("warning: {e}; delete it by hand");
    }
    let wall = t0.elapsed().as_secs_f64();
    let fluid_only = {
        let mut copy = fluid.clone();
        let times = (0..20)
            .map(|_| {
                let t = Instant::now();
                copy.step();
                t.elapsed().as_secs_f64()
            })
            .collect();
        crate::bench::median(times)
    };
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    // The first failure is the one reported; what was written before it is kept.
    keep_first(&mut failure, series.finish());
    if let Some(tr) = tracks {
        keep_first(&mut failure, tr.finish());
    }
    let t = Instant::now();
    keep_first(&mut failure, animate_frames(out));
    samples.pictures += t.elapsed().as_secs_f64();
    let analysis_wall_s = before.analysis_s + samples.analysis;
    let pictures_wall_s = before.pictures_s + samples.pictures;
    let checkpoints_wall_s = before.checkpoints_s + samples.checkpoints;
    if failure.is_none() {
        let phi = solid_fraction_field(&map, &grain_walls, &fluid, n_nodes);
        let finals = write_fields(&fluid, &units, Some(&phi), &out.join("fluid_final.vti"))
            .and_then(|()| vtp::write(&out.join("particles_final.vtp"), &records(&states, &forces)))
            .and_then(|()| write_particles_csv(&out.join("particles_final.csv"), &states, &forces))
            .and_then(|()| write_probes(scene, &fluid, &units, &out.join("probes")))
            .map_err(CoupledError::from)
            .and_then(|()| {
                if !scene.output.png {
                    return Ok(());
                }
                let (title, time_s) = picture_clock(&injection, &scene.title, done, units.dt);
                let picture = out.join("velocity.png");
                write_state_picture(&fluid, &units, &states, &title, time_s, &picture)
                    .map_err(CoupledError::from)
            });
        keep_first(&mut failure, finals);
    } else if let Some(CoupledError::Diverged(_)) = &failure {
        status = Status::Diverged;
        let phi = solid_fraction_field(&map, &grain_walls, &fluid, n_nodes);
        let path = out.join(crate::run::DIVERGED_FIELDS);
        if let Err(e) = write_fields(&fluid, &units, Some(&phi), &path) {
            eprintln!("warning: {e}");
        }
    }
    if failure
        .as_ref()
        .is_some_and(|f| !matches!(f, CoupledError::Diverged(_)))
    {
        status = Status::Failed;
    }
    let fluidization = match injection.map(|inj| inj.finish(done, status, out)) {
        Some(Ok(f)) => Some(f),
        Some(Err(e)) => {
            keep_first(&mut failure, Err(e));
            status = Status::Failed;
            None
        }
        None => None,
    };
    let summary = CoupledSummary {
        fluid: Summary {
            // Throughput over this part's steps and wall time.
            mlups: (n_nodes as f64) * (done - start) as f64 / wall.max(1e-12) / 1e6,
            final_residual: last_residual,
            obstacles: obstacle_loads::loads(&fluid, fl),
            ..Summary::of_run(scene, status, done, before.run_s + wall)
                .ok_or(CoupledError::NotCoupled)?
                .failing(failure.as_ref())
        },
        particles: particle_count,
        dem_backend: peer.backend,
        step_breakdown: samples.breakdown(fl.nodes_y, n_nodes, particle_count, fluid_only),
        analysis_wall_s,
        pictures_wall_s,
        checkpoints_wall_s,
        fluidization,
        resumed_from_steps: resumed_from,
        last_checkpoint,
    };
    let written = summary_file
        .take()
        .map_or(Ok(()), |file| write_summary(file, &summary));
    match failure {
        Some(e) => {
            if let Err(w) = written {
                eprintln!("warning: {w}");
            }
            Err(e)
        }
        None => written.map(|()| summary).map_err(CoupledError::from),
    }
}
