//! Ctrl-C typed into a terminal, as a user stops the README's coupled run: the service is
//! the foreground process group of a fresh pseudo-terminal (its own session, the terminal
//! its controlling one), spawns its DEM adapter as it always does, and the test writes the
//! terminal's interrupt character (0x03) to the master side. The line discipline then
//! sends SIGINT to the whole foreground process group, which a signal sent to the service
//! alone (`coupling_processes.rs`) does not test. The spawned adapter runs in a group of
//! its own, so the signal reaches the service alone; a signal that reaches the adapter
//! too is `adapter_interrupt.rs`'s case.
//!
//! The run executes in a private user and mount namespace (`unshare -rm`) with fresh tmpfs
//! mounts on `/dev/shm` and `/tmp/iceoryx2`, so that every shared-memory file there is the
//! run's (as in `spawned_faults.rs`); `setsid --ctty` inside it makes the service a session
//! leader on the terminal. Where `unshare -rm` is refused the test prints that it is
//! skipped and why. The run has its own run id and scratch directory; whatever the test
//! does, it ends every process of the run (`EndRun`, `Proc`).

use std::fs::File;
use std::io::{Read, Write};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use chimney_tests::{
    assert_kept_after_interrupt, binary, coupled_box, lines, partials, pids_with,
    private_mounts_or_skip, read_summary, run_files, unique, wait_for_file, EndRun, Proc, Scratch,
};
use rustix::pty::{ioctl_tiocgptpeer, openpt, unlockpt, OpenptFlags};

/// The shell run inside the namespace, its standard streams on the terminal: a watcher in
/// the background lists the shared-memory files once `series.csv.partial` holds a row
/// (`during`) and signals `ready`; in the foreground `setsid --ctty` starts the service
/// in a session of its own whose controlling terminal is the script's (its stdin). Then
/// the service's exit code (`rc`), a wait for every process of the run, and the files
/// left (`after`).
const SCRIPT: &str = concat!(
    chimney_tests::private_shm!(),
    r#"
(
  i=0
  while [ "$(cat "$OUT/series.csv.partial" 2>/dev/null | wc -l)" -lt 2 ] && [ $i -lt 3000 ]; do
    sleep 0.01; i=$((i+1))
  done
  find /dev/shm /tmp/iceoryx2 -type f > "$DIR/during"
  touch "$DIR/ready"
) &
setsid --ctty --wait "$SVC" run "$SCENE" --out "$OUT" --quiet --run-id "$ID"
echo $? > "$DIR/rc"
wait
i=0
while pgrep -f -- "$ID" > /dev/null && [ $i -lt 3000 ]; do sleep 0.01; i=$((i+1)); done
find /dev/shm /tmp/iceoryx2 -type f > "$DIR/after"
"#
);

/// A new pseudo-terminal: its master, and three handles on its slave for a child's stdin,
/// stdout and stderr (not this process's controlling terminal: `NOCTTY`).
fn terminal() -> (File, [File; 3]) {
    let master = openpt(OpenptFlags::RDWR | OpenptFlags::NOCTTY | OpenptFlags::CLOEXEC)
        .expect("open a pseudo-terminal");
    unlockpt(&master).expect("unlock the pseudo-terminal");
    let slave = File::from(
        ioctl_tiocgptpeer(&master, OpenptFlags::RDWR | OpenptFlags::NOCTTY)
            .expect("open the terminal's slave side"),
    );
    let copy = || slave.try_clone().expect("duplicate the slave");
    let streams = [copy(), copy(), slave];
    (File::from(master), streams)
}

/// Everything the terminal shows, read from `master` by a thread until the last slave
/// handle closes (reads then fail with EIO). The child must never block on a full
/// terminal buffer, and a failing assertion prints what it wrote.
fn capture(mut master: File) -> Arc<Mutex<Vec<u8>>> {
    let shown = Arc::new(Mutex::new(Vec::new()));
    let sink = Arc::clone(&shown);
    std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        while let Ok(n) = master.read(&mut buf) {
            if n == 0 {
                break;
            }
            sink.lock()
                .expect("terminal buffer")
                .extend_from_slice(&buf[..n]);
        }
    });
    shown
}

fn text(shown: &Mutex<Vec<u8>>) -> String {
    String::from_utf8_lossy(&shown.lock().expect("terminal buffer")).into_owned()
}

/// Regression (issue 11): Ctrl-C at the terminal ended 9 runs in 10 with exit 1, "the DEM
/// adapter stopped the run at step N: interrupted", no `fluid_final.vti`, `velocity.png` or
/// `particles_final.*`, and `summary.json` saying `completed`: the SIGINT reached the
/// spawned adapter too, which stopped the run before the service could. Now it reaches the
/// service alone, which checkpoints, stops the adapter and keeps its outputs.
#[test]
fn ctrl_c_at_the_terminal_stops_the_coupled_run_and_keeps_its_outputs() {
    if !private_mounts_or_skip("ctrl_c_at_the_terminal_stops_the_coupled_run_and_keeps_its_outputs")
    {
        return;
    }
    let dir = Scratch::new("terminal-ctrl-c");
    let scene = coupled_box(
        &dir.0,
        "long",
        64,
        10_000_000,
        "series_every_steps = 100\npng = true",
    );
    let id = unique("terminal");
    let _end = EndRun(id.clone());
    let out = dir.join("out");
    let (master, [stdin, stdout, stderr]) = terminal();
    let mut keys = master.try_clone().expect("duplicate the master");
    let shown = capture(master);
    let mut cmd = Command::new("unshare");
    cmd.args(["-rm", "sh", "-c", SCRIPT])
        .env("SVC", binary("lbm-service"))
        .env("SCENE", &scene)
        .env("OUT", &out)
        .env("ID", &id)
        .env("DIR", &dir.0)
        .stdin(Stdio::from(stdin))
        .stdout(Stdio::from(stdout))
        .stderr(Stdio::from(stderr));
    let mut sh = Proc(Some(cmd.spawn().expect("start the namespace script")));
    // The command's handles on the slave: once closed, the run's processes hold the only
    // ones, and the capture ends with them.
    drop(cmd);

    // Hang guard, generous: the exchange starts within seconds.
    assert!(
        wait_for_file(&dir.join("ready"), Duration::from_secs(60)),
        "the run did not start: {}",
        text(&shown)
    );
    let during = run_files(&dir.join("during"));
    assert!(
        !during.is_empty(),
        "no shared-memory file seen while the run exchanges: the final check would prove nothing"
    );
    assert_eq!(
        pids_with(&id, "serve").len(),
        1,
        "no spawned adapter: {}",
        text(&shown)
    );
    keys.write_all(&[0x03]).expect("type Ctrl-C");
    let t = Instant::now();
    let (st, _) = sh
        .wait_for(Duration::from_secs(30))
        .expect("the run's processes end after Ctrl-C");
    let took = t.elapsed();
    let shown = text(&shown);
    println!("{shown}\nall of the run ended {took:?} after Ctrl-C");
    assert!(st.success(), "the namespace script failed ({st}): {shown}");

    let rc: i32 = lines(&dir.join("rc"))[0].trim().parse().expect("exit code");
    assert_eq!(rc, 0, "an interrupted run exits 0: {shown}");
    let summary = read_summary(&out, &shown);
    assert_kept_after_interrupt(&summary, &out, &out, &shown);
    // The service's stop, not a SIGINT of the adapter's own ("served N coupling steps
    // (interrupted)"), ended the adapter.
    assert!(
        shown.contains("(interrupted (SIGINT/SIGTERM), checkpoint written)"),
        "the adapter was not stopped by the service after its checkpoint: {shown}"
    );
    let partial = partials(&out);
    assert!(partial.is_empty(), "left behind: {partial:?}");

    assert!(
        pids_with(&id, "serve").is_empty() && pids_with(&id, "run").is_empty(),
        "a process of the run is still there"
    );
    let after = run_files(&dir.join("after"));
    assert!(
        after.is_empty(),
        "{} of the {} shared-memory files of the run left after Ctrl-C: {after:?}",
        after.len(),
        during.len()
    );
}
