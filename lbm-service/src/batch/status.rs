//! Where each run of a batch stands, from its state file ([`super::marker`]) and, for a
//! batch submitted to Slurm, the queue (`squeue`, [`super::slurm::queue`]): what a
//! submission runs, what the progress display counts, and `lbm-service batch status DIR`.

use std::collections::HashMap;
use std::path::Path;

use super::marker::{self, Marker, State};
use super::plan::Plan;
use super::task::{describe_failure, has_checkpoint};

/// A run's standing.
#[derive(Debug, Clone, PartialEq)]
pub enum Standing {
    /// Its completion marker is written.
    Done,
    /// It failed; rerun with `--retry-failed`.
    Failed(Marker),
    /// A live task runs it (a live process on this host, or a running Slurm task).
    Running,
    /// Not started, interrupted, or its task died: the next submission runs it.
    Pending {
        /// It has a checkpoint to resume from.
        resumable: bool,
        /// Slurm state of the array task queued for it (`PENDING`, `REQUEUED`, …).
        queued: Option<String>,
    },
}

impl Standing {
    /// The word of `batch status`.
    pub fn name(&self) -> &'static str {
        match self {
            Standing::Done => "done",
            Standing::Failed(_) => "failed",
            Standing::Running => "running",
            Standing::Pending { .. } => "pending",
        }
    }
}

/// The Slurm state of the batch's queued array tasks, by run name.
pub type Queue = HashMap<String, String>;

/// The standing of run `name` of the batch in `dir`.
pub fn standing(dir: &Path, name: &str, queue: &Queue) -> Standing {
    let queued = queue.get(name);
    if let Some(m) = marker::read(dir, name) {
        match (m.state, queued) {
            (State::Done, _) => return Standing::Done,
            (State::Failed, None) => return Standing::Failed(m),
            // A task of this host without Slurm: running while its process lives.
            (State::Running, None)
                if m.slurm_job.is_none() && m.host == marker::host() && marker::alive(m.pid) =>
            {
                return Standing::Running
            }
            _ => {}
        }
    }
    if queued.is_some_and(|s| s == "RUNNING") {
        return Standing::Running;
    }
    Standing::Pending {
        resumable: has_checkpoint(&dir.join(name)),
        queued: queued.cloned(),
    }
}

/// Counts of a batch's runs by standing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Tally {
    /// Done.
    pub done: usize,
    /// Failed.
    pub failed: usize,
    /// Running.
    pub running: usize,
    /// Pending (queued ones included).
    pub pending: usize,
}

impl Tally {
    /// The tally of `standings`.
    pub fn of<'a>(standings: impl IntoIterator<Item = &'a Standing>) -> Tally {
        let mut t = Tally::default();
        for s in standings {
            match s {
                Standing::Done => t.done += 1,
                Standing::Failed(_) => t.failed += 1,
                Standing::Running => t.running += 1,
                Standing::Pending { .. } => t.pending += 1,
            }
        }
        t
    }

    /// `3 done, 1 running, 1 failed, 5 pending`.
    pub fn line(&self) -> String {
        format!(
            "{} done, {} running, {} failed, {} pending",
            self.done, self.running, self.failed, self.pending
        )
    }
}

/// The standing of every run of the batch in `dir`, in the plan's order.
pub fn all(dir: &Path, plan: &Plan, queue: &Queue) -> Vec<(String, Standing)> {
    plan.runs
        .iter()
        .map(|n| (n.clone(), standing(dir, n, queue)))
        .collect()
}

/// Prints each failed run with its exit status, summary status and log.
pub fn print_failures(dir: &Path, standings: &[(String, Standing)]) {
    for (name, s) in standings {
        if let Standing::Failed(m) = s {
            eprintln!("failed: {}", describe_failure(dir, name, m));
        }
    }
}

/// `lbm-service batch status DIR`: one line per run, then the tally.
pub fn print(dir: &Path) -> Result<(), String> {
    let plan = Plan::read(dir)?;
    let queue = if plan.backend == "slurm" {
        super::slurm::queue(dir)?
    } else {
        Queue::new()
    };
    let standings = all(dir, &plan, &queue);
    let width = plan.runs.iter().map(String::len).max().unwrap_or(4).max(4);
    for (name, s) in &standings {
        let detail = match s {
            Standing::Failed(m) => describe_failure(dir, name, m)
                .split_once(": ")
                .map_or(String::new(), |(_, d)| d.to_string()),
            Standing::Pending { resumable, queued } => {
                let mut d = Vec::new();
                if *resumable {
                    d.push("resumes from its checkpoint".to_string());
                }
                if let Some(q) = queued {
                    d.push(format!("Slurm {q}"));
                }
                d.join(", ")
            }
            Standing::Running => marker::read(dir, name)
                .map(|m| match m.slurm_job {
                    Some(j) => format!("Slurm job {j} on {}", m.host),
                    None => format!("pid {} on {}", m.pid, m.host),
                })
                .unwrap_or_default(),
            Standing::Done => String::new(),
        };
        println!("{name:<width$}  {:<8}  {detail}", s.name());
    }
    println!(
        "batch {} ({}): {}",
        dir.display(),
        plan.backend,
        Tally::of(standings.iter().map(|(_, s)| s)).line()
    );
    Ok(())
}
