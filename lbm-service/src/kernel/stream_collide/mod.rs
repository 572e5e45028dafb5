//! The fused stream–collide kernel, in place on one population array (the AA pattern,
//! `aa`).
//!
//! Layout: for each row `y`, the nine slot arrays of that row lie one after the other
//! (`[y][i][x]`, structure of arrays within a row). A step reads, for each node, the nine
//! populations arriving along its links, applies the boundary rules, collides (`row`), and
//! stores the nine post-collision populations into the slots it has read (`aa`): every
//! node owns its slots during the step, so the rows are cut into bands, one task each,
//! with no halo and no buffer, and in the interior of a row the nine slot arrays of a run
//! of columns are nine disjoint slices that the collision reads and overwrites.
//!
//! Memory traffic per node is 9 loads and 9 stores, 144 bytes in f64: each store goes to
//! a line its node's loads have just brought into the cache, so none reads its line from
//! memory first, as the second array of a two-lattice scheme does (216 bytes). The
//! populations are those of the two-lattice scheme bit for bit; only where they lie
//! differs, and one array takes half the memory.
//!
//! Populations are stored as `S` (`storage`: `f64` values, or `f32` deviations from the
//! rest equilibrium, half the bytes). The fast path collides the stored values by
//! `Stored::collide` (for f32 storage with MRT in f32 arithmetic on the deviations); every
//! other path converts each population to `f64` on its load and back on its store, and
//! computes in `f64` between.

pub mod aa;
pub mod row;

use rayon::prelude::*;

use crate::kernel::collision::Collide;
use crate::kernel::geometry::Geometry;
use crate::kernel::psm::{Disk, ParticleMap, Weight};
use crate::kernel::storage::Stored;

pub use aa::{InPlace, Layout, Pull, Source};
pub use row::gather;

/// Particles seen by one step: the map of covered cells, the disks, the relaxation time of
/// the Noble–Torczynski weight, and one `[fx, fy, torque]` slot per span and per cover to
/// fill.
pub struct Particles<'a> {
    /// Covered cells.
    pub map: &'a ParticleMap,
    /// The disks (lattice units).
    pub disks: &'a [Disk],
    /// The solid weight `B(ε)` of the step.
    pub weight: Weight,
    /// Receives the force and torque of each span of `map`.
    pub span_forces: &'a mut [[f64; 3]],
    /// Receives the force and torque of each cover of `map`.
    pub cover_forces: &'a mut [[f64; 3]],
}

/// One row's share of [`Particles`]: the slots of the row's spans and covers.
pub struct RowParticles<'a> {
    /// Covered cells.
    pub map: &'a ParticleMap,
    /// The disks (lattice units).
    pub disks: &'a [Disk],
    /// The solid weight `B(ε)` of the step.
    pub weight: Weight,
    /// Receives the force and torque of each span of the row.
    pub span_forces: &'a mut [[f64; 3]],
    /// Receives the force and torque of each cover of the row.
    pub cover_forces: &'a mut [[f64; 3]],
}

/// Bands per rayon thread: enough for work stealing to even out rows of unequal cost (a
/// bed's covered or interpolated cells cost several times a plain row's, and a bed fills
/// only part of the height).
const BANDS_PER_THREAD: usize = 16;

/// One step in place: `f ← collide(stream(f))` with force density `(fx, fy)` on every node.
pub fn step<S: Stored, C: Collide>(geo: &Geometry, op: C, fx: f64, fy: f64, f: &mut InPlace<S>) {
    step_with(geo, op, fx, fy, f, None);
}

/// Splits `slots` into one slice per row, `start[y]..start[y + 1]`.
fn per_row<'a, T>(mut slots: &'a mut [T], start: &[usize]) -> Vec<&'a mut [T]> {
    let mut rows = Vec::with_capacity(start.len().saturating_sub(1));
    for w in start.windows(2) {
        let (head, tail) = slots.split_at_mut(w[1] - w[0]);
        rows.push(head);
        slots = tail;
    }
    rows
}

/// The span and cover force slots of one row.
type RowSlots<'b> = (&'b mut [[f64; 3]], &'b mut [[f64; 3]]);

/// One step in place with particles: covered cells collide by the partially saturated
/// method (`psm`), inside the same row pass.
pub fn step_with<S: Stored, C: Collide>(
    geo: &Geometry,
    op: C,
    fx: f64,
    fy: f64,
    f: &mut InPlace<S>,
    particles: Option<Particles>,
) {
    let ny = geo.ny;
    // One slice of span and cover forces per row (both are sorted row-major).
    let (shared, mut rows): (_, Vec<RowSlots>) = match particles {
        Some(p) => {
            assert!(
                p.map.span_start().len() == ny + 1 && p.map.cover_start().len() == ny + 1,
                "the particle map was not built for this lattice (ParticleMap::update first)"
            );
            let spans = per_row(p.span_forces, p.map.span_start());
            let covers = per_row(p.cover_forces, p.map.cover_start());
            (
                Some((p.map, p.disks, p.weight)),
                spans.into_iter().zip(covers).collect(),
            )
        }
        None => (None, (0..ny).map(|_| (&mut [][..], &mut [][..])).collect()),
    };
    let per_band = ny.div_ceil(BANDS_PER_THREAD * rayon::current_num_threads());
    let lattice = f.shared(geo);
    let update = |(b, band): (usize, &mut [RowSlots])| {
        for (k, (spans, covers)) in band.iter_mut().enumerate() {
            let row_particles = shared.map(|(map, disks, weight)| RowParticles {
                map,
                disks,
                weight,
                span_forces: spans,
                cover_forces: covers,
            });
            row::update(geo, op, fx, fy, &lattice, b * per_band + k, row_particles);
        }
    };
    if geo.nx * ny >= PARALLEL_MIN_NODES {
        rows.par_chunks_mut(per_band).enumerate().for_each(update);
    } else {
        rows.chunks_mut(per_band).enumerate().for_each(update);
    }
    f.advance();
}

/// Lattices smaller than this many nodes are stepped on the calling thread: handing a
/// step of a few thousand nodes to the pool costs more than it saves. The bands are cut
/// the same way either way.
const PARALLEL_MIN_NODES: usize = 16_384;

#[cfg(test)]
mod tests;
