//! The DEM adapter's half of a checkpoint (`dem.bin`, see `protocol::checkpoint`): the
//! coupling step and the integrator state of the model ([`DemState`]), written when the
//! service asks for it and read back when a run is resumed.

use std::path::{Path, PathBuf};

use protocol::checkpoint::file::{self, Kind};
use protocol::checkpoint::{partial_dir, DEM_FILE};
use serde::{Deserialize, Serialize};

use crate::model::{DemState, RestoreError};
use crate::Dem;

/// Version of [`Record`]'s fields.
const RECORD_VERSION: u32 = 1;

#[derive(Debug, Serialize, Deserialize)]
struct Record {
    version: u32,
    /// Coupling steps done: the restored adapter sends `ParticleState[coupling_step]` first.
    coupling_step: u64,
    /// DEM sub-steps per coupling step, checked against the scene's.
    substeps: u32,
    state: DemState,
}

/// Why the adapter's checkpoint could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Writing failed.
    #[error(transparent)]
    Write(#[from] file::WriteError),
    /// Reading failed (missing, truncated, corrupt, other format).
    #[error(transparent)]
    Read(#[from] file::ReadError),
    /// The record is of another version.
    #[error("{path} holds a DEM state record of version {found}, this adapter reads version {RECORD_VERSION}: resume with the program that wrote it")]
    Version {
        /// The file.
        path: PathBuf,
        /// Its version.
        found: u32,
    },
    /// The scene's `dem.substeps` changed.
    #[error("{path} was written with dem.substeps = {found}, the scene has {expected}: the scene changed since the checkpoint")]
    Substeps {
        /// The file.
        path: PathBuf,
        /// The scene's.
        expected: u32,
        /// The checkpoint's.
        found: u32,
    },
    /// The state does not fit the scene's model.
    #[error("{path}: {source}")]
    Restore {
        /// The file.
        path: PathBuf,
        /// What does not fit.
        source: RestoreError,
    },
}

/// Writes the state of `dem` after `coupling_step` coupling steps into the partial
/// checkpoint directory of that step under `root` (`RUN_DIR/checkpoints`), synced.
pub fn write(
    root: &Path,
    coupling_step: u64,
    substeps: u32,
    dem: &Dem,
) -> Result<PathBuf, CheckpointError> {
    let dir = partial_dir(root, coupling_step);
    std::fs::create_dir_all(&dir).map_err(|source| file::WriteError::Io {
        path: dir.clone(),
        source,
    })?;
    let path = dir.join(DEM_FILE);
    let record = Record {
        version: RECORD_VERSION,
        coupling_step,
        substeps,
        state: dem.snapshot(),
    };
    file::write(&path, Kind::Dem, &record, &[])?;
    Ok(path)
}

/// Restores `dem` (built from the run's scene) from the `dem.bin` at `path`; returns the
/// coupling step to continue from.
pub fn restore(path: &Path, substeps: u32, dem: &mut Dem) -> Result<u64, CheckpointError> {
    let (record, _, _): (Record, _, _) = file::read(path, Kind::Dem)?;
    let p = || path.to_path_buf();
    if record.version != RECORD_VERSION {
        return Err(CheckpointError::Version {
            path: p(),
            found: record.version,
        });
    }
    if record.substeps != substeps {
        return Err(CheckpointError::Substeps {
            path: p(),
            expected: substeps,
            found: record.substeps,
        });
    }
    dem.restore(&record.state)
        .map_err(|source| CheckpointError::Restore { path: p(), source })?;
    Ok(record.coupling_step)
}
