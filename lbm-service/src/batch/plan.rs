//! A batch spec expanded into its runs, each with a stable name and the text of its scene,
//! and the batch directory's plan (`DIR/batch/plan.json`: which runs the batch has, in
//! order), which `batch status` and `batch collect` read.
//!
//! A `[[run]]`'s scene is its file with the overrides of `set` applied to its TOML and a
//! relative packing file made absolute; a `[[sweep]]` expands to the scenes
//! `lbm-service fluidize` writes (`lbm::fluidization::paper::scene`) for every set and
//! velocity, with the sweep's `set` applied to each. Every run's scene is written into
//! `DIR/<name>/scene.toml` before any run starts, so that an invalid one stops the batch
//! before it spends anything.

use std::path::{Path, PathBuf};

use lbm::fluidization::paper::{self, Closure, Request};
use lbm::output::atomic;
use scene::{overrides, Scene};
use serde::{Deserialize, Serialize};

use super::spec::{check_name, Spec, SpecError};
use crate::fluidize_cli::{write_run_scene, DEFAULT_DI_CELLS, DEFAULT_DURATION_S};

/// One run of the batch, its scene ready to be written into its directory.
#[derive(Debug, Clone)]
pub struct Planned {
    /// The run's name, its directory `DIR/<name>/`.
    pub name: String,
    /// The scene's TOML text, overrides applied.
    pub toml: String,
    /// The packing written beside the scene as `packing.txt` (a sweep's runs).
    pub packing: Option<&'static str>,
}

/// The folder of the batch's own files inside the batch directory.
pub const FOLDER: &str = "batch";

/// The batch's bookkeeping folder, `DIR/batch/`.
pub fn folder(dir: &Path) -> PathBuf {
    dir.join(FOLDER)
}

/// Expands `spec` (read from `spec_path`) into its runs, in the order given: every
/// `[[run]]`, then every sweep's runs, sets outer and velocities inner. Refuses a bad
/// name, a duplicate one, a missing scene file, an override that does not apply or makes
/// the scene invalid, and a sweep of an unknown sample or set.
pub fn expand(spec: &Spec, spec_path: &Path) -> Result<Vec<Planned>, SpecError> {
    let base = spec_path.parent().unwrap_or(Path::new("."));
    let mut runs = Vec::new();
    for r in &spec.run {
        check_name(&r.name)?;
        let origin = Scene::resolve(base, &r.scene);
        let text = std::fs::read_to_string(&origin).map_err(|e| SpecError::MissingScene {
            run: r.name.clone(),
            path: origin.clone(),
            message: e.to_string(),
        })?;
        let toml = overridden(&r.name, &text, &r.set, Some(&origin))?;
        // Fully validated where it is: its packing is found relative to its own file.
        Scene::from_toml_str(&toml, &origin).map_err(|e| SpecError::Scene {
            run: r.name.clone(),
            message: e.to_string(),
        })?;
        runs.push(Planned {
            name: r.name.clone(),
            toml,
            packing: None,
        });
    }
    for s in &spec.sweep {
        check_name(&s.name)?;
        let f = &s.fluidize;
        let sets = f.params.values();
        if sets.is_empty() {
            return Err(SpecError::NoParams {
                sweep: s.name.clone(),
            });
        }
        let velocities = f.velocity.expand(&s.name)?;
        let decimals = f.velocity.decimals();
        for set in &sets {
            for &u in &velocities {
                let name = format!("{}-{set}-{u:.decimals$}", s.name);
                check_name(&name)?;
                let req = Request {
                    sample: f.sample.clone(),
                    params: set.clone(),
                    velocity_m_s: u,
                    duration_s: f.duration.unwrap_or(DEFAULT_DURATION_S),
                    di_cells: f.di_cells.unwrap_or(DEFAULT_DI_CELLS),
                    until: f.until,
                    closure: f.closure.unwrap_or(Closure::Periodic),
                };
                let made = paper::scene(&req).map_err(|message| SpecError::Fluidize {
                    sweep: s.name.clone(),
                    run: name.clone(),
                    message,
                })?;
                let toml = overridden(&name, &made.toml, &s.set, None)?;
                // Its packing is written with it: the schema is checked here, the rest
                // where it is written.
                toml::from_str::<Scene>(&toml).map_err(|e| SpecError::Scene {
                    run: name.clone(),
                    message: format!("after the overrides of `set`: {e}"),
                })?;
                runs.push(Planned {
                    name,
                    toml,
                    packing: Some(made.packing),
                });
            }
        }
    }
    let mut seen = std::collections::HashSet::new();
    if let Some(dup) = runs.iter().find(|r| !seen.insert(r.name.as_str())) {
        return Err(SpecError::DuplicateName {
            name: dup.name.clone(),
        });
    }
    Ok(runs)
}

/// The scene keys that name files, relative to the scene file's directory.
const FILE_KEYS: [[&str; 2]; 2] = [["dem", "packing_file"], ["fluid", "initial_field"]];

/// `text` with the overrides of `set` applied, and, for a scene read from `origin`, the
/// files it names (the packing, the initial field) made absolute, so that the copy in the
/// run directory loads the same ones.
fn overridden(
    run: &str,
    text: &str,
    set: &toml::Table,
    origin: Option<&Path>,
) -> Result<String, SpecError> {
    let scene_error = |message: String| SpecError::Scene {
        run: run.into(),
        message,
    };
    let mut table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| scene_error(format!("not valid TOML: {e}")))?;
    overrides::apply_all(&mut table, set).map_err(|source| SpecError::Override {
        run: run.into(),
        source,
    })?;
    if let Some(origin) = origin {
        let dir = origin.parent().unwrap_or(Path::new("."));
        for [section, key] in FILE_KEYS {
            let value = table.get_mut(section).and_then(|t| t.get_mut(key));
            // `initial_field` is a table `{ path = … }`, `packing_file` a string.
            let file = match value {
                Some(toml::Value::Table(t)) => t.get_mut("path"),
                other => other,
            };
            if let Some(toml::Value::String(file)) = file {
                let joined = Scene::resolve(dir, Path::new(file.as_str()));
                *file = std::path::absolute(&joined)
                    .unwrap_or(joined)
                    .display()
                    .to_string();
            }
        }
    }
    toml::to_string(&table).map_err(|e| scene_error(format!("cannot write the scene: {e}")))
}

/// Writes `run`'s scene (and packing) into `dir/<name>/`, validating it there; an earlier
/// run's results in that directory are removed ([`crate::fluidize_cli::write_run_scene`]).
pub fn write_scene(dir: &Path, run: &Planned) -> Result<PathBuf, String> {
    write_run_scene(&dir.join(&run.name), &run.toml, run.packing, true)
        .map_err(|e| format!("run `{}`: {e}", run.name))
}

/// `DIR/batch/plan.json`: the batch's runs and how they were started.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Plan {
    /// The spec file, absolute.
    pub spec: PathBuf,
    /// `local` or `slurm`: the backend of the last submission.
    pub backend: String,
    /// Worker threads of every run.
    pub threads: usize,
    /// The runs' names, in the spec's order.
    pub runs: Vec<String>,
}

impl Plan {
    fn path(dir: &Path) -> PathBuf {
        folder(dir).join("plan.json")
    }

    /// Writes the plan atomically.
    pub fn write(&self, dir: &Path) -> Result<(), String> {
        std::fs::create_dir_all(folder(dir))
            .map_err(|e| format!("cannot create {}: {e}", folder(dir).display()))?;
        let text = serde_json::to_string_pretty(self).map_err(|e| e.to_string())?;
        atomic::write(&Self::path(dir), |w| {
            std::io::Write::write_all(w, text.as_bytes())
        })
        .map_err(|e| e.to_string())
    }

    /// Reads the plan of the batch in `dir`.
    pub fn read(dir: &Path) -> Result<Plan, String> {
        let path = Self::path(dir);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            format!(
                "cannot read {}: {e}; is {} the directory of a batch (`lbm-service batch SPEC --out DIR`)?",
                path.display(),
                dir.display()
            )
        })?;
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::super::spec::tests::parse;
    use super::*;

    fn spec_in_workspace(text: &str) -> (Spec, PathBuf) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/batch.toml");
        (parse(text).expect("spec"), path)
    }

    #[test]
    fn a_sweep_expands_to_runs_named_after_set_and_velocity() {
        let (spec, path) = spec_in_workspace(
            r#"
[[run]]
name = "short"
scene = "channel/fixed_disk.toml"
set = { "run.steps" = 200, "output.checkpoint_every_steps" = 100 }

[[sweep]]
name = "s10"
fluidize = { sample = "S10", params = ["A", "I"], velocity = { from = 0.08, to = 0.20, step = 0.02 }, until = "chimney" }
set = { "run.duration_s" = 0.5 }
"#,
        );
        let runs = expand(&spec, &path).unwrap();
        let names: Vec<&str> = runs.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names.len(), 15);
        assert_eq!(&names[..3], ["short", "s10-A-0.08", "s10-A-0.10"]);
        assert_eq!(names[8], "s10-I-0.08");
        assert_eq!(names[14], "s10-I-0.20");
        let short: Scene = toml::from_str(&runs[0].toml).unwrap();
        assert_eq!(short.run.steps, Some(200));
        assert!(short.dem.unwrap().packing_file.unwrap().is_absolute());
        let swept: Scene = toml::from_str(&runs[1].toml).unwrap();
        assert_eq!(swept.run.duration_s, Some(0.5));
        // Written where it runs, with its packing, it is a valid scene; so is the run's.
        let dir = std::env::temp_dir().join(format!("chimney-plan-{}", std::process::id()));
        for run in [&runs[0], &runs[1]] {
            let path = write_scene(&dir, run).unwrap();
            assert_eq!(path, dir.join(&run.name).join("scene.toml"));
            Scene::load(&path).unwrap();
        }
        assert!(dir.join("s10-A-0.08/packing.txt").is_file());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_missing_scene_a_bad_override_an_unknown_sample_and_a_duplicate_are_named() {
        let cases = [
            (
                "[[run]]\nname = \"a\"\nscene = \"nowhere.toml\"\n",
                "run `a`: cannot read scene file",
            ),
            (
                "[[run]]\nname = \"a\"\nscene = \"channel/fixed_disk.toml\"\nset = { \"run.stepz\" = 3 }\n",
                "unknown field `stepz`",
            ),
            (
                "[[run]]\nname = \"a\"\nscene = \"channel/fixed_disk.toml\"\nset = { \"run.steps.x\" = 3 }\n",
                "`run.steps` is of type integer",
            ),
            (
                "[[run]]\nname = \"a\"\nscene = \"channel/fixed_disk.toml\"\nset = { \"fluid.viscosity_m2_s\" = -1.0 }\n",
                "fluid.viscosity_m2_s",
            ),
            (
                "[[sweep]]\nname = \"s\"\nfluidize = { sample = \"S11\", params = \"A\", velocity = [0.1] }\n",
                "not a sample of Table I",
            ),
            (
                "[[sweep]]\nname = \"s\"\nfluidize = { sample = \"S10\", params = \"Z\", velocity = [0.1] }\n",
                "not a set of Table II",
            ),
            (
                "[[sweep]]\nname = \"s\"\nfluidize = { sample = \"S10\", params = [], velocity = [0.1] }\n",
                "fluidize.params is empty",
            ),
            (
                "[[sweep]]\nname = \"s\"\nfluidize = { sample = \"S10\", params = \"A\", velocity = [0.1] }\nset = { \"fluid.nodez\" = 3 }\n",
                "unknown field `nodez`",
            ),
            (
                "[[run]]\nname = \"s-A-0.10\"\nscene = \"channel/fixed_disk.toml\"\n[[sweep]]\nname = \"s\"\nfluidize = { sample = \"S10\", params = \"A\", velocity = [0.1] }\n",
                "`s-A-0.10` occurs twice",
            ),
        ];
        for (text, what) in cases {
            let (spec, path) = spec_in_workspace(text);
            let e = expand(&spec, &path).unwrap_err().to_string();
            assert!(e.contains(what), "{text}\n→ {e}");
        }
    }
}
