//! Checkpoints of a coupled run: where they lie, what completes one, and which are kept.
//!
//! A run directory `DIR` holds its checkpoints in `DIR/checkpoints/`:
//!
//! ```text
//! DIR/checkpoints/step_<n>/          one complete checkpoint after n coupling steps
//!     fluid.bin                      the LBM service's state ([`file`] format, kind fluid)
//!     dem.bin                        the DEM adapter's state ([`file`] format, kind DEM)
//!     manifest.json                  [`Manifest`]: step, scene hash, protocol version,
//!                                    lattice, particles, each file's size and checksum
//! DIR/checkpoints/.step_<n>.partial/ a checkpoint being written (ignored when resuming,
//!                                    removed by [`discard`] if not completed)
//! ```
//!
//! Both sides write their file into [`partial_dir`] and sync it; the service, once it
//! holds both (the adapter's states of step `n` arrive only after its file is synced),
//! writes the manifest, syncs it, and renames the directory to [`step_dir`]: a directory
//! named `step_<n>` is complete. [`prune`] then keeps the newest [`KEEP`]. The exchange
//! that cuts the run is described in [`crate::coupling`].

pub mod file;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// Name of the checkpoint folder inside a run directory.
pub const FOLDER: &str = "checkpoints";
/// The LBM service's file.
pub const FLUID_FILE: &str = "fluid.bin";
/// The DEM adapter's file.
pub const DEM_FILE: &str = "dem.bin";
/// The manifest that completes a checkpoint.
pub const MANIFEST: &str = "manifest.json";
/// Complete checkpoints kept; older ones are deleted.
pub const KEEP: usize = 2;
/// Version of [`Manifest`]'s fields.
pub const MANIFEST_FORMAT: u32 = 1;

/// The directory of the complete checkpoint of step `n` under `root` (`DIR/checkpoints`).
pub fn step_dir(root: &Path, step: u64) -> PathBuf {
    root.join(format!("step_{step}"))
}

/// The directory both sides write the checkpoint of step `n` into before it is complete.
pub fn partial_dir(root: &Path, step: u64) -> PathBuf {
    root.join(format!(".step_{step}.partial"))
}

/// One file of a checkpoint, as written.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileEntry {
    /// File name inside the checkpoint directory.
    pub name: String,
    /// Bytes.
    pub size: u64,
    /// Its trailing FNV-1a 64 checksum ([`file`]).
    pub checksum: u64,
}

/// What a complete checkpoint holds, written last (`manifest.json`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: u32,
    /// Coupling steps done: the run continues with `ParticleState[step]`.
    pub step: u64,
    /// [`crate::messages::PROTOCOL_VERSION`] of the run.
    pub protocol_version: u32,
    /// [`crate::messages::scene_hash`] of the run directory's `scene.toml`.
    pub scene_hash: u64,
    /// Lattice nodes `[nx, ny]`.
    pub nodes: [usize; 2],
    /// Particles.
    pub particles: usize,
    /// The files of the checkpoint.
    pub files: Vec<FileEntry>,
}

impl Manifest {
    /// The entry of `name`, if listed.
    pub fn file(&self, name: &str) -> Option<&FileEntry> {
        self.files.iter().find(|f| f.name == name)
    }
}

/// Why a checkpoint directory could not be handled.
#[derive(Debug, thiserror::Error)]
pub enum DirError {
    /// A file-system operation failed.
    #[error("checkpoint {path}: {what}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// The reason.
        source: std::io::Error,
    },
    /// The manifest is missing or malformed.
    #[error("checkpoint {path} has no valid {MANIFEST} ({reason}): it is incomplete or damaged; remove it to resume from the one before")]
    Manifest {
        /// The directory.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

fn io<'a>(path: &'a Path, what: &'static str) -> impl FnOnce(std::io::Error) -> DirError + 'a {
    move |source| DirError::Io {
        path: path.to_path_buf(),
        what,
        source,
    }
}

fn sync_dir(dir: &Path) -> Result<(), DirError> {
    std::fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(io(dir, "sync the directory"))
}

/// Creates an empty [`partial_dir`] for step `n` (removing a leftover of a killed run).
pub fn begin(root: &Path, step: u64) -> Result<PathBuf, DirError> {
    let dir = partial_dir(root, step);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).map_err(io(&dir, "remove a leftover partial checkpoint"))?;
    }
    std::fs::create_dir_all(&dir).map_err(io(&dir, "create the directory"))?;
    Ok(dir)
}

/// Removes the [`partial_dir`] of step `n`, if there is one: what a checkpoint that was
/// not completed left (either side's file, whole or cut).
pub fn discard(root: &Path, step: u64) -> Result<(), DirError> {
    let dir = partial_dir(root, step);
    match std::fs::remove_dir_all(&dir) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(io(&dir, "remove the partial checkpoint")(e))
        }
        _ => Ok(()),
    }
}

/// Completes the checkpoint in `partial`: writes and syncs `manifest`, renames the
/// directory to [`step_dir`] (replacing one of the same step) and syncs `root`.
pub fn complete(root: &Path, partial: &Path, manifest: &Manifest) -> Result<PathBuf, DirError> {
    let text = serde_json::to_string_pretty(manifest).unwrap_or_default();
    let tmp = partial.join(format!("{MANIFEST}.tmp"));
    let path = partial.join(MANIFEST);
    std::fs::write(&tmp, text.as_bytes()).map_err(io(&tmp, "write the manifest"))?;
    std::fs::File::open(&tmp)
        .and_then(|f| f.sync_all())
        .map_err(io(&tmp, "sync the manifest"))?;
    std::fs::rename(&tmp, &path).map_err(io(&path, "rename the manifest"))?;
    sync_dir(partial)?;
    let done = step_dir(root, manifest.step);
    if done.exists() {
        std::fs::remove_dir_all(&done).map_err(io(&done, "replace the checkpoint"))?;
    }
    std::fs::rename(partial, &done).map_err(io(&done, "rename the checkpoint into place"))?;
    sync_dir(root)?;
    Ok(done)
}

/// The `step_<n>` directories under `root`, newest first (complete or not: a directory
/// is complete when its manifest reads, see [`load_manifest`]).
pub fn list(root: &Path) -> Result<Vec<(u64, PathBuf)>, DirError> {
    let entries = match std::fs::read_dir(root) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(root, "list the checkpoints")(e)),
    };
    let mut found: Vec<(u64, PathBuf)> = entries
        .filter_map(Result::ok)
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let step = name.strip_prefix("step_")?.parse().ok()?;
            e.path().is_dir().then(|| (step, e.path()))
        })
        .collect();
    found.sort_by_key(|s| std::cmp::Reverse(s.0));
    Ok(found)
}

/// Reads the manifest of a checkpoint directory.
pub fn load_manifest(dir: &Path) -> Result<Manifest, DirError> {
    let path = dir.join(MANIFEST);
    let bad = |reason: String| DirError::Manifest {
        path: dir.to_path_buf(),
        reason,
    };
    let text = std::fs::read_to_string(&path).map_err(|e| bad(e.to_string()))?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    if m.format != MANIFEST_FORMAT {
        return Err(bad(format!(
            "manifest format {}, this program reads {MANIFEST_FORMAT}",
            m.format
        )));
    }
    Ok(m)
}

/// Deletes all but the newest [`KEEP`] complete checkpoints and every partial directory
/// under `root`.
pub fn prune(root: &Path) -> Result<(), DirError> {
    for (_, dir) in list(root)?.into_iter().skip(KEEP) {
        std::fs::remove_dir_all(&dir).map_err(io(&dir, "delete an old checkpoint"))?;
    }
    if let Ok(entries) = std::fs::read_dir(root) {
        for e in entries.filter_map(Result::ok) {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with(".step_") && name.ends_with(".partial") {
                let p = e.path();
                std::fs::remove_dir_all(&p).map_err(io(&p, "delete a partial checkpoint"))?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest(step: u64) -> Manifest {
        Manifest {
            format: MANIFEST_FORMAT,
            step,
            protocol_version: crate::messages::PROTOCOL_VERSION,
            scene_hash: 0xfeed_beef_0000_0001,
            nodes: [250, 160],
            particles: 150,
            files: vec![FileEntry {
                name: FLUID_FILE.into(),
                size: 10,
                checksum: u64::MAX,
            }],
        }
    }

    #[test]
    fn completed_checkpoints_are_listed_newest_first_and_two_are_kept() {
        let root = std::env::temp_dir().join(format!("chimney-ckdir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        for step in [100, 300, 200] {
            let p = begin(&root, step).expect("begin");
            std::fs::write(p.join(FLUID_FILE), b"x").expect("file");
            let done = complete(&root, &p, &manifest(step)).expect("complete");
            assert_eq!(done, step_dir(&root, step));
            assert!(!p.exists());
        }
        let abandoned = begin(&root, 350).expect("partial");
        std::fs::write(abandoned.join(FLUID_FILE), b"cut").expect("file");
        discard(&root, 350).expect("discard");
        assert!(!abandoned.exists());
        discard(&root, 350).expect("nothing to discard");
        let stale = begin(&root, 400).expect("partial");
        let steps = |r: &Path| {
            list(r)
                .expect("list")
                .iter()
                .map(|s| s.0)
                .collect::<Vec<_>>()
        };
        assert_eq!(steps(&root), vec![300, 200, 100]);
        assert_eq!(
            load_manifest(&step_dir(&root, 200)).expect("m"),
            manifest(200)
        );
        prune(&root).expect("prune");
        assert_eq!(steps(&root), vec![300, 200]);
        assert!(!stale.exists());
        std::fs::remove_file(step_dir(&root, 300).join(MANIFEST)).expect("rm");
        let e = load_manifest(&step_dir(&root, 300)).expect_err("no manifest");
        assert!(e.to_string().contains("incomplete"), "{e}");
        let _ = std::fs::remove_dir_all(&root);
    }
}
