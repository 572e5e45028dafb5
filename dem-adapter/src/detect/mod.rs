//! Contact detection behind a narrow trait. A detector only finds *candidate* pairs: every
//! disk pair and disk–wall pair whose gap (centre distance minus radii) is below a range
//! (the Verlet skin). The model then puts the candidates in canonical order (disk pairs
//! sorted by `(i, j)`, `i < j`, then disk–wall pairs sorted by `(i, wall)`) and computes
//! the exact overlaps with the shared geometry of [`crate::contact`] at every step, so the
//! forces, and the trajectories, do not depend on the detector to the last bit.

pub mod cell_list;
pub mod rapier;

pub use cell_list::CellList;
pub use rapier::RapierDetector;

use crate::walls::Wall;

/// Candidate pairs found by a detector.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Candidates {
    /// Disk pairs `[i, j]` with `i < j`.
    pub pairs: Vec<[u32; 2]>,
    /// Disk–wall pairs `[i, wall]`.
    pub walls: Vec<[u32; 2]>,
}

impl Candidates {
    /// Empties both lists, keeping their storage.
    pub fn clear(&mut self) {
        self.pairs.clear();
        self.walls.clear();
    }

    /// Sorts both lists and removes duplicates: the canonical order forces are summed in.
    pub fn canonicalize(&mut self) {
        self.pairs.sort_unstable();
        self.pairs.dedup();
        self.walls.sort_unstable();
        self.walls.dedup();
    }
}

/// A contact detection backend.
pub trait ContactDetector: Send {
    /// The backend's name as written in scenes.
    fn name(&self) -> &'static str;

    /// Writes into `out` (cleared first) every disk pair and disk–wall pair whose gap is
    /// below `range`. More pairs are allowed, none may be missing; the order is free.
    fn candidates(
        &mut self,
        positions: &[[f64; 2]],
        radii: &[f64],
        walls: &[Wall],
        range: f64,
        out: &mut Candidates,
    );
}

/// Which contact detector finds the touching pairs (a scene's `dem.backend`, mapped by
/// `setup`). Detection only: the contact law, the integrator and the order in which forces
/// are summed are the same for both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Backend {
    /// The native cell list.
    #[default]
    CellList,
    /// rapier2d-f64's broad and narrow phases.
    Rapier,
}

/// The detector of a backend.
pub fn detector(backend: Backend) -> Box<dyn ContactDetector> {
    match backend {
        Backend::CellList => Box::new(CellList::default()),
        Backend::Rapier => Box::new(RapierDetector::default()),
    }
}
