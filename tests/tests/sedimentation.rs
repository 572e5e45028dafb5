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
//!   Re, the references and the wall time: `cargo test --release -p chimney-tests --test
//!   sedimentation -- --ignored --nocapture --test-threads 1 table_h10` (`table_h20`,
//!   `table_h40` for h = d/20 and the paper's d/40).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use chimney_tests::{binary, run_within, workspace, Scratch};
use protocol::scene::Scene;

#[allow(dead_code)]
#[path = "../../lbm-service/src/track.rs"]
mod track;

/// Faxén (1946), as quoted by Happel & Brenner (1965) and Ben Richou et al. (2005): drag
/// per unit length `F/(μU)` of a cylinder translating midway between two plane walls,
/// `k = d/W` (`reference/cylinder_confined_faxen_stokes.csv`, whose header says the
/// coefficients were not checked against the original).
fn faxen_lambda(k: f64) -> f64 {
    let k2 = k * k;
    4.0 * std::f64::consts::PI
        / ((1.0 / k).ln() - 0.9157 + 1.7244 * k2 - 1.7302 * k2 * k2 + 2.4056 * k2.powi(3)
            - 4.5913 * k2.powi(4))
}

/// Lamb (1911), unbounded Oseen drag: `C_D = 8π / (Re (½ − γ + ln(8/Re)))`.
fn lamb_cd(re: f64) -> f64 {
    8.0 * std::f64::consts::PI / (re * (0.5 - 0.577_215_664_9 + (8.0 / re).ln()))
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

/// Runs `scenarios/sedimentation/<name>.toml` and extracts U, C_D, Re.
fn run(name: &str, limit: Duration) -> Outcome {
    let path = scene_path(name);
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
    let drift_d = rows
        .iter()
        .map(|r| (r.x - width / 2.0).abs() / d)
        .fold(0.0, f64::max);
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

/// The Faxén coefficients as used here reproduce the reference file's table (which was
/// computed from the same formula), and the formula behaves as confinement must: it
/// tends to the unbounded-like logarithmic drag as k → 0 and grows with k.
#[test]
fn faxen_formula_matches_its_reference_table() {
    let rows = reference("cylinder_confined_faxen_stokes.csv");
    assert!(rows.len() >= 10);
    for r in &rows {
        let l = faxen_lambda(r[0]);
        assert!((l / r[1] - 1.0).abs() < 1e-4, "k {}: {l} vs {}", r[0], r[1]);
    }
    for w in rows.windows(2) {
        assert!(w[1][1] > w[0][1]);
    }
    // At k = 0.02 the polynomial terms are < 1e-3 of the log: 4π/(ln 50 − 0.9157).
    let lead = 4.0 * std::f64::consts::PI / ((50f64).ln() - 0.9157);
    assert!((faxen_lambda(0.02) / lead - 1.0).abs() < 1e-3);
}

/// Reduced low-Re case against Faxén (d/W = 0.125), default suite.
///
/// Scene `quick_re0_5.toml`: h = d/10 (R/h = 5) instead of the paper's d/40, and
/// L/d = 24 instead of 50 (release at 2L/3 = 16 d, the window ends at least W = 8 d above
/// the floor and 8 d below the lid), τ = 1, ρ_s/ρ_f ≈ 1.2, target Re 0.5; some 10 000
/// steps of 80 × 240 nodes (≈ 15 s alone on one core).
///
/// Tolerance on C_D (equivalently on λ = F/(μU) = C_D Re/2, since the comparison is at the
/// measured Re): 10 %. Budget: (i) resolution: with R/h = 5 the partially saturated
/// disk's effective radius can differ from R by a few tenths of h, δR/R ≈ 2–6 %, which
/// moves λ by (λ/4π) δR/R ≈ 0.84 δR/R, i.e. 2–5 %; (ii) inertia: Faxén is creeping flow,
/// at Re ≈ 0.5 the Oseen length d/Re = 2 d is inside the half-width 4 d, an O(Re/10)
/// correction of a few %; (iii) the coefficients themselves are quoted, not re-derived
/// (see the reference file's caveat); only the leading log and −0.9157 matter at
/// k = 0.125 (the k² terms add 0.027 to a denominator of 1.19), so an error in the
/// quoted higher coefficients would be below 2 %. A gate tighter than 10 % would test
/// the coefficients and the resolution more than the coupling.
#[test]
fn low_re_matches_faxen_confined_drag() {
    let o = run("quick_re0_5", Duration::from_secs(240));
    println!("| scene | h | Re | C_D | Faxén | Tritton | Tritton×wall | drift | spread | force balance | wall s |");
    print_row(&o);
    assert!(o.terminal.converged, "not at terminal velocity: {o:?}");
    assert!(o.terminal.vy < 0.0, "the disk must fall: {o:?}");
    assert!(
        o.re > 0.2 && o.re <= 1.0,
        "Re {} outside the Faxén range",
        o.re
    );
    // Steady: the hydrodynamic force balances the buoyant weight (DEM side of Eq. 27).
    assert!(
        o.balance.abs() < 1e-2,
        "force balance {:e}: {o:?}",
        o.balance
    );
    // Released on the axis: symmetric, no lateral drift.
    assert!(o.drift_d < 0.02, "lateral drift {} d", o.drift_d);
    let fax = 2.0 * faxen_lambda(o.k) / o.re;
    let err = o.cd / fax - 1.0;
    println!("C_D {:.4} vs Faxén {fax:.4}: {:+.2} %", o.cd, 100.0 * err);
    assert!(
        err.abs() < 0.10,
        "C_D {} vs Faxén {fax}: {:+.1} %",
        o.cd,
        100.0 * err
    );
    // Confinement raises the drag above the unbounded value (Fig. 7's trend at low Re).
    assert!(o.cd > lamb_cd(o.re));
    assert!(o.wall_s < 240.0);
}

/// A tracked id beyond the packing is refused before anything runs.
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
    let dup = text.replace("track_particles = [3]", "track_particles = [0, 0]");
    let err = Scene::from_toml_str(&dup, &dir.join("dup.toml")).unwrap_err();
    assert!(err.to_string().contains("output.track_particles"), "{err}");
}

/// One table row: the window mean within 1 % of the window before (the printed drift says
/// whether the 0.1 % criterion was met: at Re ≳ 20 the wake is still growing when the disk
/// reaches the floor gap of the L/d = 50 box), the mean force balancing the buoyant
/// weight to 2 %, and Fig. 7's trend: the confined drag lies above the unbounded data
/// (−5 % for their scatter) and within a factor 3 of it.
fn table(name: &str) {
    let o = run(name, Duration::from_secs(36_000));
    println!("| scene | h | Re | C_D | Faxén | Tritton | Tritton×wall | drift | spread | force balance | wall s |");
    print_row(&o);
    println!(
        "{}: 0.1 % criterion {}",
        o.scene,
        if o.terminal.converged {
            "met"
        } else {
            "NOT met"
        }
    );
    assert!(o.terminal.drift <= 1e-2, "{o:?}");
    assert!(o.balance.abs() < 2e-2, "{o:?}");
    if let Some(t) = tritton_cd(o.re) {
        assert!(
            o.cd > t * 0.95 && o.cd < 3.0 * t,
            "C_D {} vs Tritton {t}",
            o.cd
        );
    }
}

macro_rules! table_tests {
    ($($test:ident => $scene:literal),* $(,)?) => {$(
        #[test]
        #[ignore = "long: one row of the sedimentation table (docs/validation.md)"]
        fn $test() {
            table($scene);
        }
    )*};
}

table_tests! {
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
