//! Lid-driven cavity against Ghia, Ghia & Shin (1982), J. Comput. Phys. 48:387,
//! doi:10.1016/0021-9991(82)90058-4: centreline velocities (Tables I, II) and the primary
//! vortex centre (Table III), from `reference/ghia1982_*.csv`.
//!
//! The runs go through the whole service: the scene file, the run loop, the probe CSVs and
//! `summary.json` (whose `lid_speed_si` and `length_si` put the probes in Ghia's
//! normalization). Wall points (y = 0, 1 and x = 0, 1, where the value is the boundary
//! condition) and the rows the reference file flags as misprints for that Re are skipped.
//!
//! Tolerances: 0.02 U on the centreline at Re 100 and 400 on 129² (the bound;
//! Ghia's own multigrid solution on that grid is second-order accurate with differences of
//! about 0.01 U against finer solutions, e.g. Erturk 2005). The `#[ignore]`d high-Re runs
//! take 0.05 U: Ghia's 257² solutions there are themselves under-resolved near the walls,
//! and the flow at Re ≥ 7500 is near its first Hopf bifurcation. The vortex centre must be
//! within 0.02 L (2.5 cells at 129²). Measured figures are in docs/validation.md;
//! `cargo test --release -p lbm-service --test cavity_ghia -- --ignored --nocapture`
//! reproduces them.

mod common;

use common::{lerp, max_or_nan, scenario, scratch, Table};
use lbm::run::{run_fluid, RunOptions, Status};

struct Outcome {
    max_u: f64,
    max_v: f64,
    vortex: [f64; 2],
    vortex_ref: [f64; 2],
    steps: u64,
    /// The steady criterion's last value, `max|Δu|/max|u|` over 1000 steps.
    residual: f64,
}

fn probe(dir: &std::path::Path, name: &str) -> Table {
    Table::read(&dir.join("probes").join(format!("{name}.csv")))
}

/// Runs the cavity scene of `re`; `must_converge` demands the steady criterion be met
/// (the high-Re scenes cap their steps and report the residual reached instead).
fn run_cavity(re: u32, must_converge: bool) -> Outcome {
    let scene = scenario(&format!("cavity/re{re}.toml"));
    let out = scratch(&format!("cavity{re}"));
    let summary = run_fluid(
        &scene,
        &RunOptions {
            out: out.clone(),
            progress: false,
        },
    )
    .expect("run");
    if must_converge {
        assert_eq!(
            summary.status,
            Status::Converged,
            "Re {re} did not reach the steady criterion"
        );
    }
    let (u_lid, l) = (
        summary.lid_speed_si.expect("cavity"),
        summary.length_si.expect("cavity"),
    );

    let mut max_dev = [0.0f64; 2];
    for (k, (file, probe_name, coord, comp, flag_key)) in [
        (
            "ghia1982_cavity_u_vertical_centerline.csv",
            "u_vertical",
            "y",
            "ux",
            "u",
        ),
        (
            "ghia1982_cavity_v_horizontal_centerline.csv",
            "v_horizontal",
            "x",
            "uy",
            "v",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let r = Table::reference(file);
        let p = probe(&out, probe_name);
        let s: Vec<f64> = p.num(coord).iter().map(|c| c / l).collect();
        let v: Vec<f64> = p.num(comp).iter().map(|c| c / u_lid).collect();
        let pos = r.num(coord);
        let val = r.num(&format!("{flag_key}_Re{re}"));
        let flags = r.text("flag");
        for i in 0..r.rows {
            let suspect = flags[i].contains(&format!("Re{re}_"));
            if pos[i] <= 0.0 || pos[i] >= 1.0 || suspect {
                continue;
            }
            let dev = (lerp(&s, &v, pos[i]) - val[i]).abs();
            max_dev[k] = max_or_nan([max_dev[k], dev]);
        }
    }
    let vt = Table::reference("ghia1982_cavity_primary_vortex.csv");
    let row = vt
        .num("Re")
        .iter()
        .position(|&x| x == re as f64)
        .expect("Re row");
    let vortex_ref = [vt.num("x_center")[row], vt.num("y_center")[row]];
    let c = summary.vortex_center_m.expect("vortex");
    let o = Outcome {
        max_u: max_dev[0],
        max_v: max_dev[1],
        vortex: [c[0] / l, c[1] / l],
        vortex_ref,
        steps: summary.steps,
        residual: summary.final_residual.unwrap_or(f64::NAN),
    };
    println!(
        "RESULT Re {re}: max|u−u_Ghia| = {:.4} U, max|v−v_Ghia| = {:.4} U, vortex ({:.4}, {:.4}) vs Ghia ({:.4}, {:.4}), {} steps ({:?}, residual {:.1e}), {:.0} s",
        o.max_u, o.max_v, o.vortex[0], o.vortex[1], vortex_ref[0], vortex_ref[1], o.steps, summary.status,
        summary.final_residual.unwrap_or(f64::NAN), summary.wall_time_s
    );
    let _ = std::fs::remove_dir_all(&out);
    o
}

fn assert_within(o: &Outcome, tol: f64, vortex_tol: f64) {
    assert!(o.max_u < tol, "u centreline deviation {} ≥ {tol}", o.max_u);
    assert!(o.max_v < tol, "v centreline deviation {} ≥ {tol}", o.max_v);
    let d = (o.vortex[0] - o.vortex_ref[0]).hypot(o.vortex[1] - o.vortex_ref[1]);
    assert!(
        d < vortex_tol,
        "vortex centre {:?} is {d} L from Ghia's {:?}",
        o.vortex,
        o.vortex_ref
    );
}

#[test]
fn cavity_re100_matches_ghia() {
    assert_within(&run_cavity(100, true), 0.02, 0.02);
}

#[test]
fn cavity_re400_matches_ghia() {
    assert_within(&run_cavity(400, true), 0.02, 0.02);
}

#[test]
#[ignore = "long: about a minute; see docs/validation.md"]
fn cavity_re1000_matches_ghia() {
    assert_within(&run_cavity(1000, true), 0.02, 0.02);
}

#[test]
#[ignore = "long: 257², several minutes; see docs/validation.md"]
fn cavity_re3200_matches_ghia() {
    assert_within(&run_cavity(3200, false), 0.05, 0.02);
}

#[test]
#[ignore = "long: 257², several minutes; see docs/validation.md"]
fn cavity_re5000_matches_ghia() {
    assert_within(&run_cavity(5000, false), 0.05, 0.02);
}

#[test]
#[ignore = "long: 257², about ten minutes; see docs/validation.md"]
fn cavity_re7500_matches_ghia() {
    assert_within(&run_cavity(7500, false), 0.05, 0.02);
}

/// Re 10 000 does not reach a steady state on 257² (beyond the first Hopf bifurcation near
/// Re ≈ 8000 the flow is periodic; the residual stalls at 1.4e-2, docs/validation.md), so
/// what is compared is the state after the scene's 10⁶ steps (390 lid transits) with Ghia's
/// steady solution. That is meaningful only while the oscillation is small against the
/// tolerance, and this is checked first: the residual, the largest change of the velocity
/// over 1000 steps (0.4 lid transit, a good part of a period) relative to the largest
/// velocity, must stay below 0.02 U (measured 1.4e-2; the margin leaves room
/// for the phase of the oscillation the run stops at), i.e. the snapshot is within a few
/// hundredths of U of every other state of the cycle, below the 0.05 U bound the
/// centrelines are held to (measured 0.033). A run that blew up or drifted to another
/// branch fails either check.
#[test]
#[ignore = "long: 257², about ten minutes; see docs/validation.md"]
fn cavity_re10000_matches_ghia() {
    let o = run_cavity(10000, false);
    assert!(
        o.residual < 0.02,
        "residual {}: the flow oscillates by more than the snapshot comparison allows",
        o.residual
    );
    assert_within(&o, 0.05, 0.02);
}
