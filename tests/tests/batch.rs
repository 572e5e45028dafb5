//! `lbm-service batch` with the real processes, on tiny coupled runs of
//! `scenarios/channel/fixed_disk.toml` (80 × 41 nodes, one fixed disk), one thread each:
//!
//! - the local pool: a run that fails on purpose (a Mach limit its flow exceeds) is
//!   reported with its exit status, summary status and log; a batch stopped by SIGTERM
//!   resumes its interrupted run from its checkpoint at the next submission;
//!   `--retry-failed` reruns the failed run alone; `batch status` and `batch collect`;
//!   an invalid spec is refused by name before anything runs;
//! - a real single-node Slurm (`slurm_cluster`, started and stopped by the test): the same
//!   batch as job arrays, the long run signalled as a job's time limit signals it
//!   (`scancel --signal=USR1 --batch`, what `--signal=B:USR1@N` sends) so that it
//!   checkpoints, requeues and resumes; the batch split into two arrays by the cluster's
//!   `MaxArraySize` of 2; the failure's exit code in the job completion log;
//!   a resubmission that reruns only the failed run; every result equal bit for bit to the
//!   local backend's. Skipped, with the reason printed, where Slurm is not installed
//!   (`.ci/run` installs it). The scheduler's own time-limit signal is the ignored test.
//!
//! Every test has its own directories and cluster, and ends what it starts.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant, SystemTime};

use chimney_tests::slurm::{unavailable, Cluster};
use chimney_tests::{binary, run_within, workspace, Proc, Scratch};

/// The files of a run that must come out byte for byte the same on both backends.
const SAME: [&str; 3] = ["series.csv", "particles_final.csv", "fluid_final.vti"];

/// A batch of three runs: `ok` (300 steps), `fails` (a Mach limit of 1e-6: the guards stop
/// it at step 50, exit 1, summary status `diverged`) and `long` (`long_steps`, a
/// checkpoint every 500).
fn spec(dir: &Scratch, long_steps: u64, extra: &str) -> PathBuf {
    let scene = workspace().join("scenarios/channel/fixed_disk.toml");
    let quiet = "\"output.vtk_every_steps\" = 0, \"output.png\" = false";
    let text = format!(
        r#"{extra}
[resources]
threads = 1

[[run]]
name = "ok"
scene = {scene:?}
set = {{ "run.steps" = 300, {quiet} }}

[[run]]
name = "fails"
scene = {scene:?}
set = {{ "run.steps" = 300, "fluid.guards.max_mach" = 1e-6, {quiet} }}

[[run]]
name = "long"
scene = {scene:?}
set = {{ "run.steps" = {long_steps}, "output.checkpoint_every_steps" = 500, {quiet} }}
"#,
        scene = scene.display().to_string()
    );
    let path = dir.join("batch.toml");
    std::fs::write(&path, text).expect("spec");
    path
}

fn batch(spec: &Path, out: &Path) -> Command {
    let mut c = Command::new(binary("lbm-service"));
    c.arg("batch").arg(spec).arg("--out").arg(out);
    c
}

/// A run's state file as JSON.
fn state(out: &Path, name: &str) -> serde_json::Value {
    let p = out.join("batch/state").join(format!("{name}.json"));
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).expect("state JSON")
}

fn modified(p: &Path) -> SystemTime {
    std::fs::metadata(p)
        .and_then(|m| m.modified())
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Waits until the run in `dir` has a complete checkpoint.
fn wait_for_checkpoint(dir: &Path, limit: Duration) {
    let t = Instant::now();
    while t.elapsed() < limit {
        let found = std::fs::read_dir(dir.join("checkpoints")).is_ok_and(|d| {
            d.filter_map(Result::ok)
                .any(|e| e.path().join("manifest.json").is_file())
        });
        if found {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("no checkpoint in {} within {limit:?}", dir.display());
}

/// The failure of `fails` as both backends report it.
fn assert_failure_reported(out: &Path, said: &str) {
    let s = state(out, "fails");
    assert_eq!(s["state"], "failed", "{s}");
    assert_eq!(s["exit_code"], 1, "{s}");
    assert_eq!(s["summary_status"], "diverged", "{s}");
    let log = out.join("batch/logs/fails.log");
    assert!(
        std::fs::read_to_string(&log).is_ok_and(|t| t.contains("Mach number")),
        "the log {} holds the run's error",
        log.display()
    );
    assert!(
        said.contains("failed: fails: exit status 1, summary status diverged, log"),
        "{said}"
    );
    assert!(said.contains("rerun them with --retry-failed"), "{said}");
}

#[test]
fn local_pool_reports_failures_resumes_interrupted_runs_and_retries_failed_ones() {
    let dir = Scratch::new("batch-local");
    let spec = spec(&dir, 10_000, "");
    let out = dir.join("out");
    // Stopped by SIGTERM once the long run has a checkpoint.
    let mut first = Proc::spawn(&mut batch(&spec, &out));
    wait_for_checkpoint(&out.join("long"), Duration::from_secs(60));
    let st = Command::new("kill")
        .args(["-TERM", &first.pid().to_string()])
        .status()
        .expect("kill");
    assert!(st.success());
    let (status, said) = first
        .wait_for(Duration::from_secs(60))
        .expect("the stopped batch ends");
    assert!(!status.success(), "{said}");
    assert!(said.contains("stopped by a signal"), "{said}");
    assert_eq!(state(&out, "long")["state"], "interrupted");
    let (_, table) = run_within(
        Command::new(binary("lbm-service"))
            .args(["batch", "status"])
            .arg(&out),
        Duration::from_secs(10),
    );
    assert!(table.contains("resumes from its checkpoint"), "{table}");

    // Submitted again: the long run resumes; the failed one is reported, not rerun.
    let (status, said) = run_within(&mut batch(&spec, &out), Duration::from_secs(120));
    assert!(!status.success(), "{said}");
    assert_failure_reported(&out, &said);
    let long = state(&out, "long");
    assert_eq!(
        (long["state"].clone(), long["attempts"].clone()),
        ("done".into(), 2.into())
    );
    let summary = std::fs::read_to_string(out.join("long/summary.json")).expect("summary");
    assert!(summary.contains("\"resumed_from_steps\""), "{summary}");
    assert_eq!(state(&out, "ok")["state"], "done");

    // --retry-failed: the failed run alone runs again.
    let ok_summary = modified(&out.join("ok/summary.json"));
    let (_, said) = run_within(
        batch(&spec, &out).arg("--retry-failed"),
        Duration::from_secs(60),
    );
    assert!(said.contains("1 to run"), "{said}");
    assert_eq!(state(&out, "fails")["attempts"], 2);
    assert_eq!(state(&out, "ok")["attempts"], 1);
    assert_eq!(modified(&out.join("ok/summary.json")), ok_summary);

    let (status, said) = run_within(
        Command::new(binary("lbm-service"))
            .args(["batch", "collect"])
            .arg(&out),
        Duration::from_secs(10),
    );
    assert!(status.success(), "{said}");
    let csv = std::fs::read_to_string(out.join("batch.csv")).expect("batch.csv");
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("name,batch_status,"), "{}", lines[0]);
    assert!(lines[0].contains(",status,"), "{}", lines[0]);
    assert!(
        lines[1].starts_with("ok,done,") && lines[1].contains(",completed,"),
        "{csv}"
    );
    assert!(
        lines[2].starts_with("fails,failed,") && lines[2].contains(",diverged,"),
        "{csv}"
    );
    assert!(lines[3].starts_with("long,done,"), "{csv}");
}

#[test]
fn an_invalid_spec_is_refused_by_name_before_anything_runs() {
    let dir = Scratch::new("batch-spec");
    let scene = workspace().join("scenarios/channel/fixed_disk.toml");
    for (text, said) in [
        (
            format!("[[run]]\nname = \"a\"\nscene = {:?}\nset = {{ \"run.stepz\" = 3 }}\n", scene.display().to_string()),
            "run `a`",
        ),
        ("[[run]]\nname = \"a\"\nscene = \"missing.toml\"\n".into(), "cannot read scene file"),
        ("[[run]]\nname = \"a/b\"\nscene = \"x.toml\"\n".into(), "run name `a/b`"),
        (
            "[[sweep]]\nname = \"s\"\nfluidize = { sample = \"S10\", params = \"A\", velocity = { from = 0.2, to = 0.1, step = 0.02 } }\n".into(),
            "must not exceed",
        ),
    ] {
        let path = dir.join("bad.toml");
        std::fs::write(&path, &text).expect("spec");
        let out = dir.join("out");
        let (status, output) = run_within(&mut batch(&path, &out), Duration::from_secs(20));
        assert!(!status.success(), "{text}");
        assert!(output.contains(said) && !output.contains("panicked"), "{text}\n→ {output}");
        assert!(!out.exists(), "{text}: nothing is written");
    }
}

/// Runs the batch of [`spec`] on the local pool into `dir/local`.
fn local_reference(dir: &Scratch, spec: &Path) -> PathBuf {
    let out = dir.join("local");
    let (status, said) = run_within(&mut batch(spec, &out), Duration::from_secs(120));
    assert!(!status.success(), "the failing run fails the batch: {said}");
    assert_eq!(state(&out, "long")["state"], "done", "{said}");
    out
}

/// The latest array submitted for the batch in `out`: its job id and its manifest's text.
fn latest_array(out: &Path) -> (String, String) {
    let jobs: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("batch/slurm/jobs.json")).expect("jobs.json"),
    )
    .expect("jobs JSON");
    let last = jobs.as_array().and_then(|a| a.last()).expect("an array");
    let manifest = std::fs::read_to_string(last["manifest"].as_str().expect("manifest"))
        .expect("manifest file");
    (last["job"].as_str().expect("job id").to_string(), manifest)
}

/// How many arrays were submitted for the batch in `out`.
fn arrays(out: &Path) -> usize {
    let text = std::fs::read_to_string(out.join("batch/slurm/jobs.json")).expect("jobs.json");
    let jobs: serde_json::Value = serde_json::from_str(&text).expect("jobs JSON");
    jobs.as_array().map_or(0, Vec::len)
}

/// The latest array's manifest.
fn latest_manifest(out: &Path) -> String {
    latest_array(out).1
}

/// The array task (`JOB_INDEX`) that runs `name` in the latest array of the batch in `out`.
fn array_task(out: &Path, name: &str) -> String {
    let (job, manifest) = latest_array(out);
    let index = manifest
        .lines()
        .position(|l| l == name)
        .expect("the run in the manifest");
    format!("{job}_{index}")
}

/// Checks that every run done on both backends has the same files, bit for bit.
fn assert_same_results(local: &Path, slurm: &Path) {
    for run in ["ok", "long"] {
        for f in SAME {
            let (a, b) = (local.join(run).join(f), slurm.join(run).join(f));
            let same = std::fs::read(&a).expect("local file") == std::fs::read(&b).expect("file");
            assert!(same, "{} and {} differ", a.display(), b.display());
        }
    }
}

#[test]
fn slurm_cluster_runs_requeues_and_reruns_failures_with_the_local_results() {
    if let Some(why) = unavailable() {
        println!(
            "SKIPPED slurm_cluster_runs_requeues_and_reruns_failures_with_the_local_results: {why}"
        );
        return;
    }
    let t = Instant::now();
    let dir = Scratch::new("batch-slurm");
    let spec = spec(&dir, 10_000, "");
    let local = local_reference(&dir, &spec);
    let local_s = t.elapsed();
    let cluster = Cluster::start();
    let out = dir.join("slurm");

    // The long run is signalled as its time limit would, once it has a checkpoint.
    let t_slurm = Instant::now();
    let mut cmd = cluster.with_conf(batch(&spec, &out));
    let mut follow = Proc::spawn(cmd.args(["--backend", "slurm"]));
    wait_for_checkpoint(&out.join("long"), Duration::from_secs(60));
    let task = array_task(&out, "long");
    let st = cluster
        .command("scancel")
        .args(["--signal=USR1", "--batch", &task])
        .status()
        .expect("scancel");
    assert!(st.success(), "scancel --signal=USR1 --batch {task}");
    let (status, said) = follow
        .wait_for(Duration::from_secs(120))
        .expect("the followed batch ends within 2 minutes");
    let slurm_s = t_slurm.elapsed();
    assert!(!status.success(), "{said}");
    assert_failure_reported(&out, &said);
    let long = state(&out, "long");
    assert_eq!(long["state"], "done", "{long}");
    assert_eq!(
        long["attempts"], 2,
        "the long run was requeued once: {long}"
    );
    let log = std::fs::read_to_string(out.join("batch/logs/long.log")).expect("log");
    assert!(
        log.contains("Interrupted after") && log.contains("resuming"),
        "{log}"
    );
    let jobs = cluster.completions();
    assert!(
        jobs.lines()
            .any(|l| l.contains("JobState=FAILED") && l.contains("ExitCode=1:0")),
        "the failing task's exit code in the completion log:\n{jobs}"
    );
    assert_same_results(&local, &out);
    assert_eq!(
        arrays(&out),
        2,
        "three runs split by MaxArraySize=2: {said}"
    );

    // Resubmitted with --retry-failed: one array of the failed run alone.
    let before = modified(&out.join("long/summary.json"));
    let t_retry = Instant::now();
    let (status, said) = run_within(
        cluster
            .with_conf(batch(&spec, &out))
            .args(["--backend", "slurm", "--retry-failed"]),
        Duration::from_secs(60),
    );
    let retry_s = t_retry.elapsed();
    assert!(!status.success(), "{said}");
    assert!(said.contains("(1 runs)"), "{said}");
    assert_eq!(
        latest_manifest(&out),
        "fails\n",
        "the retry's array holds the failed run alone"
    );
    assert_eq!(state(&out, "fails")["attempts"], 2);
    assert_eq!(state(&out, "ok")["attempts"], 1);
    assert_eq!(modified(&out.join("long/summary.json")), before);
    let (_, table) = run_within(
        cluster
            .with_conf(Command::new(binary("lbm-service")))
            .args(["batch", "status"])
            .arg(&out),
        Duration::from_secs(10),
    );
    assert!(
        table.contains("2 done, 0 running, 1 failed, 0 pending"),
        "{table}"
    );
    println!(
        "timings: local batch {:.1} s, cluster start {:.1} s, Slurm batch with requeue {:.1} s, \
         retry {:.1} s",
        local_s.as_secs_f64(),
        cluster.started_in.as_secs_f64(),
        slurm_s.as_secs_f64(),
        retry_s.as_secs_f64()
    );
}

/// The scheduler's own warning: a job of a one-minute limit with `signal_before_s = 50`
/// gets USR1 at slurmctld's next time-limit pass (every 30 s), checkpoints, requeues and
/// completes in its second attempt, equal to the local run. About 1.5 minutes; run with
/// `cargo test --release -p chimney-tests --test batch -- --ignored`.
#[test]
#[ignore]
fn slurm_time_limit_signal_requeues_a_run_from_its_checkpoint() {
    if let Some(why) = unavailable() {
        println!("SKIPPED slurm_time_limit_signal_requeues_a_run_from_its_checkpoint: {why}");
        return;
    }
    let dir = Scratch::new("batch-limit");
    let spec = spec(&dir, 150_000, "[slurm]\nsignal_before_s = 50\n");
    let text = std::fs::read_to_string(&spec).expect("spec");
    let text = text.replace("threads = 1", "threads = 1\ntime_minutes = 1");
    std::fs::write(&spec, text).expect("spec");
    let local = local_reference(&dir, &spec);
    let cluster = Cluster::start();
    let out = dir.join("slurm");
    let t = Instant::now();
    let (_, said) = run_within(
        cluster
            .with_conf(batch(&spec, &out))
            .args(["--backend", "slurm"]),
        Duration::from_secs(240),
    );
    let long = state(&out, "long");
    assert_eq!(long["state"], "done", "{said}");
    assert!(long["attempts"].as_u64() >= Some(2), "{long}");
    assert_same_results(&local, &out);
    println!(
        "Slurm batch with the time-limit requeue: {:.1} s",
        t.elapsed().as_secs_f64()
    );
}
