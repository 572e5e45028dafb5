//! The `[dem]` table: particles, contact law, walls, packing. (Filled by the DEM issue.)

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::SceneError;

/// The particle half of a scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemSection {}

impl DemSection {
    /// Checks the section; relative file names are resolved against `base_dir`.
    pub fn validate(&self, _base_dir: &Path) -> Result<(), SceneError> {
        Ok(())
    }
}
