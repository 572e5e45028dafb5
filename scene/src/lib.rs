//! Scene files of the chimney co-simulation: TOML, SI units, typed with serde and
//! `deny_unknown_fields`; their packing files (`packing`); the conversion between SI and
//! lattice units that their derived quantities use (`units`).
//!
//! Which stages a run needs follows from what the scene contains: a scene with a `[fluid]`
//! table has a lattice, a scene with a `[dem]` table has particles. A scene is loaded with
//! [`Scene::load`], which parses it and then [`Scene::validate`]s every section, so that an
//! invalid scene is refused before anything runs, with an error naming the key and the fix.

pub mod coupling;
pub mod dem;
pub mod error;
pub mod fluid;
pub mod fluidization;
pub mod initial;
pub mod inlet;
pub mod memory;
pub mod obstacle;
pub mod output;
pub mod overrides;
pub mod packing;
pub mod pair;
pub mod run;
pub mod units;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use error::SceneError;

/// A whole scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Free text shown in logs and summaries.
    #[serde(default)]
    pub title: String,
    /// How long the run lasts and when it stops.
    pub run: run::RunSection,
    /// The fluid: lattice, material, collision operator, boundaries. Absent: no lattice.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fluid: Option<fluid::FluidSection>,
    /// The particles. Absent: no DEM and no coupling.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dem: Option<dem::DemSection>,
    /// How the fluid sees the particles (scenes with both `[fluid]` and `[dem]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupling: Option<coupling::CouplingSection>,
    /// A localized-fluidization run: settling, injection through the bottom aperture,
    /// and the analysis of the fluidized zone (scenes with `[fluid]` and `[dem]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fluidization: Option<fluidization::FluidizationSection>,
    /// Line probes sampled at the end of a fluid run.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub probe: Vec<fluid::Probe>,
    /// What is written and how often.
    #[serde(default)]
    pub output: output::OutputSection,
}

impl Scene {
    /// Parses a scene from TOML text and validates it. `origin` names the text in errors.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, SceneError> {
        let scene: Scene = toml::from_str(text).map_err(|e| SceneError::Parse {
            path: origin.to_path_buf(),
            message: e
                .to_string()
                .lines()
                .map(|l| error::shortened(l.to_string(), error::MAX_PARSE_LINE))
                .collect::<Vec<_>>()
                .join("\n"),
        })?;
        scene.validate(origin.parent().unwrap_or(Path::new(".")))?;
        Ok(scene)
    }

    /// Reads, parses and validates a scene file.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|e| SceneError::Read {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Checks every section; relative file names are resolved against `base_dir`.
    pub fn validate(&self, base_dir: &Path) -> Result<(), SceneError> {
        self.run.validate()?;
        if self.fluid.is_none() && self.dem.is_none() {
            return Err(SceneError::invalid(
                "fluid",
                "absent",
                "a scene needs a [fluid] table, a [dem] table, or both",
                "add a [fluid] table (see scenarios/cavity/re100.toml) or a [dem] table",
            ));
        }
        if let Some(fluid) = &self.fluid {
            fluid.validate(&self.run, &self.probe)?;
            if let Some(field) = &fluid.initial_field {
                field.validate(fluid, base_dir)?;
            }
        } else if !self.probe.is_empty() {
            return Err(SceneError::invalid(
                "probe",
                "present",
                "line probes sample the fluid",
                "remove the [[probe]] tables or add a [fluid] table",
            ));
        }
        if let Some(c) = &self.coupling {
            if self.fluid.is_none() || self.dem.is_none() {
                return Err(SceneError::invalid(
                    "coupling",
                    "present",
                    "[coupling] needs both a [fluid] and a [dem] table",
                    "remove [coupling] or add the missing table",
                ));
            }
            c.validate()?;
        }
        if let Some(dem) = &self.dem {
            dem.validate(base_dir)?;
        }
        if let (Some(fluid), Some(dem), Some(_)) = (&self.fluid, &self.dem, &self.coupling) {
            // The container's side walls stand at x = 0 and x = width; grains beyond the
            // lattice's width would leave the fluid (a narrower box is a choice, a wider one
            // an error). Half a node of slack for decimal widths.
            let lattice_width = fluid.size_m()[0];
            let width = dem.container.width_m;
            if width > lattice_width + 0.5 * fluid.spacing_m {
                return Err(SceneError::invalid(
                    "dem.container.width_m",
                    width,
                    format!(
                        "exceeds the fluid domain's width, `fluid.nodes_x` × `fluid.spacing_m` \
                         = {lattice_width:e} m: grains beyond it would leave the lattice"
                    ),
                    format!("set `dem.container.width_m` to at most {lattice_width:e}"),
                ));
            }
        }
        if let Some(fz) = &self.fluidization {
            fz.validate()?;
            let fluid = match (&self.fluid, &self.dem) {
                (Some(f), Some(_)) => f,
                _ => {
                    return Err(SceneError::invalid(
                        "fluidization",
                        "present",
                        "a fluidization run needs both a [fluid] and a [dem] table",
                        "add the missing table, or remove [fluidization]",
                    ))
                }
            };
            if fluid.aperture().is_none() {
                return Err(SceneError::invalid(
                    "fluidization",
                    "present",
                    "a fluidization run injects through an aperture: a [[fluid.inlet]] \
                     (periodic domain) or a [[fluid.boundaries.patch]] with \
                     `side = \"bottom\"` and a velocity condition, none of which the scene has",
                    "add the aperture, e.g. a bottom patch `from_m = …, to_m = …, \
                     condition = { kind = \"velocity\", velocity_m_s = [0.0, 0.1] }` \
                     (docs/fluidization.md)",
                ));
            }
        }
        self.output.validate()
    }

    /// The coupling settings of a scene with fluid and particles (defaults if absent).
    pub fn coupling_or_default(&self) -> coupling::CouplingSection {
        self.coupling.clone().unwrap_or_default()
    }

    /// Resolves a path given in the scene relative to the scene file's directory.
    pub fn resolve(base_dir: &Path, file: &Path) -> PathBuf {
        if file.is_absolute() {
            file.to_path_buf()
        } else {
            base_dir.join(file)
        }
    }
}
