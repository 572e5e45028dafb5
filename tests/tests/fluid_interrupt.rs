//! A fluid-only run stopped by SIGINT (Ctrl-C) or SIGTERM (`kill`) ends as an interrupted
//! run: exit status 0, `summary.json` `"status": "interrupted"` with the step it stopped
//! at, `series.csv` whole up to that step (its last row), the final fields and picture
//! written, and no `.partial` file left. Every test runs in its own directory.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use chimney_tests::{binary, column, signal, workspace, Proc, Scratch};

/// The Re 100 cavity, long enough (200 000 steps, no steady stop) that the signal always
/// arrives mid-run.
fn scene(dir: &Scratch) -> std::path::PathBuf {
    let text = std::fs::read_to_string(workspace().join("scenarios/cavity/re100.toml"))
        .expect("cavity scene");
    let text = text.replace(
        "steady = { tolerance = 1e-7, check_every_steps = 1000 }\n",
        "",
    );
    let path = dir.join("cavity.toml");
    std::fs::write(&path, text).expect("scene");
    path
}

/// Waits until the run's series holds a data row (the loop is stepping).
fn wait_for_rows(out: &Path, svc: &mut Proc) {
    let t = Instant::now();
    let partial = out.join("series.csv.partial");
    while t.elapsed() < Duration::from_secs(60) {
        let rows = std::fs::read_to_string(&partial)
            .map(|s| s.lines().count())
            .unwrap_or(0);
        if rows >= 2 {
            return;
        }
        if let Some((st, text)) = svc.wait_for(Duration::from_millis(20)) {
            panic!("the run ended before the signal ({st}): {text}");
        }
    }
    panic!("no series row within 60 s");
}

fn interrupted_by(sig: &str) {
    let dir = Scratch::new(&format!("fluid-{}", sig.trim_start_matches('-')));
    let s = scene(&dir);
    let out = dir.join("out");
    let mut svc = Proc::spawn(
        Command::new(binary("lbm-service"))
            .arg("run")
            .arg(&s)
            .arg("--out")
            .arg(&out)
            .args(["--quiet", "--threads", "1"]),
    );
    wait_for_rows(&out, &mut svc);
    signal(svc.pid(), sig);
    let (st, text) = svc
        .wait_for(Duration::from_secs(30))
        .unwrap_or_else(|| panic!("still running 30 s after {sig}"));
    assert!(st.success(), "exit {st} after {sig}: {text}");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("summary.json")).expect("summary.json written"),
    )
    .expect("summary.json is JSON");
    assert_eq!(summary["status"], "interrupted", "{summary}");
    let steps = summary["steps"].as_f64().expect("steps");
    assert!(steps > 0.0 && steps < 200_000.0, "{summary}");
    let rows = column(&out.join("series.csv"), "step");
    assert_eq!(
        rows.last().copied(),
        Some(steps),
        "the series ends at the stop"
    );
    for f in ["fluid_final.vti", "velocity.png", "probes/u_vertical.csv"] {
        let len = std::fs::metadata(out.join(f)).map(|m| m.len()).unwrap_or(0);
        assert!(len > 0, "{f} missing after {sig}: {text}");
    }
    let partial: Vec<_> = std::fs::read_dir(&out)
        .expect("out")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".partial"))
        .collect();
    assert!(partial.is_empty(), "left behind: {partial:?}");
    println!(
        "{sig}: interrupted at step {steps}, {} series rows",
        rows.len()
    );
}

#[test]
fn fluid_only_run_stopped_by_sigint_keeps_its_outputs() {
    interrupted_by("-INT");
}

#[test]
fn fluid_only_run_stopped_by_sigterm_keeps_its_outputs() {
    interrupted_by("-TERM");
}
