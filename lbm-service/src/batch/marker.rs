//! Each run's state in the batch, one small JSON file per run
//! (`DIR/batch/state/<name>.json`), replaced atomically at every change: `running` when its
//! task starts, then `done` (the completion marker), `failed` (with the exit status, the
//! summary's status and the log) or `interrupted` (stopped by a signal after a checkpoint;
//! the next submission resumes it). A run without a file has not started.

use std::path::{Path, PathBuf};

use lbm::output::atomic;
use serde::{Deserialize, Serialize};

use super::plan::folder;

/// Where a run stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum State {
    /// Its task is (or was, if it died) running it.
    Running,
    /// It ended as it should (summary status `completed` or `converged`).
    Done,
    /// It ended otherwise: a non-zero exit, a kill, or a summary status `diverged` or
    /// `failed`. Rerun only with `--retry-failed`.
    Failed,
    /// A signal stopped it (Ctrl-C, a job's time limit); it resumes from its newest
    /// checkpoint, where it has one, at the next submission.
    Interrupted,
}

/// The contents of a run's state file.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Marker {
    /// Where the run stands.
    pub state: State,
    /// The exit code of the run's process, once it ended with one.
    pub exit_code: Option<i32>,
    /// The signal that ended the run's process, if one did.
    pub signal: Option<i32>,
    /// `status` of the run's `summary.json`, if it wrote one.
    pub summary_status: Option<String>,
    /// `stop_reason` of a fluidization run's `summary.json`.
    pub stop_reason: Option<String>,
    /// The run's log (its output, every attempt appended).
    pub log: PathBuf,
    /// How many times a task started it.
    pub attempts: u32,
    /// The host of the last attempt.
    pub host: String,
    /// The process id of the last attempt's task.
    pub pid: u32,
    /// The Slurm job of the last attempt (`JOBID_TASK`), where it ran under Slurm.
    pub slurm_job: Option<String>,
    /// Seconds since the Unix epoch at this state's change.
    pub updated_unix_s: u64,
}

/// `DIR/batch/state/<name>.json`.
pub fn path(dir: &Path, name: &str) -> PathBuf {
    folder(dir).join("state").join(format!("{name}.json"))
}

/// `DIR/batch/logs/<name>.log`.
pub fn log_path(dir: &Path, name: &str) -> PathBuf {
    folder(dir).join("logs").join(format!("{name}.log"))
}

/// The state of run `name`, if it has one (an unreadable file counts as none: the run is
/// started again, which its checkpoints make safe).
pub fn read(dir: &Path, name: &str) -> Option<Marker> {
    let text = std::fs::read_to_string(path(dir, name)).ok()?;
    serde_json::from_str(&text).ok()
}

/// Replaces the state of run `name` atomically.
pub fn write(dir: &Path, name: &str, marker: &Marker) -> Result<(), String> {
    let p = path(dir, name);
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent)
            .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
    }
    let text = serde_json::to_string_pretty(marker).map_err(|e| e.to_string())?;
    atomic::write(&p, |w| std::io::Write::write_all(w, text.as_bytes())).map_err(|e| e.to_string())
}

/// This machine's host name.
pub fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown".into())
}

/// Whether process `pid` is alive on this host.
pub fn alive(pid: u32) -> bool {
    // SAFETY: signal 0 only checks that the process exists and may be signalled.
    #[cfg(unix)]
    unsafe {
        libc::kill(pid as libc::pid_t, 0) == 0
    }
    #[cfg(not(unix))]
    false
}

/// Seconds since the Unix epoch.
pub fn now_unix_s() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}
