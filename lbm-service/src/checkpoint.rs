//! The LBM service's half of a coupled run's checkpoints, their completion, and the
//! restart from the newest one (see `protocol::checkpoint` for the directory layout and
//! `protocol::coupling` for the exchange that cuts the run).
//!
//! `fluid.bin` holds, after `n` coupling steps: the post-collision populations
//! (`Fluid::stored_values`: raw `f64`, `[y][i][x]`, whatever layout the in-place array
//! holds them in), the centre and radius each grain's coupling state was computed at (the
//! partially saturated map's footprints, [`ParticleMap::footprint_disks`], or the
//! interpolated coupling's nodes and links, [`GrainWalls::disks`], so that a restart keeps
//! the same and recomputes them at the same steps),
//! and a record ([`ServiceState`]) with the fluidization controller's state and the
//! lengths of the files written row by row, which a restart cuts back to.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use protocol::checkpoint::file::{self, FileInfo, Kind};
use protocol::checkpoint::{self as layout, DirError, FileEntry, Manifest, MANIFEST_FORMAT};
use protocol::messages::PROTOCOL_VERSION;
use serde::{Deserialize, Serialize};

use crate::fluidization::control::InjectionState;
use crate::kernel::psm::Disk;
#[cfg(doc)]
use crate::kernel::{ibb::GrainWalls, psm::ParticleMap};

/// Version of [`ServiceState`]'s fields.
pub const RECORD_VERSION: u32 = 2;

/// The oldest coupling protocol version whose checkpoints a run resumes. Versions 3 and 4
/// changed only the handshake (the particles' hash) and the exchange (the adapter's
/// interrupt), not what a checkpoint holds, which the manifest's own `format` and the
/// record's [`RECORD_VERSION`] version.
pub const OLDEST_RESUMABLE_PROTOCOL: u32 = 2;

/// The service's record in `fluid.bin`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ServiceState {
    /// [`RECORD_VERSION`].
    pub version: u32,
    /// Coupling steps done.
    pub step: u64,
    /// Lattice nodes `[nx, ny]`.
    pub nodes: [usize; 2],
    /// Particles.
    pub particles: usize,
    /// The fluidization controller, for scenes with `[fluidization]`.
    pub injection: Option<InjectionState>,
    /// Files written row by row (name in the run directory) and their length in bytes.
    pub outputs: Vec<(String, u64)>,
    /// The steps this run was resumed from before, oldest first.
    pub resumed_from: Vec<u64>,
    /// Whether this is the checkpoint of the run's end.
    pub finished: bool,
    /// Wall time of the run up to this checkpoint, over all its parts.
    #[serde(default)]
    pub wall: WallTimes,
}

/// Wall times of a run that has been cut into parts by restarts, s: each part adds its own
/// up to its last checkpoint (what a killed part computed after it is lost and not counted).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct WallTimes {
    /// The whole run loop.
    pub run_s: f64,
    /// The fluidization analysis.
    pub analysis_s: f64,
    /// The frames and the animation.
    pub pictures_s: f64,
    /// Writing the fluid half of the checkpoints (absent from records written before it
    /// was kept: zero).
    #[serde(default)]
    pub checkpoints_s: f64,
}

impl ServiceState {
    /// The recorded length of output file `name`.
    pub fn output_len(&self, name: &str) -> Option<u64> {
        self.outputs
            .iter()
            .find(|(n, _)| n == name)
            .map(|&(_, l)| l)
    }
}

/// What a run continues from: the checkpoint's directory and manifest, the service's
/// record, the populations and the footprint disks.
#[derive(Debug)]
pub struct Restart {
    /// The checkpoint directory (`DIR/checkpoints/step_<n>`).
    pub dir: PathBuf,
    /// Its manifest.
    pub manifest: Manifest,
    /// The service's record.
    pub state: ServiceState,
    /// `Fluid::f` after `state.step` steps.
    pub populations: Vec<f64>,
    /// The disks the coupling's state was computed for, one per grain
    /// ([`ParticleMap::footprint_disks`] or [`GrainWalls::disks`]).
    pub footprints: Vec<Disk>,
}

impl Restart {
    /// The adapter's file of the checkpoint.
    pub fn dem_file(&self) -> PathBuf {
        self.dir.join(layout::DEM_FILE)
    }
}

/// Why a checkpoint could not be written.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// A file could not be written.
    #[error(transparent)]
    File(#[from] file::WriteError),
    /// The adapter's half could not be checked.
    #[error("the DEM adapter's half of checkpoint step {step}: {source}")]
    AdapterFile {
        /// The step.
        step: u64,
        /// Why.
        source: file::ReadError,
    },
    /// The directory could not be handled.
    #[error(transparent)]
    Dir(#[from] DirError),
}

/// A checkpoint that was not written, and what the run directory holds instead: the
/// checkpoint's partial directory is removed (both halves), the earlier checkpoints are
/// left as they were.
#[derive(Debug, thiserror::Error)]
#[error(
    "the checkpoint of step {step} was not written: {source}; {}",
    aftermath(.partial, .left.as_deref(), .kept.as_deref())
)]
pub struct NotWritten {
    /// The step of the checkpoint.
    pub step: u64,
    /// Why (boxed: the error travels up the run loop's results).
    #[source]
    pub source: Box<CheckpointError>,
    /// Its partial directory.
    pub partial: PathBuf,
    /// Why the partial directory could not be removed, if it could not.
    pub left: Option<String>,
    /// The newest complete checkpoint, which a resume continues from.
    pub kept: Option<PathBuf>,
}

/// What [`NotWritten`] left: the partial directory removed or not, the checkpoint kept.
fn aftermath(partial: &Path, left: Option<&str>, kept: Option<&Path>) -> String {
    let partial = match left {
        None => format!("its partial directory {} was removed", partial.display()),
        Some(why) => format!(
            "its partial directory {} could not be removed ({why}): delete it by hand",
            partial.display()
        ),
    };
    match kept {
        Some(dir) => format!(
            "{partial}; the newest complete checkpoint, {}, is kept (`lbm-service resume` \
             continues from it)",
            dir.display()
        ),
        None => format!("{partial}; the run wrote no checkpoint before"),
    }
}

/// Why a run cannot be resumed from its newest checkpoint.
#[derive(Debug, thiserror::Error)]
pub enum ResumeError {
    /// The run directory holds no checkpoint.
    #[error("no checkpoint in {0}: the run wrote none (it stopped before its first, or ran with both `output.checkpoint_every_*` keys 0, or with an adapter started without --checkpoint-dir); start it anew with `lbm-service run`")]
    None(PathBuf),
    /// The checkpoint directory is incomplete or unreadable.
    #[error(transparent)]
    Dir(#[from] DirError),
    /// `scene.toml` differs from the one the checkpoint was taken of.
    #[error("{scene} changed since checkpoint {dir} was written (scene hash now {now:016x}, the checkpoint's {then:016x}): a checkpoint continues only the scene it was taken of; restore the scene file, or start a new run with `lbm-service run` in another directory")]
    SceneChanged {
        /// The scene file.
        scene: PathBuf,
        /// The checkpoint.
        dir: PathBuf,
        /// Hash of the file now.
        now: u64,
        /// Hash recorded.
        then: u64,
    },
    /// Written by a program speaking another protocol version.
    #[error("checkpoint {dir} was written with coupling protocol version {found}, this lbm-service resumes versions {OLDEST_RESUMABLE_PROTOCOL} to {PROTOCOL_VERSION}: resume it with the version that wrote it, or start the run anew")]
    Protocol {
        /// The checkpoint.
        dir: PathBuf,
        /// Its version.
        found: u32,
    },
    /// Another lattice.
    #[error("checkpoint {dir} holds a {found:?} lattice, the scene's is {scene:?} (`fluid.nodes_x`, `fluid.nodes_y`): the checkpoint belongs to another scene")]
    Lattice {
        /// The checkpoint.
        dir: PathBuf,
        /// Its nodes.
        found: [usize; 2],
        /// The scene's.
        scene: [usize; 2],
    },
    /// Another particle count.
    #[error("checkpoint {dir} holds {found} particles, the scene's packing {scene}: the checkpoint belongs to another scene or packing")]
    Particles {
        /// The checkpoint.
        dir: PathBuf,
        /// Its count.
        found: usize,
        /// The scene's.
        scene: usize,
    },
    /// A file the manifest lists is missing or differs from what it records.
    #[error("checkpoint {dir}: {what}; the checkpoint is damaged: remove {dir} to resume from the one before it")]
    File {
        /// The checkpoint.
        dir: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// Written without the grains' positions, as checkpoints of interpolated-coupling
    /// runs were before `fluid.bin` held them.
    #[error("checkpoint {dir} holds no grain positions, which an interpolated-coupling run (`[coupling] method = \"bouzidi\"`) needs to continue exactly; it was written by an earlier lbm-service: run the scene again from the start (`lbm-service run DIR/scene.toml --out NEW_DIR`)")]
    NoGrains {
        /// The checkpoint.
        dir: PathBuf,
    },
    /// A file does not read.
    #[error("{0}; remove the checkpoint directory to resume from the one before it")]
    Read(#[from] file::ReadError),
    /// The checkpoint is of the run's end.
    #[error(
        "the run ended at step {step} ({dir} is its final checkpoint): there is nothing to resume"
    )]
    Finished {
        /// The step.
        step: u64,
        /// The checkpoint.
        dir: PathBuf,
    },
}

/// When the service asks for checkpoints, and the one in progress.
#[derive(Debug)]
pub struct Schedule {
    /// `DIR/checkpoints`.
    pub root: PathBuf,
    /// Every this many steps.
    pub every_steps: Option<u64>,
    /// Every this much wall time.
    pub interval: Option<Duration>,
    last: Instant,
    /// The step of the checkpoint whose adapter half is being written.
    pub pending: Option<u64>,
}

impl Schedule {
    /// A schedule writing into `root`.
    pub fn new(root: PathBuf, every_steps: Option<u64>, interval: Option<Duration>) -> Self {
        Schedule {
            root,
            every_steps,
            interval,
            last: Instant::now(),
            pending: None,
        }
    }

    /// Whether a checkpoint is due after `done` steps by count or by time.
    pub fn due(&self, done: u64) -> bool {
        self.every_steps.is_some_and(|n| done.is_multiple_of(n))
            || self.interval.is_some_and(|t| self.last.elapsed() >= t)
    }

    /// Starts the checkpoint of step `n`: its partial directory exists when this returns,
    /// for the adapter to write into.
    pub fn begin(&mut self, n: u64) -> Result<(), NotWritten> {
        layout::begin(&self.root, n).map_err(|e| self.abandon(n, e.into()))?;
        self.pending = Some(n);
        Ok(())
    }

    /// Completes the pending checkpoint of step `state.step`: writes `fluid.bin`, checks
    /// that the adapter's `dem.bin` is there, writes the manifest, renames the directory
    /// into place and keeps the newest two. Returns the checkpoint's directory. A failure
    /// before the rename leaves no partial directory. That an older checkpoint could not
    /// be deleted is a warning: the new one is complete.
    pub fn complete(
        &mut self,
        state: &ServiceState,
        populations: &[f64],
        coupled: &[Disk],
        scene_hash: u64,
    ) -> Result<PathBuf, NotWritten> {
        let n = state.step;
        self.pending = None;
        let dir = self
            .write(state, populations, coupled, scene_hash)
            .map_err(|e| self.abandon(n, e))?;
        if let Err(e) = layout::prune(&self.root) {
            eprintln!("warning: {e}; delete the older checkpoints by hand");
        }
        self.last = Instant::now();
        Ok(dir)
    }

    /// Removes what the pending checkpoint wrote so far (a run that ends while the adapter
    /// writes its half: the adapter failed, died or stopped).
    pub fn discard_pending(&mut self) -> Result<(), DirError> {
        match self.pending.take() {
            Some(n) => layout::discard(&self.root, n),
            None => Ok(()),
        }
    }

    /// The failure of the checkpoint of step `n`, after its partial directory is removed.
    fn abandon(&self, n: u64, source: CheckpointError) -> NotWritten {
        let left = layout::discard(&self.root, n).err().map(|e| e.to_string());
        let kept = layout::list(&self.root)
            .ok()
            .and_then(|l| {
                l.into_iter()
                    .find(|(_, d)| layout::load_manifest(d).is_ok())
            })
            .map(|(_, d)| d);
        NotWritten {
            step: n,
            source: Box::new(source),
            partial: layout::partial_dir(&self.root, n),
            left,
            kept,
        }
    }

    /// Both halves and the manifest of the checkpoint of step `state.step`, renamed into
    /// place.
    fn write(
        &self,
        state: &ServiceState,
        populations: &[f64],
        coupled: &[Disk],
        scene_hash: u64,
    ) -> Result<PathBuf, CheckpointError> {
        let n = state.step;
        let partial = layout::partial_dir(&self.root, n);
        let fluid = write_fluid(
            &partial.join(layout::FLUID_FILE),
            state,
            populations,
            coupled,
        )?;
        let dem = file::info(&partial.join(layout::DEM_FILE))
            .map_err(|source| CheckpointError::AdapterFile { step: n, source })?;
        let entry = |name: &str, i: FileInfo| FileEntry {
            name: name.into(),
            size: i.size,
            checksum: i.hash,
        };
        let manifest = Manifest {
            format: MANIFEST_FORMAT,
            step: n,
            protocol_version: PROTOCOL_VERSION,
            scene_hash,
            nodes: state.nodes,
            particles: state.particles,
            files: vec![
                entry(layout::FLUID_FILE, fluid),
                entry(layout::DEM_FILE, dem),
            ],
        };
        Ok(layout::complete(&self.root, &partial, &manifest)?)
    }
}

/// Writes the service's half of a checkpoint: the populations and the disks `coupled`
/// the coupling's state was computed for.
pub fn write_fluid(
    path: &Path,
    state: &ServiceState,
    populations: &[f64],
    coupled: &[Disk],
) -> Result<FileInfo, file::WriteError> {
    let footprints: Vec<f64> = coupled.iter().flat_map(|d| [d.x, d.y, d.radius]).collect();
    file::write(path, Kind::Fluid, state, &[populations, &footprints])
}

/// Loads the newest checkpoint of the run directory `run` for a scene whose
/// `scene.toml` hashes to `scene_hash`, with a `nodes` lattice and `particles`
/// particles, refusing a checkpoint that does not fit.
pub fn load_newest(
    run: &Path,
    scene_hash: u64,
    nodes: [usize; 2],
    particles: usize,
) -> Result<Restart, ResumeError> {
    let root = run.join(layout::FOLDER);
    let (_, dir) = layout::list(&root)?
        .into_iter()
        .next()
        .ok_or_else(|| ResumeError::None(root.clone()))?;
    let manifest = layout::load_manifest(&dir)?;
    let d = || dir.clone();
    if manifest.scene_hash != scene_hash {
        return Err(ResumeError::SceneChanged {
            scene: run.join("scene.toml"),
            dir: d(),
            now: scene_hash,
            then: manifest.scene_hash,
        });
    }
    if !(OLDEST_RESUMABLE_PROTOCOL..=PROTOCOL_VERSION).contains(&manifest.protocol_version) {
        return Err(ResumeError::Protocol {
            dir: d(),
            found: manifest.protocol_version,
        });
    }
    if manifest.nodes != nodes {
        return Err(ResumeError::Lattice {
            dir: d(),
            found: manifest.nodes,
            scene: nodes,
        });
    }
    if manifest.particles != particles {
        return Err(ResumeError::Particles {
            dir: d(),
            found: manifest.particles,
            scene: particles,
        });
    }
    let mut infos = Vec::new();
    for name in [layout::FLUID_FILE, layout::DEM_FILE] {
        let entry = manifest.file(name).ok_or_else(|| ResumeError::File {
            dir: d(),
            what: format!("its manifest lists no {name}"),
        })?;
        let path = dir.join(name);
        if !path.is_file() {
            return Err(ResumeError::File {
                dir: d(),
                what: format!("{name} is missing"),
            });
        }
        let kind = if name == layout::FLUID_FILE {
            Kind::Fluid
        } else {
            Kind::Dem
        };
        let info = if kind == Kind::Dem {
            file::verify(&path, kind)?
        } else {
            file::info(&path)?
        };
        if (info.size, info.hash) != (entry.size, entry.checksum) {
            return Err(ResumeError::File {
                dir: d(),
                what: format!(
                    "{name} has {} bytes and checksum {:016x}, the manifest records {} bytes and {:016x}",
                    info.size, info.hash, entry.size, entry.checksum
                ),
            });
        }
        infos.push(info);
    }
    let (state, mut arrays, _): (ServiceState, _, _) =
        file::read(&dir.join(layout::FLUID_FILE), Kind::Fluid)?;
    let damaged = |what: &str| ResumeError::File {
        dir: d(),
        what: what.into(),
    };
    if state.version != RECORD_VERSION {
        return Err(damaged(&format!(
            "fluid.bin holds a service record of version {}, this program reads {RECORD_VERSION}",
            state.version
        )));
    }
    if state.step != manifest.step || state.nodes != nodes || state.particles != particles {
        return Err(damaged("fluid.bin does not match its manifest"));
    }
    if arrays.len() != 2 {
        return Err(damaged(
            "fluid.bin holds other arrays than the populations and footprints",
        ));
    }
    let footprints = arrays.pop().unwrap_or_default();
    let populations = arrays.pop().unwrap_or_default();
    if populations.len() != nodes[0] * nodes[1] * crate::kernel::lattice::Q {
        return Err(damaged("fluid.bin's populations have the wrong length"));
    }
    if footprints.is_empty() && particles > 0 {
        return Err(ResumeError::NoGrains { dir: d() });
    }
    if footprints.len() != 3 * particles {
        return Err(damaged("fluid.bin's grain positions have the wrong length"));
    }
    if state.finished {
        return Err(ResumeError::Finished {
            step: state.step,
            dir: d(),
        });
    }
    let footprints = footprints
        .chunks_exact(3)
        .map(|c| Disk {
            x: c[0],
            y: c[1],
            radius: c[2],
            ..Disk::default()
        })
        .collect();
    Ok(Restart {
        dir,
        manifest,
        state,
        populations,
        footprints,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(step: u64) -> ServiceState {
        ServiceState {
            version: RECORD_VERSION,
            step,
            nodes: [1, 1],
            particles: 0,
            injection: None,
            outputs: Vec::new(),
            resumed_from: Vec::new(),
            finished: false,
            wall: WallTimes::default(),
        }
    }

    /// Regression: a checkpoint whose completion failed (here the adapter's half is
    /// missing) left its `.step_<n>.partial` directory behind. Now it is removed, the
    /// earlier checkpoint is kept and named, and a run that ends while the adapter writes
    /// its half removes that one's too.
    #[test]
    fn a_failed_checkpoint_leaves_no_partial_directory_and_keeps_the_earlier_one() {
        let root = std::env::temp_dir()
            .join(format!("chimney-ck-failed-{}", std::process::id()))
            .join(layout::FOLDER);
        let _ = std::fs::remove_dir_all(&root);
        let mut schedule = Schedule::new(root.clone(), Some(10), None);
        let populations = [0.0; crate::kernel::lattice::Q];
        schedule.begin(10).expect("begin");
        let dem = layout::partial_dir(&root, 10).join(layout::DEM_FILE);
        file::write(&dem, Kind::Dem, &0u32, &[]).expect("the adapter's half");
        let first = schedule
            .complete(&state(10), &populations, &[], 1)
            .expect("complete");
        assert_eq!(first, layout::step_dir(&root, 10));

        schedule.begin(20).expect("begin");
        let e = schedule
            .complete(&state(20), &populations, &[], 1)
            .expect_err("the adapter's half is missing");
        assert!(!layout::partial_dir(&root, 20).exists(), "left behind");
        assert!(
            layout::load_manifest(&first).is_ok(),
            "the earlier one is gone"
        );
        let msg = e.to_string();
        for needle in ["step 20 was not written", "removed", "step_10", "is kept"] {
            assert!(msg.contains(needle), "{needle:?} not in: {msg}");
        }

        schedule.begin(30).expect("begin");
        schedule.discard_pending().expect("discard");
        assert!(!layout::partial_dir(&root, 30).exists(), "left behind");
        assert_eq!(schedule.pending, None);
        let _ = std::fs::remove_dir_all(root.parent().expect("parent"));
    }
}
