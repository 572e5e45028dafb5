//! Rows of the exit-status table (README, "Exit status"): how a run ended, as
//! `summary.json`'s `status` says it, and the exit code of each process. A fluid run that
//! diverges, and one interrupted by SIGINT; a coupled run (`--dem connect`, so that both
//! processes' codes are seen) whose fluid diverges; a spawned adapter that fails before it
//! connects, and one that fails after the run; each failure with its side and reason
//! (`failed_side`, `reason`). Each run has its own run id and scratch directory, and its processes are
//! ended however the test ends (`Proc`, `EndRun`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use chimney_tests::{
    binary, coupled_box, partials, read_summary, run_within, unique, wait_for_file, write_script,
    EndRun, Proc, Scratch,
};

/// A periodic fluid box of 32 × 32 nodes driven by a body force, `steps` steps, and
/// `extra` tables after its `[output]`.
fn fluid_box(dir: &Path, steps: u64, extra: &str) -> PathBuf {
    let path = dir.join("fluid.toml");
    let text = format!(
        r#"title = "fluid box"
[run]
steps = {steps}
[fluid]
nodes_x = 32
nodes_y = 32
spacing_m = 1e-3
lattice_speed_m_s = 1.0
density_kg_m3 = 1000.0
viscosity_m2_s = 1e-4
body_force_n_m3 = [1.0e-4, 0.0]
[fluid.boundaries]
left = {{ kind = "periodic" }}
right = {{ kind = "periodic" }}
bottom = {{ kind = "periodic" }}
top = {{ kind = "periodic" }}
[output]
series_every_steps = 100
{extra}
"#
    );
    std::fs::write(&path, text).expect("scene");
    path
}

fn service(scene: &Path, out: &Path) -> Command {
    let mut c = Command::new(binary("lbm-service"));
    c.arg("run").arg(scene).arg("--out").arg(out).arg("--quiet");
    c
}

/// Regression (issue 11): the failing side was only in the `error` text; `summary.json`
/// says it, and why, in `failed_side` and `reason`.
fn assert_failed_on(s: &serde_json::Value, side: &str, reason: &str) {
    assert_eq!(s["failed_side"], side, "{s}");
    assert_eq!(s["reason"], reason, "{s}");
}

fn no_partial(out: &Path) {
    let left = partials(out);
    assert!(left.is_empty(), "left behind: {left:?}");
}

/// Diverged: a guard stops the fluid (a Mach limit that the driven flow passes at once),
/// exit 1.
#[test]
fn diverged_fluid_run_exits_1_with_status_diverged() {
    let dir = Scratch::new("exit-diverged");
    let scene = fluid_box(&dir.0, 1000, "[fluid.guards]\nmax_mach = 1e-9");
    let out = dir.join("out");
    let (st, said) = run_within(&mut service(&scene, &out), Duration::from_secs(60));
    assert_eq!(st.code(), Some(1), "{said}");
    let s = read_summary(&out, &said);
    assert_eq!(s["status"], "diverged", "{s}");
    assert!(
        s["error"].as_str().is_some_and(|e| e.contains("diverged")),
        "{s}"
    );
    assert_failed_on(&s, "fluid_service", "diverged");
    no_partial(&out);
}

/// Regression (issue 11): SIGINT killed a fluid run (no handler), leaving
/// `summary.json.partial` and `series.csv.partial` and no summary. Now it stops after the
/// step, keeps its outputs, and exits 0 with status interrupted, as a coupled run does.
#[test]
fn interrupted_fluid_run_exits_0_with_status_interrupted() {
    let dir = Scratch::new("exit-interrupted");
    let scene = fluid_box(&dir.0, 1_000_000_000, "");
    let out = dir.join("out");
    let mut svc = Proc::spawn(&mut service(&scene, &out));
    assert!(
        wait_for_file(&out.join("series.csv.partial"), Duration::from_secs(30)),
        "the run did not start"
    );
    std::thread::sleep(Duration::from_millis(300));
    svc.interrupt();
    let (st, said) = svc
        .wait_for(Duration::from_secs(30))
        .expect("the run ends after SIGINT");
    assert_eq!(st.code(), Some(0), "{said}");
    let s = read_summary(&out, &said);
    assert_eq!(s["status"], "interrupted", "{s}");
    assert!(out.join("fluid_final.vti").is_file(), "{said}");
    no_partial(&out);
}

/// Diverged in a coupled run: the service exits 1 with status diverged; its adapter, sent
/// the service's error stop, exits 1 too.
#[test]
fn diverged_coupled_run_exits_1_on_both_sides() {
    let dir = Scratch::new("exit-coupled-diverged");
    let scene = coupled_box(
        &dir.0,
        "box",
        32,
        1000,
        "series_every_steps = 100\n[fluid.guards]\nmax_mach = 1e-6",
    );
    let out = dir.join("out");
    let id = unique("exit-diverged");
    let _end = EndRun(id.clone());
    let mut svc = Proc::spawn(service(&scene, &out).args(["--dem", "connect", "--run-id", &id]));
    let mut dem = Proc::spawn(
        Command::new(binary("dem-adapter"))
            .arg("serve")
            .arg(&scene)
            .args(["--run-id", &id, "--checkpoint-dir"])
            .arg(out.join("checkpoints")),
    );
    let (st, said) = svc.wait_for(Duration::from_secs(60)).expect("service ends");
    assert_eq!(st.code(), Some(1), "{said}");
    let (ast, asaid) = dem.wait_for(Duration::from_secs(10)).expect("adapter ends");
    assert_eq!(ast.code(), Some(1), "{asaid}");
    assert!(
        asaid.contains("the LBM service stopped the run at step"),
        "{asaid}"
    );
    let s = read_summary(&out, &said);
    assert_eq!(s["status"], "diverged", "{s}");
    assert_failed_on(&s, "fluid_service", "diverged");
    no_partial(&out);
}

/// Regression (issue 11): a spawned adapter that failed before it connected left
/// `summary.json.partial` and no summary. Now the run exits 1 with status failed and the
/// reason, naming the adapter (its exit status on stderr).
#[test]
fn failing_adapter_gives_status_failed_and_exit_1() {
    let dir = Scratch::new("exit-failed");
    let scene = coupled_box(&dir.0, "box", 32, 1000, "series_every_steps = 100");
    let fake = dir.join("fake-adapter.sh");
    write_script(
        &fake,
        "#!/bin/sh\n[ \"$1\" = check ] && exit 0\necho 'fake adapter: giving up' >&2\nexit 7\n",
    );
    let out = dir.join("out");
    let (st, said) = run_within(
        service(&scene, &out).arg("--dem-command").arg(&fake),
        Duration::from_secs(60),
    );
    assert_eq!(st.code(), Some(1), "{said}");
    let s = read_summary(&out, &said);
    assert_eq!(s["status"], "failed", "{s}");
    let error = s["error"].as_str().unwrap_or_default();
    assert!(
        error.contains("the DEM adapter exited before it connected"),
        "the summary names the adapter and what it did: {s}"
    );
    assert!(said.contains("exit status: 7"), "{said}");
    assert_failed_on(&s, "dem_adapter", "exited_before_connecting");
    no_partial(&out);
}

/// Regression (issue 11): a spawned adapter that exited with a failure status after the
/// run had ended well made the service exit 1 while `summary.json` said `completed`. The
/// summary now says what the exit code says: `failed`, on the DEM adapter's side, reason
/// `exit_status`, the run's results all written.
#[test]
fn adapter_failing_after_the_run_gives_status_failed_and_exit_1() {
    let dir = Scratch::new("exit-late");
    let scene = coupled_box(&dir.0, "box", 32, 200, "series_every_steps = 100");
    let wrapper = dir.join("late-failing-adapter.sh");
    write_script(
        &wrapper,
        &format!(
            "#!/bin/sh\n[ \"$1\" = serve ] || exec {0:?} \"$@\"\n{0:?} \"$@\" || exit $?\nexit 3\n",
            binary("dem-adapter").display().to_string()
        ),
    );
    let out = dir.join("out");
    let (st, said) = run_within(
        service(&scene, &out).arg("--dem-command").arg(&wrapper),
        Duration::from_secs(60),
    );
    assert_eq!(st.code(), Some(1), "{said}");
    assert!(
        said.contains("the DEM adapter exited with exit status: 3 after the run"),
        "{said}"
    );
    let s = read_summary(&out, &said);
    assert_eq!(s["status"], "failed", "{s}");
    assert_eq!(s["steps"], 200, "{s}");
    assert_failed_on(&s, "dem_adapter", "exit_status");
    assert!(out.join("fluid_final.vti").is_file(), "{said}");
    no_partial(&out);
}
