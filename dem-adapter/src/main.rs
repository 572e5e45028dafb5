//! `dem-adapter`: runs DEM-only scenes, deposits packings, benchmarks the contact
//! detectors, sweeps the stability of the integration, and serves coupled runs over the
//! protocol (`serve`, normally started by `lbm-service run`).

mod bench;
mod network;
mod rest;
mod stability;

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use scene::dem::DemBackend;
use scene::Scene;

use dem::deposit::{self, measure_dem};
use dem::output::picture::{self, Colouring};
use dem::output::{series, vtp, write_atomic};
use dem::packing::Packing;
use dem::setup::{self, Setup};
use dem::Dem;

#[derive(Parser)]
#[command(
    name = "dem-adapter",
    version,
    about = "2D disk DEM of the chimney co-simulation"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate a scene and print the derived DEM parameters (Δt_cr, Δt_D, λ, K_t, γ_n).
    Check {
        /// Scene file.
        scene: PathBuf,
        /// Contact detector: cell_list or rapier (overrides `dem.backend`).
        #[arg(long)]
        backend: Option<String>,
    },
    /// Deposit the packing of a scene's [dem.deposit] table and write the packing file.
    Deposit {
        /// Scene file.
        scene: PathBuf,
        /// Packing file to write.
        #[arg(long)]
        out: PathBuf,
        /// Contact detector (overrides `dem.backend`).
        #[arg(long)]
        backend: Option<String>,
        /// Also write a PNG picture of the packing here.
        #[arg(long)]
        png: Option<PathBuf>,
    },
    /// Run a DEM-only scene: series.csv, particles_*.vtp, packing.png, summary.json.
    Run {
        /// Scene file.
        scene: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Contact detector (overrides `dem.backend`).
        #[arg(long)]
        backend: Option<String>,
    },
    /// Serve one coupled run to an LBM service over shared memory (started by
    /// `lbm-service run`, or by hand for `lbm-service run --dem connect`).
    Serve {
        /// The coupled scene file (the same file the LBM service loads).
        scene: PathBuf,
        /// Run id naming the shared-memory services (the service's `--run-id`).
        #[arg(long)]
        run_id: String,
        /// Contact detector (overrides `dem.backend`).
        #[arg(long)]
        backend: Option<String>,
        /// The run's checkpoint folder (`RUN_DIR/checkpoints`): the adapter then writes its
        /// half of a checkpoint there when the service asks (passed by `lbm-service` when
        /// it spawns the adapter).
        #[arg(long)]
        checkpoint_dir: Option<PathBuf>,
        /// Continue from this checkpoint file (`RUN_DIR/checkpoints/step_N/dem.bin`; passed
        /// by `lbm-service resume`).
        #[arg(long)]
        resume: Option<PathBuf>,
    },
    /// Time detection + forces + integration per step on dense packs, for each backend.
    Bench(bench::BenchArgs),
    /// Sweep the time step factor λ and the stiffness k_n; print where the integration blows up.
    Stability(stability::StabilityArgs),
    /// Draw the normal contact-force network of a coupled run's final particle states.
    Network(network::NetworkArgs),
    /// Run a settled packing at rest and measure its kinetic-energy floor and its creep.
    Rest(rest::RestArgs),
}

type AnyError = Box<dyn std::error::Error>;

fn backend_arg(name: &Option<String>) -> Result<Option<DemBackend>, AnyError> {
    match name {
        None => Ok(None),
        Some(n) => DemBackend::from_name(n)
            .map(Some)
            .ok_or_else(|| format!("--backend {n}: expected `cell_list` or `rapier`").into()),
    }
}

fn load(scene: &Path, backend: &Option<String>) -> Result<(Scene, Setup), AnyError> {
    let s = Scene::load(scene)?;
    let base = scene.parent().unwrap_or(Path::new("."));
    let setup = setup::load(&s, base, backend_arg(backend)?)?;
    Ok((s, setup))
}

/// Prints progress on a terminal, at most once a second.
struct Progress {
    tty: bool,
    start: Instant,
    last: Instant,
}

impl Progress {
    fn new() -> Self {
        Progress {
            tty: std::io::stderr().is_terminal(),
            start: Instant::now(),
            last: Instant::now(),
        }
    }
    fn show(&mut self, dem: &Dem, total_steps: Option<u64>, extra: &str) {
        if !self.tty || self.last.elapsed().as_secs_f64() < 1.0 {
            return;
        }
        self.last = Instant::now();
        let el = self.start.elapsed().as_secs_f64();
        let rate = dem.step_count() as f64 / el.max(1e-9);
        let eta = total_steps
            .map(|t| {
                format!(
                    ", ETA {:.0} s",
                    (t.saturating_sub(dem.step_count())) as f64 / rate
                )
            })
            .unwrap_or_default();
        eprint!(
            "\rstep {} t = {:.4} s, {:.0} steps/s{eta} {extra}      ",
            dem.step_count(),
            dem.time(),
            rate
        );
        let _ = std::io::stderr().flush();
    }
    fn done(&self) {
        if self.tty {
            eprintln!();
        }
    }
}

fn check(scene: &Path, backend: &Option<String>) -> Result<(), AnyError> {
    let (s, setup) = load(scene, backend)?;
    let d = setup.derived;
    println!("scene {}: {}", scene.display(), s.title);
    println!("  particles            {}", setup.disks.len());
    println!(
        "  memory               about {} (DEM side; {} available)",
        scene::memory::human(dem::setup::estimate_bytes(setup.disks.len())),
        scene::memory::available_bytes().map_or("unknown".into(), scene::memory::human)
    );
    println!(
        "  backend              {}",
        dem::detect::detector(setup.params.backend).name()
    );
    println!("  m_min                {:e} kg/m", d.min_mass_kg_m);
    println!("  Δt_cr (Eq. 20)       {:e} s", d.critical_time_step_s);
    println!("  λ·Δt_cr              {:e} s", d.max_time_step_s);
    println!(
        "  Δt_D                 {:e} s (λ used = {:.4})",
        d.time_step_s, d.time_step_factor_used
    );
    println!(
        "  K_t                  {:e} N·s/m²",
        d.tangential_regularization_n_s_m2
    );
    println!(
        "  γ_n (Eq. 21, m_min)  {:e} N·s/m²",
        d.min_pair_damping_n_s_m2
    );
    println!("  skin                 {:e} m", d.neighbor_skin_m);
    println!("  g_eff                {:?} m/s²", d.effective_gravity_m_s2);
    if let (Some(fluid), Some(dem)) = (&s.fluid, &s.dem) {
        // A coupled scene: the DEM steps at Δt/N_sub, which must pass Eq. 20 too.
        let base = scene.parent().unwrap_or(Path::new("."));
        let model = dem::serve::coupled_model(&s, base, backend_arg(backend)?)?;
        println!(
            "  coupled: Δt_D = Δt/N_sub = {:e} s (N_sub = {}), {} fixed particles",
            fluid.units().dt / dem.substeps as f64,
            dem.substeps,
            (0..model.len()).filter(|&k| model.is_fixed(k)).count()
        );
    }
    Ok(())
}

fn deposit_cmd(
    scene: &Path,
    out: &Path,
    backend: &Option<String>,
    png: &Option<PathBuf>,
) -> Result<(), AnyError> {
    let (s, setup) = load(scene, backend)?;
    let dem_s = s.dem.as_ref().ok_or("no [dem] table")?;
    let dep = dem_s
        .deposit
        .as_ref()
        .ok_or("the scene has no [dem.deposit] table: nothing to deposit; add one (see scenarios/packings/S1.toml)")?;
    let width = dem_s.container.width_m;
    let wall = Instant::now();
    let mut dem = Dem::new(&setup.disks, setup.params.clone())?;
    let mut prog = Progress::new();
    let report = deposit::settle(&mut dem, dep, width, |d, ratio| {
        prog.show(d, None, &format!("KE ratio {ratio:.2e}"))
    })?;
    prog.done();
    let secs = wall.elapsed().as_secs_f64();
    let disks: Vec<[f64; 3]> = dem
        .positions()
        .iter()
        .zip(dem.radii())
        .map(|(p, &r)| [p[0], p[1], r])
        .collect();
    let name = scene
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let header = vec![
        ("sample".to_string(), name),
        ("title".into(), s.title.clone()),
        ("scene".into(), scene.display().to_string()),
        ("count".into(), disks.len().to_string()),
        ("seed".into(), dep.seed.to_string()),
        ("container_width_m".into(), format!("{width:e}")),
        ("mean_diameter_m".into(), format!("{:e}", dep.mean_diameter_m)),
        ("bed_height_m".into(), format!("{:.6e}", report.bed_height_m)),
        ("solid_fraction".into(), format!("{:.6}", report.solid_fraction)),
        (
            "measure".into(),
            "H_0 = mean over columns one mean diameter wide of the highest centre; \
             Phi_0 = disk area below H_0 / (width * H_0)"
                .into(),
        ),
        ("backend".into(), dem.backend_name().to_string()),
        ("time_step_s".into(), format!("{:e}", dem.dt())),
        ("steps".into(), report.steps.to_string()),
        ("settled_time_s".into(), format!("{:.4}", report.time_s)),
        (
            "rest".into(),
            match (dep.rest_max_displacement_fraction, report.max_displacement_fraction) {
                (Some(f), Some(disp)) => format!(
                    "mean disk displacement over the last {} s / d = {disp:.3e} < {f:e} \
                     (kinetic energy per particle / (m_mean g_eff d) = {:.3e})",
                    dep.rest_window_s, report.kinetic_energy_ratio
                ),
                _ => format!(
                    "kinetic energy per particle / (m_mean g_eff d) = {:.3e} < {:e} at 3 checks {} steps apart",
                    report.kinetic_energy_ratio, dep.rest_kinetic_energy_ratio, dep.check_every_steps
                ),
            },
        ),
        ("command".into(), format!("dem-adapter deposit {} --out {}", scene.display(), out.display())),
    ];
    let packing = Packing { header, disks };
    packing.write(out)?;
    if let Some(p) = png {
        let h = (report.bed_height_m * 1.25).max(10.0 * dep.mean_diameter_m);
        let time = Some(report.time_s);
        picture::write_png(
            p,
            &s.title,
            time,
            &packing.disks,
            Colouring::Radius,
            [width, h],
        )
        .map_err(|e| picture::failure(&e, "--png a path"))?;
    }
    println!(
        "{}: N = {}, H_0 = {:.2} mm, Φ_0 = {:.4}, settled after {} steps ({:.3} s simulated, {:.1} s wall, {})",
        out.display(),
        packing.disks.len(),
        report.bed_height_m * 1e3,
        report.solid_fraction,
        report.steps,
        report.time_s,
        secs,
        dem.backend_name()
    );
    Ok(())
}

fn run_cmd(scene: &Path, out: &Path, backend: &Option<String>) -> Result<(), AnyError> {
    let (s, setup) = load(scene, backend)?;
    if s.fluid.is_some() {
        return Err(
            "the scene has a [fluid] table: coupled scenes are run by lbm-service; \
                    `dem-adapter run` runs DEM-only scenes"
                .into(),
        );
    }
    let dem_s = s.dem.as_ref().ok_or("no [dem] table")?;
    std::fs::create_dir_all(out)?;
    write_atomic(&out.join("scene.toml"), toml::to_string(&s)?.as_bytes())?;
    let total = s.run.total_steps(setup.params.dt);
    let wall = Instant::now();
    let mut dem = Dem::new(&setup.disks, setup.params.clone())?;
    let mut csv = String::new();
    csv.push_str(series::HEADER);
    csv.push('\n');
    let mut buf = Vec::new();
    series::row(&mut buf, &dem)?;
    let every = s.output.series_every_steps;
    let vtk_every = s.output.vtk_every_steps;
    let mut vtk_files = Vec::new();
    let write_vtp = |dem: &Dem, files: &mut Vec<String>| -> std::io::Result<()> {
        let name = format!("particles_{:08}.vtp", dem.step_count());
        write_atomic(&out.join(&name), vtp::to_string(dem).as_bytes())?;
        files.push(name);
        Ok(())
    };
    if vtk_every > 0 {
        write_vtp(&dem, &mut vtk_files)?;
    }
    let mut prog = Progress::new();
    let mut failure = None;
    while dem.step_count() < total {
        let next = (dem.step_count() / every + 1) * every;
        let n = next.min(total) - dem.step_count();
        if let Err(e) = dem.advance(n) {
            failure = Some(e);
            break;
        }
        series::row(&mut buf, &dem)?;
        if vtk_every > 0 && dem.step_count() % vtk_every == 0 {
            write_vtp(&dem, &mut vtk_files)?;
        }
        prog.show(&dem, Some(total), "");
    }
    prog.done();
    let secs = wall.elapsed().as_secs_f64();
    csv.push_str(&String::from_utf8_lossy(&buf));
    write_atomic(&out.join("series.csv"), csv.as_bytes())?;
    if failure.is_none() && (vtk_every == 0 || dem.step_count() % vtk_every != 0) {
        write_vtp(&dem, &mut vtk_files)?;
    }
    let width = dem_s.container.width_m;
    let d_mean = 2.0 * dem.radii().iter().sum::<f64>() / dem.len() as f64;
    let bed = measure_dem(&dem, width, d_mean);
    if s.output.png {
        let disks: Vec<[f64; 3]> = dem
            .positions()
            .iter()
            .zip(dem.radii())
            .map(|(p, &r)| [p[0], p[1], r])
            .collect();
        let top = dem.positions().iter().fold(0.0_f64, |a, p| a.max(p[1]));
        let h = (top + 2.0 * d_mean).min(dem_s.container.height_m);
        let colouring = Colouring::Speed(dem.velocities());
        let path = out.join("packing.png");
        picture::write_png(
            &path,
            &s.title,
            Some(dem.time()),
            &disks,
            colouring,
            [width, h],
        )
        .map_err(|e| picture::failure(&e, "--out a directory"))?;
    }
    let st = dem.stats();
    let summary = serde_json::json!({
        "scene": scene.display().to_string(),
        "title": s.title,
        "backend": dem.backend_name(),
        "particles": dem.len(),
        "steps": dem.step_count(),
        "steps_requested": total,
        "time_s": dem.time(),
        "completed": failure.is_none(),
        "error": failure.as_ref().map(|e| e.to_string()),
        "derived": setup.derived,
        "final": {
            "kinetic_energy_j_m": dem.kinetic_energy(),
            "contacts": st.contacts,
            "max_overlap_m": st.max_overlap,
            "max_overlap_fraction": st.max_overlap_fraction,
            "bed_height_m": bed.bed_height,
            "solid_fraction": bed.solid_fraction,
        },
        "candidate_rebuilds": st.rebuilds,
        "wall_time_s": secs,
        "particle_steps_per_s": dem.len() as f64 * dem.step_count() as f64 / secs.max(1e-12),
        "vtp_files": vtk_files,
    });
    write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    match failure {
        Some(e) => Err(format!(
            "{e} (scene {}); output so far in {}",
            scene.display(),
            out.display()
        )
        .into()),
        None => {
            println!(
                "{}: {} steps of {} disks in {:.2} s ({:.3e} particle-steps/s), output in {}",
                scene.display(),
                dem.step_count(),
                dem.len(),
                secs,
                dem.len() as f64 * dem.step_count() as f64 / secs.max(1e-12),
                out.display()
            );
            Ok(())
        }
    }
}

fn serve_cmd(
    scene_path: &Path,
    run_id: &str,
    backend: &Option<String>,
    checkpoint_dir: &Option<PathBuf>,
    resume: &Option<PathBuf>,
) -> Result<(), AnyError> {
    use protocol::coupling::{AdapterSide, Timeouts};
    use protocol::transport::ipc::{IpcAdapter, IpcConfig};
    use protocol::transport::RunId;
    // SIGINT/SIGTERM from here on set the interrupt flag instead of killing this process
    // (the run then ends as an interrupt, whenever the signal came).
    protocol::interrupt::install();
    // Open our end first: if the scene is refused below, this process exits and the
    // service sees a peer that came and went (ipc's liveness check) instead of waiting out
    // the handshake timeout.
    let config = IpcConfig::default();
    let end = IpcAdapter::open(&RunId::new(run_id)?, &config)?;
    let loaded = (|| -> Result<_, AnyError> {
        let scene = Scene::load(scene_path)?;
        let hash = protocol::messages::scene_file_hash(scene_path)?;
        let base = scene_path.parent().unwrap_or(Path::new("."));
        let mut model = dem::serve::coupled_model(&scene, base, backend_arg(backend)?)?;
        let particles = dem::serve::loaded_particles_hash(&scene, &model);
        let substeps = scene.dem.as_ref().map(|d| d.substeps).unwrap_or(1);
        let first_step = match resume {
            Some(path) => dem::checkpoint::restore(path, substeps, &mut model)?,
            None => 0,
        };
        Ok((scene, hash, model, particles, first_step))
    })();
    let (scene, hash, model, particles, first_step) = match loaded {
        Ok(l) => l,
        Err(e) => {
            // Stay visible for two of a waiting service's liveness checks, so that it sees
            // this end come and go and reports the exit at once (a `--dem connect` service
            // does not watch this process).
            std::thread::sleep(2 * config.liveness_interval + Duration::from_millis(100));
            return Err(e);
        }
    };
    let base = scene_path.parent().unwrap_or(Path::new("."));
    let (Some(fluid), Some(d)) = (&scene.fluid, &scene.dem) else {
        return Err(dem::serve::ServeError::NotCoupled.into());
    };
    let checkpoints = dem::serve::Checkpoints {
        root: checkpoint_dir.clone(),
        first_step,
    };
    let timeouts = Timeouts {
        step: scene.coupling_or_default().peer_timeout(),
        ..Timeouts::default()
    };
    let mut adapter = AdapterSide::new(end, timeouts);
    let served = dem::serve::serve(
        model,
        d.substeps,
        fluid.units().dt,
        (hash, particles),
        &mut adapter,
        &checkpoints,
    )
    .map_err(|e| match (e, &d.packing_file) {
        // The service's reason names no file: say which ones this adapter read.
        (e @ dem::serve::ServeError::Refused(_), Some(f)) => {
            let packing = Scene::resolve(base, f);
            format!(
                "{e} (this adapter read scene {} and packing file {}: particle data hash \
                 {particles:016x})",
                scene_path.display(),
                std::path::absolute(&packing).unwrap_or(packing).display()
            )
            .into()
        }
        (e, _) => AnyError::from(e),
    })?;
    // Not `eprintln!`, which panics where a write to stderr fails: a full disk under the
    // run's `dem_adapter.log`, or a pipe whose reader has gone.
    let _ = writeln!(
        std::io::stderr(),
        "dem-adapter: served {} coupling steps ({}); {} sub-steps took {:.1} µs per coupling step (median)",
        served.steps,
        served.reason,
        d.substeps,
        served.substeps_median_s * 1e6
    );
    Ok(())
}

/// Lets a closed stdout pipe (`dem-adapter check S | head -1`) end the program quietly, as
/// it does other Unix tools, instead of a panic in `println!`. Not for `serve`, which holds
/// shared memory: it keeps SIGPIPE ignored, so that a write error cannot kill it before its
/// resources are removed.
fn end_quietly_on_closed_pipe() {
    // SAFETY: restoring the default disposition of a signal at start-up, before any thread.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() {
    let cli = Cli::parse();
    if !matches!(cli.command, Command::Serve { .. }) {
        end_quietly_on_closed_pipe();
    }
    let r = match &cli.command {
        Command::Check { scene, backend } => check(scene, backend),
        Command::Deposit {
            scene,
            out,
            backend,
            png,
        } => deposit_cmd(scene, out, backend, png),
        Command::Run {
            scene,
            out,
            backend,
        } => run_cmd(scene, out, backend),
        Command::Serve {
            scene,
            run_id,
            backend,
            checkpoint_dir,
            resume,
        } => serve_cmd(scene, run_id, backend, checkpoint_dir, resume),
        Command::Bench(a) => bench::run(a),
        Command::Stability(a) => stability::run(a),
        Command::Rest(a) => rest::run(a),
        Command::Network(a) => network::run(a).map_err(Into::into),
    };
    if let Err(e) = r {
        // As above: a failed write to stderr must not turn this into a panic.
        let _ = writeln!(std::io::stderr(), "dem-adapter: error: {e}");
        std::process::exit(1);
    }
}
