//! `lbm-service run` for a coupled scene: opens the shared-memory services under a run id,
//! spawns the DEM adapter (or waits for one started by hand with `--dem connect`), runs the
//! exchange, and makes sure the child process ends with the run.

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use clap::{Args, ValueEnum};
use lbm::coupled::{run_coupled, CoupledSummary};
use lbm::run::RunOptions;
use protocol::coupling::{ServiceSide, Timeouts};
use protocol::messages::scene_hash;
use protocol::scene::Scene;
use protocol::transport::ipc::{IpcConfig, IpcService};
use protocol::transport::RunId;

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

/// Particles in the scene: the packing file's data lines, or the deposit count.
fn particle_count(scene: &Scene, scene_path: &Path) -> Result<usize, String> {
    let dem = scene.dem.as_ref().ok_or("the scene has no [dem] table")?;
    if let Some(file) = &dem.packing_file {
        let base = scene_path.parent().unwrap_or(Path::new("."));
        let path = Scene::resolve(base, file);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            format!(
                "cannot read packing file {} (dem.packing_file): {e}",
                path.display()
            )
        })?;
        Ok(text
            .lines()
            .filter(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
            .count())
    } else if let Some(d) = &dem.deposit {
        Ok(d.count)
    } else {
        Err("the [dem] table gives neither `packing_file` nor [dem.deposit]".into())
    }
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

/// Ends the child: waits up to 3 s for it to exit on its own, then kills it.
fn reap(mut child: Child) -> Option<std::process::ExitStatus> {
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs(3) {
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

/// Runs a coupled scene; returns its summary.
pub fn run(
    scene: &Scene,
    scene_path: &Path,
    out: PathBuf,
    quiet: bool,
    args: &CoupledArgs,
) -> Result<CoupledSummary, String> {
    let bytes = std::fs::read(scene_path)
        .map_err(|e| format!("cannot read {}: {e}", scene_path.display()))?;
    let hash = scene_hash(&bytes);
    let count = particle_count(scene, scene_path)?;
    let run_id = match (&args.run_id, args.dem) {
        (Some(id), _) => RunId::new(id).map_err(|e| format!("--run-id: {e}"))?,
        (None, DemMode::Spawn) => RunId::fresh(),
        (None, DemMode::Connect) => {
            return Err(
                "--dem connect needs --run-id ID (start the adapter with the same id)".into(),
            )
        }
    };
    // The service waits only for the adapter's sub-steps (a fraction of a millisecond on
    // the S10 benchmark), with nothing else to do: a longer spin than the default catches
    // the states without a wake-up (S10 exchange 0.28 → 0.21 ms, docs/benchmarks.md).
    let config = IpcConfig {
        spin: SERVICE_SPIN,
        ..IpcConfig::default()
    };
    let end = IpcService::open(&run_id, &config).map_err(|e| e.to_string())?;
    let child =
        match args.dem {
            DemMode::Spawn => {
                let program = adapter_program(args)?;
                // Let the adapter check the scene first, so a refusal is reported at once
                // with its reason rather than as a handshake timeout.
                let mut check = Command::new(&program);
                check.arg("check").arg(scene_path);
                if let Some(b) = &args.backend {
                    check.arg("--backend").arg(b);
                }
                let verdict = check.output().map_err(|e| {
                    format!("cannot start the DEM adapter {}: {e}", program.display())
                })?;
                if !verdict.status.success() {
                    return Err(format!(
                        "the DEM adapter refused the scene: {}",
                        String::from_utf8_lossy(&verdict.stderr).trim()
                    ));
                }
                let mut cmd = Command::new(&program);
                cmd.arg("serve")
                    .arg(scene_path)
                    .arg("--run-id")
                    .arg(run_id.as_str());
                if let Some(b) = &args.backend {
                    cmd.arg("--backend").arg(b);
                }
                Some(cmd.spawn().map_err(|e| {
                    format!("cannot start the DEM adapter {}: {e}", program.display())
                })?)
            }
            DemMode::Connect => {
                eprintln!(
                    "waiting for a DEM adapter: start it with `dem-adapter serve {} --run-id {}`",
                    scene_path.display(),
                    run_id.as_str()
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
    let result = run_coupled(scene, hash, count, &mut svc, &opts);
    drop(svc);
    let child_status = child.and_then(reap);
    match result {
        Ok(s) => {
            if let Some(st) = child_status {
                if !st.success() {
                    return Err(format!("the DEM adapter exited with {st} after the run"));
                }
            }
            if scene.output.png && args.dem == DemMode::Spawn {
                draw_force_network(args, scene_path, &out_dir);
            }
            Ok(s)
        }
        Err(e) => Err(e.to_string()),
    }
}
