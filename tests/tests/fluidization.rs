//! Localized fluidization at reduced size (Ngoma et al. 2018, Sec. IV): a bed of 150 grains
//! (`scenarios/packings/mini.txt`, 40 mm wide, H_0 ≈ 14 mm, the paper's grains, contact
//! law and resolution) over an 8 mm aperture, parameter set A of Table II.
//!
//! - Well below the chimney threshold the bed stays static (closed by a pressure outlet);
//!   well above it a chimney reaches the surface (the paper's periodic closure). The paper's S1–S10 thresholds for set A follow `U_c ≈ 0.8 s⁻¹ ·
//!   H_0` (Fig. 15a), about 0.011 m/s for this bed's height; 0.004 m/s (a third of it) and
//!   0.1 m/s (nine times it) sit far enough on either side that the narrower bed's
//!   different walls cannot move the threshold across them.
//! - What the analysis reports agrees with the solid-fraction field the run writes: the
//!   last profile of `space_time.csv` is the ROI of `fluid_final.vti`'s `solid_fraction`.
//! - `lbm-service analyze` reads a run killed mid-way (its `space_time.csv.partial`).
//!
//! Each run takes 10–15 s on 2 cores.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use chimney_tests::{binary, column, run_within, unique, Proc, Scratch};
use lbm::fluidization::paper::Closure;
use lbm::output::zlib::VtkFile;

/// Lattice of the reduced scene.
const NX: usize = 250;
/// Lattice rows.
const NY: usize = 160;
/// Aperture columns (50 h centred).
const APERTURE: std::ops::Range<usize> = 100..150;
/// Lattice spacing, m.
const H: f64 = 1.6e-4;
/// Grain diameter, m.
const D: f64 = 2e-3;

/// Writes the reduced scene with injection velocity `u` into `dir` (with its packing).
fn scene(dir: &Path, closure: Closure, u: f64, duration_s: f64, until: &str) -> std::path::PathBuf {
    let packing = chimney_tests::workspace().join("scenarios/packings/mini.txt");
    std::fs::copy(&packing, dir.join("packing.txt")).expect("copy packing");
    let text = format!(
        r#"title = "reduced fluidization, U = {u} m/s"
[run]
duration_s = {duration_s}
[fluid]
nodes_x = {NX}
nodes_y = {NY}
spacing_m = {H:e}
lattice_speed_m_s = 10.0
density_kg_m3 = 1000.0
viscosity_m2_s = 5.0e-5
{tables}[dem]
density_kg_m3 = 2500.0
gravity_m_s2 = [0.0, -9.81]
substeps = 2
time_step_factor = 0.2
packing_file = "packing.txt"
[dem.contact]
normal_stiffness_n_m2 = 5.0e7
restitution = 0.2
friction = 0.3
tangential_regularization_n_s_m2 = 1600.0
[dem.container]
width_m = 0.04
height_m = 0.0256
[coupling]
peer_timeout_s = 10.0
[fluidization]
mean_diameter_m = {D:e}
until = "{until}"
[output]
series_every_steps = 625
png = false
"#,
        tables = closure.tables(
            NX,
            NY,
            H,
            APERTURE.start as f64 * H,
            APERTURE.end as f64 * H,
            u
        ),
    );
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).expect("scene");
    path
}

/// Runs the scene in `dir` to its end; returns the parsed `summary.json`.
fn run(dir: &Path, scene: &Path) -> serde_json::Value {
    let (status, text) = run_within(
        Command::new(binary("lbm-service"))
            .arg("run")
            .arg(scene)
            .arg("--out")
            .arg(dir)
            .arg("--quiet"),
        Duration::from_secs(240),
    );
    assert!(status.success(), "run failed: {text}");
    summary(dir)
}

fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary is JSON")
}

/// The named `Float64` field of a VTK image file (zlib-compressed appended data).
fn vti_field(path: &Path, name: &str) -> Vec<f64> {
    let file = VtkFile::read(path).expect("vti");
    assert!(file.is_compressed(), "{} is not compressed", path.display());
    file.f64s(name).expect("field")
}

/// Starts the service and the adapter of the scene `path` by hand (`--dem connect`), so
/// that a test can stop either.
fn start_pair(dir: &Path, path: &Path) -> (Proc, Proc) {
    let id = unique("fz");
    let service = Proc::spawn(
        Command::new(binary("lbm-service"))
            .arg("run")
            .arg(path)
            .arg("--out")
            .arg(dir)
            .arg("--quiet")
            .args(["--dem", "connect", "--run-id", &id]),
    );
    let adapter = Proc::spawn(
        Command::new(binary("dem-adapter"))
            .arg("serve")
            .arg(path)
            .args(["--run-id", &id]),
    );
    (service, adapter)
}

/// Waits until `space_time.csv.partial` in `dir` holds `samples` profiles.
fn wait_for_samples(dir: &Path, samples: usize) {
    let partial = dir.join("space_time.csv.partial");
    let t = std::time::Instant::now();
    while std::fs::read_to_string(&partial).map_or(0, |s| s.lines().count()) <= samples {
        assert!(t.elapsed() < Duration::from_secs(120), "no samples written");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn chimney_reaches_the_surface_well_above_the_threshold() {
    let dir = Scratch::new("fz-chimney");
    let s = run(
        &dir.0,
        &scene(&dir.0, Closure::Periodic, 0.1, 0.5, "chimney"),
    );
    assert_eq!(s["regime"], "fluidized_chimney", "{s:#}");
    assert_eq!(s["stop_reason"], "chimney");
    let (h0, t0) = (
        s["h0_m"].as_f64().expect("h0"),
        s["t0_s"].as_f64().expect("t0"),
    );
    // The packing's H_0 (mean highest centre per column) is 14.0 mm; the ROI's surface lies
    // about a grain radius above it.
    assert!((h0 - 14.0e-3).abs() < 2.0 * D, "H_0 = {h0}");
    assert!(t0 > 0.0 && t0 < 0.5, "t_0 = {t0}");
    assert!((s["v0_m_s"].as_f64().expect("v0") - h0 / t0).abs() < 1e-12);
    let saved = s["simulated_time_saved_s"].as_f64().expect("saved");
    assert!((saved - (0.5 - t0)).abs() < 1e-9, "saved {saved}");

    // The fluidized height climbs to the surface and the last profile is the final field's.
    let hf = column(&dir.join("fluidized_height.csv"), "fluidized_height_m");
    assert_eq!(hf[0], 0.0);
    assert!(*hf.last().expect("samples") >= h0 - 0.5 * D);
    last_profile_is_the_final_field(&dir.0);
}

/// The last profile of `space_time.csv` in `dir` is the ROI's void fraction in the solid
/// fraction of `fluid_final.vti` (the run's last step is its last sample).
fn last_profile_is_the_final_field(dir: &Path) {
    let text = std::fs::read_to_string(dir.join("space_time.csv")).expect("space_time.csv");
    let last: Vec<f64> = text
        .lines()
        .last()
        .expect("a sample")
        .split(',')
        .skip(1)
        .map(|v| v.parse().expect("number"))
        .collect();
    let phi = vti_field(&dir.join("fluid_final.vti"), "solid_fraction");
    for (y, &eps) in last.iter().enumerate() {
        let solid: f64 = APERTURE.map(|x| phi[y * NX + x].min(1.0)).sum();
        let from_field = 1.0 - solid / APERTURE.len() as f64;
        assert!(
            (eps - from_field).abs() < 1e-6,
            "row {y}: {eps} vs {from_field}"
        );
    }
}

/// The paper's own coupling, interpolated bounce-back (`method = "bouzidi"`), runs the
/// fluidization scenes: its solid fraction is 1 on grain nodes, so the ROI finds the same
/// bed surface as the partially saturated cells (within a grain) and its profiles are those
/// of the 0 / 1 field.
#[test]
fn interpolated_coupling_measures_the_bed() {
    let dir = Scratch::new("fz-bouzidi");
    let path = scene(&dir.0, Closure::Periodic, 0.1, 0.02, "duration");
    let text = std::fs::read_to_string(&path).expect("scene");
    std::fs::write(
        &path,
        text.replace("[coupling]\n", "[coupling]\nmethod = \"bouzidi\"\n")
            .replace(
                "until = \"duration\"",
                "until = \"duration\"\n\
                 settle = { window_s = 0.01, min_duration_s = 0.01, max_duration_s = 0.02 }",
            ),
    )
    .expect("scene");
    let s = run(&dir.0, &path);
    assert_eq!(s["stop_reason"], "duration", "{s:#}");
    let h0 = s["h0_m"].as_f64().expect("h0");
    assert!((h0 - 14.0e-3).abs() < 2.0 * D, "H_0 = {h0}");
    let phi = vti_field(&dir.join("fluid_final.vti"), "solid_fraction");
    assert!(phi.iter().all(|&v| v == 0.0 || v == 1.0));
    assert!(phi.contains(&1.0));
    last_profile_is_the_final_field(&dir.0);
}

#[test]
fn bed_stays_static_well_below_the_threshold() {
    let dir = Scratch::new("fz-static");
    let s = run(
        &dir.0,
        &scene(&dir.0, Closure::Outlet, 0.004, 0.2, "duration"),
    );
    assert_eq!(s["regime"], "static", "{s:#}");
    assert!(s["t0_s"].is_null());
    assert_eq!(s["stop_reason"], "duration");
    assert_eq!(s["settled"], true);
    let hf = column(&dir.join("fluidized_height.csv"), "fluidized_height_m");
    assert_eq!(hf.len(), 21, "a profile every 0.01 s from t = 0 to 0.2 s");
    assert!(hf.iter().all(|&h| h < D), "{hf:?}");
}

#[test]
fn analyze_reads_a_killed_run() {
    let dir = Scratch::new("fz-killed");
    let path = scene(&dir.0, Closure::Outlet, 0.1, 1.0, "duration");
    let (mut service, mut adapter) = start_pair(&dir.0, &path);
    wait_for_samples(&dir.0, 5);
    service.kill();
    let _ = service.wait_for(Duration::from_secs(5));
    adapter
        .wait_for(Duration::from_secs(10))
        .expect("the adapter ends when the service is killed");
    assert!(!dir.join("summary.json").exists());

    let (status, text) = run_within(
        Command::new(binary("lbm-service"))
            .arg("analyze")
            .arg(&dir.0),
        Duration::from_secs(30),
    );
    assert!(status.success(), "analyze failed: {text}");
    let s = summary(&dir.0);
    assert_eq!(s["status"], "interrupted");
    assert!(s["regime"].is_string(), "{s:#}");
    assert!(s["h0_m"].as_f64().expect("h0") > 0.0);
    let hf = column(&dir.join("fluidized_height.csv"), "fluidized_height_m");
    assert!(hf.len() >= 5, "{} samples", hf.len());
    assert_eq!(s["samples"].as_u64(), Some(hf.len() as u64));

    // A directory that is not a fluidization run is refused by name.
    let empty = Scratch::new("fz-empty");
    let (status, text) = run_within(
        Command::new(binary("lbm-service"))
            .arg("analyze")
            .arg(&empty.0),
        Duration::from_secs(30),
    );
    assert!(!status.success());
    assert!(text.contains("scene.toml"), "{text}");
}

/// Regression: a run whose DEM adapter died wrote `"status": "completed"` with the error
/// beside it; the status now says that the run failed.
#[test]
fn summary_says_failed_when_the_adapter_dies() {
    let dir = Scratch::new("fz-adapter-dies");
    let path = scene(&dir.0, Closure::Outlet, 0.1, 1.0, "duration");
    let (mut service, mut adapter) = start_pair(&dir.0, &path);
    wait_for_samples(&dir.0, 2);
    adapter.kill();
    let (status, text) = service
        .wait_for(Duration::from_secs(20))
        .expect("the service ends when the adapter dies");
    assert!(!status.success(), "{text}");
    let s = summary(&dir.0);
    assert_eq!(s["status"], "failed", "{s:#}");
    assert_eq!(s["stop_reason"], "failed");
    assert!(
        s["error"].as_str().is_some_and(|e| e.contains("died")),
        "{s:#}"
    );
    // Which side failed, and why, as fields (issue 11).
    assert_eq!(s["failed_side"], "dem_adapter", "{s:#}");
    assert_eq!(s["reason"], "died", "{s:#}");
}

#[test]
fn until_steady_stops_a_static_bed_after_the_window() {
    let dir = Scratch::new("fz-steady");
    let path = scene(&dir.0, Closure::Outlet, 0.004, 1.0, "steady");
    let text = std::fs::read_to_string(&path).expect("scene");
    let text = text.replace(
        "until = \"steady\"",
        "until = \"steady\"\nsteady_window_s = 0.1",
    );
    std::fs::write(&path, text).expect("scene");
    let s = run(&dir.0, &path);
    assert_eq!(s["stop_reason"], "steady", "{s:#}");
    assert_eq!(s["regime"], "static");
    // H_f stays 0, so the window is steady as soon as it has passed.
    let t = s["injection_time_s"].as_f64().expect("injection time");
    assert!((t - 0.1).abs() < 1e-9, "stopped after {t} s");
    let saved = s["simulated_time_saved_s"].as_f64().expect("saved");
    assert!((saved - 0.9).abs() < 1e-9, "saved {saved}");
}
