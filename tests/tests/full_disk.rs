//! A disk that fills up during a run, for real: the run writes into a small tmpfs mounted
//! in a private user and mount namespace (`unshare -rm`), sized so that it fills in the
//! middle of the run. The service must exit 1 naming the file and the full disk, keep what
//! it wrote before (`series.csv` up to its last complete row, earlier fields and frames
//! whole), leave no `.partial` file, and record the failure in `summary.json`.
//!
//! The namespace's mounts vanish with it, so the script inside copies the output directory
//! out before it ends. Each run uses its own scratch directory (and, coupled, its own run
//! id); every process is ended by the script or, failing that, by the test. Where
//! `unshare -rm` is refused the tests print that they are skipped and why.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use chimney_tests::{
    binary, coupled_box, lines, partials, pids_with, private_mounts_or_skip, run_files, unique,
    workspace, EndRun, Proc, Scratch,
};

/// Runs the service in the namespace on a tmpfs of `$SIZE` at `$DIR/disk`, then copies the
/// output directory to `$DIR/kept` and lists the shared-memory files once no process of
/// the run (`$ID`) is left.
const SCRIPT: &str = concat!(
    chimney_tests::private_shm!(),
    r#"
mkdir -p "$DIR/disk" && mount -t tmpfs -o size="$SIZE" tmpfs "$DIR/disk" || exit 92
"$SVC" run "$SCENE" --out "$DIR/disk/out" --quiet $ARGS > "$DIR/log" 2>&1
echo $? > "$DIR/rc"
i=0
while pgrep -f -- "$ID" > /dev/null && [ $i -lt 3000 ]; do sleep 0.01; i=$((i+1)); done
df -k "$DIR/disk" > "$DIR/df"
cp -a "$DIR/disk/out" "$DIR/kept"
find /dev/shm /tmp/iceoryx2 -type f > "$DIR/after"
"#
);

/// What a run on a disk of `size` left: its exit code, its messages, the output directory
/// as copied out, and the shared-memory files left.
struct Filled {
    rc: i32,
    log: String,
    kept: PathBuf,
    shm_left: Vec<String>,
}

impl Filled {
    /// The service's error line (`error: …`; empty if there is none).
    fn error(&self) -> &str {
        self.log
            .lines()
            .find(|l| l.starts_with("error:"))
            .unwrap_or_default()
    }
}

/// What a coupled run must not leave: a process of the run `id` or a shared-memory file.
fn assert_nothing_left(f: &Filled, id: &str) {
    assert!(
        pids_with(id, "serve").is_empty() && pids_with(id, "run").is_empty(),
        "a process of the run is still there"
    );
    assert!(
        f.shm_left.is_empty(),
        "shared memory left: {:?}",
        f.shm_left
    );
}

fn run_on_full_disk(dir: &Scratch, scene: &Path, size: &str, id: &str, args: &str) -> Filled {
    let _end = EndRun(id.to_string());
    let mut sh = Command::new("unshare");
    sh.args(["-rm", "sh", "-c", SCRIPT])
        .env("SVC", binary("lbm-service"))
        .env("SCENE", scene)
        .env("SIZE", size)
        .env("ID", id)
        .env("ARGS", args)
        .env("DIR", &dir.0);
    // Hang guard, generous: the runs fill their disk within seconds.
    let (st, text) = Proc::spawn(&mut sh)
        .wait_for(Duration::from_secs(120))
        .expect("the run on a filling disk ends");
    let log = std::fs::read_to_string(dir.join("log")).unwrap_or_default();
    assert!(
        st.success(),
        "the namespace script failed ({st}): {text}{log}"
    );
    println!(
        "{log}{}",
        std::fs::read_to_string(dir.join("df")).unwrap_or_default()
    );
    Filled {
        rc: lines(&dir.join("rc"))[0].trim().parse().expect("exit code"),
        log,
        kept: dir.join("kept"),
        shm_left: run_files(&dir.join("after")),
    }
}

/// Every file under `dir`, recursively.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(files(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// The checks all runs share: exit 1 naming a file of the output directory and the full
/// disk, no `.partial` file or directory, `summary.json` saying `failed` and why,
/// `series.csv` of the header and complete rows every `every` steps, every field and frame
/// complete; `summary.json`'s `failed_side` the fluid service, its `reason` `reason`.
/// Returns the last step of the series.
fn assert_kept(f: &Filled, every: u64, reason: &str) -> u64 {
    let log = f.log.to_lowercase();
    assert_eq!(f.rc, 1, "exit code: {}", f.log);
    assert!(
        log.contains("no space left") && log.contains("disk/out/"),
        "the message names neither the file nor the full disk: {}",
        f.log
    );
    let partial = partials(&f.kept);
    assert!(partial.is_empty(), "left behind: {partial:?}");

    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(f.kept.join("summary.json")).expect("summary.json written"),
    )
    .expect("summary.json parses");
    assert_eq!(summary["status"], "failed", "{summary}");
    let error = summary["error"].as_str().unwrap_or_default().to_lowercase();
    assert!(error.contains("no space left"), "{summary}");
    assert_eq!(summary["failed_side"], "fluid_service", "{summary}");
    assert_eq!(summary["reason"], reason, "{summary}");

    let text = std::fs::read_to_string(f.kept.join("series.csv")).expect("series.csv kept");
    assert!(text.ends_with('\n'), "series.csv ends in a cut row");
    let mut rows = text.lines();
    let columns = rows.next().expect("header").split(',').count();
    let steps: Vec<u64> = rows
        .map(|r| {
            assert_eq!(r.split(',').count(), columns, "cut row {r:?}");
            r.split(',')
                .next()
                .and_then(|s| s.parse().ok())
                .expect("step")
        })
        .collect();
    assert!(
        !steps.is_empty() && steps.iter().zip(1..).all(|(&s, k)| s == k * every),
        "rows missing or out of order: {steps:?}"
    );
    let last = *steps.last().unwrap_or(&0);
    let ran = summary["steps"].as_u64().expect("steps");
    assert!(
        last <= ran && ran < last + 2 * every,
        "the series ends at step {last}, the run at step {ran}"
    );

    for p in &files(&f.kept) {
        let bytes = std::fs::read(p).expect("read");
        let name = p.to_string_lossy();
        if name.ends_with(".vti") || name.ends_with(".vtp") {
            assert!(bytes.ends_with(b"</VTKFile>\n"), "{name} is cut off");
        } else if name.ends_with(".png") {
            // The IEND chunk (its length, type and CRC) closes every PNG.
            assert!(bytes.len() > 12, "{name} is empty");
            assert_eq!(
                &bytes[bytes.len() - 8..bytes.len() - 4],
                b"IEND",
                "{name} is cut off"
            );
        }
    }
    last
}

/// Regression: a fluid-only run whose disk filled exited 1 but left no `summary.json`, its
/// rows in `series.csv.partial` (cut in the middle of a row, or empty) and the field being
/// written as an empty `fluid_<step>.vti.partial`.
#[test]
fn fluid_run_on_a_filling_disk_keeps_its_outputs_and_says_why() {
    if !private_mounts_or_skip("fluid_run_on_a_filling_disk_keeps_its_outputs_and_says_why") {
        return;
    }
    let dir = Scratch::new("full-disk-fluid");
    let scene = dir.join("fluid.toml");
    // About 4 KB of compressed field every 2000 steps and 3 KB of rows: 100 KB fill in
    // about 15 000 of the 40 000 steps (2 s).
    std::fs::write(
        &scene,
        r#"
title = "a disk that fills"
[run]
steps = 40000
[fluid]
nodes_x = 64
nodes_y = 64
spacing_m = 1e-3
lattice_speed_m_s = 1.0
density_kg_m3 = 1000.0
viscosity_m2_s = 1e-4
body_force_n_m3 = [1.0, 0.0]
[fluid.boundaries]
left = { kind = "periodic" }
right = { kind = "periodic" }
bottom = { kind = "wall" }
top = { kind = "wall" }
[output]
series_every_steps = 20
vtk_every_steps = 2000
"#,
    )
    .expect("scene");
    let id = unique("full-disk-fluid");
    let f = run_on_full_disk(&dir, &scene, "100k", &id, "");
    let last = assert_kept(&f, 20, "output");
    assert!(
        last < 40000,
        "the disk did not fill: the test proves nothing"
    );
    let fields = files(&f.kept)
        .iter()
        .filter(|p| p.to_string_lossy().contains("fluid_0"))
        .count();
    println!("series kept to step {last}, {fields} fields");
    assert!(fields > 0, "no field was written before the disk filled");
}

/// Regression: a coupled run (the demo, 0.1 s) whose disk filled while it wrote a frame
/// left no `summary.json` and its rows in `series.csv.partial` and `space_time.csv.partial`,
/// and its adapter reported a service that "closed the connection without sending a stop".
/// Now the adapter is told why, and the run leaves no shared memory either. Regression
/// too: the frame's error lacked the advice the other writers give for a full disk.
#[test]
fn coupled_run_on_a_filling_disk_keeps_its_outputs_and_says_why() {
    if !private_mounts_or_skip("coupled_run_on_a_filling_disk_keeps_its_outputs_and_says_why") {
        return;
    }
    let dir = Scratch::new("full-disk-coupled");
    let demo = workspace().join("scenarios/fluidization/demo.toml");
    let text = std::fs::read_to_string(&demo).expect("demo scene");
    let packing = workspace().join("scenarios/packings/demo.txt");
    let text = text
        .replace("duration_s = 2.0", "duration_s = 0.1")
        .replace("\"../packings/demo.txt\"", &format!("{:?}", packing));
    assert!(text.contains("duration_s = 0.1"), "the demo scene changed");
    let scene = dir.join("demo.toml");
    std::fs::write(&scene, text).expect("scene");
    let id = unique("full-disk-coupled");
    // A frame is about 350 KB: 1200 KB fill at the third or fourth of the run's eight.
    let f = run_on_full_disk(&dir, &scene, "1200k", &id, &format!("--run-id {id}"));
    let last = assert_kept(&f, 625, "output");
    assert!(
        last < 10000,
        "the disk did not fill: the test proves nothing"
    );
    let error = f.error();
    assert!(
        error.contains(".png") && error.contains("the disk is full: free some space"),
        "the picture's error does not say what to do: {}",
        f.log
    );
    assert!(
        f.log.contains("dem-adapter") && f.log.contains("stopped the run"),
        "the adapter was not told why the run stopped: {}",
        f.log
    );
    assert_nothing_left(&f, &id);
    let kept = std::fs::read_to_string(f.kept.join("space_time.csv")).expect("space_time.csv");
    assert!(kept.ends_with('\n'), "space_time.csv ends in a cut row");
    println!("series kept to step {last}");
}

/// Regression: a checkpoint whose write failed on a full disk left its
/// `checkpoints/.step_<n>.partial` directory behind (the adapter's `dem.bin` and a cut
/// `fluid.bin`). Now it is removed, the two checkpoints before it are kept whole, and the
/// message says which one a resume continues from.
#[test]
fn coupled_checkpoint_on_a_filling_disk_leaves_no_partial_directory() {
    if !private_mounts_or_skip("coupled_checkpoint_on_a_filling_disk_leaves_no_partial_directory") {
        return;
    }
    let dir = Scratch::new("full-disk-checkpoint");
    let scene = coupled_box(
        &dir.0,
        "box",
        32,
        100_000,
        "series_every_steps = 100\ncheckpoint_every_steps = 200\npng = false",
    );
    let id = unique("full-disk-checkpoint");
    // A checkpoint takes about 84 KB of the tmpfs (fluid.bin 74 KB, dem.bin and the
    // manifest a page each), the scene, the rows and the held summary.json about 24 KB:
    // 230 KB hold two checkpoints, not a third.
    let f = run_on_full_disk(&dir, &scene, "230k", &id, &format!("--run-id {id}"));
    assert_kept(&f, 100, "checkpoint");
    let error = f.error();
    let failed: u64 = error
        .split("the checkpoint of step ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("the error names no failed checkpoint: {}", f.log));
    let mut kept: Vec<u64> = std::fs::read_dir(f.kept.join("checkpoints"))
        .expect("checkpoints kept")
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.strip_prefix("step_")?.parse().ok())
        .collect();
    kept.sort();
    assert_eq!(
        kept,
        [failed - 400, failed - 200],
        "not the two checkpoints before the failed one"
    );
    for step in &kept {
        for name in ["fluid.bin", "dem.bin", "manifest.json"] {
            let p = f.kept.join(format!("checkpoints/step_{step}/{name}"));
            assert!(p.is_file(), "{} missing", p.display());
        }
    }
    let newest = format!("checkpoints/step_{}", failed - 200);
    assert!(
        error.contains("partial directory")
            && error.contains("was removed")
            && error.contains(&newest)
            && error.contains("is kept"),
        "the error does not say what is left: {error}"
    );
    assert_nothing_left(&f, &id);
}

/// Runs `dem-adapter network` in the namespace, its picture on a tmpfs of 4 KB.
const NETWORK_SCRIPT: &str = r#"
set -u
mkdir -p "$DIR/disk" && mount -t tmpfs -o size=4k tmpfs "$DIR/disk" || exit 92
"$DEM" network "$SCENE" --states "$STATES" --out "$DIR/disk/network.png" > "$DIR/log" 2>&1
echo $? > "$DIR/rc"
ls -A "$DIR/disk" > "$DIR/left"
"#;

/// Regression (issue 11): a picture of `dem-adapter` on a full disk said only "cannot
/// write …: No space left on device", without the advice `lbm-service` gives for its
/// pictures; it now gives the same advice, from the same function, and leaves no file.
#[test]
fn adapter_picture_on_a_full_disk_says_what_to_do() {
    if !private_mounts_or_skip("adapter_picture_on_a_full_disk_says_what_to_do") {
        return;
    }
    let dir = Scratch::new("full-disk-picture");
    let scene = coupled_box(&dir.0, "box", 32, 100, "series_every_steps = 100");
    let states = dir.join("particles_final.csv");
    std::fs::write(
        &states,
        "id,x_m,y_m,vx_m_s,vy_m_s,omega_rad_s,radius_m,fx_n_m,fy_n_m,torque_n\n\
         0,0.016,0.016,0,0,0,0.004,0,0,0\n",
    )
    .expect("states");
    let mut sh = Command::new("unshare");
    sh.args(["-rm", "sh", "-c", NETWORK_SCRIPT])
        .env("DEM", binary("dem-adapter"))
        .env("SCENE", &scene)
        .env("STATES", &states)
        .env("DIR", &dir.0);
    let (st, text) = Proc::spawn(&mut sh)
        .wait_for(Duration::from_secs(60))
        .expect("the picture's command ends");
    let log = std::fs::read_to_string(dir.join("log")).unwrap_or_default();
    assert!(
        st.success(),
        "the namespace script failed ({st}): {text}{log}"
    );
    let rc: i32 = lines(&dir.join("rc"))[0].trim().parse().expect("exit code");
    assert_eq!(rc, 1, "{log}");
    assert!(
        log.contains("network.png")
            && log.contains("No space left on device")
            && log.contains(
                "(the disk is full: free some space on it, or give --out a path on another disk)"
            ),
        "the error does not say what to do: {log}"
    );
    let left = lines(&dir.join("left"));
    assert!(left.is_empty(), "left on the full disk: {left:?}");
}
