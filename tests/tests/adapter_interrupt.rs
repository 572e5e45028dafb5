//! SIGINT or SIGTERM delivered to the DEM adapter of a spawn-mode coupled run (`lbm-service
//! run SCENE` spawning `dem-adapter serve`): to the adapter alone, as `kill -INT PID` does,
//! or to both processes at once, as a terminal's process group gets Ctrl-C (the spawned
//! adapter runs in its own group, so a real terminal reaches the service alone:
//! `terminal_ctrl_c.rs`). Each must end the run as an interrupt: exit 0, `summary.json`
//! status `interrupted`, the checkpoint at the interrupt, the final fields and pictures
//! whole, no `.partial` file, no process or shared-memory file left; and `lbm-service
//! resume` continues from that checkpoint (interrupted in turn once it has written rows).
//!
//! Each run executes in a private user and mount namespace (`unshare -rm`) with fresh tmpfs
//! mounts on `/dev/shm` and `/tmp/iceoryx2`, so that every shared-memory file there is the
//! run's (as in `spawned_faults.rs`). Where `unshare -rm` is refused the tests print that
//! they are skipped and why. Each run has its own run id and scratch directory; whatever a
//! test does, it ends every process of its runs (`EndRun`, `Proc`).

use std::process::Command;
use std::time::{Duration, Instant};

use chimney_tests::{
    assert_kept_after_interrupt, binary, coupled_box, lines, partials, pids_with,
    private_mounts_or_skip, read_summary, run_files, unique, EndRun, Proc, Scratch,
    INTERRUPT_FINALS,
};

/// The shell run inside the namespace: starts the service, waits for two rows of
/// `series.csv`, lists the shared-memory files (`during`), signals as `$HOW` says
/// (`adapter-int`, `adapter-term`, `both-int`: one `kill` to the service and the adapter,
/// in the order `$ORDER` gives), and records the service's exit code (`rc`), the files
/// left once every process of the run ended (`after`), its `.partial` files (`partials`),
/// and copies of `summary.json` and the final outputs (`$FINALS`, into `first/`). Then `lbm-service resume`: once it
/// has written two rows past the first part's, SIGINT to it; its exit code (`resume.rc`)
/// and what is left (`resume.after`).
const SCRIPT: &str = concat!(
    chimney_tests::private_shm!(),
    r#"
rows() { cat "$1" 2>/dev/null | wc -l; }
ended() {
  i=0
  while pgrep -f -- "$1" > /dev/null && [ $i -lt 3000 ]; do sleep 0.01; i=$((i+1)); done
}
"$SVC" run "$SCENE" --out "$OUT" --quiet --run-id "$ID" > "$DIR/log" 2>&1 &
svc=$!
i=0
while [ "$(rows "$OUT/series.csv.partial")" -lt 3 ] && [ $i -lt 3000 ]; do sleep 0.01; i=$((i+1)); done
find /dev/shm /tmp/iceoryx2 -type f > "$DIR/during"
adapter=$(pgrep -f -- "serve .*--run-id $ID")
echo "$adapter" > "$DIR/adapter.pid"
case "$HOW" in
  adapter-int) kill -INT "$adapter" ;;
  adapter-term) kill -TERM "$adapter" ;;
  both-int) if [ "$ORDER" = adapter-first ]; then kill -INT "$adapter" "$svc"; else kill -INT "$svc" "$adapter"; fi ;;
esac
wait "$svc"
echo $? > "$DIR/rc"
ended "$ID"
find /dev/shm /tmp/iceoryx2 -type f > "$DIR/after"
find "$OUT" -name '*.partial' > "$DIR/partials"
mkdir "$DIR/first"
for f in $FINALS; do [ -e "$OUT/$f" ] && cp "$OUT/$f" "$DIR/first/"; done
before=$(rows "$OUT/series.csv")
"$SVC" resume "$OUT" --quiet > "$DIR/resume.log" 2>&1 &
res=$!
i=0
while [ "$(rows "$OUT/series.csv.partial")" -lt $((before + 2)) ] && [ $i -lt 3000 ]; do sleep 0.01; i=$((i+1)); done
kill -INT "$res"
wait "$res"
echo $? > "$DIR/resume.rc"
ended "$OUT"
find /dev/shm /tmp/iceoryx2 -type f > "$DIR/resume.after"
"#
);

/// SIGKILLs, on drop, the resumed run's processes (`lbm-service resume OUT` and the adapter
/// it spawns with `--checkpoint-dir OUT/checkpoints`), which carry another run id.
struct EndResume(std::path::PathBuf);

impl Drop for EndResume {
    fn drop(&mut self) {
        let dir = self.0.display().to_string();
        let checkpoints = self.0.join("checkpoints").display().to_string();
        let pids = pids_with(&dir, "resume")
            .into_iter()
            .chain(pids_with(&checkpoints, "serve"));
        for pid in pids {
            let _ = Command::new("kill")
                .args(["-KILL", &pid.to_string()])
                .status();
        }
    }
}

/// One interrupted run and its resumption; `how` and `order` as [`SCRIPT`] reads them.
fn interrupted_run(how: &str, order: &str) {
    let dir = Scratch::new("adapter-interrupt");
    let scene = coupled_box(
        &dir.0,
        "long",
        64,
        10_000_000,
        "series_every_steps = 100\npng = true",
    );
    let id = unique("adapter-int");
    let _end = EndRun(id.clone());
    let out = dir.join("out");
    let _end_resume = EndResume(out.clone());
    let mut cmd = Command::new("unshare");
    cmd.args(["-rm", "sh", "-c", SCRIPT])
        .env("SVC", binary("lbm-service"))
        .env("SCENE", &scene)
        .env("OUT", &out)
        .env("ID", &id)
        .env("DIR", &dir.0)
        .env("HOW", how)
        .env("ORDER", order)
        .env(
            "FINALS",
            format!("summary.json {}", INTERRUPT_FINALS.join(" ")),
        );
    let t = Instant::now();
    let mut sh = Proc::spawn(&mut cmd);
    let (st, said) = sh
        .wait_for(Duration::from_secs(120))
        .expect("the namespace script ends");
    let log = std::fs::read_to_string(dir.join("log")).unwrap_or_default();
    println!("{how} {order}: {:?}\n{log}", t.elapsed());
    assert!(st.success(), "the namespace script failed ({st}): {said}");

    let during = run_files(&dir.join("during"));
    assert!(
        !during.is_empty(),
        "no shared-memory file seen while the run exchanges: the final check would prove nothing"
    );
    assert!(
        !lines(&dir.join("adapter.pid"))
            .first()
            .is_none_or(|p| p.trim().is_empty()),
        "no spawned adapter found to signal: {log}"
    );
    let rc: i32 = lines(&dir.join("rc"))[0].trim().parse().expect("exit code");
    assert_eq!(rc, 0, "an interrupted run exits 0 ({how}, {order}): {log}");
    let first = dir.join("first");
    let s = read_summary(&first, &log);
    assert_kept_after_interrupt(&s, &first, &out, &format!("{how} {order}: {log}"));
    assert!(
        log.contains("dem-adapter: served") && log.contains("interrupted"),
        "the adapter ended on the service's stop, with status 0: {log}"
    );
    let partial = lines(&dir.join("partials"));
    assert!(partial.is_empty(), "left behind: {partial:?}");
    let steps = s["steps"].as_u64().expect("steps");
    let after = run_files(&dir.join("after"));
    assert!(
        after.is_empty(),
        "{} of the {} shared-memory files of the run left: {after:?}",
        after.len(),
        during.len()
    );

    let resumed_log = std::fs::read_to_string(dir.join("resume.log")).unwrap_or_default();
    let rc: i32 = lines(&dir.join("resume.rc"))[0]
        .trim()
        .parse()
        .expect("exit code");
    assert_eq!(rc, 0, "the resumed run, interrupted: {resumed_log}");
    let r = read_summary(&out, &resumed_log);
    assert_eq!(r["status"], "interrupted", "{r}");
    assert_eq!(r["resumed_from_steps"][0], steps, "{r}");
    assert!(
        r["steps"].as_u64().is_some_and(|n| n > steps),
        "the resumed run continued past step {steps}: {r}\n{resumed_log}"
    );
    assert!(
        partials(&out).is_empty(),
        "left behind: {:?}",
        partials(&out)
    );
    let after = run_files(&dir.join("resume.after"));
    assert!(after.is_empty(), "left by the resumed run: {after:?}");
    assert!(
        pids_with(&id, "serve").is_empty() && pids_with(&id, "run").is_empty(),
        "a process of the run is still there"
    );
}

/// Regression (issue 11): SIGINT to the spawned adapter alone ended the run with exit 1,
/// "the DEM adapter stopped the run at step N: interrupted (SIGINT/SIGTERM)", status
/// `failed` and no final fields: the adapter stopped the run itself, which the service took
/// for the adapter's failure.
#[test]
fn sigint_to_the_adapter_alone_interrupts_the_run() {
    if private_mounts_or_skip("sigint_to_the_adapter_alone_interrupts_the_run") {
        interrupted_run("adapter-int", "");
    }
}

/// Regression (issue 11): as [`sigint_to_the_adapter_alone_interrupts_the_run`], SIGTERM.
#[test]
fn sigterm_to_the_adapter_alone_interrupts_the_run() {
    if private_mounts_or_skip("sigterm_to_the_adapter_alone_interrupts_the_run") {
        interrupted_run("adapter-term", "");
    }
}

/// Regression (issue 11): SIGINT to both processes at once (a manual check ended 5 runs in
/// 6 with exit 1 and status `failed`): whichever sees it first, the run ends as an
/// interrupt. A race, so five runs, the signal's order alternating.
#[test]
fn sigint_to_both_at_once_interrupts_the_run() {
    if !private_mounts_or_skip("sigint_to_both_at_once_interrupts_the_run") {
        return;
    }
    for k in 0..5 {
        let order = if k % 2 == 0 {
            "service-first"
        } else {
            "adapter-first"
        };
        interrupted_run("both-int", order);
    }
}
