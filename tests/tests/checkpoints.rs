//! Checkpoint and restart of a coupled fluidization run, with the real processes: a run
//! stopped by SIGINT, or by a SIGKILL of the service, and resumed with `lbm-service resume`
//! ends with files byte-identical to an uninterrupted run; a checkpoint of another scene
//! is refused; the last two checkpoints are kept. The scene is
//! `scenarios/fluidization/mini_chimney.toml` (150 grains, 250 × 160 nodes, 0.05 s of
//! injection). Every test uses its own run ids and directory and ends what it starts.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use chimney_tests::{binary, run_within, unique, workspace, Proc, Scratch};
use protocol::transport::ipc::{leftover_nodes, leftover_services};
use protocol::transport::RunId;

/// The files of a run that must come out byte for byte the same.
const SAME: [&str; 4] = [
    "particles_final.csv",
    "space_time.csv",
    "series.csv",
    "fluidized_height.csv",
];

/// The fluidization fields of `summary.json`.
const FLUIDIZATION_KEYS: [&str; 13] = [
    "\"regime\"",
    "\"h0_m\"",
    "\"t0_s\"",
    "\"v0_m_s\"",
    "\"fluidized_height_m\"",
    "\"bulk_void_fraction\"",
    "\"settle_time_s\"",
    "\"settled\"",
    "\"settle_displacement_fraction\"",
    "\"injection_time_s\"",
    "\"stop_reason\"",
    "\"samples\"",
    "\"steps\"",
];

/// The mini chimney scene in `dir`, its packing path made absolute, with `extra` lines
/// appended to its `[output]` table (the last one).
fn scene(dir: &Scratch, name: &str, extra: &str) -> PathBuf {
    let ws = workspace();
    let text = std::fs::read_to_string(ws.join("scenarios/fluidization/mini_chimney.toml"))
        .expect("mini_chimney.toml");
    let packing = ws.join("scenarios/packings/mini.txt");
    let packing = packing.canonicalize().expect("mini.txt");
    let text = text.replace(
        "\"../packings/mini.txt\"",
        &format!("{:?}", packing.display().to_string()),
    );
    let path = dir.join(&format!("{name}.toml"));
    std::fs::write(&path, format!("{text}{extra}\n")).expect("scene");
    path
}

fn run_cmd(scene: &Path, out: &Path, run_id: &str) -> Command {
    let mut c = Command::new(binary("lbm-service"));
    c.arg("run").arg(scene).arg("--out").arg(out).args([
        "--quiet",
        "--threads",
        "1",
        "--run-id",
        run_id,
    ]);
    c
}

fn resume_cmd(out: &Path) -> Command {
    let mut c = Command::new(binary("lbm-service"));
    c.arg("resume").arg(out).args(["--quiet", "--threads", "1"]);
    c
}

/// Runs `scene` into `out` until its checkpoint at step 1000 is complete, then kills the
/// service (SIGKILL); returns `out`.
fn killed_after_a_checkpoint(scene: &Path, out: &Path, tag: &str) -> PathBuf {
    let mut svc = Proc::spawn(&mut run_cmd(scene, out, &unique(tag)));
    let first = out.join("checkpoints/step_1000/manifest.json");
    let t = Instant::now();
    while !first.is_file() {
        assert!(t.elapsed() < Duration::from_secs(60), "no checkpoint");
        if let Some((st, text)) = svc.wait_for(Duration::from_millis(20)) {
            panic!("the run ended before the kill ({st}): {text}");
        }
    }
    svc.kill();
    let _ = svc.wait_for(Duration::from_secs(5));
    out.to_path_buf()
}

/// Runs `scene` to its end in `out`.
fn complete_run(scene: &Path, out: &Path) {
    let (st, text) = run_within(
        &mut run_cmd(scene, out, &unique("ckref")),
        Duration::from_secs(120),
    );
    assert!(st.success(), "{text}");
}

/// Waits until `out/space_time.csv.partial` (flushed after every sample) has at least
/// `lines` lines.
fn wait_for_rows(out: &Path, lines: usize, proc: &mut Proc) {
    let t = Instant::now();
    loop {
        let n = std::fs::read_to_string(out.join("space_time.csv.partial"))
            .map(|s| s.lines().count())
            .unwrap_or(0);
        if n >= lines {
            return;
        }
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "the run wrote {n} rows in 60 s"
        );
        if let Some((st, text)) = proc.wait_for(Duration::from_millis(20)) {
            panic!("the run ended before it could be interrupted ({st}): {text}");
        }
    }
}

fn fluidization_lines(out: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
    text.lines()
        .filter(|l| {
            FLUIDIZATION_KEYS
                .iter()
                .any(|k| l.trim_start().starts_with(k))
        })
        .map(str::to_string)
        .collect()
}

fn assert_identical(reference: &Path, resumed: &Path) {
    for f in SAME {
        let a = std::fs::read(reference.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        let b = std::fs::read(resumed.join(f)).unwrap_or_else(|e| panic!("resumed {f}: {e}"));
        assert!(
            a == b,
            "{f} differs between the uninterrupted and the resumed run"
        );
    }
    let (a, b) = (fluidization_lines(reference), fluidization_lines(resumed));
    assert!(
        a.len() >= 10,
        "summary lacks the fluidization fields: {a:?}"
    );
    assert_eq!(a, b, "summary.json's fluidization fields differ");
    let summary = std::fs::read_to_string(resumed.join("summary.json")).expect("summary");
    assert!(summary.contains("\"resumed_from_steps\""), "{summary}");
    assert!(summary.contains("\"status\": \"completed\""), "{summary}");
}

/// The pid of the DEM adapter serving run `run_id`, from /proc.
fn adapter_pid(run_id: &str) -> Option<u32> {
    std::fs::read_dir("/proc")
        .ok()?
        .filter_map(Result::ok)
        .find_map(|e| {
            let pid: u32 = e.file_name().to_str()?.parse().ok()?;
            let cmd = std::fs::read(e.path().join("cmdline")).ok()?;
            let cmd = String::from_utf8_lossy(&cmd);
            (cmd.contains("dem-adapter") && cmd.contains(run_id)).then_some(pid)
        })
}

/// Whether process `pid` has ended (gone, or a zombie nobody reaped yet).
fn ended(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => true,
        Ok(stat) => stat
            .rsplit(')')
            .next()
            .is_some_and(|rest| rest.trim_start().starts_with('Z')),
    }
}

/// SIGINT to the service mid-run: it finishes the step, writes a checkpoint and stops;
/// `lbm-service resume` continues from it, and the final particles, the space–time
/// diagram, the series and the summary's fluidization fields are byte-identical to an
/// uninterrupted run's.
#[test]
fn run_interrupted_by_sigint_and_resumed_is_bit_identical() {
    let dir = Scratch::new("ck-sigint");
    interrupted_and_resumed("ck-sigint", &dir, &scene(&dir, "mini", ""));
}

/// The same with the populations stored in f32 (`fluid.precision = "f32"`): a checkpoint
/// keeps the stored values exactly.
#[test]
fn f32_run_interrupted_by_sigint_and_resumed_is_bit_identical() {
    let dir = Scratch::new("ck-sigint-f32");
    let s = scene(&dir, "mini", "");
    add_to_table(&s, "fluid", "precision = \"f32\"");
    interrupted_and_resumed("ck-sigint-f32", &dir, &s);
}

/// The same with the interpolated coupling (`[coupling] method = "bouzidi"`): the
/// checkpoint keeps the disks the grains' nodes and links were computed for, so the
/// resumed run covers and uncovers the same nodes as the uninterrupted one.
#[test]
fn bouzidi_run_interrupted_by_sigint_and_resumed_is_bit_identical() {
    let dir = Scratch::new("ck-sigint-ibb");
    let s = scene(&dir, "mini", "");
    add_to_table(&s, "coupling", "method = \"bouzidi\"");
    interrupted_and_resumed("ck-sigint-ibb", &dir, &s);
}

/// Adds `line` at the top of table `[table]` of the scene file `s`.
fn add_to_table(s: &Path, table: &str, line: &str) {
    let text = std::fs::read_to_string(s).expect("scene");
    let header = format!("\n[{table}]\n");
    assert!(text.contains(&header), "the scene has a [{table}] table");
    let text = text.replacen(&header, &format!("{header}{line}\n"), 1);
    std::fs::write(s, text).expect("scene");
}

fn interrupted_and_resumed(name: &str, dir: &Scratch, s: &Path) {
    let reference = dir.join("reference");
    complete_run(s, &reference);
    let out = dir.join("interrupted");
    let id = unique(name);
    let mut svc = Proc::spawn(&mut run_cmd(s, &out, &id));
    wait_for_rows(&out, 5, &mut svc);
    svc.interrupt();
    let (_, text) = svc
        .wait_for(Duration::from_secs(20))
        .expect("service stops on SIGINT");
    let summary = std::fs::read_to_string(out.join("summary.json")).expect("summary");
    assert!(summary.contains("\"status\": \"interrupted\""), "{text}");
    let checkpoint = summary
        .lines()
        .find(|l| l.contains("\"last_checkpoint\""))
        .unwrap_or_else(|| panic!("no checkpoint at the interrupt: {summary}"))
        .to_string();
    println!("interrupted: {checkpoint}");
    let first = summary_json(&out);
    let (st, text) = run_within(&mut resume_cmd(&out), Duration::from_secs(120));
    assert!(st.success(), "{text}");
    assert_identical(&reference, &out);
    // `wall_time_s` adds the first part's wall time up to its checkpoint to the second
    // part's; `mlups` is the second part's, over its own steps.
    let last = summary_json(&out);
    let num = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    let axis = |i: usize| last["nodes"][i].as_f64().unwrap_or(f64::NAN);
    let nodes = axis(0) * axis(1);
    let part_wall =
        nodes * (num(&last, "steps") - num(&first, "steps")) / num(&last, "mlups") / 1e6;
    let before = num(&last, "wall_time_s") - part_wall;
    let first_wall = num(&first, "wall_time_s");
    assert!(
        before > 0.0 && before <= first_wall * (1.0 + 1e-9),
        "the resumed run's wall time does not add the first part's ({first_wall} s, to its \
         checkpoint {before} s): {last:#}"
    );
}

fn summary_json(out: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary.json parses")
}

/// `output.checkpoint_every_steps`, and a SIGKILL of the service after its second
/// checkpoint: the adapter notices the dead peer and exits, no shared memory of the run
/// is left, and the resumed run (which first drops the rows the killed run wrote after its
/// last checkpoint) ends byte-identical to an uninterrupted one.
#[test]
fn run_killed_after_two_checkpoints_and_resumed_is_bit_identical() {
    let dir = Scratch::new("ck-kill");
    let s = scene(&dir, "mini", "checkpoint_every_steps = 1000");
    let reference = dir.join("reference");
    complete_run(&s, &reference);
    let out = dir.join("killed");
    let id = unique("ck-kill");
    let mut svc = Proc::spawn(&mut run_cmd(&s, &out, &id));
    let second = out.join("checkpoints/step_2000/manifest.json");
    let t = Instant::now();
    while !second.is_file() {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "no second checkpoint"
        );
        if let Some((st, text)) = svc.wait_for(Duration::from_millis(20)) {
            panic!("the run ended before the kill ({st}): {text}");
        }
    }
    let adapter = adapter_pid(&id).expect("the adapter's pid");
    // Let the killed run write rows past its last checkpoint.
    std::thread::sleep(Duration::from_millis(300));
    svc.kill();
    let _ = svc.wait_for(Duration::from_secs(5));
    let t = Instant::now();
    while !ended(adapter) {
        if t.elapsed() > Duration::from_secs(10) {
            let _ = Command::new("kill")
                .args(["-KILL", &adapter.to_string()])
                .status();
            panic!("the DEM adapter still runs 10 s after the service was killed");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let run = RunId::new(&id).expect("run id");
    assert!(leftover_services(&run).expect("services").is_empty());
    assert!(leftover_nodes(&run).expect("nodes").is_empty());
    let (st, text) = run_within(&mut resume_cmd(&out), Duration::from_secs(120));
    assert!(st.success(), "{text}");
    assert!(
        text.contains("step_2000") || text.contains("step_3000"),
        "{text}"
    );
    assert_identical(&reference, &out);
}

/// A checkpoint is refused, saying what differs and what to do, when the run directory's
/// scene was edited, and when the newest checkpoint directory is incomplete.
#[test]
fn checkpoint_of_another_scene_is_refused() {
    let dir = Scratch::new("ck-refuse");
    let s = scene(&dir, "mini", "checkpoint_every_steps = 500");
    let out = killed_after_a_checkpoint(&s, &dir.join("run"), "ck-refuse");
    let scene_file = out.join("scene.toml");
    let original = std::fs::read_to_string(&scene_file).expect("scene.toml");
    std::fs::write(
        &scene_file,
        original.replace("duration_s = 0.05", "duration_s = 0.06"),
    )
    .expect("edit");
    assert_ne!(
        std::fs::read_to_string(&scene_file).expect("read"),
        original
    );
    let (st, text) = run_within(&mut resume_cmd(&out), Duration::from_secs(30));
    assert!(
        !st.success(),
        "resumed a checkpoint of another scene: {text}"
    );
    assert!(
        text.contains("changed since checkpoint") && text.contains("restore the scene file"),
        "{text}"
    );
    // Scene restored, newest checkpoint without its manifest: refused as incomplete.
    std::fs::write(&scene_file, &original).expect("restore");
    let newest = std::fs::read_dir(out.join("checkpoints"))
        .expect("checkpoints")
        .filter_map(Result::ok)
        .filter_map(|e| {
            let n: u64 = e
                .file_name()
                .to_str()?
                .strip_prefix("step_")?
                .parse()
                .ok()?;
            Some((n, e.path()))
        })
        .max()
        .expect("a checkpoint");
    std::fs::remove_file(newest.1.join("manifest.json")).expect("rm manifest");
    let (st, text) = run_within(&mut resume_cmd(&out), Duration::from_secs(30));
    assert!(!st.success(), "{text}");
    assert!(
        text.contains("incomplete") && text.contains("remove it"),
        "{text}"
    );
}

/// A run with `checkpoint_every_steps` keeps its newest two checkpoints (the last of
/// them the end of the run), no older one and no partial directory.
#[test]
fn the_last_two_checkpoints_are_kept() {
    let dir = Scratch::new("ck-keep");
    let s = scene(&dir, "mini", "checkpoint_every_steps = 1000");
    let out = dir.join("run");
    complete_run(&s, &out);
    let mut names: Vec<String> = std::fs::read_dir(out.join("checkpoints"))
        .expect("checkpoints")
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let steps: u64 = std::fs::read_to_string(out.join("summary.json"))
        .expect("summary")
        .lines()
        .find_map(|l| {
            l.trim()
                .strip_prefix("\"steps\": ")?
                .trim_end_matches(',')
                .parse()
                .ok()
        })
        .expect("steps");
    let last_full = steps / 1000 * 1000;
    let mut expected = vec![format!("step_{last_full}"), format!("step_{steps}")];
    expected.sort();
    assert_eq!(names, expected);
    for n in &names {
        for f in ["fluid.bin", "dem.bin", "manifest.json"] {
            assert!(out.join("checkpoints").join(n).join(f).is_file(), "{n}/{f}");
        }
    }
    // The final checkpoint is of the run's end: nothing to resume.
    let (st, text) = run_within(&mut resume_cmd(&out), Duration::from_secs(30));
    assert!(
        !st.success() && text.contains("nothing to resume"),
        "{text}"
    );
}

/// A checkpoint of an older coupling protocol version whose checkpoint files are unchanged
/// (version 2) resumes; one older still (version 1) is refused, naming the versions.
#[test]
fn checkpoint_of_an_older_protocol_resumes_where_its_files_are_unchanged() {
    let dir = Scratch::new("ck-version");
    let s = scene(&dir, "mini", "checkpoint_every_steps = 500");
    let out = killed_after_a_checkpoint(&s, &dir.join("run"), "ck-version");
    let manifests: Vec<PathBuf> = std::fs::read_dir(out.join("checkpoints"))
        .expect("checkpoints")
        .filter_map(Result::ok)
        .map(|e| e.path().join("manifest.json"))
        .filter(|m| m.is_file())
        .collect();
    let set_version = |v: u32| {
        for m in &manifests {
            let text = std::fs::read_to_string(m).expect("manifest");
            let edited: String = text
                .lines()
                .map(|l| {
                    if l.trim_start().starts_with("\"protocol_version\"") {
                        format!("  \"protocol_version\": {v},")
                    } else {
                        l.to_string()
                    }
                })
                .collect::<Vec<_>>()
                .join("\n");
            assert_ne!(
                edited,
                text.trim_end(),
                "no protocol_version in {}",
                m.display()
            );
            std::fs::write(m, edited).expect("edit manifest");
        }
    };
    set_version(1);
    let (st, text) = run_within(&mut resume_cmd(&out), Duration::from_secs(30));
    assert!(!st.success(), "resumed a version 1 checkpoint: {text}");
    assert!(
        text.contains("protocol version 1") && text.contains("versions 2 to"),
        "{text}"
    );
    set_version(2);
    let (st, text) = run_within(&mut resume_cmd(&out), Duration::from_secs(120));
    assert!(
        st.success(),
        "a version 2 checkpoint was not resumed: {text}"
    );
}
