//! `lbm-service run` for a coupled scene: opens the shared-memory services under a run id,
//! spawns the DEM adapter (or waits for one started by hand with `--dem connect`), runs the
//! exchange, and makes sure the child process ends with the run; `lbm-service resume`
//! continues such a run from its newest checkpoint.

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use clap::{Args, ValueEnum};

use crate::adapter_stderr::{quoted, StderrTail};
use lbm::checkpoint::{load_newest, Restart};
use lbm::coupled::{run_coupled_from, CoupledSummary};
use lbm::coupled_error::CoupledError;
use lbm::run::{FailedSide, Failure, FailureReason, RunOptions};
use protocol::coupling::{HandshakeError, Refusal, ServiceSide, Timeouts};
use protocol::messages::{particles_hash, scene_hash};
use protocol::transport::ipc::{IpcConfig, IpcService};
use protocol::transport::{RunId, TransportError};
use scene::packing::Packing;
use scene::Scene;

/// How long the service's receive of the states polls before it sleeps
/// ([`IpcConfig::spin`]).
const SERVICE_SPIN: Duration = Duration::from_millis(2);

/// How the DEM side of a coupled run is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DemMode {
    /// Start the DEM adapter as a child process.
    Spawn,
    /// Wait for an adapter started by hand with the same `--run-id`.
    Connect,
}

/// Options of coupled runs.
#[derive(Args, Debug, Clone)]
pub struct CoupledArgs {
    /// Spawn the DEM adapter, or connect to one started by hand.
    #[arg(long, value_enum, default_value_t = DemMode::Spawn)]
    dem: DemMode,
    /// The DEM adapter program [default: `dem-adapter` next to this executable].
    #[arg(long)]
    dem_command: Option<PathBuf>,
    /// Run id naming the shared-memory services [default: fresh]; required with
    /// `--dem connect` so that both sides meet.
    #[arg(long)]
    run_id: Option<String>,
    /// Contact-detection backend passed to the spawned adapter (`cell-list`, `rapier`).
    #[arg(long)]
    backend: Option<String>,
}

/// The scene as the run directory keeps it (`DIR/scene.toml`): a relative packing file
/// is made absolute, so that the copy loads from the run directory (`lbm-service resume`).
/// A scene that already is the run directory's copy is left as it is.
fn resolved_for(scene: &Scene, scene_path: &Path, out: &Path) -> Scene {
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    let mut resolved = scene.clone();
    if same(scene_path, &out.join("scene.toml")) {
        return resolved;
    }
    if let Some(file) = resolved.dem.as_mut().and_then(|d| d.packing_file.as_mut()) {
        if file.is_relative() {
            let base = scene_path.parent().unwrap_or(Path::new("."));
            let joined = Scene::resolve(base, file);
            *file = std::path::absolute(&joined).unwrap_or(joined);
        }
    }
    resolved
}

/// The particles of a coupled scene as the service loads them.
struct SceneParticles {
    /// How many.
    count: usize,
    /// [`protocol::messages::particles_hash`] of the packing file's disks (of none for a
    /// deposit), which the adapter's hello must announce.
    hash: u64,
    /// Where they come from, for messages.
    source: String,
}

/// The packing file's disks, or the deposit's count (the DEM adapter makes the grid from
/// scene keys, which the scene hash covers).
fn scene_particles(scene: &Scene, scene_path: &Path) -> Result<SceneParticles, String> {
    let dem = scene.dem.as_ref().ok_or("the scene has no [dem] table")?;
    if let Some(file) = &dem.packing_file {
        let base = scene_path.parent().unwrap_or(Path::new("."));
        let path = Scene::resolve(base, file);
        let packing = Packing::read(&path).map_err(|e| format!("{e} (dem.packing_file)"))?;
        Ok(SceneParticles {
            count: packing.disks.len(),
            hash: particles_hash(packing.disks.iter().copied()),
            source: format!(
                "packing file {}",
                std::path::absolute(&path).unwrap_or(path).display()
            ),
        })
    } else if let Some(d) = &dem.deposit {
        Ok(SceneParticles {
            count: d.count,
            hash: particles_hash([]),
            source: "the deposition grid of [dem.deposit]".into(),
        })
    } else {
        Err("the [dem] table gives neither `packing_file` nor [dem.deposit]".into())
    }
}

/// The particle count of a coupled scene, after checking what depends on it
/// ([`scene::output::OutputSection::validate_particles`]: `check` refuses what `run` would).
pub fn check_particles(scene: &Scene, scene_path: &Path) -> Result<usize, String> {
    let count = scene_particles(scene, scene_path)?.count;
    scene
        .output
        .validate_particles(count)
        .map_err(|e| format!("scene file {}: {e}", scene_path.display()))?;
    Ok(count)
}

fn adapter_program(args: &CoupledArgs) -> Result<PathBuf, String> {
    if let Some(p) = &args.dem_command {
        return Ok(p.clone());
    }
    let exe = std::env::current_exe().map_err(|e| format!("cannot locate this executable: {e}"))?;
    let sibling = exe.with_file_name(format!("dem-adapter{}", std::env::consts::EXE_SUFFIX));
    if sibling.is_file() {
        Ok(sibling)
    } else {
        Err(format!(
            "no dem-adapter next to {} — build it (`cargo build --release -p dem-adapter`) or give --dem-command",
            exe.display()
        ))
    }
}

/// How long a spawned adapter is given to exit on its own once the run is over (it exits
/// on the stop it was sent, or once it sees the service's end closed) before it is killed.
const CHILD_GRACE: Duration = Duration::from_secs(3);

/// Whether `e` says that the adapter is alive but silent past the peer timeout: hung, so
/// that it will not exit on its own.
fn adapter_hung(e: &CoupledError) -> bool {
    let transport = match e {
        CoupledError::Exchange(s) => s.transport(),
        CoupledError::Handshake(HandshakeError::Transport(t)) => Some(t),
        _ => None,
    };
    matches!(transport, Some(TransportError::Timeout { .. }))
}

/// Whether the spawned adapter that exited before it connected was ended by SIGINT or
/// SIGTERM: in the moment after its start, before its handler is installed, they still
/// end it. That is an interrupt of the run before it started, not a failure.
fn interrupted_before_connecting(
    e: &CoupledError,
    status: Option<&std::process::ExitStatus>,
) -> bool {
    #[cfg(unix)]
    let by_interrupt = status.is_some_and(|st| {
        use std::os::unix::process::ExitStatusExt;
        matches!(st.signal(), Some(libc::SIGINT | libc::SIGTERM))
    });
    #[cfg(not(unix))]
    let by_interrupt = false;
    by_interrupt
        && matches!(
            e,
            CoupledError::Handshake(HandshakeError::Transport(
                TransportError::PeerExitedEarly { .. }
            ))
        )
}

/// Ends the child: waits up to `grace` for it to exit on its own, then kills it.
fn reap(mut child: Child, grace: Duration) -> Option<std::process::ExitStatus> {
    let t = Instant::now();
    while t.elapsed() < grace {
        if let Ok(Some(status)) = child.try_wait() {
            return Some(status);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    child.wait().ok()
}

/// The one-line description of a finished coupled run.
pub fn describe(s: &CoupledSummary) -> String {
    format!(
        "{:?} after {} coupling steps ({:.3e} s simulated), {} particles, DEM backend {}, in {:.1} s",
        s.fluid.status, s.fluid.steps, s.fluid.simulated_time_s, s.particles, s.dem_backend, s.fluid.wall_time_s
    )
}

/// Draws `force_network.png` of the run's final particles with the DEM adapter's own
/// contact law (`dem-adapter network`); a failure is reported and does not fail the run,
/// whose results are all written by then.
fn draw_force_network(args: &CoupledArgs, scene_path: &Path, out: &Path) {
    let Ok(program) = adapter_program(args) else {
        return;
    };
    let picture = out.join("force_network.png");
    let result = Command::new(&program)
        .arg("network")
        .arg(scene_path)
        .arg("--states")
        .arg(out.join("particles_final.csv"))
        .arg("--out")
        .arg(&picture)
        .output();
    match result {
        Ok(o) if o.status.success() => {}
        Ok(o) => eprintln!(
            "warning: no {}: {}",
            picture.display(),
            String::from_utf8_lossy(&o.stderr).trim()
        ),
        Err(e) => eprintln!("warning: no {}: {e}", picture.display()),
    }
}

/// A spawned adapter that exited with a failure status after the run had ended well, and
/// its last lines on stderr (`None` where they went to the terminal, not to its log).
struct LateExit(std::process::ExitStatus, Option<Vec<String>>);

impl std::fmt::Display for LateExit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the DEM adapter exited with {} after the run (the run's results are written){}",
            self.0,
            quoted(self.1.as_deref())
        )
    }
}

impl Failure for LateExit {
    fn failure(&self) -> (FailedSide, FailureReason) {
        (FailedSide::DemAdapter, FailureReason::ExitStatus)
    }
}

/// What the spawned adapter is started with.
struct Launch<'a> {
    scene_path: &'a Path,
    /// The run directory, which keeps the adapter's stderr.
    out: &'a Path,
    run_id: &'a RunId,
    /// The run's checkpoint folder, where the run writes checkpoints.
    checkpoint_dir: Option<&'a Path>,
    /// The checkpoint's `dem.bin` a resumed run starts from.
    dem_file: Option<&'a Path>,
}

/// The spawned adapter and its stderr, passed through to ours.
struct Spawned {
    child: Child,
    stderr: Option<StderrTail>,
}

/// Lets the adapter check the scene, then starts `dem-adapter serve` in a process group of
/// its own, its stderr written to the run's `dem_adapter.log` and followed from there
/// ([`StderrTail`]; inherited where the log cannot be created). `None` where
/// SIGINT/SIGTERM came first (a Ctrl-C reaches the check too, in
/// this process group, and may have cut it short: that is no refusal): the handshake then
/// reports the run as interrupted before it started.
fn spawn_adapter(args: &CoupledArgs, launch: &Launch) -> Result<Option<Spawned>, String> {
    if lbm::interrupt::requested() {
        return Ok(None);
    }
    let program = adapter_program(args)?;
    // Let the adapter check the scene first, so a refusal is reported at once with its
    // reason rather than as a handshake timeout.
    let mut check = Command::new(&program);
    check.arg("check").arg(launch.scene_path);
    if let Some(b) = &args.backend {
        check.arg("--backend").arg(b);
    }
    let verdict = check
        .output()
        .map_err(|e| format!("cannot start the DEM adapter {}: {e}", program.display()))?;
    if lbm::interrupt::requested() {
        return Ok(None);
    }
    if !verdict.status.success() {
        let said = String::from_utf8_lossy(&verdict.stderr);
        return Err(format!(
            "the DEM adapter refused the scene (`{} check` failed, {}): {}",
            program.display(),
            verdict.status,
            if said.trim().is_empty() {
                "it printed no reason"
            } else {
                said.trim()
            }
        ));
    }
    let mut cmd = Command::new(&program);
    cmd.arg("serve")
        .arg(launch.scene_path)
        .arg("--run-id")
        .arg(launch.run_id.as_str());
    if let Some(b) = &args.backend {
        cmd.arg("--backend").arg(b);
    }
    if let Some(dir) = launch.checkpoint_dir {
        cmd.arg("--checkpoint-dir").arg(dir);
    }
    if let Some(f) = launch.dem_file {
        cmd.arg("--resume").arg(f);
    }
    // Its own process group: Ctrl-C at the terminal reaches the service alone, which then
    // finishes the step, checkpoints and stops the adapter.
    #[cfg(unix)]
    std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
    let log = launch.out.join(crate::adapter_stderr::LOG);
    let stderr = match StderrTail::create(&log) {
        Ok((file, tail)) => {
            cmd.stderr(file);
            Some(tail)
        }
        Err(e) => {
            eprintln!(
                "warning: cannot create {} ({e}): the DEM adapter writes to this terminal",
                log.display()
            );
            None
        }
    };
    let child = cmd
        .spawn()
        .map_err(|e| format!("cannot start the DEM adapter {}: {e}", program.display()))?;
    Ok(Some(Spawned { child, stderr }))
}

/// Runs a coupled scene; returns its summary, or `None` when SIGINT/SIGTERM came before
/// the exchange started (`summary.json` says `interrupted`; nothing was computed).
pub fn run(
    scene: &Scene,
    scene_path: &Path,
    out: PathBuf,
    quiet: bool,
    args: &CoupledArgs,
) -> Result<Option<CoupledSummary>, String> {
    run_from(scene, scene_path, out, quiet, args, None)
}

/// Options of `lbm-service resume`.
#[derive(Args, Debug, Clone)]
pub struct ResumeArgs {
    /// The run directory (holding `scene.toml` and `checkpoints/`).
    pub dir: PathBuf,
    /// Worker threads [default: all cores]; use the count of the interrupted run for a
    /// result bit-identical to an uninterrupted one.
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// The DEM adapter program [default: `dem-adapter` next to this executable].
    #[arg(long)]
    pub dem_command: Option<PathBuf>,
    /// Contact-detection backend passed to the spawned adapter (`cell-list`, `rapier`).
    #[arg(long)]
    pub backend: Option<String>,
}

/// Loads `DIR/scene.toml` and its newest checkpoint, refusing one that does not fit.
pub fn load_resume(dir: &Path) -> Result<(Scene, PathBuf, Restart), String> {
    let scene_path = dir.join("scene.toml");
    if !scene_path.is_file() {
        return Err(format!(
            "{} not found: is {} the directory of a coupled run?",
            scene_path.display(),
            dir.display()
        ));
    }
    let scene = Scene::load(&scene_path).map_err(|e| e.to_string())?;
    let fl = scene
        .fluid
        .as_ref()
        .ok_or("the run's scene has no [fluid] table: only coupled runs resume")?;
    let hash = protocol::messages::scene_file_hash(&scene_path)
        .map_err(|e| format!("cannot read {}: {e}", scene_path.display()))?;
    let count = scene_particles(&scene, &scene_path)?.count;
    let restart = load_newest(dir, hash, [fl.nodes_x, fl.nodes_y], count)
        .map_err(|e| format!("cannot resume {}: {e}", dir.display()))?;
    Ok((scene, scene_path, restart))
}

/// Continues the coupled run in `args.dir` from its newest checkpoint; `None` as for
/// [`run`].
pub fn resume(
    scene: &Scene,
    scene_path: &Path,
    restart: Restart,
    args: &ResumeArgs,
) -> Result<Option<CoupledSummary>, String> {
    eprintln!(
        "resuming {} from {} (step {})",
        args.dir.display(),
        restart.dir.display(),
        restart.manifest.step
    );
    let coupled = CoupledArgs {
        dem: DemMode::Spawn,
        dem_command: args.dem_command.clone(),
        run_id: None,
        backend: args.backend.clone(),
    };
    run_from(
        scene,
        scene_path,
        args.dir.clone(),
        args.quiet,
        &coupled,
        Some(restart),
    )
}

fn run_from(
    scene: &Scene,
    scene_path: &Path,
    out: PathBuf,
    quiet: bool,
    args: &CoupledArgs,
    restart: Option<Restart>,
) -> Result<Option<CoupledSummary>, String> {
    let checkpoint_dir = out.join(protocol::checkpoint::FOLDER);
    let dem_file = restart.as_ref().map(Restart::dem_file);
    let bytes = std::fs::read(scene_path)
        .map_err(|e| format!("cannot read {}: {e}", scene_path.display()))?;
    let hash = scene_hash(&bytes);
    let particles = scene_particles(scene, scene_path)?;
    let run_id = match (&args.run_id, args.dem) {
        (Some(id), _) => RunId::new(id).map_err(|e| format!("--run-id: {e}"))?,
        (None, DemMode::Spawn) => RunId::fresh(),
        (None, DemMode::Connect) => {
            return Err(
                "--dem connect needs --run-id ID (start the adapter with the same id)".into(),
            )
        }
    };
    // The service waits only for the adapter's sub-steps (a fraction of a millisecond),
    // with nothing else to do: a longer spin than the default catches the states before
    // the thread would sleep, and so saves the wake-up (docs/benchmarks.md, "The
    // covered-cell kernel and the mapping").
    let config = IpcConfig {
        spin: SERVICE_SPIN,
        ..IpcConfig::default()
    };
    // Opening the end puts the interrupt flag in front of iceoryx2's signal handler.
    let mut end = IpcService::open(&run_id, &config).map_err(|e| e.to_string())?;
    let child = match args.dem {
        DemMode::Spawn => {
            let launch = Launch {
                scene_path,
                out: &out,
                run_id: &run_id,
                checkpoint_dir: scene
                    .output
                    .checkpoints_enabled()
                    .then_some(&*checkpoint_dir),
                dem_file: dem_file.as_deref(),
            };
            let spawned = spawn_adapter(args, &launch)?;
            if let Some(s) = &spawned {
                end.watch_peer_process(s.child.id() as i32);
            }
            spawned
        }
        DemMode::Connect => {
            eprintln!(
                "waiting for a DEM adapter: start it with `dem-adapter serve {} --run-id {} \
                     --checkpoint-dir {}`",
                scene_path.display(),
                run_id.as_str(),
                checkpoint_dir.display()
            );
            None
        }
    };
    let timeouts = Timeouts {
        step: scene.coupling_or_default().peer_timeout(),
        ..Timeouts::default()
    };
    let mut svc = ServiceSide::new(end, timeouts);
    let opts = RunOptions {
        out,
        progress: !quiet,
    };
    let out_dir = opts.out.clone();
    let start = restart.as_ref().map_or(0, |r| r.state.step);
    let resolved = resolved_for(scene, scene_path, &opts.out);
    let result = run_coupled_from(
        &resolved,
        hash,
        (particles.count, particles.hash),
        &mut svc,
        &opts,
        restart,
    );
    drop(svc);
    // A hung adapter is killed at once: waiting for it would only delay the report; so is
    // one still starting when the run was interrupted before it started.
    let grace = match &result {
        Err(e) if adapter_hung(e) => Duration::ZERO,
        Err(CoupledError::Interrupted) => Duration::ZERO,
        _ => CHILD_GRACE,
    };
    let (child_status, said) = match child {
        Some(s) => (Some(reap(s.child, grace)), s.stderr.map(StderrTail::lines)),
        None => (None, None),
    };
    // What a child that ended after our end closed left (a killed one: all of its shared
    // memory, and the run's services it was the last to hold).
    if child_status.is_some() {
        protocol::transport::ipc::remove_ended_ends(&run_id);
    }
    let child_status = child_status.flatten();
    let result = match result {
        Err(e) if interrupted_before_connecting(&e, child_status.as_ref()) => {
            let summary = lbm::coupled::interrupted_before_start(scene, start);
            if let Some(Err(w)) = summary.map(|s| lbm::run::rewrite_summary(&out_dir, &s)) {
                eprintln!("warning: {w}");
            }
            Err(CoupledError::Interrupted)
        }
        r => r,
    };
    match result {
        Ok(mut s) => {
            if let Some(st) = child_status.filter(|st| !st.success()) {
                let late = LateExit(st, said);
                if let Err(w) = s.fail_after(&out_dir, &late) {
                    eprintln!("warning: {w}");
                }
                return Err(late.to_string());
            }
            if scene.output.png && args.dem == DemMode::Spawn {
                draw_force_network(args, scene_path, &out_dir);
            }
            Ok(Some(s))
        }
        Err(e @ CoupledError::Interrupted) => {
            eprintln!("{e}; summary.json says interrupted");
            Ok(None)
        }
        // The adapter's reason names no file: say which one the service read.
        Err(e @ CoupledError::Refused(Refusal::Particles { .. })) => {
            Err(format!("{e} (the fluid service read {})", particles.source))
        }
        // Before the exchange the adapter's own end is the news; after, it follows ours.
        // A failed adapter's exit status and last lines go into summary.json's `error` too.
        Err(
            e @ (CoupledError::Handshake(_) | CoupledError::Refused(_) | CoupledError::Exchange(_)),
        ) => Err(match child_status {
            Some(_) if grace.is_zero() => format!("{e}; the DEM adapter was killed"),
            Some(st) if !st.success() => {
                let message = format!("{e} (DEM adapter {st}){}", quoted(said.as_deref()));
                if let Err(w) = lbm::run::amend_summary_error(&out_dir, &message) {
                    eprintln!("warning: {w}");
                }
                message
            }
            _ => e.to_string(),
        }),
        Err(e) => Err(e.to_string()),
    }
}
