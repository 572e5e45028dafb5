//! The Slurm backend: the runs to do go into job arrays of at most `MaxArraySize` tasks
//! (`scontrol show config`, 1001 where it cannot be read), one script and one manifest per
//! array in `DIR/batch/slurm/`; array task K runs line K of its manifest with the same
//! `lbm-service batch task` the local pool runs. Each task asks for the run's threads as
//! CPUs, its memory and time limit, and `--signal=B:USR1@N`: N seconds before the limit
//! the script passes SIGTERM to the task, whose run checkpoints and stops, and requeues
//! the array task (`scontrol requeue`), which then resumes from that checkpoint.
//! `squeue` tells which tasks are queued or running; the state files tell the rest.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use lbm::output::atomic;
use scene::Scene;
use serde::{Deserialize, Serialize};

use super::plan::folder;
use super::progress::Progress;
use super::spec::SlurmSection;
use super::status::{self, Queue, Standing, Tally};

/// Slurm's default `MaxArraySize`: array indices run from 0 to 1000.
pub const DEFAULT_MAX_ARRAY_SIZE: usize = 1001;

/// Nanoseconds per lattice node and coupled step on one thread, the default time limit's
/// step cost: the S10 benchmark scene on one thread of the loaded development host,
/// rounded up (docs/batches.md, "The local default").
const STEP_NS_PER_NODE_THREAD: f64 = 64.0;
/// The default time limit is the estimate times this, plus [`TIME_FLOOR_MIN`].
const TIME_MARGIN: f64 = 1.5;
/// Minutes added to every default time limit: start-up, pictures, checkpoints.
const TIME_FLOOR_MIN: f64 = 5.0;
/// Default time limits are capped at a day: a run longer than its limit checkpoints and
/// requeues itself, so a cap costs a requeue, not the run.
const TIME_CAP_MIN: f64 = 24.0 * 60.0;
/// Bytes of the DEM process per particle and its own base, added to the fluid's estimate.
const DEM_BYTES_PER_PARTICLE: f64 = 2e3;
/// The DEM process's resident bytes independent of the particles, rounded up.
const DEM_BASE_BYTES: f64 = 50e6;

/// Particles assumed for a scene that loads a packing file: the largest sample's, S10.
const PACKING_PARTICLES: f64 = 5000.0;

/// Where the backend's scripts, manifests and job list live.
pub fn slurm_folder(dir: &Path) -> PathBuf {
    folder(dir).join("slurm")
}

/// A submitted array: its job id and its manifest.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Submitted {
    /// `SLURM_ARRAY_JOB_ID`.
    pub job: String,
    /// The manifest its tasks read.
    pub manifest: PathBuf,
}

fn jobs_path(dir: &Path) -> PathBuf {
    slurm_folder(dir).join("jobs.json")
}

/// The arrays submitted for the batch in `dir`, oldest first.
pub fn submitted(dir: &Path) -> Vec<Submitted> {
    std::fs::read_to_string(jobs_path(dir))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default()
}

/// The resources every task of a submission asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskResources {
    /// `--cpus-per-task`, the run's threads.
    pub cpus: usize,
    /// `--mem` in MB.
    pub memory_mb: u64,
    /// `--time` in minutes.
    pub time_minutes: u64,
}

/// The default memory (MB) of a task running `scene`: the fluid side's estimate
/// (`lbm::memory::estimate_bytes`) and the DEM process, a quarter more, rounded up to
/// 100 MB.
pub fn default_memory_mb(scene: &Scene) -> u64 {
    let particles = scene.dem.as_ref().map_or(0.0, |d| {
        let count = d
            .deposit
            .as_ref()
            .map_or(PACKING_PARTICLES, |d| d.count as f64);
        DEM_BASE_BYTES + DEM_BYTES_PER_PARTICLE * count
    });
    let bytes = (lbm::memory::estimate_bytes(scene) + particles) * 1.25;
    ((bytes / 1e8).ceil() as u64).max(1) * 100
}

/// The default time limit (minutes) of a task running `scene` on `threads` threads: its
/// steps (and a fluidization run's longest settling) times the nodes times the measured
/// step cost, with a margin, capped at a day.
pub fn default_time_minutes(scene: &Scene, threads: usize) -> u64 {
    let Some(f) = &scene.fluid else {
        return TIME_FLOOR_MIN as u64;
    };
    let dt = f.units().dt;
    let settle = scene
        .fluidization
        .as_ref()
        .map_or(0.0, |fz| fz.settle.max_duration_s / dt);
    let steps = scene.run.total_steps(dt) as f64 + settle;
    let nodes = f.nodes_x as f64 * f.nodes_y as f64;
    let minutes = steps * nodes * STEP_NS_PER_NODE_THREAD * 1e-9 / threads.max(1) as f64 / 60.0;
    (minutes * TIME_MARGIN + TIME_FLOOR_MIN)
        .min(TIME_CAP_MIN)
        .ceil() as u64
}

/// `MaxArraySize` of the cluster, from `scontrol show config`.
pub fn max_array_size() -> usize {
    Command::new("scontrol")
        .args(["show", "config"])
        .output()
        .ok()
        .and_then(|o| {
            String::from_utf8_lossy(&o.stdout).lines().find_map(|l| {
                let (k, v) = l.split_once('=')?;
                (k.trim() == "MaxArraySize")
                    .then(|| v.trim().parse().ok())
                    .flatten()
            })
        })
        .filter(|&n: &usize| n > 0)
        .unwrap_or(DEFAULT_MAX_ARRAY_SIZE)
}

/// `text` as one shell word.
fn shell_quoted(text: &str) -> String {
    format!("'{}'", text.replace('\'', "'\\''"))
}

/// The job script of one array of `count` tasks reading `manifest`.
pub fn script(
    dir: &Path,
    exe: &Path,
    manifest: &Path,
    count: usize,
    res: TaskResources,
    settings: &SlurmSection,
) -> String {
    let name = dir
        .file_name()
        .map_or("batch".into(), |n| n.to_string_lossy().into_owned());
    let stem = manifest.with_extension("");
    let mut s = String::from("#!/bin/bash\n");
    let mut opt = |o: String| s.push_str(&format!("#SBATCH {o}\n"));
    opt(format!("--job-name=chimney-{name}"));
    opt(format!(
        "--array=0-{}{}",
        count - 1,
        settings
            .max_running
            .map_or(String::new(), |m| format!("%{m}"))
    ));
    opt(format!("--cpus-per-task={}", res.cpus));
    opt(format!("--mem={}M", res.memory_mb));
    opt(format!("--time={}", res.time_minutes));
    opt(format!("--signal=B:USR1@{}", settings.signal_before_s));
    opt("--requeue".into());
    opt("--open-mode=append".into());
    opt(format!("--output={}_%a.out", stem.display()));
    for (key, v) in [
        ("partition", &settings.partition),
        ("account", &settings.account),
        ("qos", &settings.qos),
    ] {
        if let Some(v) = v {
            opt(format!("--{key}={v}"));
        }
    }
    for line in &settings.sbatch {
        opt(line.clone());
    }
    s.push_str(&format!(
        "# Array task K runs line K (from 0) of {manifest} with `lbm-service batch task`.\n\
         # USR1, {before} s before the time limit: the task's run checkpoints and stops\n\
         # (exit {interrupted}), and the task is requeued; it resumes from the checkpoint.\n",
        manifest = manifest.display(),
        before = settings.signal_before_s,
        interrupted = super::task::EXIT_INTERRUPTED,
    ));
    for m in &settings.modules {
        s.push_str(&format!("module load {m}\n"));
    }
    for line in &settings.setup {
        s.push_str(line);
        s.push('\n');
    }
    s.push_str(&format!(
        "{exe} batch task {dir} --manifest {manifest} --index \"$SLURM_ARRAY_TASK_ID\" --threads {threads} &\n\
         task=$!\n\
         requeue=0\n\
         trap 'requeue=1; kill -TERM \"$task\" 2>/dev/null' USR1\n\
         while :; do\n\
         \x20 wait \"$task\"; status=$?\n\
         \x20 kill -0 \"$task\" 2>/dev/null || break\n\
         done\n\
         if [ \"$requeue\" = 1 ] && [ \"$status\" = {interrupted} ]; then\n\
         \x20 scontrol requeue \"${{SLURM_ARRAY_JOB_ID}}_${{SLURM_ARRAY_TASK_ID}}\"\n\
         fi\n\
         exit \"$status\"\n",
        exe = shell_quoted(&exe.display().to_string()),
        dir = shell_quoted(&dir.display().to_string()),
        manifest = shell_quoted(&manifest.display().to_string()),
        threads = res.cpus,
        interrupted = super::task::EXIT_INTERRUPTED,
    ));
    s
}

/// Writes the scripts and manifests of `names` in arrays of at most `max_array` tasks
/// and submits them with `sbatch`; returns the arrays submitted.
pub fn submit(
    dir: &Path,
    names: &[String],
    res: TaskResources,
    settings: &SlurmSection,
) -> Result<Vec<Submitted>, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot locate this executable: {e}"))?;
    let folder = slurm_folder(dir);
    std::fs::create_dir_all(&folder)
        .map_err(|e| format!("cannot create {}: {e}", folder.display()))?;
    let dir = std::path::absolute(dir).map_err(|e| e.to_string())?;
    let max_array = max_array_size();
    let mut all = submitted(&dir);
    let first = all.len();
    let stamp = super::marker::now_unix_s();
    for (k, chunk) in names.chunks(max_array).enumerate() {
        let stem = folder.join(format!("array-{stamp}-{k}"));
        let manifest =
            std::path::absolute(stem.with_extension("runs")).map_err(|e| e.to_string())?;
        let script_path = stem.with_extension("sh");
        let put = |path: &Path, text: String| {
            atomic::write(path, |w| std::io::Write::write_all(w, text.as_bytes()))
                .map_err(|e| e.to_string())
        };
        put(&manifest, chunk.join("\n") + "\n")?;
        put(
            &script_path,
            script(&dir, &exe, &manifest, chunk.len(), res, settings),
        )?;
        let out = Command::new("sbatch")
            .arg("--parsable")
            .arg(&script_path)
            .output()
            .map_err(|e| {
                format!("cannot run sbatch: {e}; is this a Slurm login node (`sbatch --version`)?")
            })?;
        if !out.status.success() {
            return Err(format!(
                "sbatch {} refused the array ({}): {}",
                script_path.display(),
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
        let job = String::from_utf8_lossy(&out.stdout)
            .trim()
            .split(';')
            .next()
            .unwrap_or_default()
            .to_string();
        eprintln!(
            "submitted {} as Slurm job array {job} ({} runs)",
            script_path.display(),
            chunk.len()
        );
        all.push(Submitted { job, manifest });
        let text = serde_json::to_string_pretty(&all).map_err(|e| e.to_string())?;
        put(&jobs_path(&dir), text)?;
    }
    Ok(all.split_off(first))
}

/// The queued and running array tasks of the batch in `dir`, by run name (`squeue` for
/// the user's jobs, filtered to the batch's arrays).
pub fn queue(dir: &Path) -> Result<Queue, String> {
    let arrays = submitted(dir);
    let mut q = Queue::new();
    if arrays.is_empty() {
        return Ok(q);
    }
    let out = Command::new("squeue")
        .args(["--me", "-h", "-r", "-o", "%F|%K|%T"])
        .output()
        .map_err(|e| format!("cannot run squeue: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "squeue failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let manifests: Vec<(String, Vec<String>)> = arrays
        .iter()
        .map(|a| {
            let names = std::fs::read_to_string(&a.manifest)
                .map(|t| t.lines().map(str::to_string).collect())
                .unwrap_or_default();
            (a.job.clone(), names)
        })
        .collect();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let mut parts = line.split('|');
        let (Some(job), Some(index), Some(state)) = (parts.next(), parts.next(), parts.next())
        else {
            continue;
        };
        let Some((_, names)) = manifests.iter().find(|(j, _)| j == job.trim()) else {
            continue;
        };
        if let Some(name) = index
            .trim()
            .parse::<usize>()
            .ok()
            .and_then(|k| names.get(k))
        {
            q.insert(name.clone(), state.trim().to_string());
        }
    }
    Ok(q)
}

/// Follows the batch until none of `names` is queued or running, showing its progress.
pub fn follow(dir: &Path, names: &[String], poll: Duration) -> Result<(), String> {
    let mut progress = Progress::new(names.len());
    let mut reported: Vec<String> = Vec::new();
    loop {
        let q = queue(dir)?;
        let standings: Vec<(String, Standing)> = names
            .iter()
            .map(|n| (n.clone(), status::standing(dir, n, &q)))
            .collect();
        for (name, s) in &standings {
            if reported.contains(name) {
                continue;
            }
            match s {
                Standing::Done => progress.println(&format!("done: {name}")),
                Standing::Failed(m) => progress.println(&format!(
                    "failed: {}",
                    super::task::describe_failure(dir, name, m)
                )),
                _ => continue,
            }
            reported.push(name.clone());
        }
        let t = Tally::of(standings.iter().map(|(_, s)| s));
        progress.done = t.done;
        progress.failed = t.failed;
        progress.running = t.running;
        progress.show();
        if names.iter().all(|n| !q.contains_key(n)) {
            progress.finish();
            return Ok(());
        }
        std::thread::sleep(poll);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s10_bench() -> Scene {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/fluidization/s10_bench.toml");
        Scene::load(&path).expect("s10_bench.toml")
    }

    #[test]
    fn default_resources_follow_the_lattice_and_the_steps() {
        let s = s10_bench();
        // Fluid 284 MB (lbm::memory), DEM 60 MB, a quarter more: 430 MB, rounded up.
        assert_eq!(default_memory_mb(&s), 500);
        // 200 steps × 1.11e6 nodes × 64 ns = 14 s on one thread: the floor dominates.
        assert_eq!(default_time_minutes(&s, 1), 6);
        let mut long = s.clone();
        long.run.steps = Some(1_000_000);
        assert_eq!(default_time_minutes(&long, 1), TIME_CAP_MIN as u64);
        assert!(default_time_minutes(&long, 8) < TIME_CAP_MIN as u64);
    }

    #[test]
    fn the_script_passes_the_settings_through_and_requeues_on_usr1() {
        let settings = SlurmSection {
            partition: Some("compute".into()),
            account: Some("geomech".into()),
            qos: None,
            max_running: Some(4),
            signal_before_s: 300,
            modules: vec!["gcc/12".into()],
            sbatch: vec!["--constraint=avx2".into()],
            setup: vec!["ulimit -c 0".into()],
        };
        let res = TaskResources {
            cpus: 2,
            memory_mb: 500,
            time_minutes: 90,
        };
        let text = script(
            Path::new("/data/b it's"),
            Path::new("/opt/lbm-service"),
            Path::new("/data/b/batch/slurm/array-1-0.runs"),
            10,
            res,
            &settings,
        );
        for line in [
            "#SBATCH --array=0-9%4\n",
            "#SBATCH --cpus-per-task=2\n",
            "#SBATCH --mem=500M\n",
            "#SBATCH --time=90\n",
            "#SBATCH --signal=B:USR1@300\n",
            "#SBATCH --requeue\n",
            "#SBATCH --partition=compute\n",
            "#SBATCH --account=geomech\n",
            "#SBATCH --constraint=avx2\n",
            "#SBATCH --output=/data/b/batch/slurm/array-1-0_%a.out\n",
            "module load gcc/12\nulimit -c 0\n",
            "'/opt/lbm-service' batch task '/data/b it'\\''s' --manifest",
            "--index \"$SLURM_ARRAY_TASK_ID\" --threads 2 &",
            "scontrol requeue \"${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}\"",
        ] {
            assert!(text.contains(line), "{line:?} not in\n{text}");
        }
        assert!(!text.contains("--qos"), "{text}");
    }
}
