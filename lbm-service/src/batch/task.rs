//! One run of a batch, as both backends execute it: `lbm-service batch task DIR --run NAME`
//! (the local pool) or `--manifest FILE --index K` (a Slurm array task). It runs
//! `lbm-service run DIR/NAME/scene.toml --out DIR/NAME`, or `lbm-service resume DIR/NAME`
//! where the run has a checkpoint and did not fail, as a child of this same executable
//! with its output appended to the run's log, passes SIGINT and SIGTERM on to it (the run
//! then finishes its step, checkpoints and stops), and records how it ended
//! ([`super::marker`]).
//!
//! Exit status: 0 when the run is done; [`EXIT_INTERRUPTED`] when a signal stopped it (it
//! resumes at the next submission); otherwise the run's own non-zero exit code, 128 + the
//! signal that killed it, or 1 for a run that exited normally with a summary status of
//! `diverged` or `failed`.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, SystemTime};

use super::marker::{self, Marker, State};

/// Exit status of a task whose run a signal stopped after a checkpoint (`EX_TEMPFAIL`).
pub const EXIT_INTERRUPTED: i32 = 75;

/// How often the task looks at its child and at the signal flag.
const POLL: Duration = Duration::from_millis(50);

/// The name of the run at line `index` (from 0) of a manifest, one name per line.
pub fn name_in_manifest(manifest: &Path, index: usize) -> Result<String, String> {
    let text = std::fs::read_to_string(manifest)
        .map_err(|e| format!("cannot read the manifest {}: {e}", manifest.display()))?;
    text.lines().nth(index).map(str::to_string).ok_or_else(|| {
        format!(
            "the manifest {} has {} runs, no index {index}",
            manifest.display(),
            text.lines().count()
        )
    })
}

/// Whether the run in `run_dir` has a checkpoint to resume from.
pub fn has_checkpoint(run_dir: &Path) -> bool {
    std::fs::read_dir(run_dir.join(protocol::checkpoint::FOLDER))
        .map(|d| {
            d.filter_map(Result::ok)
                .any(|e| e.path().join("manifest.json").is_file())
        })
        .unwrap_or(false)
}

/// The arguments of the run's command: a resume where the run kept a checkpoint and its
/// last attempt did not fail, a fresh run otherwise (replacing what an earlier attempt
/// left; the scene was written by the batch).
fn run_arguments(run_dir: &Path, previous: Option<&Marker>, threads: usize) -> Vec<String> {
    let failed = previous.is_some_and(|m| m.state == State::Failed);
    let dir = run_dir.display().to_string();
    let mut args: Vec<String> = if has_checkpoint(run_dir) && !failed {
        vec!["resume".into(), dir]
    } else {
        vec![
            "run".into(),
            run_dir.join("scene.toml").display().to_string(),
            "--out".into(),
            dir,
            "--overwrite".into(),
        ]
    };
    args.extend(["--threads".into(), threads.to_string(), "--quiet".into()]);
    args
}

/// `status` and `stop_reason` of `run_dir/summary.json`, if written after `since`.
fn summary_of(run_dir: &Path, since: SystemTime) -> (Option<String>, Option<String>) {
    let path = run_dir.join("summary.json");
    let fresh = std::fs::metadata(&path)
        .and_then(|m| m.modified())
        .is_ok_and(|t| t >= since);
    let json: Option<serde_json::Value> = fresh
        .then(|| std::fs::read_to_string(&path).ok())
        .flatten()
        .and_then(|t| serde_json::from_str(&t).ok());
    let field = |k: &str| {
        json.as_ref()
            .and_then(|j| {
                j.get(k)
                    .or_else(|| j.get("fluidization").and_then(|f| f.get(k)))
            })
            .and_then(|v| v.as_str())
            .map(str::to_string)
    };
    (field("status"), field("stop_reason"))
}

/// Sends `signal` to process `pid`.
pub fn send(pid: u32, signal: i32) {
    // SAFETY: kill(2) with a pid of our own child.
    #[cfg(unix)]
    unsafe {
        libc::kill(pid as libc::pid_t, signal);
    }
}

/// The state, the exit status of the task, and the child's code and signal, of a run
/// whose child ended with `status`, `summary` its summary's status, `signalled` whether
/// the task passed a signal on.
fn verdict(
    status: ExitStatus,
    summary: Option<&str>,
    signalled: bool,
) -> (State, i32, Option<i32>, Option<i32>) {
    #[cfg(unix)]
    let signal = std::os::unix::process::ExitStatusExt::signal(&status);
    #[cfg(not(unix))]
    let signal = None;
    let code = status.code();
    let ok_summary = matches!(summary, Some("completed" | "converged"));
    if status.success() && ok_summary {
        (State::Done, 0, code, signal)
    } else if summary == Some("interrupted")
        || (signalled && (summary.is_none() || signal.is_some()))
    {
        (State::Interrupted, EXIT_INTERRUPTED, code, signal)
    } else {
        let exit = match (code, signal) {
            (Some(c), _) if c != 0 => c,
            (_, Some(s)) => 128 + s,
            _ => 1,
        };
        (State::Failed, exit, code, signal)
    }
}

/// Runs run `name` of the batch in `dir` with `threads` worker threads; returns the task's
/// exit status.
pub fn run(dir: &Path, name: &str, threads: usize) -> Result<i32, String> {
    let run_dir = dir.join(name);
    if !run_dir.join("scene.toml").is_file() {
        return Err(format!(
            "{} has no scene.toml: submit the batch with `lbm-service batch SPEC --out {}`",
            run_dir.display(),
            dir.display()
        ));
    }
    let previous = marker::read(dir, name);
    let log = marker::log_path(dir, name);
    if let Some(parent) = log.parent() {
        std::fs::create_dir_all(parent)
            .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
    }
    let mut log_file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log)
        .map_err(|e| format!("cannot open the log {}: {e}", log.display()))?;
    let exe = std::env::current_exe().map_err(|e| format!("cannot locate this executable: {e}"))?;
    let args = run_arguments(&run_dir, previous.as_ref(), threads);
    let slurm_job = match (
        std::env::var("SLURM_ARRAY_JOB_ID"),
        std::env::var("SLURM_ARRAY_TASK_ID"),
    ) {
        (Ok(j), Ok(t)) => Some(format!("{j}_{t}")),
        _ => std::env::var("SLURM_JOB_ID").ok(),
    };
    let mut m = Marker {
        state: State::Running,
        exit_code: None,
        signal: None,
        summary_status: None,
        stop_reason: None,
        log: std::path::absolute(&log).unwrap_or(log.clone()),
        attempts: previous.as_ref().map_or(0, |m| m.attempts) + 1,
        host: marker::host(),
        pid: std::process::id(),
        slurm_job: slurm_job.clone(),
        updated_unix_s: marker::now_unix_s(),
    };
    marker::write(dir, name, &m)?;
    {
        use std::io::Write;
        let _ = writeln!(
            log_file,
            "== batch task: attempt {} on {}{} at {} (Unix s): {} {}",
            m.attempts,
            m.host,
            slurm_job.map_or(String::new(), |j| format!(", Slurm job {j}")),
            m.updated_unix_s,
            exe.display(),
            args.join(" ")
        );
    }
    lbm::interrupt::install();
    let started = SystemTime::now();
    let err_file = log_file
        .try_clone()
        .map_err(|e| format!("cannot share the log {}: {e}", log.display()))?;
    let mut child = Command::new(&exe)
        .args(&args)
        .stdin(Stdio::null())
        .stdout(log_file)
        .stderr(err_file)
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
    let mut signalled = false;
    let status = loop {
        if let Some(st) = child
            .try_wait()
            .map_err(|e| format!("cannot wait for the run: {e}"))?
        {
            break st;
        }
        if lbm::interrupt::requested() && !signalled {
            send(child.id(), libc::SIGTERM);
            signalled = true;
        }
        std::thread::sleep(POLL);
    };
    let (summary, stop) = summary_of(&run_dir, started);
    let (state, exit, code, signal) = verdict(status, summary.as_deref(), signalled);
    m.state = state;
    m.exit_code = code;
    m.signal = signal;
    m.summary_status = summary;
    m.stop_reason = stop;
    m.updated_unix_s = marker::now_unix_s();
    marker::write(dir, name, &m)?;
    Ok(exit)
}

/// One line on a failed run: its exit status, its summary's status and stop reason, its log
/// and its directory.
pub fn describe_failure(dir: &Path, name: &str, m: &Marker) -> String {
    let exit = match (m.exit_code, m.signal) {
        (_, Some(s)) => format!("killed by signal {s}"),
        (Some(c), _) => format!("exit status {c}"),
        _ => "no exit status".into(),
    };
    let run_dir: PathBuf = dir.join(name);
    format!(
        "{name}: {exit}, summary status {}{}, log {} (run directory {})",
        m.summary_status
            .as_deref()
            .unwrap_or("none (no summary.json written)"),
        m.stop_reason
            .as_deref()
            .map_or(String::new(), |s| format!(", stop reason {s}")),
        m.log.display(),
        run_dir.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    fn exited(code: i32) -> ExitStatus {
        std::os::unix::process::ExitStatusExt::from_raw(code << 8)
    }

    #[cfg(unix)]
    #[test]
    fn a_run_is_done_only_when_it_exits_cleanly_with_a_good_summary() {
        assert_eq!(verdict(exited(0), Some("completed"), false).0, State::Done);
        assert_eq!(verdict(exited(0), Some("converged"), false).0, State::Done);
        // A guard stopped it: the process exits 0, the summary says diverged.
        assert_eq!(verdict(exited(0), Some("diverged"), false).1, 1);
        assert_eq!(
            verdict(exited(1), None, false),
            (State::Failed, 1, Some(1), None)
        );
        // Stopped by a signal the task passed on, after its checkpoint.
        let (s, exit, ..) = verdict(exited(0), Some("interrupted"), true);
        assert_eq!((s, exit), (State::Interrupted, EXIT_INTERRUPTED));
        // Killed outright by a signal nobody passed on.
        let killed = std::os::unix::process::ExitStatusExt::from_raw(9);
        assert_eq!(verdict(killed, None, false).1, 137);
    }
}
