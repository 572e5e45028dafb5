//! A crashed, killed or hung peer in the mode the README describes, `lbm-service run
//! SCENE` spawning `dem-adapter serve` itself: the survivor stops, non-zero where it is the
//! service, with a message that reports the peer's death (or silence), and no
//! shared-memory file is left behind.
//!
//! The files are looked at directly, not through iceoryx2's own view: each run executes
//! in a private user and mount namespace (`unshare -rm`) with fresh tmpfs mounts on
//! `/dev/shm` and `/tmp/iceoryx2`, so that every file there belongs to this run and none
//! of the machine's other runs is seen or touched. The script inside lists the files while
//! the exchange runs (they must be there, or the final check would prove nothing) and
//! again once no process of the run is left; the one machine-wide file of iceoryx2, which
//! a normal run leaves as well, is not the run's (`chimney_tests::is_machine_wide`). Needs
//! unprivileged user namespaces: where `unshare -rm` is refused, each test prints that it is skipped
//! and why ([`private_mounts_or_skip`]).
//!
//! Each run uses its own run id and scratch directory; the test ends every process of its
//! run (the service, and the adapter it spawned, which outlives a killed service) however
//! it ends. How long the survivor took is printed, and bounded for a hung adapter only (the
//! peer timeout plus 0.5 s; docs/validation.md).

use std::process::Command;
use std::time::{Duration, Instant};

use chimney_tests::{
    binary, coupled_box, lines, pids_with, private_mounts_or_skip, run_files, signal, unique,
    wait_for_file, EndRun, Proc, Scratch,
};

/// The shell run inside the namespace: mounts, starts the service, lists the shared-memory
/// files once the exchange runs (`during`), signals `ready`, waits for the service (its
/// exit code in `rc`) and for every process of the run, and lists the files again
/// (`after`). Inputs come from the environment, so no argument carries the run id.
const SCRIPT: &str = concat!(
    chimney_tests::private_shm!(),
    r#"
"$SVC" run "$SCENE" --out "$OUT" --quiet --run-id "$ID" > "$DIR/log" 2>&1 &
svc=$!
echo "$svc" > "$DIR/svc.pid"
i=0
while [ ! -e "$OUT/series.csv.partial" ] && [ $i -lt 3000 ]; do sleep 0.01; i=$((i+1)); done
sleep 0.3
find /dev/shm /tmp/iceoryx2 -type f > "$DIR/during"
touch "$DIR/ready"
wait "$svc"
echo $? > "$DIR/rc"
i=0
while pgrep -f -- "$ID" > /dev/null && [ $i -lt 3000 ]; do sleep 0.01; i=$((i+1)); done
find /dev/shm /tmp/iceoryx2 -type f > "$DIR/after"
"#
);

/// Which process is ended, and how.
#[derive(Clone, Copy, Debug)]
enum Fault {
    /// SIGKILL to the spawned adapter.
    KillAdapter,
    /// SIGILL to the spawned adapter: a crash, as the illegal instruction of Rust's abort
    /// intrinsic raises it. (SIGSEGV, SIGBUS, SIGABRT or SIGQUIT sent from outside would not
    /// do: the handler iceoryx2 installs for them records the signal and returns, and the
    /// process runs on.)
    CrashAdapter,
    /// SIGKILL to the service; its adapter survives it.
    KillService,
    /// SIGSTOP to the spawned adapter: alive, and silent.
    HangAdapter,
}

/// `[coupling] peer_timeout_s` of the scene: how long the service waits for a silent
/// adapter before calling it hung.
const PEER_TIMEOUT: Duration = Duration::from_millis(1500);

/// How long after the peer timeout a hung adapter may be reported, killed and cleaned up.
const HUNG_GRACE: Duration = Duration::from_millis(500);

fn fault(f: Fault) {
    if !private_mounts_or_skip(&format!("{f:?}")) {
        return;
    }
    let dir = Scratch::new("spawned-fault");
    let scene = coupled_box(
        &dir.0,
        "long",
        64,
        10_000_000,
        &format!(
            "series_every_steps = 1000\npng = false\n[coupling]\npeer_timeout_s = {}",
            PEER_TIMEOUT.as_secs_f64()
        ),
    );
    let id = unique("spawned");
    let _end = EndRun(id.clone());
    let out = dir.join("out");
    let mut sh = Command::new("unshare");
    sh.args(["-rm", "sh", "-c", SCRIPT])
        .env("SVC", binary("lbm-service"))
        .env("SCENE", &scene)
        .env("OUT", &out)
        .env("ID", &id)
        .env("DIR", &dir.0);
    let mut sh = Proc::spawn(&mut sh);
    // Hang guards, generous: the exchange starts within seconds.
    assert!(
        wait_for_file(&dir.join("ready"), Duration::from_secs(60)),
        "the run did not start: {}",
        std::fs::read_to_string(dir.join("log")).unwrap_or_default()
    );
    let during = run_files(&dir.join("during"));
    assert!(
        !during.is_empty(),
        "no shared-memory file seen while the run exchanges: the final check would prove nothing"
    );
    let adapters = pids_with(&id, "serve");
    println!(
        "{f:?}: {} files of the run while it exchanges",
        during.len()
    );
    let services: Vec<u32> = lines(&dir.join("svc.pid"))
        .iter()
        .filter_map(|l| l.trim().parse().ok())
        .collect();
    assert_eq!(adapters.len(), 1, "the spawned adapter: {adapters:?}");
    assert_eq!(services.len(), 1, "the service: {services:?}");
    let (victim, dead_name, what, sig) = match f {
        Fault::KillAdapter => (adapters[0], "the DEM adapter", "died", "-KILL"),
        Fault::CrashAdapter => (adapters[0], "the DEM adapter", "died", "-ILL"),
        Fault::KillService => (services[0], "the LBM service", "died", "-KILL"),
        Fault::HangAdapter => (adapters[0], "the DEM adapter", "stopped answering", "-STOP"),
    };
    signal(victim, sig);
    let t = Instant::now();
    let (st, text) = sh
        .wait_for(Duration::from_secs(60))
        .expect("the run's processes end after the fault");
    let took = t.elapsed();
    println!("{f:?}: all of the run ended {took:?} after the signal");
    assert!(st.success(), "the namespace script failed ({st}): {text}");
    let log = std::fs::read_to_string(dir.join("log")).expect("log");
    println!("{f:?}: {log}");
    let rc: i32 = lines(&dir.join("rc"))[0].trim().parse().expect("exit code");
    match f {
        Fault::KillAdapter | Fault::CrashAdapter | Fault::HangAdapter => {
            assert_eq!(rc, 1, "the service's exit code: {log}")
        }
        // Killed by the signal: the shell reports 128 + 9.
        Fault::KillService => assert_eq!(rc, 137, "{log}"),
    }
    // The service reports on its stderr; the spawned adapter writes into the run's
    // `dem_adapter.log`, which outlives the killed service that passed it through.
    let survivor = match f {
        Fault::KillService => std::fs::read_to_string(out.join("dem_adapter.log"))
            .unwrap_or_else(|e| format!("no dem_adapter.log: {e}")),
        _ => log.clone(),
    };
    assert!(
        survivor.contains(dead_name) && survivor.contains(what),
        "the survivor does not report that {dead_name} {what}: {survivor}"
    );
    assert!(
        pids_with(&id, "serve").is_empty() && pids_with(&id, "run").is_empty(),
        "a process of the run is still there"
    );
    let after = run_files(&dir.join("after"));
    assert!(
        after.is_empty(),
        "{} shared-memory files left after {f:?}: {after:?}",
        after.len()
    );
    if let Fault::HangAdapter = f {
        // The timeout runs from the service's last receive, before the signal; the grace
        // is for the kill of the child, the cleanup and the namespace script's own polls.
        assert!(
            took < PEER_TIMEOUT + HUNG_GRACE,
            "a hung adapter ended after {took:?}, past the timeout of {PEER_TIMEOUT:?} plus \
             {HUNG_GRACE:?}"
        );
    }
}

#[test]
fn spawned_adapter_killed_is_reported_and_leaves_no_files() {
    fault(Fault::KillAdapter);
}

#[test]
fn spawned_adapter_crashed_is_reported_and_leaves_no_files() {
    fault(Fault::CrashAdapter);
}

/// Regression: a hung (SIGSTOPped) adapter was reported only 3 s after the 1.5 s peer
/// timeout (the service waited for its child to exit on its own), and about 50 files of
/// its shared memory stayed until some later run removed them.
#[test]
fn spawned_adapter_hung_is_reported_killed_and_leaves_no_files() {
    fault(Fault::HangAdapter);
}

#[test]
fn service_killed_is_reported_by_its_spawned_adapter_and_leaves_no_files() {
    fault(Fault::KillService);
}
