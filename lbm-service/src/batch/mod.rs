//! `lbm-service batch`: many runs stated once in a spec ([`spec`]), expanded into named
//! runs ([`plan`]) with a directory each, `DIR/<name>/`, executed by a local pool
//! ([`local`]) or as Slurm job arrays ([`slurm`]). Both backends run every run through the
//! same `lbm-service batch task` ([`task`]), which records how it ended ([`marker`]), so a
//! resubmission runs only what is not done (resuming interrupted runs from their
//! checkpoints), `batch status` ([`status`]) tells where each run stands and `batch collect`
//! ([`collect`]) gathers the summaries into `DIR/batch.csv`. Users' guide: docs/batches.md.

mod collect;
mod local;
mod marker;
mod plan;
mod progress;
mod slurm;
mod spec;
mod status;
mod task;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use clap::{Args, Subcommand, ValueEnum};
use scene::Scene;

use plan::Plan;
use spec::Spec;
use status::{Queue, Standing, Tally};

/// Where the runs execute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// A pool of processes on this machine.
    Local,
    /// Slurm job arrays, submitted with `sbatch`.
    Slurm,
}

impl Backend {
    fn name(self) -> &'static str {
        match self {
            Backend::Local => "local",
            Backend::Slurm => "slurm",
        }
    }
}

/// Arguments of `lbm-service batch`.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct BatchArgs {
    #[command(subcommand)]
    command: Option<BatchCommand>,
    /// The batch spec (TOML: [[run]] and [[sweep]] entries, docs/batches.md).
    #[arg(required = true)]
    spec: Option<PathBuf>,
    /// The batch directory: a directory per run, `DIR/<name>/`, and `DIR/batch/`.
    #[arg(long, required = true)]
    out: Option<PathBuf>,
    /// Where the runs execute.
    #[arg(long, value_enum, default_value_t = Backend::Local)]
    backend: Backend,
    /// Worker threads per run (Slurm: CPUs per task) [default: the spec's
    /// `resources.threads`, else 1].
    #[arg(long)]
    threads: Option<usize>,
    /// Local: runs at a time [default: the spec's `local.parallel_runs`, else the cores
    /// over the threads per run].
    #[arg(long)]
    parallel_runs: Option<usize>,
    /// Slurm: memory per task in MB [default: the spec's, else from the lattice].
    #[arg(long)]
    memory_mb: Option<u64>,
    /// Slurm: time limit per task in minutes [default: the spec's, else from the steps].
    #[arg(long)]
    time_minutes: Option<u64>,
    /// Slurm: partition [default: the spec's `slurm.partition`].
    #[arg(long)]
    partition: Option<String>,
    /// Slurm: account [default: the spec's `slurm.account`].
    #[arg(long)]
    account: Option<String>,
    /// Slurm: QOS [default: the spec's `slurm.qos`].
    #[arg(long)]
    qos: Option<String>,
    /// Run the failed runs again (from scratch) with the ones not done.
    #[arg(long)]
    retry_failed: bool,
    /// Slurm: submit and return, without following the jobs.
    #[arg(long)]
    no_follow: bool,
}

#[derive(Subcommand, Debug)]
enum BatchCommand {
    /// Where each run of a batch stands: done, running, failed or pending.
    Status {
        /// The batch directory.
        dir: PathBuf,
    },
    /// Gather every run's summary.json into DIR/batch.csv.
    Collect {
        /// The batch directory.
        dir: PathBuf,
    },
    /// Run one run of a batch (what both backends execute).
    #[command(hide = true)]
    Task(TaskArgs),
}

/// Arguments of `lbm-service batch task`.
#[derive(Args, Debug)]
struct TaskArgs {
    /// The batch directory.
    dir: PathBuf,
    /// The run's name.
    #[arg(
        long,
        required_unless_present = "manifest",
        conflicts_with = "manifest"
    )]
    run: Option<String>,
    /// A manifest of run names, one per line (a Slurm array's).
    #[arg(long, requires = "index")]
    manifest: Option<PathBuf>,
    /// The line of the manifest, from 0 (`$SLURM_ARRAY_TASK_ID`).
    #[arg(long)]
    index: Option<usize>,
    /// Worker threads of the run.
    #[arg(long)]
    threads: usize,
}

/// `lbm-service batch …`; the exit status of the command.
pub fn main(args: &BatchArgs) -> Result<ExitCode, String> {
    match &args.command {
        Some(BatchCommand::Status { dir }) => status::print(dir).map(|()| ExitCode::SUCCESS),
        Some(BatchCommand::Collect { dir }) => {
            let (path, rows) = collect::collect(dir)?;
            eprintln!("wrote {} ({rows} runs)", path.display());
            Ok(ExitCode::SUCCESS)
        }
        Some(BatchCommand::Task(t)) => {
            if t.threads == 0 {
                return Err("--threads must be at least 1".into());
            }
            let name = match (&t.run, &t.manifest, t.index) {
                (Some(n), _, _) => n.clone(),
                (None, Some(m), Some(k)) => task::name_in_manifest(m, k)?,
                _ => return Err("give --run NAME, or --manifest FILE --index K".into()),
            };
            let code = task::run(&t.dir, &name, t.threads)?;
            Ok(ExitCode::from(u8::try_from(code).unwrap_or(1)))
        }
        None => submit(args).map(|()| ExitCode::SUCCESS),
    }
}

/// The spec's value unless the command line gives one.
fn either<T: Clone>(cli: &Option<T>, spec: &Option<T>) -> Option<T> {
    cli.clone().or_else(|| spec.clone())
}

/// `lbm-service batch SPEC --out DIR`: expands the spec, writes the scenes of the runs to
/// do, and executes them with the backend.
fn submit(args: &BatchArgs) -> Result<(), String> {
    let (Some(spec_path), Some(dir)) = (&args.spec, &args.out) else {
        return Err("give the spec and --out DIR".into());
    };
    let spec = Spec::load(spec_path).map_err(|e| e.to_string())?;
    let runs = plan::expand(&spec, spec_path).map_err(|e| e.to_string())?;
    let threads = either(&args.threads, &spec.resources.threads).unwrap_or(local::DEFAULT_THREADS);
    if threads == 0 {
        return Err("--threads must be at least 1".into());
    }
    let old_plan = Plan::read(dir).ok();
    if let Some(old) = &old_plan {
        if old.threads != threads {
            eprintln!(
                "warning: the batch's runs so far used {} threads, these {threads}: a run \
                 resumed on another thread count is not bit-identical to an uninterrupted one",
                old.threads
            );
        }
    }
    let queue = match old_plan.as_ref().map(|p| p.backend.as_str()) {
        Some("slurm") => slurm::queue(dir)?,
        _ => Queue::new(),
    };
    // The runs to do, each with whether it resumes from a checkpoint.
    let mut todo = Vec::new();
    let (mut done, mut skipped_failed, mut busy) = (0, 0, 0);
    for r in &runs {
        match status::standing(dir, &r.name, &queue) {
            Standing::Done => done += 1,
            Standing::Running
            | Standing::Pending {
                queued: Some(_), ..
            } => busy += 1,
            Standing::Failed(_) if !args.retry_failed => skipped_failed += 1,
            Standing::Failed(_) => todo.push((r, false)),
            Standing::Pending { resumable, .. } => todo.push((r, resumable)),
        }
    }
    let resuming = todo.iter().filter(|(_, resumes)| *resumes).count();
    // Every scene is written (and validated where it lies) before anything runs; a run
    // that resumes keeps the scene its checkpoints were made with.
    for (r, resumes) in &todo {
        if !resumes {
            plan::write_scene(dir, r)?;
        }
    }
    let names: Vec<String> = todo.iter().map(|(r, _)| r.name.clone()).collect();
    let plan = Plan {
        spec: std::path::absolute(spec_path).unwrap_or(spec_path.clone()),
        backend: args.backend.name().into(),
        threads,
        runs: runs.iter().map(|r| r.name.clone()).collect(),
    };
    plan.write(dir)?;
    eprintln!(
        "batch {}: {} runs: {done} done, {} to run ({resuming} from their checkpoints), {busy} \
         running or queued already{}",
        dir.display(),
        runs.len(),
        names.len(),
        if skipped_failed > 0 {
            format!(", {skipped_failed} failed (not rerun; --retry-failed reruns them)")
        } else {
            String::new()
        }
    );
    if names.is_empty() {
        return report(dir, &plan, false);
    }
    let scenes = names
        .iter()
        .map(|n| Scene::load(&dir.join(n).join("scene.toml")).map_err(|e| e.to_string()))
        .collect::<Result<Vec<_>, _>>()?;
    match args.backend {
        Backend::Local => {
            let largest = scenes
                .iter()
                .map(lbm::memory::estimate_bytes)
                .fold(0.0, f64::max);
            let parallel = local::parallel_runs(
                either(&args.parallel_runs, &spec.local.parallel_runs),
                threads,
                largest,
            );
            let parallel = parallel.min(names.len());
            eprintln!("local pool: {parallel} runs at a time, {threads} threads each");
            let stopped = local::run(dir, &names, threads, parallel)?;
            report(dir, &plan, stopped)
        }
        Backend::Slurm => {
            let mut settings = spec.slurm.clone();
            for (cli, field) in [
                (&args.partition, &mut settings.partition),
                (&args.account, &mut settings.account),
                (&args.qos, &mut settings.qos),
            ] {
                if cli.is_some() {
                    field.clone_from(cli);
                }
            }
            let res = slurm::TaskResources {
                cpus: threads,
                memory_mb: either(&args.memory_mb, &spec.resources.memory_mb).unwrap_or_else(
                    || {
                        scenes
                            .iter()
                            .map(slurm::default_memory_mb)
                            .max()
                            .unwrap_or(100)
                    },
                ),
                time_minutes: either(&args.time_minutes, &spec.resources.time_minutes)
                    .unwrap_or_else(|| {
                        scenes
                            .iter()
                            .map(|s| slurm::default_time_minutes(s, threads))
                            .max()
                            .unwrap_or(5)
                    }),
            };
            if res.memory_mb == 0 || res.time_minutes == 0 {
                return Err("--memory-mb and --time-minutes must be at least 1".into());
            }
            eprintln!(
                "Slurm: {} CPUs, {} MB, {} min per task",
                res.cpus, res.memory_mb, res.time_minutes
            );
            slurm::submit(dir, &names, res, &settings)?;
            if args.no_follow {
                eprintln!(
                    "not following: `lbm-service batch status {}` tells where the runs stand",
                    dir.display()
                );
                return Ok(());
            }
            eprintln!("following the jobs (Ctrl-C stops following, not the jobs)");
            slurm::follow(dir, &names, Duration::from_secs(2))?;
            report(dir, &plan, false)
        }
    }
}

/// Prints the batch's tally and its failed runs; an error when some failed.
fn report(dir: &Path, plan: &Plan, stopped: bool) -> Result<(), String> {
    let queue = if plan.backend == "slurm" {
        slurm::queue(dir).unwrap_or_default()
    } else {
        Queue::new()
    };
    let standings = status::all(dir, plan, &queue);
    status::print_failures(dir, &standings);
    let t = Tally::of(standings.iter().map(|(_, s)| s));
    eprintln!("batch {}: {}", dir.display(), t.line());
    if stopped {
        return Err(
            "stopped by a signal: the runs under way checkpointed; submit the batch again to \
             resume them"
                .into(),
        );
    }
    if t.failed > 0 {
        return Err(format!(
            "{} of {} runs failed (above); rerun them with --retry-failed",
            t.failed,
            plan.runs.len()
        ));
    }
    Ok(())
}
