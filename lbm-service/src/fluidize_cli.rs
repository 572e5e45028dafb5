//! `lbm-service fluidize` (writes and runs one of the paper's injection scenes) and
//! `lbm-service analyze` (the chimney analysis of a finished or interrupted run directory).

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use lbm::fluidization::control::FluidizationSummary;
use lbm::fluidization::detect::{analyze, Analysis, Detector};
use lbm::fluidization::paper::{self, Request};
use lbm::fluidization::{figure, record};
use lbm::output::{atomic, run_dir};
use scene::fluidization::Until;
use scene::Scene;

use crate::coupled_cli::CoupledArgs;

/// Simulated time after the injection starts when none is asked for (s).
pub const DEFAULT_DURATION_S: f64 = 10.0;
/// Aperture width in lattice spacings when none is asked for (the paper's 50 h = 8 mm).
pub const DEFAULT_DI_CELLS: usize = 50;

/// `--until` on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum UntilArg {
    /// Run the whole duration.
    Duration,
    /// Stop once the chimney reaches the surface.
    Chimney,
    /// Stop once the fluidized height is steady.
    Steady,
}

impl From<UntilArg> for Until {
    fn from(u: UntilArg) -> Self {
        match u {
            UntilArg::Duration => Until::Duration,
            UntilArg::Chimney => Until::Chimney,
            UntilArg::Steady => Until::Steady,
        }
    }
}

/// `--closure` on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ClosureArg {
    /// The paper's: top and bottom periodic, the aperture the only passage.
    Periodic,
    /// A pressure outlet on top.
    Outlet,
}

/// Arguments of `lbm-service fluidize`.
#[derive(Args, Debug, Clone)]
pub struct FluidizeArgs {
    /// Sample of Table I, S1 … S10.
    #[arg(long)]
    sample: String,
    /// Parameter set of Table II, A … K.
    #[arg(long)]
    params: String,
    /// Injection velocity U (m/s).
    #[arg(long)]
    velocity: f64,
    /// Simulated time after the injection starts (s).
    #[arg(long, default_value_t = DEFAULT_DURATION_S)]
    duration: f64,
    /// Aperture width in lattice spacings h = 0.16 mm.
    #[arg(long, default_value_t = DEFAULT_DI_CELLS)]
    di_cells: usize,
    /// Stop before the duration: once the chimney reaches the surface, or once steady.
    #[arg(long, value_enum, default_value_t = UntilArg::Duration)]
    until: UntilArg,
    /// How the domain is closed above and below.
    #[arg(long, value_enum, default_value_t = ClosureArg::Periodic)]
    closure: ClosureArg,
    /// Run directory (created): the resolved scene, its packing, and every result.
    #[arg(long)]
    out: PathBuf,
    /// Change a key of the generated scene, `KEY=VALUE` with a dotted key and a TOML value
    /// (a bare word is taken as a string), e.g. `--set coupling.solid_weight=fraction`;
    /// repeatable, applied in order and validated as the scene file would be.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
    set: Vec<(String, toml::Value)>,
    /// Write the scene only, do not run it.
    #[arg(long)]
    dry_run: bool,
    /// Replace an unfinished run in `--out`, and leave files this program does not write
    /// there instead of refusing the directory (an earlier finished run is always replaced).
    #[arg(long)]
    overwrite: bool,
    /// Worker threads [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// How the DEM adapter is found.
    #[command(flatten)]
    coupled: CoupledArgs,
}

/// Writes `DIR/scene.toml` and `DIR/packing.txt`; returns the scene's path.
fn write_scene(args: &FluidizeArgs) -> Result<PathBuf, String> {
    let req = Request {
        sample: args.sample.clone(),
        params: args.params.clone(),
        velocity_m_s: args.velocity,
        duration_s: args.duration,
        di_cells: args.di_cells,
        until: args.until.into(),
        closure: match args.closure {
            ClosureArg::Periodic => paper::Closure::Periodic,
            ClosureArg::Outlet => paper::Closure::Outlet,
        },
    };
    let made = paper::scene(&req)?;
    let text = if args.set.is_empty() {
        made.toml
    } else {
        let mut table: toml::Table = made.toml.parse().map_err(|e| format!("{e}"))?;
        for (key, value) in &args.set {
            scene::overrides::apply(&mut table, key, value.clone())
                .map_err(|e| format!("--set {key}: {e}"))?;
        }
        toml::to_string(&table).map_err(|e| e.to_string())?
    };
    write_run_scene(&args.out, &text, Some(made.packing), args.overwrite)
}

/// `KEY=VALUE` of `--set`: the value as TOML (`10`, `"fraction"`, `[0.0, 1.0]`), a bare word
/// that is not TOML as a string.
fn parse_override(arg: &str) -> Result<(String, toml::Value), String> {
    let (key, value) = arg.split_once('=').ok_or_else(|| {
        format!("`{arg}` is not KEY=VALUE; write e.g. `--set coupling.solid_weight=fraction`")
    })?;
    let value = value.trim();
    let parsed = format!("v = {value}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    Ok((key.trim().to_string(), parsed))
}

/// Writes a scene into `dir` as `scene.toml`, with the packing it loads as `packing.txt`
/// where one is given, the scene checked against its packing in place and written fully
/// resolved (every default explicit), exactly as a run writes its scene; returns the
/// scene's path. An earlier run's results in `dir` are removed first
/// ([`run_dir::prepare`]).
pub fn write_run_scene(
    dir: &Path,
    toml_text: &str,
    packing: Option<&str>,
    overwrite: bool,
) -> Result<PathBuf, String> {
    run_dir::prepare(dir, &[], overwrite)?;
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let put = |name: &str, text: &str| {
        atomic::write(&dir.join(name), |w| {
            std::io::Write::write_all(w, text.as_bytes())
        })
        .map_err(|e| e.to_string())
    };
    if let Some(packing) = packing {
        put("packing.txt", packing)?;
    }
    let path = dir.join("scene.toml");
    let scene = Scene::from_toml_str(toml_text, &path).map_err(|e| e.to_string())?;
    let resolved = toml::to_string_pretty(&scene).map_err(|e| e.to_string())?;
    put("scene.toml", &resolved)?;
    Ok(path)
}

/// `lbm-service fluidize`.
pub fn fluidize(args: &FluidizeArgs) -> Result<(), String> {
    let path = write_scene(args)?;
    eprintln!("scene written to {}", path.display());
    if args.dry_run {
        return Ok(());
    }
    let scene = Scene::load(&path).map_err(|e| e.to_string())?;
    crate::run_coupled_scene(
        &scene,
        &path,
        args.out.clone(),
        args.threads,
        args.quiet,
        &args.coupled,
    )
}

/// Prints the fluidization lines of a summary.
pub fn print_fluidization(f: &FluidizationSummary) {
    let mm = |v: Option<f64>| v.map_or("–".into(), |v| format!("{:.2} mm", v * 1e3));
    let regime = f
        .regime
        .map_or("none (the injection never started)", |r| r.name());
    eprintln!("regime: {regime}");
    eprintln!(
        "  H_0 = {}, final H_f = {}, t_0 = {}, V_0 = {}",
        mm(f.h0_m),
        mm(f.fluidized_height_m),
        f.t0_s
            .map_or("– (not reached)".into(), |t| format!("{t:.3} s")),
        f.v0_m_s.map_or("–".into(), |v| format!("{v:.4} m/s")),
    );
    eprintln!(
        "  stopped: {:?} after {:.3} s of injection ({:.3} s settling{}), {:.3} s saved",
        f.stop_reason,
        f.injection_time_s,
        f.settle_time_s,
        if f.settled { "" } else { ", not settled" },
        f.simulated_time_saved_s
    );
}

/// Arguments of `lbm-service analyze`.
#[derive(Args, Debug, Clone)]
pub struct AnalyzeArgs {
    /// Run directory of a fluidization run (finished or interrupted).
    dir: PathBuf,
}

/// The analysis of the run in `dir` from its scene and `space_time.csv`.
pub fn analyze_dir(dir: &Path) -> Result<Analysis, String> {
    let scene_path = dir.join("scene.toml");
    let scene = Scene::load(&scene_path).map_err(|e| e.to_string())?;
    let (Some(fluid), Some(fz)) = (&scene.fluid, &scene.fluidization) else {
        return Err(format!(
            "{} has no [fluidization] table: not a fluidization run",
            scene_path.display()
        ));
    };
    let st = record::read_space_time(dir).map_err(|e| e.to_string())?;
    let det = Detector::new(
        &st.profiles[0],
        fluid.spacing_m,
        fz.mean_diameter_m,
        fz.void_fraction_rise,
    );
    let a = analyze(&det, &st.times, &st.profiles, fz.steady_window_s);
    record::write_heights(dir, &st.times, &a.fluidized_height_m).map_err(|e| e.to_string())?;
    let title = format!("{}: space–time diagram", scene.title);
    figure::write_space_time(dir, &title, &st.times, &st.profiles, fluid.spacing_m, &a)
        .map_err(|e| e.to_string())?;
    Ok(a)
}

/// `lbm-service analyze DIR`: writes `fluidized_height.csv` and the analysis keys of
/// `summary.json` (created for a run that was killed before writing one).
pub fn analyze_cmd(args: &AnalyzeArgs) -> Result<(), String> {
    let a = analyze_dir(&args.dir)?;
    let path = args.dir.join("summary.json");
    let mut json: serde_json::Value = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_else(|| serde_json::json!({ "status": "interrupted" }));
    let fields = serde_json::to_value(&a).map_err(|e| e.to_string())?;
    if let (Some(obj), Some(new)) = (json.as_object_mut(), fields.as_object()) {
        for (k, v) in new {
            obj.insert(k.clone(), v.clone());
        }
        obj.insert("samples".into(), a.fluidized_height_m.len().into());
    }
    let text = serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?;
    atomic::write(&path, |w| std::io::Write::write_all(w, text.as_bytes()))
        .map_err(|e| e.to_string())?;
    let mm = |v: f64| format!("{:.2} mm", v * 1e3);
    eprintln!("regime: {}", a.regime.name());
    eprintln!(
        "  H_0 = {}, final H_f = {}, t_0 = {}, V_0 = {}",
        mm(a.h0_m),
        mm(a.final_fluidized_height_m),
        a.t0_s
            .map_or("– (not reached)".into(), |t| format!("{t:.3} s")),
        a.v0_m_s.map_or("–".into(), |v| format!("{v:.4} m/s")),
    );
    eprintln!(
        "wrote {}, {} and {}",
        args.dir.join(record::HEIGHTS).display(),
        args.dir.join(figure::SPACE_TIME_PNG).display(),
        path.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::parse_override;

    #[test]
    fn overrides_take_toml_values_and_bare_words() {
        let (k, v) = parse_override("coupling.solid_weight=fraction").unwrap();
        assert_eq!(
            (k.as_str(), v),
            ("coupling.solid_weight", toml::Value::from("fraction"))
        );
        let (_, v) = parse_override("run.steps = 200").unwrap();
        assert_eq!(v, toml::Value::Integer(200));
        let (_, v) = parse_override("fluid.guards.max_mach=0.5").unwrap();
        assert_eq!(v, toml::Value::Float(0.5));
        let (_, v) = parse_override("a.b=\"x y\"").unwrap();
        assert_eq!(v, toml::Value::from("x y"));
        let e = parse_override("coupling.solid_weight").unwrap_err();
        assert!(e.contains("KEY=VALUE"), "{e}");
    }
}
