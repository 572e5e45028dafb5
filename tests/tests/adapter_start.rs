//! A DEM adapter that cannot start is reported at once, with what it said and how it ended,
//! instead of as a handshake timeout (30 s): a spawned one whose `check` refuses the scene,
//! one that passes `check` and then exits before connecting, and a `--dem connect` one
//! whose scene is refused once its end is open. Each run picks a fresh run id; the adapters
//! end by themselves and the test waits for the service. The service quotes the adapter's
//! exit status and last lines on stderr in its message and in `summary.json`.

use std::process::Command;
use std::time::{Duration, Instant};

use chimney_tests::{binary, run_within, workspace, Scratch};

/// Runs the demo scene with `adapter` as the DEM adapter program; returns whether it
/// succeeded, its output and how long it took.
fn run_with_adapter(dir: &Scratch, adapter: &std::path::Path) -> (bool, String, Duration) {
    let scene = workspace().join("scenarios/fluidization/demo.toml");
    let t = Instant::now();
    let (status, out) = run_within(
        Command::new(binary("lbm-service"))
            .arg("run")
            .arg(&scene)
            .arg("--out")
            .arg(dir.join("out"))
            .arg("--quiet")
            .arg("--dem-command")
            .arg(adapter),
        Duration::from_secs(60),
    );
    (status.success(), out, t.elapsed())
}

/// Writes an executable shell script.
fn script(dir: &Scratch, name: &str, body: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    chimney_tests::write_script(&path, &format!("#!/bin/sh\n{body}\n"));
    path
}

#[test]
fn an_adapter_that_refuses_the_scene_is_reported_with_its_status() {
    let dir = Scratch::new("adapter-refuses");
    let adapter = script(&dir, "refuses.sh", "exit 2");
    let (ok, out, _) = run_with_adapter(&dir, &adapter);
    assert!(!ok, "{out}");
    assert!(
        out.contains("refused the scene")
            && out.contains("exit status: 2")
            && out.contains("printed no reason"),
        "{out}"
    );
}

#[test]
fn an_adapter_that_exits_before_connecting_is_reported_before_the_handshake_timeout() {
    let dir = Scratch::new("adapter-exits");
    let real = binary("dem-adapter");
    let adapter = script(
        &dir,
        "exits.sh",
        &format!(
            "if [ \"$1\" = check ]; then exec '{}' \"$@\"; fi\necho 'adapter gives up' >&2\nexit 3",
            real.display()
        ),
    );
    let (ok, out, took) = run_with_adapter(&dir, &adapter);
    println!("reported after {took:?}");
    assert!(!ok, "{out}");
    assert!(
        out.contains("exited before it connected")
            && out.contains("exit status: 3")
            && out.contains("adapter gives up"),
        "{out}"
    );
    // The service's own report quotes the adapter's last line (passed through to the
    // terminal, it is also above), and so does summary.json, for runs nobody watched.
    assert!(
        out.contains("its last lines on stderr:\n  | adapter gives up"),
        "{out}"
    );
    let s = chimney_tests::read_summary(&dir.join("out"), &out);
    let error = s["error"].as_str().unwrap_or_default();
    assert!(
        error.contains("exit status: 3") && error.contains("| adapter gives up"),
        "{s}"
    );
    assert_eq!(s["status"], "failed", "{s}");
    assert_eq!(s["failed_side"], "dem_adapter", "{s}");
    // The handshake timeout is 30 s; the exit is seen at the next liveness check (0.2 s).
    // The bound leaves room for a loaded machine and still fails a wait for the timeout.
    assert!(
        took < Duration::from_secs(15),
        "reported only after {took:?}"
    );
}

/// Regression (issue 11): with `--dem connect`, an adapter whose scene is refused after its
/// end is open (here a restitution of 5) said so at once and exited 1, but the service
/// waited out the handshake timeout (30 s) and then reported that no adapter connected
/// ("is it running, with the same run id?"). The service now sees the adapter's end come
/// and go: "the DEM adapter exited before it connected", within a second or so, status
/// failed on the adapter's side.
#[test]
fn a_connect_mode_adapter_that_refuses_its_scene_is_reported_at_once() {
    let dir = Scratch::new("adapter-connect-refuses");
    let scene = chimney_tests::coupled_box(&dir.0, "box", 32, 1000, "series_every_steps = 100");
    let bad = dir.join("bad.toml");
    let text = std::fs::read_to_string(&scene).expect("scene");
    std::fs::write(&bad, text.replace("restitution = 0.5", "restitution = 5.0")).expect("bad");
    let id = chimney_tests::unique("adapter-connect-refuses");
    let _end = chimney_tests::EndRun(id.clone());
    let out = dir.join("out");
    let mut svc = chimney_tests::Proc::spawn(
        Command::new(binary("lbm-service"))
            .arg("run")
            .arg(&scene)
            .arg("--out")
            .arg(&out)
            .args(["--quiet", "--dem", "connect", "--run-id", &id]),
    );
    assert!(
        chimney_tests::wait_for_file(&out.join("summary.json.partial"), Duration::from_secs(30)),
        "the service did not start"
    );
    let t = Instant::now();
    let (st, said) = run_within(
        Command::new(binary("dem-adapter"))
            .arg("serve")
            .arg(&bad)
            .args(["--run-id", &id]),
        Duration::from_secs(30),
    );
    assert_eq!(st.code(), Some(1), "{said}");
    assert!(said.contains("dem.contact.restitution"), "{said}");
    let (st, text) = svc
        .wait_for(Duration::from_secs(20))
        .expect("the service ends");
    let took = t.elapsed();
    println!("reported after {took:?}");
    assert_eq!(st.code(), Some(1), "{text}");
    assert!(
        text.contains("the DEM adapter exited before it connected"),
        "{text}"
    );
    // The exit is seen at the next liveness check (0.2 s); the handshake timeout is 30 s.
    assert!(
        took < Duration::from_secs(10),
        "reported only after {took:?}"
    );
    let s = chimney_tests::read_summary(&out, &text);
    assert_eq!(s["failed_side"], "dem_adapter", "{s}");
    assert_eq!(s["reason"], "exited_before_connecting", "{s}");
}
