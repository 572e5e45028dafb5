//! The local backend: a pool of `lbm-service batch task` processes on this machine, as many
//! at a time as its cores (and memory) hold, with a progress display over the batch.
//! Ctrl-C or SIGTERM stops it: every run under way checkpoints and stops, and the next
//! submission of the batch resumes them.

use std::collections::VecDeque;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use super::marker;
use super::progress::Progress;
use super::task::{self, describe_failure};

/// Worker threads per run when neither the spec nor the command line says: one, so that
/// the pool runs as many runs as there are cores. Two runs of one thread each finished a
/// pair of S10 benchmark runs sooner than one run of two threads after the other on the
/// 2-core development host (docs/batches.md, "The local default"): the pool overlaps one
/// run's start and end (packing, adapter start, outputs), which more threads do not
/// shorten, with another run's steps.
pub const DEFAULT_THREADS: usize = 1;

/// How often the pool looks at its tasks.
const POLL: Duration = Duration::from_millis(200);

/// Runs at a time: `parallel` if given, else the cores divided by the threads per run and
/// bounded by the memory available over the largest run's estimate, at least 1.
pub fn parallel_runs(parallel: Option<usize>, threads: usize, run_bytes: f64) -> usize {
    parallel.unwrap_or_else(|| {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let by_memory = lbm::memory::available_bytes()
            .map_or(usize::MAX, |have| (have / run_bytes.max(1.0)) as usize);
        (cores / threads.max(1)).min(by_memory).max(1)
    })
}

/// Runs `names` of the batch in `dir`, `parallel` at a time with `threads` threads each;
/// returns whether a signal stopped the pool before its end.
pub fn run(dir: &Path, names: &[String], threads: usize, parallel: usize) -> Result<bool, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot locate this executable: {e}"))?;
    lbm::interrupt::install();
    let mut queue: VecDeque<&String> = names.iter().collect();
    let mut running: Vec<(&String, Child)> = Vec::new();
    let mut progress = Progress::new(names.len());
    let mut stopping = false;
    loop {
        if lbm::interrupt::requested() && !stopping {
            stopping = true;
            progress.println("stopping: the runs under way checkpoint and stop");
            for (_, child) in &running {
                task::send(child.id(), libc::SIGTERM);
            }
        }
        while !stopping && running.len() < parallel {
            let Some(name) = queue.pop_front() else { break };
            let child = Command::new(&exe)
                .args(["batch", "task"])
                .arg(dir)
                .args(["--run", name, "--threads", &threads.to_string()])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .spawn()
                .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
            running.push((name, child));
        }
        let mut k = 0;
        while k < running.len() {
            match running[k].1.try_wait() {
                Ok(None) => k += 1,
                ended => {
                    let (name, _) = running.swap_remove(k);
                    let line = match (ended, marker::read(dir, name)) {
                        (_, Some(m)) if m.state == marker::State::Done => {
                            progress.done += 1;
                            format!("done: {name}")
                        }
                        (_, Some(m)) if m.state == marker::State::Failed => {
                            progress.failed += 1;
                            format!("failed: {}", describe_failure(dir, name, &m))
                        }
                        (_, Some(m)) if m.state == marker::State::Interrupted => {
                            format!("interrupted: {name} (resumes at the next submission)")
                        }
                        (status, _) => {
                            progress.failed += 1;
                            format!(
                                "failed: {name}: its task ended ({}) without recording the run's end; log {}",
                                status.map_or_else(|e| e.to_string(), |s| format!("{s:?}")),
                                marker::log_path(dir, name).display()
                            )
                        }
                    };
                    progress.println(&line);
                }
            }
        }
        progress.running = running.len();
        progress.show();
        if running.is_empty() && (stopping || queue.is_empty()) {
            break;
        }
        std::thread::sleep(POLL);
    }
    progress.finish();
    Ok(stopping)
}
