//! SIGINT or SIGTERM during the start-up of a coupled run, before or while the two
//! processes shake hands: to a service waiting for its adapter (`--dem connect`), to an
//! adapter waiting for its service, to a spawn-mode service at points of its start-up
//! (the adapter's `check`, the spawn, the handshake, the first steps), and to an adapter
//! that has just started beside a waiting service. Each is an interrupt, not a failure
//! (README, "Exit status"): exit 0, `summary.json` `interrupted` without an error, no
//! `.partial` file, no process of the run left.
//!
//! A program is signalled once it has installed its SIGINT handler
//! ([`catches_sigint`]): before, in the moment its `main` has not run yet, the signal ends
//! it as it ends any program. Each run has its own run id and scratch directory, and its
//! processes are ended however the test ends (`Proc`, `EndRun`).

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use chimney_tests::{
    binary, catches_sigint, coupled_box, partials, pids_with, read_summary, signal, unique,
    wait_for_file, write_script, EndRun, Proc, Scratch,
};

/// `lbm-service run SCENE --out OUT --quiet --run-id ID`.
fn service(scene: &Path, out: &Path, id: &str) -> Command {
    let mut c = Command::new(binary("lbm-service"));
    c.arg("run")
        .arg(scene)
        .arg("--out")
        .arg(out)
        .args(["--quiet", "--run-id", id]);
    c
}

/// `dem-adapter serve SCENE --run-id ID --checkpoint-dir OUT/checkpoints`.
fn adapter(scene: &Path, out: &Path, id: &str) -> Command {
    let mut c = Command::new(binary("dem-adapter"));
    c.arg("serve")
        .arg(scene)
        .args(["--run-id", id, "--checkpoint-dir"])
        .arg(out.join("checkpoints"));
    c
}

/// Waits (up to 10 s) until `p` catches SIGINT.
fn until_it_catches_sigint(p: &Proc) {
    let t = Instant::now();
    while !catches_sigint(p.pid()) {
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "process {} never installed its SIGINT handler",
            p.pid()
        );
        std::thread::sleep(Duration::from_micros(200));
    }
}

/// What every run interrupted before or during its start-up must show: exit 0 within 15 s
/// of the signal, `summary.json` `interrupted` without error, side or reason, no
/// `.partial` file, no process of the run `id` left. Returns the steps it ran and what it
/// said.
fn assert_interrupted(svc: &mut Proc, out: &Path, id: &str, what: &str) -> (u64, String) {
    let (st, said) = svc
        .wait_for(Duration::from_secs(15))
        .unwrap_or_else(|| panic!("{what}: the service did not end after the signal"));
    assert_eq!(st.code(), Some(0), "{what}: {said}");
    let s = read_summary(out, &said);
    assert_eq!(s["status"], "interrupted", "{what}: {s}\n{said}");
    for key in ["error", "failed_side", "reason"] {
        assert!(s[key].is_null(), "{what}: {key} in {s}");
    }
    let left = partials(out);
    assert!(left.is_empty(), "{what}: left behind: {left:?}");
    // The service reaps its adapter before it exits; a connect-mode adapter exits on its
    // stop (the caller waits for it).
    assert!(
        pids_with(id, "run").is_empty(),
        "{what}: a service of the run is still there"
    );
    (s["steps"].as_u64().expect("steps"), said)
}

/// Regression (issue 11): SIGINT or SIGTERM to a service waiting for its adapter exited 1
/// with "handshake with the DEM adapter failed: termination requested (SIGINT/SIGTERM)"
/// and status `failed`. It is an interrupt of a run that did not start: exit 0, status
/// `interrupted`, 0 steps.
#[test]
fn a_signal_while_the_service_waits_for_its_adapter_is_an_interrupt() {
    for sig in ["-INT", "-TERM"] {
        let dir = Scratch::new("startup-svc-waits");
        let scene = coupled_box(&dir.0, "box", 32, 1000, "series_every_steps = 100");
        let out = dir.join("out");
        let id = unique("startup-svc");
        let _end = EndRun(id.clone());
        let mut svc = Proc::spawn(service(&scene, &out, &id).args(["--dem", "connect"]));
        assert!(
            wait_for_file(&out.join("summary.json.partial"), Duration::from_secs(30)),
            "the run did not start"
        );
        // Now in the handshake's wait.
        std::thread::sleep(Duration::from_millis(200));
        signal(svc.pid(), sig);
        let (steps, said) = assert_interrupted(&mut svc, &out, &id, sig);
        assert_eq!(steps, 0, "{said}");
        assert!(
            said.contains("interrupted (SIGINT/SIGTERM) before the DEM adapter's hello came"),
            "{said}"
        );
    }
}

/// Regression (issue 11): SIGINT to an adapter waiting for its service exited 1 with
/// "handshake with the LBM service failed: termination requested (SIGINT/SIGTERM)". It
/// ends at once, interrupted, with exit 0, whether the signal comes while it loads the
/// scene or while it waits.
#[test]
fn a_signal_while_the_adapter_waits_for_its_service_is_an_interrupt() {
    for wait_ms in [0, 300] {
        let dir = Scratch::new("startup-dem-waits");
        let scene = coupled_box(&dir.0, "box", 32, 1000, "series_every_steps = 100");
        let id = unique("startup-dem");
        let _end = EndRun(id.clone());
        let mut dem = Proc::spawn(&mut adapter(&scene, &dir.join("out"), &id));
        until_it_catches_sigint(&dem);
        std::thread::sleep(Duration::from_millis(wait_ms));
        dem.interrupt();
        let (st, said) = dem
            .wait_for(Duration::from_secs(10))
            .expect("the adapter ends after SIGINT");
        assert_eq!(st.code(), Some(0), "after {wait_ms} ms: {said}");
        assert!(
            said.contains("interrupted (SIGINT/SIGTERM) before the LBM service answered"),
            "{said}"
        );
    }
}

/// Regression (issue 11): Ctrl-C to a spawn-mode service during its start-up ended the run
/// as a failure: exit 1, "handshake with the DEM adapter failed: termination requested",
/// after waiting 3 s for the adapter, which was then killed. At every point of the start-up
/// (the adapter's `check`, its spawn, the handshake, the first steps) the run is
/// interrupted: exit 0, at once.
#[test]
fn sigint_at_points_of_the_spawned_start_up_is_an_interrupt() {
    let dir = Scratch::new("startup-spawn");
    let scene = coupled_box(&dir.0, "box", 32, 10_000_000, "series_every_steps = 100");
    for k in 0..8u64 {
        let out = dir.join(&format!("out{k}"));
        let id = unique("startup-spawn");
        let _end = EndRun(id.clone());
        let mut svc = Proc::spawn(&mut service(&scene, &out, &id));
        until_it_catches_sigint(&svc);
        let delay = Duration::from_millis(12 * k);
        std::thread::sleep(delay);
        svc.interrupt();
        let t = Instant::now();
        let (steps, said) = assert_interrupted(&mut svc, &out, &id, &format!("after {delay:?}"));
        println!(
            "SIGINT {delay:?} after start: {steps} steps, ended {:?} later",
            t.elapsed()
        );
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "the run took {:?} to end: {said}",
            t.elapsed()
        );
        assert!(
            pids_with(&id, "serve").is_empty(),
            "the spawned adapter is still there"
        );
    }
}

/// Regression (issue 11): SIGINT to an adapter that has just started, its service waiting
/// (`--dem connect`), failed its handshake, and the service reported a failure. The adapter
/// now finishes the handshake and flags its first states INTERRUPT: both end the run as an
/// interrupt (a checkpoint, then the stop), both exit 0.
#[test]
fn sigint_to_an_adapter_during_its_start_up_is_an_interrupt() {
    let dir = Scratch::new("startup-dem-int");
    let scene = coupled_box(&dir.0, "box", 32, 10_000_000, "series_every_steps = 100");
    for k in 0..6u64 {
        let out = dir.join(&format!("out{k}"));
        let id = unique("startup-dem-int");
        let _end = EndRun(id.clone());
        let mut svc = Proc::spawn(service(&scene, &out, &id).args(["--dem", "connect"]));
        assert!(
            wait_for_file(&out.join("summary.json.partial"), Duration::from_secs(30)),
            "the run did not start"
        );
        let mut dem = Proc::spawn(&mut adapter(&scene, &out, &id));
        until_it_catches_sigint(&dem);
        let delay = Duration::from_millis(3 * k);
        std::thread::sleep(delay);
        dem.interrupt();
        let (dst, dsaid) = dem
            .wait_for(Duration::from_secs(15))
            .expect("the adapter ends after SIGINT");
        assert_eq!(dst.code(), Some(0), "after {delay:?}: {dsaid}");
        assert!(dsaid.contains("interrupted"), "{dsaid}");
        let (steps, said) = assert_interrupted(&mut svc, &out, &id, &format!("after {delay:?}"));
        println!("SIGINT to the adapter {delay:?} after its start: {steps} steps");
        assert!(
            said.contains("the DEM adapter was interrupted"),
            "the service did not end the run on the adapter's interrupt: {said}"
        );
    }
}

/// A spawned adapter that SIGINT ends before it could catch it (the moment before its
/// `main`; here a script that signals itself) exits before it connects: that is an
/// interrupt of the run, not the adapter's failure.
#[test]
fn a_spawned_adapter_ended_by_sigint_before_it_connects_interrupts_the_run() {
    let dir = Scratch::new("startup-dem-killed");
    let scene = coupled_box(&dir.0, "box", 32, 1000, "series_every_steps = 100");
    let fake = dir.join("interrupted-adapter.sh");
    write_script(
        &fake,
        "#!/bin/sh\n[ \"$1\" = check ] && exit 0\nkill -INT $$\nsleep 5\nexit 9\n",
    );
    let out = dir.join("out");
    let id = unique("startup-dem-killed");
    let _end = EndRun(id.clone());
    let mut svc = Proc::spawn(service(&scene, &out, &id).arg("--dem-command").arg(&fake));
    let (steps, said) = assert_interrupted(&mut svc, &out, &id, "adapter ended by SIGINT");
    assert_eq!(steps, 0, "{said}");
}
