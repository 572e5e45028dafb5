//! `lbm-service`: runs scenes, checks them, and measures throughput.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use scene::fluid::Side;
use scene::Scene;

mod adapter_stderr;
mod batch;
mod bench_cli;
mod coupled_cli;
mod fluidize_cli;
mod stability_cli;
mod study_cli;

/// The scene run when `lbm-service run` is given none: the chimney demo, written with its
/// packing into the output directory and run from there.
const DEFAULT_SCENE: &str = include_str!("../../scenarios/fluidization/demo.toml");
const DEFAULT_PACKING: &str = include_str!("../../scenarios/packings/demo.txt");
const DEFAULT_SCENE_NAME: &str = "scenarios/fluidization/demo.toml (built in)";

#[derive(Parser)]
#[command(
    name = "lbm-service",
    version,
    about = "D2Q9 lattice Boltzmann fluid service of the chimney DEM-LBM co-simulation"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene (the built-in chimney demo, `scenarios/fluidization/demo.toml`, when none is given).
    Run {
        /// Scene file (TOML).
        scene: Option<PathBuf>,
        /// Output directory [default: out/<scene name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads [default: all cores].
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Replace an unfinished run in the output directory, and leave files this program
        /// does not write there instead of refusing it (an earlier finished run is always
        /// replaced).
        #[arg(long)]
        overwrite: bool,
        /// Coupled scenes: how the DEM adapter is found.
        #[command(flatten)]
        coupled: coupled_cli::CoupledArgs,
    },
    /// Continue a coupled run from its newest checkpoint (`DIR/checkpoints/step_N`) to its
    /// end, appending to its outputs.
    Resume(coupled_cli::ResumeArgs),
    /// Run a batch of runs locally or on Slurm (`batch SPEC --out DIR`), or see where one
    /// stands (`batch status DIR`) and gather its results (`batch collect DIR`).
    Batch(batch::BatchArgs),
    /// Write and run one of the paper's injection scenes (sample S1–S10, parameter set A–K).
    Fluidize(fluidize_cli::FluidizeArgs),
    /// Chimney analysis of a fluidization run directory (finished or interrupted).
    Analyze(fluidize_cli::AnalyzeArgs),
    /// Validate a scene and print the derived lattice parameters.
    Check {
        /// Scene file (TOML).
        scene: PathBuf,
    },
    /// Measure copy bandwidth and kernel MLUPS on the paper's 1385×801 lattice.
    Bench(bench_cli::BenchArgs),
    /// Sweep τ towards ½ and the lid velocity up to Ma 0.3 for BGK and MRT cavities.
    Stability(stability_cli::StabilityArgs),
    /// Drag error against resolution and coupling choices, fixed disk in a periodic array.
    WorkPrecision(study_cli::StudyArgs),
}

/// Reads and validates a scene, and refuses one whose run cannot fit in the available
/// memory.
fn load(path: &Path) -> Result<Scene, String> {
    let mut scene = Scene::load(path).map_err(|e| e.to_string())?;
    // The run reads the initial field, and keeps the scene in its directory, with the
    // field's path made absolute against the scene file's directory.
    if let Some(field) = scene.fluid.as_mut().and_then(|f| f.initial_field.as_mut()) {
        let joined = Scene::resolve(path.parent().unwrap_or(Path::new(".")), &field.path);
        field.path = std::path::absolute(&joined).unwrap_or(joined);
    }
    lbm::memory::check_fits(&scene, lbm::memory::available_bytes())
        .map_err(|e| format!("scene file {}: {e}", path.display()))?;
    Ok(scene)
}

fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, String> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        if t == 0 {
            return Err("--threads must be at least 1".into());
        }
        b = b.num_threads(t);
    }
    b.build()
        .map_err(|e| format!("cannot start worker threads: {e}"))
}

fn check(path: &Path) -> Result<(), String> {
    let scene = load(path)?;
    println!("scene {}: valid", path.display());
    if let Some(f) = &scene.fluid {
        let u = f.units();
        let size = f.size_m();
        println!(
            "  lattice          {} × {} nodes, domain {:.6e} × {:.6e} m",
            f.nodes_x, f.nodes_y, size[0], size[1]
        );
        println!("  h                {:.6e} m", u.h);
        println!("  c = h/dt         {:.6e} m/s", u.c);
        println!("  dt               {:.6e} s", u.dt);
        println!("  tau              {:.6}  (Eq. 26: ½ + 3 ν dt / h²)", u.tau);
        println!("  collision        {:?}", f.collision);
        println!("  steps            {}", scene.run.total_steps(u.dt));
        println!(
            "  memory           about {} (fluid side; {} available)",
            lbm::memory::human(lbm::memory::estimate_bytes(&scene)),
            lbm::memory::available_bytes().map_or("unknown".into(), lbm::memory::human)
        );
        let b = &f.boundaries;
        let mut vmax: f64 = 0.0;
        let mut report = |what: String, v: [f64; 2]| {
            let s = v[0].hypot(v[1]);
            vmax = vmax.max(s);
            println!(
                "  {what:<16} |u| = {s:.6e} m/s, lattice {:.6}, Ma = |u|/c_s = {:.4}",
                u.velocity_to_lattice(s),
                u.mach(s)
            );
        };
        for side in Side::ALL {
            if let Some(v) = b.side(side).peak_velocity() {
                report(format!("{} ({})", side.name(), b.side(side).kind()), v);
            }
        }
        for (k, p) in b.patch.iter().enumerate() {
            if let Some(v) = p.condition.peak_velocity() {
                report(format!("patch[{k}] peak"), v);
            }
        }
        for (k, inlet) in f.inlet.iter().enumerate() {
            report(format!("inlet[{k}]"), inlet.velocity_m_s);
        }
        use lbm::stability::SpeedSource;
        // The largest lattice speed the scene sets or drives, and where it comes from.
        let mut fastest = (0.0, SpeedSource::Prescribed);
        let mut faster = |speed: f64, source| {
            if speed > fastest.0 {
                fastest = (speed, source);
            }
        };
        if vmax > 0.0 {
            println!(
                "  Re               {:.6}  (peak prescribed speed × domain width / ν)",
                u.reynolds(vmax, size[0])
            );
            faster(u.velocity_to_lattice(vmax), SpeedSource::Prescribed);
        }
        let nu = (u.tau - 0.5) / 3.0;
        if let Some(field) = &f.initial_field {
            let states = lbm::initial_field::read(field, f, Path::new("."))
                .map_err(|e| format!("scene file {}: {e}", path.display()))?;
            let peak = states
                .u
                .iter()
                .map(|v| v[0].hypot(v[1]))
                .fold(0.0, f64::max);
            println!(
                "  initial field    {} ({} nodes), peak lattice speed {peak:.6}",
                field.path.display(),
                states.rho.len()
            );
            faster(peak, SpeedSource::InitialField);
        }
        // An analytic initial flow replaces the uniform one.
        let initial = match &f.initial {
            Some(flow) => flow.peak_speed(size),
            None => f.initial_velocity_m_s[0].hypot(f.initial_velocity_m_s[1]),
        };
        if initial > 0.0 {
            println!(
                "  initial flow     peak |u| = {initial:.6e} m/s, lattice {:.6}, Ma = {:.4}",
                u.velocity_to_lattice(initial),
                u.mach(initial)
            );
            faster(u.velocity_to_lattice(initial), SpeedSource::InitialField);
        }
        if f.body_force_n_m3 != [0.0, 0.0] {
            let g = f.body_force_n_m3.map(|g| u.force_density_to_lattice(g));
            println!("  body force       lattice ({:.6e}, {:.6e})", g[0], g[1]);
            // Each component drives a channel where no-slip walls close the domain across it.
            let no_slip = |side| {
                matches!(
                    b.side(side),
                    scene::fluid::Condition::Wall | scene::fluid::Condition::MovingWall { .. }
                )
            };
            let across = [
                (g[0], [Side::Bottom, Side::Top], f.nodes_y),
                (g[1], [Side::Left, Side::Right], f.nodes_x),
            ];
            for (component, [a, c], width) in across {
                if component != 0.0 && no_slip(a) && no_slip(c) {
                    let peak = lbm::stability::poiseuille_peak(component, width as f64, nu);
                    println!(
                        "  body force       drives a channel {width} nodes wide: Poiseuille peak, lattice {peak:.6}, Ma = {:.4}",
                        peak * 3f64.sqrt()
                    );
                    faster(peak, SpeedSource::BodyForce);
                }
            }
        }
        let mrt = f.collision == scene::fluid::Collision::Mrt;
        if let Some(w) = lbm::stability::cell_reynolds_warning(mrt, fastest.0, nu, fastest.1) {
            println!("warning: {w}");
        }
        if scene.dem.is_some() {
            let c = scene.coupling_or_default();
            let method = match c.method {
                scene::coupling::Method::Psm => format!(
                    "psm (partially saturated cells, solid fraction {:?}, remap tolerance {} h)",
                    c.solid_fraction, c.remap_tolerance_cells
                ),
                scene::coupling::Method::Bouzidi => {
                    "bouzidi (interpolated bounce-back on the hydraulic disks)".to_string()
                }
            };
            println!(
                "  coupling         {method}, R_h = {} R",
                c.hydraulic_radius_factor
            );
            let count = coupled_cli::check_particles(&scene, path)?;
            println!("  particles        {count}");
        }
    }
    Ok(())
}

fn run(
    scene_path: Option<PathBuf>,
    out: Option<PathBuf>,
    threads: Option<usize>,
    quiet: bool,
    overwrite: bool,
    coupled: coupled_cli::CoupledArgs,
) -> Result<(), String> {
    let (path, out) = match scene_path {
        Some(p) => {
            let stem = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "run".into());
            let out = out.unwrap_or_else(|| PathBuf::from("out").join(stem));
            (p, out)
        }
        None => {
            let dir = out.unwrap_or_else(|| PathBuf::from("out").join("default"));
            let text = DEFAULT_SCENE.replace("../packings/demo.txt", "packing.txt");
            let path =
                fluidize_cli::write_run_scene(&dir, &text, Some(DEFAULT_PACKING), overwrite)?;
            eprintln!("{DEFAULT_SCENE_NAME} written to {}", path.display());
            (path, dir)
        }
    };
    let scene = load(&path)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut inputs = vec![path.clone()];
    inputs.extend(
        scene
            .dem
            .as_ref()
            .and_then(|d| d.packing_file.as_ref())
            .map(|p| base.join(p)),
    );
    lbm::output::run_dir::prepare(&out, &inputs, overwrite)?;
    eprintln!("running {} → {}", path.display(), out.display());
    if scene.fluid.is_some() && scene.dem.is_some() {
        return run_coupled_scene(&scene, &path, out, threads, quiet, &coupled);
    }
    if scene.fluid.is_none() {
        return Err(
            "this scene has no [fluid] table: run particle-only scenes with `dem-adapter run`"
                .into(),
        );
    }
    let opts = lbm::run::RunOptions {
        out: out.clone(),
        progress: !quiet,
    };
    let summary = pool(threads)?
        .install(|| lbm::run::run_fluid(&scene, &opts))
        .map_err(|e| e.to_string())?;
    eprintln!(
        "{:?} after {} steps ({:.3e} s simulated) in {:.1} s, {:.1} MLUPS",
        summary.status, summary.steps, summary.simulated_time_s, summary.wall_time_s, summary.mlups
    );
    print_results(&scene, &out, false);
    Ok(())
}

/// Runs a coupled scene file and reports its results.
fn run_coupled_scene(
    scene: &Scene,
    path: &Path,
    out: PathBuf,
    threads: Option<usize>,
    quiet: bool,
    coupled: &coupled_cli::CoupledArgs,
) -> Result<(), String> {
    let Some(summary) =
        pool(threads)?.install(|| coupled_cli::run(scene, path, out.clone(), quiet, coupled))?
    else {
        return Ok(());
    };
    eprintln!("{}", coupled_cli::describe(&summary));
    print_results(scene, &out, true);
    if let Some(f) = &summary.fluidization {
        fluidize_cli::print_fluidization(f);
    }
    Ok(())
}

/// `lbm-service resume DIR`.
fn resume(args: &coupled_cli::ResumeArgs) -> Result<(), String> {
    let (scene, path, restart) = coupled_cli::load_resume(&args.dir)?;
    let Some(summary) =
        pool(args.threads)?.install(|| coupled_cli::resume(&scene, &path, restart, args))?
    else {
        return Ok(());
    };
    eprintln!("{}", coupled_cli::describe(&summary));
    print_results(&scene, &args.dir, true);
    if let Some(f) = &summary.fluidization {
        fluidize_cli::print_fluidization(f);
    }
    Ok(())
}

/// Lists the files a completed run of `scene` wrote into `out`.
fn print_results(scene: &Scene, out: &Path, coupled: bool) {
    let o = &scene.output;
    eprintln!("results in {}:", out.display());
    if o.png {
        let what = if coupled { " with the particles" } else { "" };
        eprintln!("  velocity.png           picture of the velocity magnitude{what}");
    }
    eprintln!("  fluid_final.vti        density and velocity for ParaView");
    if coupled {
        eprintln!("  particles_final.vtp    particles for ParaView (and particles_final.csv)");
    }
    if o.vtk_every_steps > 0 {
        let p = if coupled { " and particles_*.vtp" } else { "" };
        eprintln!("  fluid_*.vti{p}    every {} steps", o.vtk_every_steps);
        let c = if coupled { " and particles.pvd" } else { "" };
        eprintln!("  fluid.pvd{c}    the series for ParaView (File > Open)");
    }
    let series = if coupled {
        "mass, max velocity, forces and momentum over time"
    } else {
        "mass, max velocity and residual over time"
    };
    eprintln!("  series.csv             {series}");
    if coupled && !o.track_particles.is_empty() {
        eprintln!("  tracks.csv             tracked particles over time");
    }
    if !scene.probe.is_empty() {
        eprintln!("  probes/*.csv           line probes");
    }
    // Both depend on the adapter too (`--dem connect` may bring one that draws no
    // network or cannot checkpoint): listed only where they were written.
    if out.join("force_network.png").is_file() {
        eprintln!("  force_network.png      normal contact forces of the final state");
    }
    if out.join("dem_adapter.log").is_file() {
        eprintln!("  dem_adapter.log        the spawned DEM adapter's messages (its stderr)");
    }
    if out.join(protocol::checkpoint::FOLDER).is_dir() {
        eprintln!(
            "  checkpoints/           the newest two, for `lbm-service resume {}`",
            out.display()
        );
    }
    if o.frame_every_steps > 0 && coupled {
        eprintln!(
            "  frames/*.png, animation.gif  pictures every {} steps",
            o.frame_every_steps
        );
    }
    if scene.fluidization.is_some() {
        eprintln!(
            "  space_time.csv, .png   void fraction of the ROI's rows over time (paper Fig. 13)"
        );
        eprintln!("  fluidized_height.csv   fluidized height H_f over time");
    }
    eprintln!("  summary.json           steps, wall time, MLUPS and more");
}

/// Lets a closed stdout pipe (`lbm-service check S | head -1`) end the program quietly, as
/// it does other Unix tools, instead of a panic in `println!`. Not for the commands that
/// hold shared memory (`run`, `resume`, `fluidize`): they keep SIGPIPE ignored, so that a
/// write error cannot kill them before their resources are removed.
fn end_quietly_on_closed_pipe() {
    // SAFETY: restoring the default disposition of a signal at start-up, before any thread.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if !matches!(
        cli.command,
        Command::Run { .. } | Command::Resume(_) | Command::Fluidize(_)
    ) {
        end_quietly_on_closed_pipe();
    }
    if matches!(
        cli.command,
        Command::Run { .. } | Command::Resume(_) | Command::Fluidize(_)
    ) {
        // From here on SIGINT/SIGTERM set the interrupt flag instead of killing the run,
        // whenever they come: the run then ends as interrupted (before it started, if the
        // signal came during its start-up).
        lbm::interrupt::install();
    }
    let result = match cli.command {
        Command::Run {
            scene,
            out,
            threads,
            quiet,
            overwrite,
            coupled,
        } => run(scene, out, threads, quiet, overwrite, coupled),
        Command::Resume(args) => resume(&args),
        Command::Batch(args) => match batch::main(&args) {
            Ok(code) => return code,
            Err(e) => Err(e),
        },
        Command::Fluidize(args) => fluidize_cli::fluidize(&args),
        Command::Analyze(args) => fluidize_cli::analyze_cmd(&args),
        Command::Check { scene } => check(&scene),
        Command::Bench(args) => bench_cli::bench(&args),
        Command::Stability(args) => stability_cli::stability(&args),
        Command::WorkPrecision(args) => study_cli::study(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
