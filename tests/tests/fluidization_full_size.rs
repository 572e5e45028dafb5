//! The paper's full-size runs (S10 in the 1385 × 801 domain, Ngoma et al. 2018 Sec. IV),
//! `#[ignore]`d: each takes from half an hour to several hours on 2 cores
//! (docs/fluidization.md records the latest results and wall times).
//!
//! ```text
//! cargo build --release
//! cargo test --release -p chimney-tests --test fluidization_full_size -- --ignored --nocapture [NAME]
//! ```
//!
//! Each run lives in `target/full-size/<name>/`, with its pictures, and survives an
//! interruption: a test finding its run interrupted with a checkpoint resumes it
//! (`lbm-service resume`) rather than starting again.
//!
//! - Fig. 9, S10 with parameter set I: static at U = 0.10 m/s, a fluidized cavity at 0.20
//!   m/s, a chimney at 0.30 m/s, each within the paper's 10 s.
//! - S10 with set A at three velocities above the paper's U_c = 0.071 m/s: t_0 against
//!   Eq. 28 with the paper's fits (U_c = 0.071 m/s from Fig. 11a, t_c = 0.62 s + 13.4 s/m ·
//!   H_0 = 1.77 s from Fig. 15b, α = 0.58 ± 0.10 from Fig. 14), widened by ±20 %: the
//!   paper gives the fits, not the scatter of its t_0 about them, so the margin is a choice,
//!   of the order of the α range's own spread at these velocities.

use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use chimney_tests::{binary, run_within, workspace};

/// Runs (or resumes) `lbm-service fluidize --sample S10 --params SET --velocity U --until
/// UNTIL` in `target/full-size/<name>/`; returns its `summary.json`.
fn fluidize(name: &str, set: &str, u: f64, until: &str) -> serde_json::Value {
    let dir: PathBuf = workspace().join("target/full-size").join(name);
    let summary = dir.join("summary.json");
    let interrupted = std::fs::read_to_string(&summary)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|s| s["status"] == "interrupted" && dir.join("checkpoints").is_dir());
    let mut cmd = Command::new(binary("lbm-service"));
    if interrupted {
        println!("{name}: resuming {}", dir.display());
        cmd.arg("resume").arg(&dir).arg("--quiet");
    } else {
        cmd.args(["fluidize", "--sample", "S10", "--params", set])
            .args(["--velocity", &u.to_string(), "--until", until, "--quiet"])
            .arg("--out")
            .arg(&dir);
    }
    let (status, text) = run_within(&mut cmd, Duration::from_secs(24 * 3600));
    assert!(status.success(), "{name}: {text}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).expect("summary.json"))
            .expect("summary is JSON");
    println!(
        "{name}: regime {}, t_0 {} s, final H_f {} m, H_0 {} m, {} steps in {} s, stopped: {}",
        s["regime"],
        s["t0_s"],
        s["fluidized_height_m"],
        s["h0_m"],
        s["steps"],
        s["wall_time_s"],
        s["stop_reason"]
    );
    s
}

#[test]
#[ignore = "full size, about an hour on 2 cores"]
fn fig_9a_set_i_stays_static_at_0_10_m_s() {
    let s = fluidize("s10-I-0.10", "I", 0.10, "steady");
    assert_eq!(s["regime"], "static", "{s}");
}

/// The whole 10 s: `--until steady` would judge a bed static whose cavity opens after its
/// one-second window, and the paper's state is the one at 10 s.
#[test]
#[ignore = "full size, 10 s simulated: hours on 2 cores"]
fn fig_9b_set_i_forms_a_fluidized_cavity_at_0_20_m_s() {
    let s = fluidize("s10-I-0.20", "I", 0.20, "duration");
    assert_eq!(s["regime"], "fluidized_cavity", "{s}");
}

#[test]
#[ignore = "full size, up to 10 s simulated: hours on 2 cores"]
fn fig_9c_set_i_forms_a_chimney_at_0_30_m_s() {
    let s = fluidize("s10-I-0.30", "I", 0.30, "chimney");
    assert_eq!(s["regime"], "fluidized_chimney", "{s}");
}

/// t_0 of set A at `u` within Eq. 28's band (α = 0.48 … 0.68) widened by 20 %.
fn set_a_chimney_time(u: f64) {
    let (uc, tc) = (0.071, 1.77);
    let t = |alpha: f64| tc * (u / uc - 1.0).powf(-alpha);
    let (a, b) = (t(0.48), t(0.68));
    let (lo, hi) = (0.8 * a.min(b), 1.2 * a.max(b));
    let s = fluidize(&format!("s10-A-{u:.2}"), "A", u, "chimney");
    assert_eq!(s["regime"], "fluidized_chimney", "{s}");
    let t0 = s["t0_s"].as_f64().expect("t_0 of a chimney");
    println!(
        "U = {u} m/s: t_0 = {t0:.3} s, Eq. 28 {:.3}–{:.3} s, band {lo:.3}–{hi:.3} s",
        a.min(b),
        a.max(b)
    );
    assert!((lo..=hi).contains(&t0), "t_0 = {t0} s outside {lo}–{hi} s");
}

#[test]
#[ignore = "full size, about an hour on 2 cores"]
fn set_a_chimney_time_at_0_15_m_s_follows_eq_28() {
    set_a_chimney_time(0.15);
}

#[test]
#[ignore = "full size, about an hour on 2 cores"]
fn set_a_chimney_time_at_0_20_m_s_follows_eq_28() {
    set_a_chimney_time(0.20);
}

#[test]
#[ignore = "full size, about an hour on 2 cores"]
fn set_a_chimney_time_at_0_30_m_s_follows_eq_28() {
    set_a_chimney_time(0.30);
}
