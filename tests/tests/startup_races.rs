//! Start-up races: one side of a coupled run killed (SIGKILL) at a random point of the
//! start-up, many times over, then an immediate rerun with the same run id.
//!
//! * Spawn mode: the service spawns its adapter and the adapter is killed 0 to 1.5 s after
//!   it appeared (while it loads the scene, opens its end, says hello, or in the first
//!   steps; half of the kills in the first 375 ms). The service must exit non-zero within [`BOUND`] naming the dead adapter, and
//!   leave no process and no shared-memory file of the run.
//! * Connect mode: service and adapter started side by side (`--dem connect`), the service
//!   killed 0 to 1.5 s later. An adapter that saw the service must exit non-zero within a
//!   second or so, naming the dead service. One that never saw it is waiting for a
//!   service, rightly: the service died before it opened its end, or before the adapter
//!   looked, and the adapter's own start removed what the dead one left (iceoryx2 cleans
//!   dead nodes when a node is created), so nothing tells it that a service was there.
//!
//! Then a rerun with the same run id: in spawn mode a short run with `--run-id`, which
//! must complete; in connect mode a new service, with the waiting adapter or a new one,
//! which must connect and stop with exit code 0 on SIGINT. Either way nothing of the run
//! may be left behind.
//!
//! Everything runs in one private user and mount namespace (`unshare -rm`) per test, with
//! fresh tmpfs mounts on `/dev/shm` and `/tmp/iceoryx2` (see `spawned_faults.rs`): the
//! shell script inside does the timing and the kills and writes what it saw per try into
//! the scratch directory, which the test then checks. The delays come from a fixed,
//! printed seed. Run ids are unique per try; the test ends every process of its runs.
//!
//! The default tests make 24 tries each (about 30 s together on 2 shared cores); the
//! campaigns of 100 tries each are `#[ignore]`d:
//! `cargo test --release -p chimney-tests --test startup_races -- --ignored --nocapture`.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use chimney_tests::{
    binary, coupled_box, lines, pids_with, private_mounts_or_skip, unique, EndRun, Proc, Scratch,
};

/// How long the survivor may take to exit once its peer is killed.
const BOUND: Duration = Duration::from_secs(10);

/// Latest kill after the start, in milliseconds.
const MAX_DELAY_MS: u64 = 1500;

/// Helpers of the script: whether a pid runs (not ended, not a zombie; read with the
/// shell's own `read`, since a helper process that cannot start must not count as a
/// running one), waiting for a pid to end (up to `$2` hundredths of a second of wall time;
/// prints the milliseconds taken or `hung`), waiting for every process of a run id to end,
/// and the shared-memory files.
const FUNCTIONS: &str = r#"
running() {
  read -r st < "/proc/$1/stat" 2>/dev/null || return 1
  case "$st" in *") Z "*|*") X "*) return 1;; esac
}
ms() { t=$(date +%s%N) && echo $((t / 1000000)); }
await() {
  t0=$(ms); end=$((t0 + $2 * 10))
  while running "$1" && [ "$(ms)" -lt $end ]; do sleep 0.01; done
  if running "$1"; then echo hung; else echo $(($(ms) - t0)); fi
}
settle() {
  i=0; while pgrep -f -- "$1" > /dev/null && [ $i -lt 500 ]; do sleep 0.01; i=$((i+1)); done
  pgrep -f -- "$1" > "$2/left"
  find /dev/shm /tmp/iceoryx2 -type f ! -name '*.global_mgmt' > "$2/files"
}
"#;

/// Spawn mode, per delay (seconds) in `$DELAYS`: start the service, wait for its adapter,
/// kill it after the delay, time the service's exit; then the rerun.
const SPAWN: &str = r#"
k=0
for d in $DELAYS; do
  k=$((k+1)); id="$ID-$k"; o="$DIR/$k"; mkdir -p "$o/rerun"
  "$SVC" run "$LONG" --out "$o/out" --quiet --run-id "$id" > "$o/log" 2>&1 &
  svc=$!
  i=0
  while [ -z "$(pgrep -f -- "serve .*$id")" ] && running $svc && [ $i -lt 2000 ]; do
    sleep 0.005; i=$((i+1))
  done
  sleep "$d"
  a=$(pgrep -f -- "serve .*$id")
  if [ -n "$a" ]; then kill -KILL $a; else echo "no adapter" > "$o/missing"; fi
  await $svc $((BOUND * 100)) > "$o/took"
  if running $svc; then
    for t in /proc/$svc/task/*; do echo "$t $(cat $t/comm) $(cut -d' ' -f3 $t/stat) $(cat $t/wchan)"; done > "$o/diag"
  fi
  kill -KILL $svc 2>/dev/null
  wait $svc; echo $? > "$o/rc"
  settle "$id" "$o"
  timeout 60 "$SVC" run "$SHORT" --out "$o/rerun/out" --quiet --run-id "$id" > "$o/rerun/log" 2>&1
  echo $? > "$o/rerun/rc"
  settle "$id" "$o/rerun"
done
"#;

/// Connect mode, per delay: start adapter and service, kill the service after the delay,
/// time the adapter's exit; one still running a second later is waiting for a service
/// (`waiting`). The rerun: a new service, and the waiting adapter or a new one, which
/// must connect; once they exchange (`series.csv.partial` is there) the service is sent
/// SIGINT, and both must stop with exit code 0.
const CONNECT: &str = r#"
k=0
for d in $DELAYS; do
  k=$((k+1)); id="$ID-$k"; o="$DIR/$k"; mkdir -p "$o/rerun"
  "$ADP" serve "$LONG" --run-id "$id" > "$o/adapter-log" 2>&1 &
  adp=$!
  "$SVC" run "$LONG" --out "$o/out" --quiet --dem connect --run-id "$id" > "$o/log" 2>&1 &
  svc=$!
  sleep "$d"
  kill -KILL $svc
  wait $svc
  took=$(await $adp 100)
  if [ "$took" = hung ]; then
    echo waiting > "$o/took"
  else
    echo "$took" > "$o/took"
    wait $adp; echo $? > "$o/rc"
    settle "$id" "$o"
    "$ADP" serve "$LONG" --run-id "$id" > "$o/rerun/adapter-log" 2>&1 &
    adp=$!
  fi
  "$SVC" run "$LONG" --out "$o/rerun/out" --quiet --dem connect --run-id "$id" \
    > "$o/rerun/log" 2>&1 &
  svc=$!
  i=0
  while [ ! -e "$o/rerun/out/series.csv.partial" ] && running $svc && [ $i -lt 3000 ]; do
    sleep 0.01; i=$((i+1))
  done
  sleep 0.2
  kill -INT $svc
  await $svc 3000 > /dev/null
  kill -KILL $svc 2>/dev/null
  wait $svc; echo $? > "$o/rerun/rc"
  await $adp 3000 > /dev/null
  kill -KILL $adp 2>/dev/null
  wait $adp; echo $? > "$o/rerun/adapter-rc"
  settle "$id" "$o/rerun"
done
"#;

/// Which side is killed.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    /// The spawned adapter.
    Spawn,
    /// The service, with an adapter started beside it (`--dem connect`).
    Connect,
}

/// A small deterministic generator (SplitMix64) for the delays.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

/// The coupled box of `steps` steps, without checkpoints.
fn scene(dir: &Scratch, name: &str, steps: u64) -> std::path::PathBuf {
    let output = "series_every_steps = 100\npng = false\ncheckpoint_every_minutes = 0";
    coupled_box(&dir.0, name, 64, steps, output)
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_default()
}

/// Checks what the script recorded of the run in `o` (the killed one or its rerun):
/// nothing of it left.
fn assert_nothing_left(o: &Path, what: &str) {
    let left = read(&o.join("left"));
    assert!(left.trim().is_empty(), "{what}: processes left: {left}");
    let files = lines(&o.join("files"));
    assert!(
        files.is_empty(),
        "{what}: {} shared-memory files left: {files:?}",
        files.len()
    );
}

fn campaign(mode: Mode, tries: usize, seed: u64) {
    let name = format!("{mode:?} start-up campaign");
    if !private_mounts_or_skip(&name) {
        return;
    }
    let dir = Scratch::new("startup-race");
    let long = scene(&dir, "long", 10_000_000);
    let short = scene(&dir, "short", 200);
    let mut rng = SplitMix(seed);
    let delays: Vec<u64> = (0..tries)
        .map(|_| rng.next() % (MAX_DELAY_MS + 1))
        .collect();
    println!("{name}: seed {seed:#x}, {tries} tries, kills at {delays:?} ms");
    let id = unique("race");
    // Each try's run id is `{id}-{k}`.
    let ids: Vec<String> = (1..=tries).map(|k| format!("{id}-{k}")).collect();
    let _end: Vec<EndRun> = ids.iter().cloned().map(EndRun).collect();
    let script = format!(
        "{}{FUNCTIONS}BOUND={}\n{}",
        chimney_tests::private_shm!(),
        BOUND.as_secs(),
        match mode {
            Mode::Spawn => SPAWN,
            Mode::Connect => CONNECT,
        }
    );
    let secs: Vec<String> = delays
        .iter()
        .map(|ms| format!("{}.{:03}", ms / 1000, ms % 1000))
        .collect();
    let mut sh = Command::new("unshare");
    sh.args(["-rm", "sh", "-c", &script])
        .env("SVC", binary("lbm-service"))
        .env("ADP", binary("dem-adapter"))
        .env("LONG", &long)
        .env("SHORT", &short)
        .env("ID", &id)
        .env("DELAYS", secs.join(" "))
        .env("DIR", &dir.0);
    // Hang guard: each try's waits are bounded in the script.
    let limit = Duration::from_secs(120 + 90 * tries as u64);
    let (st, text) = Proc::spawn(&mut sh)
        .wait_for(limit)
        .expect("the campaign's script ends");
    assert!(st.success(), "the namespace script failed ({st}): {text}");

    let mut took = Vec::new();
    let mut unseen = 0;
    for (k, delay) in delays.iter().enumerate() {
        let o = dir.0.join((k + 1).to_string());
        let what = format!("try {} (kill after {delay} ms)", k + 1);
        let (survivor_log, dead) = match mode {
            Mode::Spawn => (read(&o.join("log")), "the DEM adapter"),
            Mode::Connect => (read(&o.join("adapter-log")), "the LBM service"),
        };
        assert!(
            !o.join("missing").exists(),
            "{what}: the adapter never appeared"
        );
        let t = read(&o.join("took")).trim().to_string();
        let rc: i32 = read(&o.join("rc")).trim().parse().unwrap_or(-1);
        match t.as_str() {
            "hung" => panic!("{what}: the survivor did not exit within {BOUND:?}: {survivor_log}"),
            "waiting" => unseen += 1,
            ms => {
                assert_ne!(rc, 0, "{what}: the survivor exited 0: {survivor_log}");
                assert!(
                    survivor_log.contains(dead),
                    "{what}: the survivor does not name {dead}: {survivor_log}"
                );
                took.push(ms.parse::<u64>().unwrap_or(u64::MAX));
            }
        }
        if t != "waiting" {
            assert_nothing_left(&o, &what);
        }
        let rerun = o.join("rerun");
        let rerun_rc = read(&rerun.join("rc")).trim().to_string();
        assert_eq!(
            rerun_rc,
            "0",
            "{what}: the rerun with the same run id failed: {}{}",
            read(&rerun.join("log")),
            read(&rerun.join("adapter-log"))
        );
        if mode == Mode::Connect {
            assert_eq!(
                read(&rerun.join("adapter-rc")).trim(),
                "0",
                "{what}: the rerun's adapter failed: {}",
                read(&rerun.join("adapter-log"))
            );
        }
        assert_nothing_left(&rerun, &format!("{what}, rerun"));
    }
    took.sort_unstable();
    println!(
        "{name}: {} survivors reported the death, in {:?} ms (min, median, max){}",
        took.len(),
        [took.first(), took.get(took.len() / 2), took.last()],
        if mode == Mode::Connect {
            format!("; {unseen} adapters never saw their service and waited for the rerun's")
        } else {
            String::new()
        }
    );
    assert!(
        ids.iter()
            .all(|i| pids_with(i, "serve").is_empty() && pids_with(i, "run").is_empty()),
        "a process of the campaign is still there"
    );
}

#[test]
fn spawned_adapter_killed_during_start_up_is_reported_and_the_run_id_reusable() {
    campaign(Mode::Spawn, 24, 0x5EED_0001);
}

#[test]
fn service_killed_during_start_up_is_reported_and_the_run_id_reusable() {
    campaign(Mode::Connect, 24, 0x5EED_0002);
}

/// The longer campaign: `cargo test --release -p chimney-tests --test startup_races --
/// --ignored --nocapture`.
#[test]
#[ignore]
fn spawned_adapter_start_up_campaign() {
    campaign(Mode::Spawn, 100, 0x5EED_1001);
}

/// The longer campaign of the connect mode (command as above).
#[test]
#[ignore]
fn service_start_up_campaign() {
    campaign(Mode::Connect, 100, 0x5EED_1002);
}
