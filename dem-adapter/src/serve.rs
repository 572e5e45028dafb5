//! Serving one coupled run over the protocol (see `protocol::coupling` for the state
//! machine): announce, then per coupling step send `ParticleState[n]`, receive
//! `HydroForce[n]`, and run `N_sub` DEM sub-steps with that force held constant (paper
//! Eq. 25), until the LBM service stops the run. Generic over the transport, so the same
//! loop runs between processes (iceoryx2) and inside a test (in-process transport).
//!
//! The DEM time step of a coupled scene is `Δt_D = Δt / N_sub`, `Δt = h / c` the lattice
//! time step; it must satisfy `Δt_D ≤ λ Δt_cr` (Eq. 20) like any DEM step. Particles listed
//! in `coupling.fixed_particles` are held in place ([`Dem::fix`]).
//!
//! Checkpoints: an adapter given the run's checkpoint folder ([`Checkpoints`]) announces
//! `CAN_CHECKPOINT`; when the forces of step `n − 1` carry `CHECKPOINT` it writes its state
//! after step `n` there ([`crate::checkpoint`]) before it sends `ParticleState[n]`. A model
//! restored from a checkpoint starts the exchange at the checkpoint's step.
//!
//! SIGINT/SIGTERM: the adapter does not stop the run itself, which the service would have
//! to report as the adapter's failure, without its final fields. It keeps stepping, its
//! states flagged `INTERRUPT` ([`AdapterSide::send_states`]), and the service ends the run
//! as on its own interrupt: a checkpoint, whose half this adapter writes as usual, then a
//! stop. The same holds when both processes get the signal at once, and when the signal
//! comes during the start-up, once the hello is sent; before the service is there, the
//! adapter ends at once, interrupted (exit status 0).

use std::path::Path;

use protocol::coupling::{
    despite_termination, AdapterSide, HandshakeError, Incoming, PeerStop, StepError,
};
use protocol::messages::{particles_hash, Hello, HydroForce, ParticleState};
use protocol::transport::{AdapterRole, Transport, TransportError};
use scene::dem::DemBackend;
use scene::Scene;

use crate::checkpoint::{self, CheckpointError};
use crate::model::{BlowUp, ExternalError};
use crate::setup::{self, SetupError};
use crate::Dem;

/// Why serving a run failed.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The scene is not a coupled one.
    #[error("`dem-adapter serve` needs a scene with both [fluid] and [dem] tables")]
    NotCoupled,
    /// `dem.time_step_s` is given and differs from `Δt / N_sub`.
    #[error(
        "scene key `dem.time_step_s` = {given:e} s, but a coupled run steps the DEM at Δt/N_sub = \
         {required:e} s (lattice Δt = {dt_lbm:e} s, `dem.substeps` = {n_sub}); fix: remove \
         `dem.time_step_s`, or change `dem.substeps` or `fluid.lattice_speed_m_s`"
    )]
    TimeStepMismatch {
        /// The scene's DEM step.
        given: f64,
        /// `Δt / N_sub`.
        required: f64,
        /// Lattice time step.
        dt_lbm: f64,
        /// `N_sub`.
        n_sub: u32,
    },
    /// The model could not be built (includes the Eq. 20 check of `Δt / N_sub`).
    #[error("{0}; in a coupled run Δt_D = Δt/N_sub: raise `dem.substeps` or `fluid.lattice_speed_m_s` to lower it")]
    Setup(#[from] SetupError),
    /// A fixed particle id is out of range.
    #[error("scene key `coupling.fixed_particles` lists particle {id}, but the packing has {count} particles (ids 0..{count})")]
    FixedId {
        /// The id.
        id: usize,
        /// Particles in the run.
        count: usize,
    },
    /// The scene does not fit the particles (`output.track_particles` lists one the
    /// packing lacks).
    #[error(transparent)]
    Scene(#[from] scene::SceneError),
    /// The handshake failed (the service died, hung or did not connect).
    #[error("handshake with the LBM service failed: {0}")]
    Handshake(HandshakeError),
    /// The LBM service refused this adapter at the handshake, saying why.
    #[error("the LBM service refused this adapter at the handshake: {0}")]
    Refused(String),
    /// The exchange failed (the service died, hung or broke the protocol).
    #[error("coupling exchange failed: {0}")]
    Exchange(#[from] StepError),
    /// The service stopped the run because of a failure on its side.
    #[error("the LBM service stopped the run at step {}: {}", .0.step, .0.reason)]
    ServiceFailed(PeerStop),
    /// The hydrodynamic force is unusable.
    #[error("hydrodynamic force from the LBM service: {0}")]
    External(#[from] ExternalError),
    /// The DEM blew up (the service was told to stop).
    #[error(transparent)]
    BlowUp(#[from] BlowUp),
    /// A stop could not be sent.
    #[error("cannot tell the LBM service to stop: {0}")]
    Transport(#[from] TransportError),
    /// A checkpoint could not be written (the service was told why).
    #[error("checkpoint: {0}")]
    Checkpoint(#[from] CheckpointError),
    /// The service asked for a checkpoint this adapter was not set up to write.
    #[error("the LBM service asked for a checkpoint at step {0}, but this adapter has no checkpoint folder (start it with --checkpoint-dir RUN_DIR/checkpoints)")]
    NoCheckpointDir(u64),
}

impl From<HandshakeError> for ServeError {
    /// A refusal is [`ServeError::Refused`], so that its message says once what was
    /// refused and why.
    fn from(e: HandshakeError) -> Self {
        match e {
            HandshakeError::RefusedByService { reason } => ServeError::Refused(reason),
            e => ServeError::Handshake(e),
        }
    }
}

/// Where the adapter writes its half of a checkpoint, and from which step it starts.
#[derive(Debug, Clone, Default)]
pub struct Checkpoints {
    /// The run's checkpoint folder (`RUN_DIR/checkpoints`); `None`: this adapter cannot
    /// checkpoint and says so in its hello.
    pub root: Option<std::path::PathBuf>,
    /// The coupling step of the restored model (0 for a fresh run).
    pub first_step: u64,
}

/// What a served run did.
#[derive(Debug, Clone, PartialEq)]
pub struct Served {
    /// Coupling steps answered.
    pub steps: u64,
    /// The service's reason for stopping.
    pub reason: String,
    /// `true` when SIGINT/SIGTERM ended the run.
    pub interrupted: bool,
    /// Median wall time of the `N_sub` sub-steps of one coupling step (s).
    pub substeps_median_s: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Builds the DEM of a coupled scene, with `Δt_D = Δt / N_sub` and the fixed particles.
pub fn coupled_model(
    scene: &Scene,
    base_dir: &Path,
    backend: Option<DemBackend>,
) -> Result<Dem, ServeError> {
    let (Some(fluid), Some(dem)) = (&scene.fluid, &scene.dem) else {
        return Err(ServeError::NotCoupled);
    };
    let dt_lbm = fluid.units().dt;
    let required = dt_lbm / dem.substeps as f64;
    if let Some(given) = dem.time_step_s {
        if (given - required).abs() > 1e-12 * required {
            return Err(ServeError::TimeStepMismatch {
                given,
                required,
                dt_lbm,
                n_sub: dem.substeps,
            });
        }
    }
    let mut coupled = scene.clone();
    if let Some(d) = coupled.dem.as_mut() {
        d.time_step_s = Some(required);
    }
    let s = setup::load(&coupled, base_dir, backend)?;
    let mut model = Dem::new(&s.disks, s.params).map_err(SetupError::from)?;
    for &id in &scene.coupling_or_default().fixed_particles {
        if !model.fix(id) {
            return Err(ServeError::FixedId {
                id,
                count: model.len(),
            });
        }
    }
    // The service writes the tracks; both sides' `check` refuse an id the run lacks.
    scene.output.validate_particles(model.len())?;
    Ok(model)
}

fn fill_states(dem: &Dem, states: &mut [ParticleState]) {
    let (p, v, w, r) = (dem.positions(), dem.velocities(), dem.omegas(), dem.radii());
    for (k, s) in states.iter_mut().enumerate() {
        *s = ParticleState {
            x: p[k][0],
            y: p[k][1],
            vx: v[k][0],
            vy: v[k][1],
            omega: w[k],
            radius: r[k],
            flags: if dem.is_fixed(k) {
                ParticleState::FIXED
            } else {
                0
            },
        };
    }
}

/// The particle hash the hello announces ([`protocol::messages::particles_hash`]): of the
/// disks of `dem` as built from the scene's packing file (before any checkpoint is
/// restored), or of no disks when the scene deposits its grains (`[dem.deposit]`: the grid
/// follows from scene keys, which the scene hash covers).
pub fn loaded_particles_hash(scene: &Scene, dem: &Dem) -> u64 {
    let from_file = scene.dem.as_ref().is_some_and(|d| d.packing_file.is_some());
    if !from_file {
        return particles_hash([]);
    }
    particles_hash(
        dem.positions()
            .iter()
            .zip(dem.radii())
            .map(|(p, &r)| [p[0], p[1], r]),
    )
}

/// Serves the coupled run of `scene` over `adapter`, announcing `scene_hash` (of the scene
/// file) and `particles_hash` ([`loaded_particles_hash`]), writing checkpoints into
/// `checkpoints.root` when asked.
pub fn serve<T: Transport<Role = AdapterRole>>(
    mut dem: Dem,
    substeps: u32,
    dt_lbm: f64,
    (scene_hash, particles_hash): (u64, u64),
    adapter: &mut AdapterSide<T>,
    checkpoints: &Checkpoints,
) -> Result<Served, ServeError> {
    let n = dem.len();
    let caps = if checkpoints.root.is_some() {
        Hello::CAN_CHECKPOINT
    } else {
        0
    };
    let hello = Hello::new(dem.backend_name(), n, scene_hash, particles_hash);
    match adapter.announce(&hello.with_capabilities(caps)) {
        Ok(_) => {}
        // SIGINT/SIGTERM before the service answered (it was not there yet, or did not
        // answer the hello within the step timeout): the run is interrupted before it
        // started, which is no failure of this adapter.
        Err(HandshakeError::Transport(TransportError::TerminationRequested)) => {
            return Ok(Served {
                steps: checkpoints.first_step,
                reason: "interrupted (SIGINT/SIGTERM) before the LBM service answered the \
                         handshake: the run did not start"
                    .into(),
                interrupted: true,
                substeps_median_s: 0.0,
            })
        }
        Err(e) => return Err(e.into()),
    }
    let mut states = vec![ParticleState::default(); n];
    let mut forces = vec![HydroForce::default(); n];
    let mut ext = vec![[0.0; 3]; n];
    let mut step = checkpoints.first_step;
    let mut times = Vec::new();
    let timeouts = adapter.timeouts();
    // After a checkpoint the service writes its half before it answers: wait as long as
    // for the handshake for that one message.
    let slow = protocol::coupling::Timeouts {
        step: timeouts.handshake.max(timeouts.step),
        ..timeouts
    };
    let mut checkpoint_asked = false;
    loop {
        let time = step as f64 * dt_lbm;
        fill_states(&dem, &mut states);
        adapter.send_states(step, time, &states)?;
        let wait = if checkpoint_asked { slow } else { timeouts };
        adapter.set_timeouts(wait);
        // After SIGINT/SIGTERM the service still answers the states just sent (flagged
        // INTERRUPT), with forces or with its stop.
        match despite_termination(wait.step, || adapter.recv_forces(&mut forces)) {
            Ok(Incoming::Step(info)) => checkpoint_asked = info.checkpoint,
            Ok(Incoming::Stopped(stop)) if stop.error => {
                return Err(ServeError::ServiceFailed(stop))
            }
            Ok(Incoming::Stopped(stop)) => {
                let interrupted =
                    stop.reason.contains("interrupted") || adapter.termination_requested();
                return Ok(Served {
                    steps: step,
                    reason: stop.reason,
                    interrupted,
                    substeps_median_s: median(times),
                });
            }
            Err(StepError::Transport(TransportError::TerminationRequested)) => {
                // Interrupted, and the service did not end the run within the step
                // timeout: stop it without an error (the service keeps what it has).
                adapter.stop(step, time, false, "interrupted (SIGINT/SIGTERM)")?;
                return Ok(Served {
                    steps: step,
                    reason: "interrupted, the LBM service did not end the run in time".into(),
                    interrupted: true,
                    substeps_median_s: median(times),
                });
            }
            Err(e) => return Err(e.into()),
        }
        for (e, f) in ext.iter_mut().zip(&forces) {
            *e = [f.fx, f.fy, f.torque];
        }
        if let Err(e) = dem.set_external(&ext) {
            adapter.stop(step, time, true, &e.to_string())?;
            return Err(e.into());
        }
        let t = std::time::Instant::now();
        let advanced = dem.advance(substeps as u64);
        times.push(t.elapsed().as_secs_f64());
        if let Err(b) = advanced {
            adapter.stop(step, time, true, &b.to_string())?;
            return Err(b.into());
        }
        step += 1;
        if checkpoint_asked {
            let written = match &checkpoints.root {
                Some(root) => checkpoint::write(root, step, substeps, &dem).map_err(Into::into),
                None => Err(ServeError::NoCheckpointDir(step)),
            };
            if let Err(e) = written {
                adapter.stop(step, step as f64 * dt_lbm, true, &e.to_string())?;
                return Err(e);
            }
        }
    }
}
