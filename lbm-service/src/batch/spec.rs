//! The batch spec, `batch.toml`: runs given one by one (a scene file with overrides of its
//! keys) and sweeps of the paper's injection scenes (the arguments of `lbm-service
//! fluidize`, some of them lists or ranges), with the resources each run gets and the
//! settings of the local pool and of Slurm. Unknown keys are errors, as in a scene.
//!
//! ```toml
//! [resources]
//! threads = 1                 # worker threads per run
//!
//! [[run]]
//! name = "short"
//! scene = "channel.toml"      # relative to this file
//! set = { "run.steps" = 200 }
//!
//! [[sweep]]
//! name = "s10"                # runs s10-A-0.08, s10-A-0.10, ...
//! fluidize = { sample = "S10", params = ["A", "I"], velocity = { from = 0.08, to = 0.20, step = 0.02 }, until = "chimney" }
//! ```

use std::path::{Path, PathBuf};

use lbm::fluidization::paper::Closure;
use scene::fluidization::Until;
use serde::Deserialize;

/// Why a batch spec was refused. Every variant names the entry and what to change.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// The spec file could not be read.
    #[error("cannot read batch spec {path}: {message}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        message: String,
    },
    /// Malformed TOML, an unknown key, a value of the wrong type or a missing one.
    #[error("batch spec {path} is not valid: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message, with line, column and key.
        message: String,
    },
    /// The spec has no `[[run]]` and no `[[sweep]]`.
    #[error("batch spec {path} has no runs; fix: add a [[run]] (name, scene) or a [[sweep]] (name, fluidize)")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A run's name cannot name a directory.
    #[error("run name `{name}`: {why}; fix: use letters, digits, `.`, `_` and `-` only, not starting with `.`")]
    BadName {
        /// The name.
        name: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// Two runs (given or expanded) have the same name.
    #[error("run name `{name}` occurs twice in the batch; fix: give every [[run]] and [[sweep]] its own name")]
    DuplicateName {
        /// The name.
        name: String,
    },
    /// A sweep's velocity range expands to no value, or to too many.
    #[error("sweep `{sweep}`: fluidize.velocity {range}: {why}; fix: {fix}")]
    Velocity {
        /// The sweep's name.
        sweep: String,
        /// The range as written.
        range: String,
        /// What is wrong.
        why: String,
        /// What to change.
        fix: &'static str,
    },
    /// A sweep's `params` is empty.
    #[error("sweep `{sweep}`: fluidize.params is empty; fix: give at least one set, e.g. params = [\"A\"]")]
    NoParams {
        /// The sweep's name.
        sweep: String,
    },
    /// A run's scene file does not exist or cannot be read.
    #[error("run `{run}`: cannot read scene file {path}: {message}; fix: give `scene` relative to the batch spec's directory")]
    MissingScene {
        /// The run's name.
        run: String,
        /// The path tried.
        path: PathBuf,
        /// The operating system's reason.
        message: String,
    },
    /// A run's scene, its overrides applied, is not a valid scene.
    #[error("run `{run}`: {message}")]
    Scene {
        /// The run's name.
        run: String,
        /// The scene's error, naming the key and the fix.
        message: String,
    },
    /// An override of `set` cannot be applied.
    #[error("run `{run}`: {source}")]
    Override {
        /// The run's name.
        run: String,
        /// Why.
        #[source]
        source: scene::overrides::OverrideError,
    },
    /// A sweep's arguments name no scene of the paper (an unknown sample or set).
    #[error(
        "run `{run}` of sweep `{sweep}`: {message} (keys fluidize.sample, fluidize.params, …)"
    )]
    Fluidize {
        /// The sweep's name.
        sweep: String,
        /// The run's name.
        run: String,
        /// What `lbm-service fluidize` would say of the same arguments.
        message: String,
    },
    /// A resource or setting is out of range.
    #[error("batch spec key `{key}` = {value}: {allowed}")]
    Setting {
        /// The dotted key.
        key: String,
        /// The value as given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
}

/// The whole spec file.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// What each run gets (threads, memory, time limit).
    #[serde(default)]
    pub resources: Resources,
    /// The local pool.
    #[serde(default)]
    pub local: LocalSection,
    /// The Slurm backend.
    #[serde(default)]
    pub slurm: SlurmSection,
    /// Runs given one by one.
    #[serde(default)]
    pub run: Vec<RunEntry>,
    /// Sweeps of the paper's injection scenes.
    #[serde(default)]
    pub sweep: Vec<SweepEntry>,
}

/// Resources of every run of the batch; the command line's options override them.
#[derive(Debug, Clone, Deserialize, Default, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Resources {
    /// Worker threads per run (Slurm: `--cpus-per-task`) [default: local, by the measured
    /// choice of `super::local::default_threads`; Slurm, 1].
    pub threads: Option<usize>,
    /// Memory per run in MB (Slurm `--mem`) [default: the largest run's estimate,
    /// `lbm::memory::estimate_bytes`, with its DEM side and a margin].
    pub memory_mb: Option<u64>,
    /// Time limit of a job in minutes (Slurm `--time`) [default: from the lattice, the
    /// steps and a measured step cost; a run past it requeues from its checkpoint].
    pub time_minutes: Option<u64>,
}

/// The local pool's settings.
#[derive(Debug, Clone, Deserialize, Default, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LocalSection {
    /// Runs at a time [default: the cores divided by the threads per run, at least 1].
    pub parallel_runs: Option<usize>,
}

/// What a Slurm job array is submitted with, passed through to its `#SBATCH` lines.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SlurmSection {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--account`.
    pub account: Option<String>,
    /// `--qos`.
    pub qos: Option<String>,
    /// Array tasks running at a time, the `%M` of `--array=0-N%M` [default: no limit].
    pub max_running: Option<usize>,
    /// Seconds before the time limit at which a task checkpoints and requeues itself
    /// (`--signal=B:USR1@N`).
    #[serde(default = "default_signal_before_s")]
    pub signal_before_s: u32,
    /// Environment modules loaded before the run (`module load …`).
    #[serde(default)]
    pub modules: Vec<String>,
    /// Further `#SBATCH` options, one per entry, e.g. `"--constraint=avx2"`.
    #[serde(default)]
    pub sbatch: Vec<String>,
    /// Shell lines run before the run, after the modules (e.g. `export OMP_NUM_THREADS=1`).
    #[serde(default)]
    pub setup: Vec<String>,
}

/// Slurm's default warning time of [`SlurmSection::signal_before_s`]: two minutes, room
/// for the step under way and a checkpoint of a full-size lattice (under a second here).
fn default_signal_before_s() -> u32 {
    120
}

impl Default for SlurmSection {
    fn default() -> Self {
        SlurmSection {
            partition: None,
            account: None,
            qos: None,
            max_running: None,
            signal_before_s: default_signal_before_s(),
            modules: Vec::new(),
            sbatch: Vec::new(),
            setup: Vec::new(),
        }
    }
}

/// `[[run]]`: one scene file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunEntry {
    /// The run's name and directory `DIR/<name>/`.
    pub name: String,
    /// The scene file, relative to the spec.
    pub scene: PathBuf,
    /// Overrides of its keys by dotted name.
    #[serde(default)]
    pub set: toml::Table,
}

/// `[[sweep]]`: the paper's injection scenes over sets and velocities.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepEntry {
    /// Prefix of the runs' names, `<name>-<params>-<velocity>`.
    pub name: String,
    /// The arguments of `lbm-service fluidize`.
    pub fluidize: FluidizeSweep,
    /// Overrides of the keys of every scene of the sweep.
    #[serde(default)]
    pub set: toml::Table,
}

/// The arguments of `lbm-service fluidize`, `params` and `velocity` as lists.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidizeSweep {
    /// Sample of Table I.
    pub sample: String,
    /// Parameter sets of Table II: one (`"A"`) or a list.
    pub params: OneOrMany,
    /// Injection velocities (m/s).
    pub velocity: Velocities,
    /// When a run stops [default: `duration`].
    #[serde(default)]
    pub until: Until,
    /// Simulated time after the injection starts (s) [default: `fluidize`'s].
    pub duration: Option<f64>,
    /// Aperture width in lattice spacings [default: `fluidize`'s].
    pub di_cells: Option<usize>,
    /// How the domain is closed [default: periodic].
    pub closure: Option<Closure>,
}

/// A string or a list of strings.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum OneOrMany {
    /// One.
    One(String),
    /// Several.
    Many(Vec<String>),
}

impl OneOrMany {
    /// The values in order.
    pub fn values(&self) -> Vec<String> {
        match self {
            OneOrMany::One(s) => vec![s.clone()],
            OneOrMany::Many(v) => v.clone(),
        }
    }
}

/// Injection velocities: a list, or a range `{ from, to, step }` with both ends included.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum Velocities {
    /// The values as listed.
    List(Vec<f64>),
    /// `from`, `from + step`, … up to `to`.
    Range(Range),
}

/// `{ from, to, step }` (m/s).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// First value.
    pub from: f64,
    /// Last value (included when the steps reach it).
    pub to: f64,
    /// Increment, positive.
    pub step: f64,
}

/// Most runs one sweep may expand to: a range with a step typed too small is refused rather
/// than a batch of millions of directories.
pub const MAX_SWEEP_RUNS: usize = 10_000;

impl Spec {
    /// Reads and parses `path`, refusing an unknown key, an empty batch and settings out of
    /// range (the runs themselves are checked when they are expanded, `super::plan`).
    pub fn load(path: &Path) -> Result<Spec, SpecError> {
        let text = std::fs::read_to_string(path).map_err(|e| SpecError::Read {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let spec: Spec = toml::from_str(&text).map_err(|e| SpecError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        if spec.run.is_empty() && spec.sweep.is_empty() {
            return Err(SpecError::Empty {
                path: path.to_path_buf(),
            });
        }
        spec.validate()?;
        Ok(spec)
    }

    /// Checks the settings that are not runs.
    fn validate(&self) -> Result<(), SpecError> {
        let at_least_one = |key: &str, v: Option<u64>| match v {
            Some(0) => Err(SpecError::Setting {
                key: key.into(),
                value: "0".into(),
                allowed: "must be at least 1 (or left out for the default)".into(),
            }),
            _ => Ok(()),
        };
        at_least_one(
            "resources.threads",
            self.resources.threads.map(|t| t as u64),
        )?;
        at_least_one("resources.memory_mb", self.resources.memory_mb)?;
        at_least_one("resources.time_minutes", self.resources.time_minutes)?;
        at_least_one(
            "local.parallel_runs",
            self.local.parallel_runs.map(|t| t as u64),
        )?;
        at_least_one(
            "slurm.max_running",
            self.slurm.max_running.map(|t| t as u64),
        )?;
        for (k, line) in self.slurm.sbatch.iter().enumerate() {
            if !line.starts_with('-') || line.contains('\n') {
                return Err(SpecError::Setting {
                    key: format!("slurm.sbatch[{k}]"),
                    value: format!("{line:?}"),
                    allowed: "one sbatch option on one line, starting with `-`, e.g. \
                              \"--constraint=avx2\""
                        .into(),
                });
            }
        }
        Ok(())
    }
}

impl Velocities {
    /// The velocities of sweep `sweep`, checked: finite, positive, a range with `step > 0`,
    /// `from ≤ to` and at most [`MAX_SWEEP_RUNS`] values.
    pub fn expand(&self, sweep: &str) -> Result<Vec<f64>, SpecError> {
        let bad = |range: String, why: String, fix| SpecError::Velocity {
            sweep: sweep.into(),
            range,
            why,
            fix,
        };
        let values = match self {
            Velocities::List(v) => v.clone(),
            Velocities::Range(r) => {
                let shown = format!("{{ from = {}, to = {}, step = {} }}", r.from, r.to, r.step);
                if !(r.step.is_finite() && r.step > 0.0) {
                    return Err(bad(
                        shown,
                        "the step must be a positive number".into(),
                        "give a step > 0, e.g. step = 0.02",
                    ));
                }
                if !(r.from.is_finite() && r.to.is_finite() && r.from <= r.to) {
                    return Err(bad(
                        shown,
                        "`from` must not exceed `to`".into(),
                        "swap them, or list the velocities: velocity = [0.1, 0.2]",
                    ));
                }
                // The last step that does not pass `to`, allowing for the rounding of
                // decimal steps (0.08 + 6 × 0.02 is 0.20000000000000004).
                let n = ((r.to - r.from) / r.step + 1e-9).floor();
                if n >= MAX_SWEEP_RUNS as f64 {
                    return Err(bad(
                        shown,
                        format!("expands to more than {MAX_SWEEP_RUNS} runs"),
                        "use a larger step or a narrower range",
                    ));
                }
                (0..=n as usize)
                    .map(|k| r.from + k as f64 * r.step)
                    .collect()
            }
        };
        if values.is_empty() {
            return Err(bad(
                "[]".into(),
                "no velocity".into(),
                "list at least one, e.g. velocity = [0.2]",
            ));
        }
        if let Some(v) = values.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(bad(
                format!("{values:?}"),
                format!("{v} is not a positive velocity in m/s"),
                "give positive injection velocities, e.g. 0.2",
            ));
        }
        Ok(values)
    }

    /// Decimals that name every velocity of the sweep apart: those of the step (or of the
    /// list's values), at least two, at most six.
    pub fn decimals(&self) -> usize {
        let of = |v: f64| {
            (2..=6)
                .find(|&d| {
                    let scale = 10f64.powi(d as i32);
                    ((v * scale).round() / scale - v).abs() < 1e-9
                })
                .unwrap_or(6)
        };
        match self {
            Velocities::List(v) => v.iter().map(|&x| of(x)).max().unwrap_or(2),
            Velocities::Range(r) => of(r.step).max(of(r.from)),
        }
    }
}

/// Checks that `name` can name a run directory.
pub fn check_name(name: &str) -> Result<(), SpecError> {
    let why = if name.is_empty() {
        Some("is empty")
    } else if name.starts_with('.') {
        Some("starts with `.`")
    } else if name.len() > 200 {
        Some("is longer than 200 characters")
    } else if !name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
    {
        Some("has a character other than a letter, a digit, `.`, `_` or `-`")
    } else {
        None
    };
    match why {
        Some(why) => Err(SpecError::BadName {
            name: name.into(),
            why,
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// `Spec::load` of `text` written to a file of its own.
    pub(crate) fn parse(text: &str) -> Result<Spec, SpecError> {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "chimney-spec-{}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("batch.toml");
        std::fs::write(&path, text).unwrap();
        let r = Spec::load(&path);
        let _ = std::fs::remove_dir_all(&dir);
        r
    }

    #[test]
    fn the_issue_s_example_parses() {
        let s = parse(
            r#"
[[run]]
name = "short"
scene = "channel.toml"
set = { "run.steps" = 200 }

[[sweep]]
name = "s10"
fluidize = { sample = "S10", params = ["A", "I"], velocity = { from = 0.08, to = 0.20, step = 0.02 }, until = "chimney" }
"#,
        )
        .unwrap();
        assert_eq!(s.run[0].set["run.steps"].as_integer(), Some(200));
        let v = s.sweep[0].fluidize.velocity.expand("s10").unwrap();
        assert_eq!(v.len(), 7);
        assert!((v[6] - 0.20).abs() < 1e-12);
        assert_eq!(s.sweep[0].fluidize.velocity.decimals(), 2);
        assert_eq!(s.sweep[0].fluidize.until, Until::Chimney);
        assert_eq!(s.slurm.signal_before_s, 120);
    }

    #[test]
    fn unknown_keys_an_empty_batch_and_zero_resources_are_refused_by_name() {
        let e = parse("[[run]]\nname = \"a\"\nscene = \"x.toml\"\nsteps = 3\n").unwrap_err();
        assert!(e.to_string().contains("unknown field `steps`"), "{e}");
        let e = parse("[resources]\nthreads = 1\n").unwrap_err();
        assert!(matches!(e, SpecError::Empty { .. }), "{e}");
        let e = parse("[resources]\nthreads = 0\n[[run]]\nname = \"a\"\nscene = \"x.toml\"\n")
            .unwrap_err();
        assert!(e.to_string().contains("`resources.threads` = 0"), "{e}");
        let e = parse(
            "[slurm]\nsbatch = [\"constraint=x\"]\n[[run]]\nname = \"a\"\nscene = \"x.toml\"\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("slurm.sbatch[0]"), "{e}");
    }

    #[test]
    fn bad_velocity_ranges_are_refused_with_the_fix() {
        let range = |from, to, step| Velocities::Range(Range { from, to, step });
        for (v, what) in [
            (range(0.1, 0.2, 0.0), "positive number"),
            (range(0.1, 0.2, -0.01), "positive number"),
            (range(0.3, 0.2, 0.01), "must not exceed"),
            (range(0.1, 0.2, 1e-9), "more than 10000"),
            (range(f64::NAN, 0.2, 0.01), "must not exceed"),
            (Velocities::List(vec![]), "no velocity"),
            (Velocities::List(vec![0.1, -0.1]), "not a positive velocity"),
        ] {
            let e = v.expand("s").unwrap_err();
            assert!(e.to_string().contains(what), "{e}");
            assert!(e.to_string().contains("sweep `s`"), "{e}");
        }
        assert_eq!(range(0.1, 0.1, 0.05).expand("s").unwrap(), vec![0.1]);
        assert_eq!(range(0.1, 0.125, 0.005).decimals(), 3);
    }

    #[test]
    fn names_that_cannot_name_a_directory_are_refused() {
        for bad in ["", ".hidden", "a/b", "a b", "ü"] {
            assert!(check_name(bad).is_err(), "{bad}");
        }
        check_name("s10-A-0.08").unwrap();
    }
}
