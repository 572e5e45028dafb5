//! The fused stream–collide kernel, in place on one population array.
//!
//! Layout: for each row `y`, the nine population arrays of that row lie one after the
//! other (`[y][i][x]`, structure of arrays within a row). Each step pulls
//! `f_i(x) = f*_i(x − c_i)` from the post-collision populations of the previous step,
//! collides (`row`), and stores the new post-collision populations over the old ones.
//!
//! A row's update reads the previous step's rows `y − 1`, `y` and `y + 1` (a [`Window`]),
//! so its result cannot replace row `y` at once: it waits in a row buffer and is copied in
//! after row `y + 1` has been updated, when no update reads the old row `y` any more (a
//! lagged write-back of one row; cf. the compressed grid of Pohl et al. 2003, Parallel
//! Process. Lett. 13, 549, which shifts the rows instead). The rows are cut into bands,
//! one task each; before the step, each band's two outer neighbour rows are copied aside
//! (halos), since the neighbouring bands overwrite them.
//!
//! Memory traffic per node is 9 loads and 9 stores of f64, 144 bytes: the stores go to
//! lines of the old row that its own and its neighbours' updates have just brought into
//! the cache, so no store has to read its line from memory first, as the second array of
//! a two-lattice scheme does (216 bytes). The working set of a row update, three source
//! rows and two buffers of `9 nx` values (500 KB at nx = 1385), stays in the L2/L3 caches.
//! The stored populations are those of the two-lattice scheme bit for bit; the only
//! difference is where they are read from, and one array takes half the memory.
//!
//! Populations are stored as `S` (`storage`: `f64` values, or `f32` deviations from the
//! rest equilibrium, half the bytes); each is converted to `f64` on its load and back on
//! its store, and everything between is `f64`.

pub mod row;
mod window;

use rayon::prelude::*;

use crate::collision::Collide;
use crate::geometry::Geometry;
use crate::lattice::Q;
use crate::psm::{Disk, ParticleMap};
use crate::storage::Stored;

pub use row::gather;
pub use window::Window;

/// Particles seen by one step: the map of covered cells, the disks, the relaxation time of
/// the Noble–Torczynski weight, and one `[fx, fy, torque]` slot per span and per cover to
/// fill.
pub struct Particles<'a> {
    /// Covered cells.
    pub map: &'a ParticleMap,
    /// The disks (lattice units).
    pub disks: &'a [Disk],
    /// Relaxation time τ.
    pub tau: f64,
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
    /// Relaxation time τ.
    pub tau: f64,
    /// Receives the force and torque of each span of the row.
    pub span_forces: &'a mut [[f64; 3]],
    /// Receives the force and torque of each cover of the row.
    pub cover_forces: &'a mut [[f64; 3]],
}

/// The buffers of the in-place step, kept between steps: per band, its two halo rows and
/// two row buffers.
#[derive(Debug, Clone)]
pub struct Workspace<S = f64> {
    bands: Vec<BandBuffers<S>>,
}

impl<S> Default for Workspace<S> {
    fn default() -> Self {
        Workspace { bands: Vec::new() }
    }
}

#[derive(Debug, Clone)]
struct BandBuffers<S> {
    /// The previous step's row below the band (empty across a closed bottom).
    below: Vec<S>,
    /// The previous step's row above the band (empty across a closed top).
    above: Vec<S>,
    /// Updated rows waiting for their write-back, alternately.
    rows: [Vec<S>; 2],
}

impl<S> Default for BandBuffers<S> {
    fn default() -> Self {
        BandBuffers {
            below: Vec::new(),
            above: Vec::new(),
            rows: [Vec::new(), Vec::new()],
        }
    }
}

/// Bands per rayon thread: enough for work stealing to even out rows of unequal cost (the
/// bed's covered cells), few enough that the halo copies (two rows per band) stay small.
const BANDS_PER_THREAD: usize = 4;

/// One step in place: `f ← collide(stream(f))` with force density `(fx, fy)` on every node.
pub fn step<S: Stored, C: Collide>(
    geo: &Geometry,
    op: C,
    fx: f64,
    fy: f64,
    f: &mut [S],
    work: &mut Workspace<S>,
) {
    step_with(geo, op, fx, fy, f, work, None);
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

/// One step in place with particles: covered cells collide by the partially saturated
/// method (`psm`), inside the same row pass.
pub fn step_with<S: Stored, C: Collide>(
    geo: &Geometry,
    op: C,
    fx: f64,
    fy: f64,
    f: &mut [S],
    work: &mut Workspace<S>,
    particles: Option<Particles>,
) {
    let (nx, ny) = (geo.nx, geo.ny);
    let len = Q * nx;
    assert_eq!(f.len(), ny * len, "the populations do not fit the geometry");
    // One slice of span and cover forces per row (both are sorted row-major).
    let (shared, mut rows) = match particles {
        Some(p) => {
            assert!(
                p.map.span_start().len() == ny + 1 && p.map.cover_start().len() == ny + 1,
                "the particle map was not built for this lattice (ParticleMap::update first)"
            );
            let spans = per_row(p.span_forces, p.map.span_start());
            let covers = per_row(p.cover_forces, p.map.cover_start());
            (
                Some((p.map, p.disks, p.tau)),
                spans.into_iter().zip(covers).collect(),
            )
        }
        None => (
            None,
            (0..ny)
                .map(|_| (&mut [][..], &mut [][..]))
                .collect::<Vec<_>>(),
        ),
    };
    let per_band = ny.div_ceil(BANDS_PER_THREAD * rayon::current_num_threads());
    let bands = ny.div_ceil(per_band);
    work.bands.resize_with(bands, BandBuffers::default);
    let wrap = geo.periodic_y();
    let halos = |(b, buffers): (usize, &mut BandBuffers<S>)| {
        copy_halos(f, len, ny, wrap, b * per_band, per_band, buffers)
    };
    let update = |(b, ((band, buffers), forces)): Band<S>| {
        let p = shared.map(|(map, disks, tau)| (map, disks, tau, forces));
        update_band(geo, op, fx, fy, b * per_band, band, buffers, p);
    };
    if nx * ny >= PARALLEL_MIN_NODES {
        work.bands.par_iter_mut().enumerate().for_each(halos);
        f.par_chunks_mut(per_band * len)
            .zip(work.bands.par_iter_mut())
            .zip(rows.par_chunks_mut(per_band))
            .enumerate()
            .for_each(update);
    } else {
        work.bands.iter_mut().enumerate().for_each(halos);
        f.chunks_mut(per_band * len)
            .zip(work.bands.iter_mut())
            .zip(rows.chunks_mut(per_band))
            .enumerate()
            .for_each(update);
    }
}

/// Lattices smaller than this many nodes are stepped on the calling thread: handing a
/// step of a few thousand nodes to the pool costs more than it saves. The bands are cut
/// the same way either way.
const PARALLEL_MIN_NODES: usize = 16_384;

/// The span and cover force slots of one row.
type RowSlots<'b> = (&'b mut [[f64; 3]], &'b mut [[f64; 3]]);

/// A band's index, its rows of `f`, its buffers and its rows' force slots.
type Band<'a, 'b, S> = (
    usize,
    (
        (&'a mut [S], &'a mut BandBuffers<S>),
        &'a mut [RowSlots<'b>],
    ),
);

/// The particles of one band: map, disks, τ and the band's rows' force slots.
type BandParticles<'a, 'b> = (&'a ParticleMap, &'a [Disk], f64, &'a mut [RowSlots<'b>]);

/// Updates the rows of `band` (the first is row `first`) in place: each row from the
/// previous step's rows around it (the halos at the band's ends), written back once the
/// next row is done.
#[allow(clippy::too_many_arguments)]
fn update_band<S: Stored, C: Collide>(
    geo: &Geometry,
    op: C,
    fx: f64,
    fy: f64,
    first: usize,
    band: &mut [S],
    buffers: &mut BandBuffers<S>,
    mut particles: Option<BandParticles>,
) {
    let (nx, len) = (geo.nx, Q * geo.nx);
    let BandBuffers {
        below,
        above,
        rows: out,
    } = buffers;
    let n = band.len() / len;
    for k in 0..n {
        {
            let here = &band[k * len..(k + 1) * len];
            let below = match k {
                0 if below.is_empty() => here,
                0 => &below[..],
                _ => &band[(k - 1) * len..k * len],
            };
            let above = if k + 1 < n {
                &band[(k + 1) * len..(k + 2) * len]
            } else if above.is_empty() {
                here
            } else {
                &above[..]
            };
            let win = Window::new(below, here, above, nx);
            let row_particles = particles.as_mut().map(|(map, disks, tau, forces)| {
                let (spans, covers) = &mut forces[k];
                RowParticles {
                    map,
                    disks,
                    tau: *tau,
                    span_forces: spans,
                    cover_forces: covers,
                }
            });
            row::update(
                geo,
                op,
                fx,
                fy,
                &win,
                &mut out[k % 2],
                first + k,
                row_particles,
            );
        }
        if k > 0 {
            band[(k - 1) * len..k * len].copy_from_slice(&out[(k - 1) % 2]);
        }
    }
    band[(n - 1) * len..].copy_from_slice(&out[(n - 1) % 2]);
}

/// Copies the outer neighbour rows of the band of `per_band` rows from `first` (of `ny`
/// rows of `len` values in `f`) into its halos: the row below its first (the top row
/// across a periodic bottom, none across a closed one) and the row above its last; sizes
/// its row buffers.
fn copy_halos<S: Stored>(
    f: &[S],
    len: usize,
    ny: usize,
    wrap: bool,
    first: usize,
    per_band: usize,
    buffers: &mut BandBuffers<S>,
) {
    let end = (first + per_band).min(ny);
    let below = match first {
        0 if wrap => Some(ny - 1),
        0 => None,
        _ => Some(first - 1),
    };
    let above = match end {
        _ if end < ny => Some(end),
        _ if wrap => Some(0),
        _ => None,
    };
    for (halo, row) in [(&mut buffers.below, below), (&mut buffers.above, above)] {
        halo.clear();
        if let Some(r) = row {
            halo.extend_from_slice(&f[r * len..(r + 1) * len]);
        }
    }
    for out in &mut buffers.rows {
        out.resize(len, S::default());
    }
}

#[cfg(test)]
mod tests;
