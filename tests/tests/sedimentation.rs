//! Sedimentation of a disk in a closed channel (paper Sec. II D 2, Eq. 27, Fig. 7): the
//! real `lbm-service` and `dem-adapter` processes, the disk tracked through `tracks.csv`
//! (`[output] track_particles`), its terminal velocity `U` extracted with
//! `lbm-service/src/track.rs` and turned into `C_D = π (ρ_s − ρ_f) g d / (2 ρ_f U²)`,
//! `Re = U d / ν`. Scenes: `scenarios/sedimentation/` (written by its `generate.py`).
//!
//! * `low_re_matches_faxen_confined_drag` (default suite): the reduced scene
//!   `quick_re0_5.toml` (h = d/10, L/d = 24 instead of d/40 and 50) against Faxén's
//!   creeping-flow drag of a cylinder midway between two walls at d/W = 0.125.
//! * `table_*` (`#[ignore]`d): one scene of the Re ≈ 0.5 … 100 table each, printing C_D,
//!   Re, the references and the wall time, and asserting the figures docs/validation.md
//!   records for that scene ([`table`]): `cargo test --release -p chimney-tests --test
//!   sedimentation -- --ignored --nocapture --test-threads 1 table_h10` (`table_h20`,
//!   `table_h40` for h = d/20 and the paper's d/40; `table_interpolated_h10` for the
//!   h = d/10 scenes with `[coupling] method = "bouzidi"`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use chimney_tests::{binary, max_or_nan, run_within, workspace, Scratch};
use scene::Scene;

#[allow(dead_code)]
#[path = "../../lbm-service/src/track.rs"]
mod track;

/// Faxén (1946), as quoted by Happel & Brenner (1965) and Ben Richou et al. (2005): drag
/// per unit length `λ = F/(μU)` of a cylinder translating midway between two plane walls,
/// at `k = d/W`, the row of `reference/cylinder_confined_faxen_stokes.csv` for that k
/// (whose header gives the formula the rows were computed from and says its coefficients
/// were not checked against the original).
fn faxen_lambda(k: f64) -> f64 {
    reference("cylinder_confined_faxen_stokes.csv")
        .iter()
        .find(|r| (r[0] - k).abs() < 1e-9)
        .map(|r| r[1])
        .unwrap_or_else(|| panic!("no row k = {k} in cylinder_confined_faxen_stokes.csv"))
}

/// Lamb (1911), unbounded Oseen drag `C_D(Re)`, interpolated log–log between the rows of
/// `reference/cylinder_drag_lamb_stokes_formula.csv` (0.2 % off the formula at Re 0.54).
fn lamb_cd(re: f64) -> f64 {
    let rows = reference("cylinder_drag_lamb_stokes_formula.csv");
    let w = rows
        .windows(2)
        .find(|w| w[0][0] <= re && re <= w[1][0])
        .unwrap_or_else(|| panic!("Re {re} outside the Lamb table"));
    let s = (re / w[0][0]).ln() / (w[1][0] / w[0][0]).ln();
    (w[0][1].ln() + s * (w[1][1] / w[0][1]).ln()).exp()
}

/// Data rows of a reference CSV (comment lines `#` and the header skipped).
fn reference(name: &str) -> Vec<[f64; 2]> {
    let p = workspace().join("reference").join(name);
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .filter_map(|l| {
            let mut c = l.split(',').map(|v| v.trim().parse::<f64>());
            Some([c.next()?.ok()?, c.next()?.ok()?])
        })
        .collect()
}

/// Tritton (1959), digitised: C_D at `re` by a least-squares line in log–log through the
/// points within a factor 1.5 of `re` (the data scatter by 5–10 %); `None` outside the data.
fn tritton_cd(re: f64) -> Option<f64> {
    let pts: Vec<(f64, f64)> = reference("cylinder_drag_tritton1959_experiment.csv")
        .iter()
        .filter(|p| p[0] / re < 1.5 && re / p[0] < 1.5)
        .map(|p| (p[0].ln(), p[1].ln()))
        .collect();
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    Some((my + slope * (re.ln() - mx)).exp())
}

/// What one sedimentation run gave.
#[derive(Debug)]
struct Outcome {
    scene: String,
    d_over_h: f64,
    re: f64,
    cd: f64,
    terminal: track::Terminal,
    /// `|f_y|` over the window against the buoyant weight `(ρ_s − ρ_f) g π R²`, minus 1.
    balance: f64,
    /// Largest `|x − W/2|` over the track, in diameters.
    drift_d: f64,
    wall_s: f64,
    k: f64,
}

fn scene_path(name: &str) -> PathBuf {
    workspace()
        .join("scenarios/sedimentation")
        .join(format!("{name}.toml"))
}

/// Runs `scenarios/sedimentation/<name>.toml` and extracts U, C_D, Re. `limit` guards
/// against a hung run only (the process is killed past it); it claims no speed.
fn run(name: &str, limit: Duration) -> Outcome {
    run_scene(&scene_path(name), name, limit)
}

/// [`run`] of the scene file at `path`.
fn run_scene(path: &Path, name: &str, limit: Duration) -> Outcome {
    let path = path.to_path_buf();
    let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let fl = scene.fluid.as_ref().expect("[fluid]");
    let dem = scene.dem.as_ref().expect("[dem]");
    let packing = Scene::resolve(path.parent().unwrap(), dem.packing_file.as_ref().unwrap());
    let disk: Vec<f64> = std::fs::read_to_string(&packing)
        .unwrap()
        .lines()
        .find(|l| !l.starts_with('#') && !l.trim().is_empty())
        .expect("a disk")
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect();
    let (radius, d) = (disk[3], 2.0 * disk[3]);
    let width = fl.nodes_x as f64 * fl.spacing_m;
    let (rho_s, rho_f, nu) = (dem.density_kg_m3, fl.density_kg_m3, fl.viscosity_m2_s);
    let g = -dem.gravity_m_s2[1];

    let dir = Scratch::new(&format!("sed-{name}"));
    let out = dir.join("out");
    let t = Instant::now();
    let mut cmd = Command::new(binary("lbm-service"));
    cmd.arg("run")
        .arg(&path)
        .arg("--out")
        .arg(&out)
        .arg("--quiet");
    let (status, text) = run_within(&mut cmd, limit);
    let wall_s = t.elapsed().as_secs_f64();
    assert!(status.success(), "{name}: lbm-service failed:\n{text}");

    let rows = track::read(&out.join("tracks.csv")).unwrap();
    assert!(rows.len() > 10, "{name}: {} track rows", rows.len());
    // Criterion (track.rs): the last window of 2 d / U_est above a floor gap of W, where
    // the disk is at least one channel width above the floor; converged when that window's
    // mean differs from the window before by at most 0.1 %.
    let crit = track::Criterion {
        window_s: window_from_header(&path),
        tolerance: 1e-3,
        min_floor_gap_m: width,
        radius_m: radius,
    };
    let terminal = track::terminal_velocity(&rows, 0, &crit).unwrap();
    let u = terminal.vy.abs();
    let weight = (rho_s - rho_f) * g * std::f64::consts::PI * radius * radius;
    let drift_d = max_or_nan(rows.iter().map(|r| (r.x - width / 2.0).abs() / d));
    Outcome {
        scene: name.to_string(),
        d_over_h: d / fl.spacing_m,
        re: u * d / nu,
        cd: track::drag_coefficient(rho_s, rho_f, g, d, u),
        terminal,
        balance: terminal.fy.abs() / weight - 1.0,
        drift_d,
        wall_s,
        k: d / width,
    }
}

/// `scenarios/sedimentation/<name>.toml` with the interpolated coupling (`[coupling]
/// method = "bouzidi"`), written into `dir`: the packing file made absolute, and the track
/// written every step, since the force jumps by a few per cent whenever the disk covers or
/// uncovers a node and a window mean sampled every N steps is biased by that (2 % for the
/// quick scene's 16, [`low_re_with_interpolated_walls_matches_faxen_confined_drag`]).
fn interpolated_scene(dir: &Scratch, name: &str) -> PathBuf {
    let source = scene_path(name);
    let base = source.parent().unwrap();
    let text: Vec<String> = std::fs::read_to_string(&source)
        .unwrap()
        .lines()
        .map(|line| {
            if line == "[coupling]" {
                "[coupling]\nmethod = \"bouzidi\"".to_string()
            } else if line.starts_with("track_every_steps") {
                "track_every_steps = 1".to_string()
            } else if let Some(file) = line.strip_prefix("packing_file = ") {
                let file = base.join(file.trim_matches('"'));
                format!("packing_file = {:?}", file.display().to_string())
            } else {
                line.to_string()
            }
        })
        .collect();
    let text = text.join("\n");
    assert!(
        text.contains("method = \"bouzidi\"") && text.lines().any(|l| l == "track_every_steps = 1"),
        "{name}: the scene has a [coupling] table and a track interval"
    );
    let path = dir.join(&format!("{name}_bouzidi.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// The window length `2 d / U_est` the scene header states (generate.py writes it).
fn window_from_header(path: &Path) -> f64 {
    let text = std::fs::read_to_string(path).unwrap();
    let line = text
        .lines()
        .find(|l| l.contains("Terminal velocity: last window of"))
        .expect("window line in the scene header");
    line.split('=')
        .nth(1)
        .unwrap()
        .trim()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

fn print_row(o: &Outcome) {
    let fax = 2.0 * faxen_lambda(o.k) / o.re;
    let trit = tritton_cd(o.re);
    // Wall correction of the unbounded data for Re <= 1: Faxén's confined over Lamb's
    // unbounded creeping-flow drag at the same Re.
    let trit_wall = trit
        .filter(|_| o.re <= 1.0)
        .map(|c| c * fax / lamb_cd(o.re));
    let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
    println!(
        "| {} | d/{} | {:.3} | {:.4} | {} | {} | {} | {:.1e} | {:.1e} | {:+.1e} | {:.1} |",
        o.scene,
        o.d_over_h,
        o.re,
        o.cd,
        if o.re <= 1.0 {
            format!("{fax:.3}")
        } else {
            "-".into()
        },
        f(trit),
        f(trit_wall),
        o.terminal.drift,
        o.terminal.spread,
        o.balance,
        o.wall_s
    );
}

/// Reduced low-Re case against Faxén (d/W = 0.125), default suite.
///
/// Scene `quick_re0_5.toml`: h = d/10 (R/h = 5) instead of the paper's d/40, and
/// L/d = 24 instead of 50 (release at 2L/3 = 16 d, the window ends at least W = 8 d above
/// the floor and 8 d below the lid), τ = 1, ρ_s/ρ_f ≈ 1.2, target Re 0.5; some 10 000
/// steps of 80 × 240 nodes (≈ 15 s alone on one core).
///
/// Measured 2026-12-17 (commit 5a71fdb, the 2-core development machine): Re 0.542, C_D
/// 38.363 against Faxén's 38.931 (−1.46 %; docs/validation.md records −1.5 %), drift
/// 1.2e-4 between the last two windows, force balance −4.0e-4, the disk on the axis to the
/// last digit of `tracks.csv`. Bounds:
///
/// * C_D within 2 % of Faxén (λ = F/(μU) = C_D Re/2 equivalently, since the comparison is at
///   the measured Re): the measured 1.46 % plus half a point for another target's rounding
///   and for a re-tuned window. The run is deterministic otherwise; what this gate cannot
///   say is whether Faxén's quoted coefficients are right (the reference file's caveat):
///   the agreement is that of this model with that formula, at R/h = 5, where the finer
///   lattices land at +0.29 % and +0.73 % (docs/validation.md, resolution table).
/// * The 0.1 % terminal-velocity criterion met.
/// * Force balance 1e-3: the measured 4e-4 with room for the window's phase against the
///   0.35 % wobble of a disk crossing cells at R/h = 5 (the spread).
/// * Lateral drift 1e-9 d: the start is exactly symmetric and stays so to round-off
///   (docs: |v_x| ≤ 1.3e-16 m/s); an asymmetric wake would move the disk by orders of
///   magnitude more.
/// * C_D above Lamb's unbounded value (Fig. 7's trend at low Re).
///
/// The process limit of 900 s guards against a hung run; the wall time is printed, not
/// asserted (5–15 s on the loaded 2-core machine, docs/validation.md).
#[test]
fn low_re_matches_faxen_confined_drag() {
    let o = run("quick_re0_5", Duration::from_secs(900));
    println!("| scene | h | Re | C_D | Faxén | Tritton | Tritton×wall | drift | spread | force balance | wall s |");
    print_row(&o);
    println!("lateral drift {:e} d", o.drift_d);
    assert!(o.terminal.converged, "not at terminal velocity: {o:?}");
    assert!(o.terminal.vy < 0.0, "the disk must fall: {o:?}");
    assert!(
        o.re > 0.2 && o.re <= 1.0,
        "Re {} outside the Faxén range",
        o.re
    );
    // Steady: the hydrodynamic force balances the buoyant weight (DEM side of Eq. 27).
    assert!(
        o.balance.abs() < 1e-3,
        "force balance {:e}: {o:?}",
        o.balance
    );
    // Released on the axis: symmetric, no lateral drift.
    assert!(o.drift_d <= 1e-9, "lateral drift {} d", o.drift_d);
    let fax = 2.0 * faxen_lambda(o.k) / o.re;
    let err = o.cd / fax - 1.0;
    println!("C_D {:.4} vs Faxén {fax:.4}: {:+.2} %", o.cd, 100.0 * err);
    assert!(
        err.abs() < 0.02,
        "C_D {} vs Faxén {fax}: {:+.2} %",
        o.cd,
        100.0 * err
    );
    // Confinement raises the drag above the unbounded value (Fig. 7's trend at low Re).
    assert!(
        o.cd > lamb_cd(o.re),
        "C_D {} vs Lamb {}",
        o.cd,
        lamb_cd(o.re)
    );
}

/// `quick_re0_5` with the interpolated coupling (`[coupling] method = "bouzidi"`, issue
/// 14): the same disk, R/h = 5, settling between the walls, against Faxén's confined drag
/// with the bounds of [`low_re_matches_faxen_confined_drag`] (C_D within 2 %, terminal
/// velocity, force balance 1e-3, lateral drift 1e-9 d). The track is written every step:
/// the force jumps by a few per cent when the disk covers or uncovers a node (spread 4 %
/// against 0.35 % with the partially saturated cells), and sampled every 16 steps, as the
/// scene does, its window mean is off by 2 % for the sampling alone. Measured 2026-12-18:
/// Re 0.532, C_D 39.943 against Faxén's 39.725 (+0.55 %; the partially saturated cells
/// −1.46 %), force balance −3.8e-4, no lateral drift. About 8 s;
/// `cargo build --release && cargo test --release -p chimney-tests --test sedimentation --
/// --ignored --nocapture low_re_with_interpolated`.
#[test]
#[ignore]
fn low_re_with_interpolated_walls_matches_faxen_confined_drag() {
    let dir = Scratch::new("sed-bouzidi-scene");
    let path = interpolated_scene(&dir, "quick_re0_5");
    let o = run_scene(&path, "quick_re0_5_bouzidi", Duration::from_secs(900));
    println!("| scene | h | Re | C_D | Faxén | Tritton | Tritton×wall | drift | spread | force balance | wall s |");
    print_row(&o);
    println!("lateral drift {:e} d", o.drift_d);
    assert!(o.terminal.converged, "not at terminal velocity: {o:?}");
    assert!(o.terminal.vy < 0.0, "the disk must fall: {o:?}");
    assert!(
        o.balance.abs() < 1e-3,
        "force balance {:e}: {o:?}",
        o.balance
    );
    assert!(o.drift_d <= 1e-9, "lateral drift {} d", o.drift_d);
    let fax = 2.0 * faxen_lambda(o.k) / o.re;
    let err = o.cd / fax - 1.0;
    println!("C_D {:.4} vs Faxén {fax:.4}: {:+.2} %", o.cd, 100.0 * err);
    assert!(
        err.abs() < 0.02,
        "C_D {} vs Faxén {fax}: {:+.2} %",
        o.cd,
        100.0 * err
    );
}

/// A tracked id beyond the packing is refused before anything runs, and by `check` of
/// both programs (regression, issue 11: `check` accepted it, `run` refused it).
#[test]
fn unknown_tracked_particle_is_refused() {
    let dir = Scratch::new("sed-bad-track");
    let src = std::fs::read_to_string(scene_path("quick_re0_5")).unwrap();
    let packing = workspace().join("scenarios/sedimentation/disk_80x240.txt");
    let text = src
        .replace("track_particles = [0]", "track_particles = [3]")
        .replace(
            "\"disk_80x240.txt\"",
            &format!("{:?}", packing.display().to_string()),
        );
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, &text).unwrap();
    let mut cmd = Command::new(binary("lbm-service"));
    cmd.arg("run")
        .arg(&bad)
        .arg("--out")
        .arg(dir.join("out"))
        .arg("--quiet");
    let (status, out) = run_within(&mut cmd, Duration::from_secs(60));
    assert!(!status.success());
    assert!(out.contains("output.track_particles"), "{out}");
    for program in ["lbm-service", "dem-adapter"] {
        let (status, out) = run_within(
            Command::new(binary(program)).arg("check").arg(&bad),
            Duration::from_secs(60),
        );
        assert_eq!(status.code(), Some(1), "{program} check: {out}");
        assert!(
            out.contains("output.track_particles") && out.contains("has 1 particles"),
            "{program} check: {out}"
        );
    }
    let dup = text.replace("track_particles = [3]", "track_particles = [0, 0]");
    let err = Scene::from_toml_str(&dup, &dir.join("dup.toml")).unwrap_err();
    assert!(err.to_string().contains("output.track_particles"), "{err}");
}

/// `value` fails the upper bound `bound`: above it, or NaN.
fn exceeds(value: f64, bound: f64) -> bool {
    value.is_nan() || value > bound
}

/// How far the terminal velocity of a table row had settled when it was recorded.
#[derive(Clone, Copy, Debug)]
enum Settled {
    /// The 0.1 % criterion was met (drift between the last two windows ≤ 1e-3).
    Converged,
    /// Not met: the wake still grows when the disk reaches the floor gap (Re 20–40 in the
    /// L/d = 50 box, and Re 40–100 with the interpolated coupling at h = d/10); the drift
    /// must stay below this bound.
    DriftBelow(f64),
}

/// The figures docs/validation.md records for a table scene: Re, C_D, and how far the
/// terminal velocity had settled.
fn recorded(scene: &str, coupling: Coupling) -> (f64, f64, Settled) {
    use Settled::{Converged, DriftBelow};
    // Rows short of the 0.1 % criterion: recorded drifts 2.0e-3 (re20_h10), 2.5e-3
    // (re40_h10) and 4.1e-3 (re40, h = d/40; re20's was not kept), with the interpolated
    // coupling 3.2e-3 (re40_h10) and 2.8e-3 (re100_h10); 5e-3 is the largest plus 20 %.
    let unsettled = DriftBelow(5e-3);
    if coupling == Coupling::Interpolated {
        // Measured 2026-12-18 (docs/validation.md, "Sedimentation: both couplings at h =
        // d/10", which gives each row's drift).
        return match scene {
            "re0_5_h10" => (0.531, 39.97, Converged),
            "re1_h10" => (1.085, 20.10, Converged),
            "re2_h10" => (2.170, 10.84, Converged),
            "re5_h10" => (5.191, 5.621, Converged),
            "re10_h10" => (9.924, 3.767, Converged),
            "re20_h10" => (19.16, 2.667, Converged),
            "re40_h10" => (37.48, 1.981, unsettled),
            "re100_h10" => (90.54, 1.488, unsettled),
            other => panic!("no recorded figures for {other} with the interpolated coupling"),
        };
    }
    match scene {
        "re0_5_h10" => (0.542, 38.41, Converged),
        "re1_h10" => (1.107, 19.31, Converged),
        "re2_h10" => (2.209, 10.46, Converged),
        "re5_h10" => (5.247, 5.502, Converged),
        "re10_h10" => (9.995, 3.714, Converged),
        "re20_h10" => (19.20, 2.657, unsettled),
        "re40_h10" => (37.15, 2.017, unsettled),
        "re100_h10" => (88.08, 1.572, Converged),
        "re0_5_h20" => (0.533, 39.73, Converged),
        "re1_h20" => (1.089, 19.96, Converged),
        "re2_h20" => (2.181, 10.74, Converged),
        "re5_h20" => (5.226, 5.546, Converged),
        "re0_5" => (0.531, 40.09, Converged),
        "re1" => (1.084, 20.13, Converged),
        "re2" => (2.172, 10.82, Converged),
        "re5" => (5.214, 5.573, Converged),
        "re10" => (10.006, 3.706, Converged),
        "re20" => (19.37, 2.609, unsettled),
        "re40" => (37.93, 1.935, unsettled),
        "re100" => (92.85, 1.415, Converged),
        other => panic!("no recorded figures for {other}"),
    }
}

/// One table row against the figures docs/validation.md records for it (the tables of
/// "Coupling: sedimentation of a disk in a channel"; the h = d/20 figures are those of the
/// resolution table, the interpolated coupling's those of "Sedimentation: both couplings
/// at h = d/10"), with these tolerances:
///
/// * Re and C_D within 0.5 % of the recorded figures. A run is deterministic for a given
///   thread count, and what else changes the result (the thread count, another target's
///   rounding) moves it by round-off only; the figures are recorded to four digits
///   (≤ 0.013 %). The 0.5 % leaves room for that and for a kernel change that alters
///   rounding; a change of the physics or of the terminal-velocity extraction by more
///   fails and must be re-measured and re-recorded.
/// * Settling as recorded: the 0.1 % criterion met, or where it was not (Re 20–40; with the
///   interpolated coupling Re 40–100) the drift below [`Settled::DriftBelow`]. Where the drift was not kept (docs: h = d/20 rows, re2–re100 at
///   d/40 but re40), the row is held to what the same Re gave at the other resolutions.
/// * The mean hydrodynamic force balances the buoyant weight to 0.4 % (docs: "better than
///   0.4 %" in every row; 4e-6 and 2e-6 at h = d/40, Re 1 and 0.5); 0.6 % with the
///   interpolated coupling, whose rows reached 0.42 % (Re 100).
/// * The disk stays on the axis: |x − W/2| ≤ 1e-9 d (docs: "exactly", |v_x| ≤ 1.3e-16 m/s
///   in the tracks inspected; an asymmetric wake would move it by orders of magnitude more).
/// * Fig. 7's trend against Tritton's unbounded data: the confined drag lies above them
///   (recorded ratios 1.10–2.54).
/// * For Re ≤ 0.6, inside Faxén's creeping-flow range, within 2 % of Faxén (recorded
///   −1.4 %, +0.29 %, +0.73 % at h = d/10, d/20, d/40; +0.58 % with the interpolated
///   coupling at d/10).
///
/// The partially saturated rows were not re-run when the bounds were written
/// (2026-12-17); their bounds come from the recorded figures. The interpolated rows were
/// recorded and then re-run against these bounds (2026-12-18).
fn table(name: &str, coupling: Coupling) {
    // Hang guard only: the longest recorded run took 3912 s.
    let limit = Duration::from_secs(36_000);
    let o = match coupling {
        Coupling::PartiallySaturated => run(name, limit),
        Coupling::Interpolated => {
            let dir = Scratch::new(&format!("sed-bouzidi-{name}"));
            run_scene(
                &interpolated_scene(&dir, name),
                &format!("{name}_bouzidi"),
                limit,
            )
        }
    };
    println!("| scene | h | Re | C_D | Faxén | Tritton | Tritton×wall | drift | spread | force balance | wall s |");
    print_row(&o);
    let (re, cd, settled) = recorded(name, coupling);
    let mut failures = Vec::new();
    let rel = |a: f64, b: f64| (a / b - 1.0).abs();
    if exceeds(rel(o.re, re), 5e-3) {
        failures.push(format!("Re {} against the recorded {re}", o.re));
    }
    if exceeds(rel(o.cd, cd), 5e-3) {
        failures.push(format!("C_D {} against the recorded {cd}", o.cd));
    }
    match settled {
        Settled::Converged if !o.terminal.converged => failures.push(format!(
            "0.1 % criterion not met: drift {:e}",
            o.terminal.drift
        )),
        Settled::DriftBelow(b) if exceeds(o.terminal.drift, b) => {
            failures.push(format!("drift {:e} above {b:e}", o.terminal.drift))
        }
        _ => {}
    }
    // The interpolated walls' force jumps when the disk covers or uncovers a node; the
    // window mean of that force balanced the weight to 4.2e-3 at worst (Re 100), hence
    // 6e-3 for that coupling.
    let balance_bound = match coupling {
        Coupling::PartiallySaturated => 4e-3,
        Coupling::Interpolated => 6e-3,
    };
    if exceeds(o.balance.abs(), balance_bound) {
        failures.push(format!("force balance {:e}", o.balance));
    }
    if exceeds(o.drift_d, 1e-9) {
        failures.push(format!("lateral drift {:e} d", o.drift_d));
    }
    match tritton_cd(o.re) {
        Some(t) if o.cd.is_nan() || o.cd <= t => {
            failures.push(format!("C_D {} below Tritton's {t}", o.cd))
        }
        Some(_) => {}
        None => failures.push(format!("Re {} outside Tritton's data", o.re)),
    }
    if o.re <= 0.6 {
        let fax = 2.0 * faxen_lambda(o.k) / o.re;
        if exceeds(rel(o.cd, fax), 0.02) {
            failures.push(format!("C_D {} against Faxén's {fax}", o.cd));
        }
    }
    assert!(
        failures.is_empty(),
        "{name}: {}\n{o:?}",
        failures.join("; ")
    );
}

/// The fluid–particle coupling of a table row.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Coupling {
    /// The scenes as written: partially saturated cells.
    PartiallySaturated,
    /// `[coupling] method = "bouzidi"` ([`interpolated_scene`]).
    Interpolated,
}

macro_rules! table_tests {
    ($coupling:expr; $($test:ident => $scene:literal),* $(,)?) => {$(
        #[test]
        #[ignore = "long: one row of the sedimentation table (docs/validation.md)"]
        fn $test() {
            table($scene, $coupling);
        }
    )*};
}

table_tests! {
    Coupling::PartiallySaturated;
    table_h10_re0_5 => "re0_5_h10",
    table_h10_re1 => "re1_h10",
    table_h10_re2 => "re2_h10",
    table_h10_re5 => "re5_h10",
    table_h10_re10 => "re10_h10",
    table_h10_re20 => "re20_h10",
    table_h10_re40 => "re40_h10",
    table_h10_re100 => "re100_h10",
    table_h20_re0_5 => "re0_5_h20",
    table_h20_re1 => "re1_h20",
    table_h20_re2 => "re2_h20",
    table_h20_re5 => "re5_h20",
    table_h40_re0_5 => "re0_5",
    table_h40_re1 => "re1",
    table_h40_re2 => "re2",
    table_h40_re5 => "re5",
    table_h40_re10 => "re10",
    table_h40_re20 => "re20",
    table_h40_re40 => "re40",
    table_h40_re100 => "re100",
}

table_tests! {
    Coupling::Interpolated;
    table_interpolated_h10_re0_5 => "re0_5_h10",
    table_interpolated_h10_re1 => "re1_h10",
    table_interpolated_h10_re2 => "re2_h10",
    table_interpolated_h10_re5 => "re5_h10",
    table_interpolated_h10_re10 => "re10_h10",
    table_interpolated_h10_re20 => "re20_h10",
    table_interpolated_h10_re40 => "re40_h10",
    table_interpolated_h10_re100 => "re100_h10",
}
