//! Which lattice cells each disk covers, and by how much, brought up to date every coupling step.
//!
//! Each disk keeps a footprint (`footprint`): the solid fractions ε of the cells of its
//! bounding box, computed at some centre. The footprint is recomputed when the disk has
//! moved by more than a tolerance δ (lattice units) from that centre, or its radius or the
//! solid-fraction method changed; δ = 0 recomputes on any motion. With exact fractions a
//! cell's fraction changes by about `ℓ δ` when its disk moves by δ, ℓ the length of the
//! boundary arc in the cell (≤ √2 for R ≫ h, 1.42 at R = 6 h, 1.57 at R = h), which bounds
//! the error a kept footprint carries to first order in δ; with cell-centre fractions a
//! cell whose centre lies within δ of the boundary may flip from 0 to 1 (or back) up to δ
//! late. The solid velocity and lever arm of each cell always use the current centre.
//!
//! A disk meets a lattice row in one run of contiguous cells. The map stores these runs as
//! spans when they lie in the interior of a plain row (no static solids, no side
//! conditions) and share no cell with another disk, the common case: the kernel updates
//! a span by the partially saturated collision in one straight-line pass (`span`). Every
//! other covered cell — cells of edge rows and columns, rows next to obstacles, and cells
//! covered by several disks — is a [`Cover`] for the general per-cell path, where the
//! fractions of several disks covering one cell are scaled together to sum at most 1.
//!
//! A row lists the runs of every footprint that meets it, taking the disks in order of
//! their footprint's x (kept from step to step) so that its runs come out sorted unless
//! they overlap or wrap, and copies their fractions into one block, which the kernel then
//! reads instead of the hundred-odd footprints the row crosses. Spans and covers hold
//! cell positions, not lever arms (those follow the disk centres at each use), so a row
//! depends on its footprints alone and is kept from step to step. An update copies the new
//! fractions of footprints recomputed over the same columns of a row into place; a row
//! where a recomputed footprint covers other columns keeps the spans of the other disks
//! and lists that footprint's runs again (merge), and only a row with covers (runs that
//! overlap or touch a side) is listed again from every footprint; every other row stays
//! as it was. With the default δ = 1e-2 most rows of a moving bed are only patched. Rows
//! are worked on in parallel bands.

use rayon::prelude::*;

use super::footprint::{Extent, Footprint};
use super::{prefetch, prefetch_all, Disk};
use crate::kernel::coverage::SolidFraction;
use crate::kernel::geometry::Geometry;

/// One (cell, particle) pair of the general path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cover {
    /// Node index `y · nx + x`.
    pub node: usize,
    /// Particle index.
    pub particle: usize,
    /// Solid fraction of the cell due to this particle.
    pub eps: f64,
    /// Column and row of the cell, unwrapped across periodic sides into the image of the
    /// lattice next to the particle's footprint.
    pub col: i64,
    /// See `col`.
    pub row: i64,
}

impl Cover {
    /// Position `[rx, ry]` of the cell centre relative to the centre of `d`.
    #[inline]
    pub fn arm(&self, d: &Disk) -> [f64; 2] {
        [self.col as f64 + 0.5 - d.x, self.row as f64 + 0.5 - d.y]
    }
}

/// A run of cells of one row covered by one disk alone, in the interior of a plain row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    /// First column.
    pub x: usize,
    /// Number of cells.
    pub len: usize,
    /// Particle index.
    pub particle: usize,
    /// Index of the first cell's ε in its row's fractions in listing order
    /// ([`ParticleMap::span_eps`]).
    pub offset: usize,
    /// Column of the first cell and the row, unwrapped across periodic sides into the
    /// image of the lattice next to the particle's footprint.
    pub col: i64,
    /// See `col`.
    pub row: i64,
}

impl Span {
    /// Position `[rx0, ry]` of the first cell centre relative to the centre of `d` (the
    /// cell `c` of the span lies at `rx0 + c`).
    #[inline]
    pub fn arm(&self, d: &Disk) -> [f64; 2] {
        [self.col as f64 + 0.5 - d.x, self.row as f64 + 0.5 - d.y]
    }
}

/// Spans at most this many fluid cells apart are collided as one run, the gap cells with
/// B = 0: a vector loop over a single disk's few cells spends most of its time in the
/// scalar remainder and the per-call set-up, while a run over long fluid stretches would
/// make their cells pay the solid term. 32 lies where the covered-cell kernel's time no
/// longer falls with the gap (docs/benchmarks.md) and stays short against a row.
pub const MAX_GAP: usize = 32;

/// At most this many spans are collided as one run, so that a cell's span within its run
/// fits in a byte ([`ParticleMap::run_spans`]).
pub const MAX_RUN_SPANS: usize = 256;

/// Whether span `next` (after `prev` in a row) is collided in the same run as `prev`, the
/// run holding `spans` spans so far: at most [`MAX_GAP`] cells after its end, and the run
/// not yet full ([`MAX_RUN_SPANS`]).
#[inline]
pub fn same_run(prev: &Span, next: &Span, spans: usize) -> bool {
    next.x <= prev.x + prev.len + MAX_GAP && spans < MAX_RUN_SPANS
}

/// What the last update did to a disk's footprint.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
enum Change {
    /// Kept.
    #[default]
    None,
    /// Recomputed over the same cells: only its fractions changed.
    Fractions,
    /// Recomputed over other cells (those of before in the footprint's `was_*`).
    Shape,
}

/// What an update does to a lattice row, in increasing order of work.
#[derive(Debug, Clone, Copy, Default, PartialEq, PartialOrd)]
enum Work {
    /// Nothing of it changed.
    #[default]
    Keep,
    /// Copies the new fractions of its footprints recomputed over the same columns of
    /// this row.
    Patch,
    /// Keeps the spans of the unchanged footprints, with their fractions, and lists the
    /// runs of the recomputed ones again (a row without covers).
    Merge,
    /// Lists its runs again from every footprint that meets it.
    Relist,
}

/// The covered cells of one lattice row.
#[derive(Debug, Clone, Default)]
pub struct RowMap {
    /// Spans, by increasing x.
    pub spans: Vec<Span>,
    /// General-path pairs, sorted by node then particle.
    pub covers: Vec<Cover>,
    /// The solid fractions of the row's spans, copied from the footprints as the runs are
    /// listed (each footprint read front to back): the kernel reads a row's fractions
    /// from one block instead of from the hundred-odd footprints the row crosses. After
    /// `build`, each run of spans that the kernel collides together lies contiguous, its
    /// gaps as zeros ([`ParticleMap::run_eps`]).
    eps: Vec<f64>,
    /// Per cell of `eps` after `build`, the index of its span within its run (a gap cell
    /// takes the span before it).
    run_span: Vec<u8>,
    /// Per run while building: whether it goes to the general path.
    general: Vec<bool>,
    /// The spans and fractions of before while merging.
    spare_spans: Vec<Span>,
    spare_eps: Vec<f64>,
}

/// The covered cells of one step: spans and general-path covers, row by row.
#[derive(Debug, Clone, Default)]
pub struct ParticleMap {
    footprints: Vec<Footprint>,
    /// Per disk, where its footprint lies.
    extents: Vec<Extent>,
    /// Disk indices by the x of their footprint's centre as of the last relisting: listed
    /// in this order, a row's runs come out sorted but where runs overlap or wrap (kept
    /// from step to step, so re-sorting it is nearly free).
    order: Vec<usize>,
    rows: Vec<RowMap>,
    /// `span_start[y]` spans lie in the rows below `y` (`ny + 1` entries).
    span_start: Vec<usize>,
    /// Same for covers.
    cover_start: Vec<usize>,
    /// Per disk, what the last update did to its footprint.
    changes: Vec<Change>,
    /// Per row, what the last update did to it.
    work: Vec<Work>,
    /// `(row, disk)` for every recomputed footprint and lattice row it meets, sorted.
    met: Vec<(usize, usize)>,
    /// Disks whose footprint the last update recomputed (`changes` of all others: none).
    recomputed: Vec<usize>,
    /// Solid-fraction method of the footprints.
    method: SolidFraction,
    /// `(nx, ny)` of the lattice the rows were listed for.
    lattice: (usize, usize),
    /// Footprints recomputed by the last update.
    pub remapped: usize,
    /// Rows merged or listed again by the last update (the others were kept or patched).
    pub relisted: usize,
}

impl ParticleMap {
    /// Maps `disks` onto the lattice with the given solid-fraction method, every footprint
    /// computed at the disks' current centres.
    pub fn new(geo: &Geometry, disks: &[Disk], method: SolidFraction) -> Self {
        let mut map = ParticleMap::default();
        map.update(geo, disks, method, 0.0);
        map
    }

    /// Maps `disks` again, recomputing only footprints whose disk moved by more than
    /// `tolerance` (lattice units) since they were computed, and only the rows those
    /// footprints meet. Static solid nodes are skipped; periodic sides wrap. A map belongs
    /// to one lattice: another size, or another number of disks, lists every row again.
    pub fn update(
        &mut self,
        geo: &Geometry,
        disks: &[Disk],
        method: SolidFraction,
        tolerance: f64,
    ) {
        let everything = self.footprints.len() != disks.len() || self.lattice != (geo.nx, geo.ny);
        self.footprints.resize_with(disks.len(), Footprint::default);
        self.footprints.truncate(disks.len());
        self.extents.resize(disks.len(), Extent::default());
        self.changes.resize(disks.len(), Change::None);
        let new_method = self.method != method;
        self.method = method;
        // Only the stale footprints' records are touched.
        self.footprints
            .par_iter_mut()
            .zip(&mut self.extents)
            .zip(&mut self.changes)
            .zip(disks)
            .for_each(|(((fp, extent), change), d)| {
                *change = Change::None;
                if new_method || extent.stale(d, tolerance) {
                    fp.recompute(d, method);
                    *change = if fp.same_shape_as_before() {
                        Change::Fractions
                    } else {
                        Change::Shape
                    };
                    *extent = Extent::of(d, fp);
                }
            });
        self.recomputed.clear();
        let changed = self.changes.iter().enumerate();
        self.recomputed
            .extend(changed.filter(|(_, c)| **c != Change::None).map(|(p, _)| p));
        self.remapped = self.recomputed.len();
        if self.order.len() != disks.len() {
            self.order = (0..disks.len()).collect();
        }
        self.list(geo, everything);
    }

    /// Brings the rows up to date with the footprints: every row if `everything`, else the
    /// rows of the footprints the last update changed.
    fn list(&mut self, geo: &Geometry, everything: bool) {
        self.lattice = (geo.nx, geo.ny);
        self.rows.resize_with(geo.ny, RowMap::default);
        self.work.clear();
        let all = if everything { Work::Relist } else { Work::Keep };
        self.work.resize(geo.ny, all);
        if !everything {
            for &p in &self.recomputed {
                let (fp, change) = (&self.footprints[p], &self.changes[p]);
                let now = fp.j0..fp.j0 + fp.rows.len() as i64;
                match change {
                    Change::None => {}
                    Change::Fractions => {
                        now.for_each(|j| raise(geo, &mut self.work, j, Work::Patch));
                    }
                    // A row whose covered columns stay the same is only patched.
                    Change::Shape => {
                        let before = fp.was_j0..fp.was_j0 + fp.was_rows.len() as i64;
                        for j in now.start.min(before.start)..now.end.max(before.end) {
                            let cols = Footprint::columns(fp.i0, fp.j0, &fp.rows, j);
                            let was = Footprint::columns(fp.was_i0, fp.was_j0, &fp.was_rows, j);
                            let w = match (cols, was) {
                                (None, None) => continue,
                                (a, b) if a == b => Work::Patch,
                                _ => Work::Merge,
                            };
                            raise(geo, &mut self.work, j, w);
                        }
                    }
                }
            }
        }
        self.met.clear();
        for &p in &self.recomputed {
            let fp = &self.footprints[p];
            let rows = fp.j0..fp.j0 + fp.rows.len() as i64;
            self.met
                .extend(rows.filter_map(|j| lattice_row(geo, j)).map(|y| (y, p)));
        }
        self.met.sort_unstable();
        // Covers hold fractions scaled per cell, and runs that overlap: a row with covers
        // of a changed footprint, or one to merge, is relisted.
        let changes = &self.changes;
        for (row, w) in self.rows.iter().zip(self.work.iter_mut()) {
            let changed_cover = || {
                row.covers
                    .iter()
                    .any(|c| changes[c.particle] != Change::None)
            };
            if (*w == Work::Patch && changed_cover())
                || (*w == Work::Merge && !row.covers.is_empty())
            {
                *w = Work::Relist;
            }
        }
        // Only relisting takes the disks in order of x: kept from step to step, so that
        // sorting it again is nearly free, and sorted only when needed.
        if self.work.contains(&Work::Relist) {
            let extents = &self.extents;
            self.order
                .sort_by(|&a, &b| extents[a].x.total_cmp(&extents[b].x));
        }
        // Bands of rows in parallel. A relisted row lists its runs from every footprint in
        // `order` (so a row's runs come in the same order whatever the banding); then rows
        // are sorted and classified.
        let band = geo.ny.div_ceil(4 * rayon::current_num_threads()).max(1);
        let (footprints, extents, order) = (&self.footprints, &self.extents, &self.order);
        let met = &self.met;
        self.rows
            .par_chunks_mut(band)
            .zip(self.work.par_chunks_mut(band))
            .enumerate()
            .for_each(|(k, (rows, work))| {
                let y0 = k * band;
                for (row, w) in rows.iter_mut().zip(work.iter()) {
                    if *w == Work::Relist {
                        row.spans.clear();
                        row.eps.clear();
                    }
                }
                if work.contains(&Work::Relist) {
                    list_runs(geo, footprints, extents, order, y0, rows, work);
                }
                for (y, (row, w)) in (y0..).zip(rows.iter_mut().zip(work.iter())) {
                    match w {
                        Work::Keep => {}
                        Work::Patch => row.patch(footprints, changes),
                        Work::Merge => {
                            let at = met.partition_point(|&(r, _)| r < y);
                            let here = met[at..].iter().take_while(|&&(r, _)| r == y);
                            row.merge(geo, y, footprints, changes, here.map(|&(_, p)| p));
                            row.build(geo, y);
                        }
                        Work::Relist => row.build(geo, y),
                    }
                }
            });
        self.relisted = self.work.iter().filter(|&&w| w >= Work::Merge).count();
        offsets(
            self.rows.iter().map(|r| r.spans.len()),
            &mut self.span_start,
        );
        offsets(
            self.rows.iter().map(|r| r.covers.len()),
            &mut self.cover_start,
        );
    }

    /// Per disk, the centre and radius its footprint was computed at (NaN centre: never
    /// computed). A map rebuilt by [`ParticleMap::new`] from these holds the same
    /// footprints, so a run restarted from a checkpoint recomputes the same footprints at
    /// the same steps as the run it continues.
    pub fn footprint_disks(&self) -> Vec<Disk> {
        self.extents
            .iter()
            .map(|e| Disk {
                x: e.x,
                y: e.y,
                vx: 0.0,
                vy: 0.0,
                omega: 0.0,
                radius: e.radius,
            })
            .collect()
    }

    /// The spans of row `y`.
    #[inline]
    pub fn spans(&self, y: usize) -> &[Span] {
        self.rows.get(y).map_or(&[], |r| &r.spans)
    }

    /// The general-path covers of row `y`.
    #[inline]
    pub fn covers(&self, y: usize) -> &[Cover] {
        self.rows.get(y).map_or(&[], |r| &r.covers)
    }

    /// Offsets of each row's spans in a row-major list of all spans (`ny + 1` entries).
    pub fn span_start(&self) -> &[usize] {
        &self.span_start
    }

    /// Offsets of each row's covers in a row-major list of all covers (`ny + 1` entries).
    pub fn cover_start(&self) -> &[usize] {
        &self.cover_start
    }

    /// All spans, row-major.
    pub fn all_spans(&self) -> impl Iterator<Item = &Span> {
        self.rows.iter().flat_map(|r| &r.spans)
    }

    /// All covers, row-major.
    pub fn all_covers(&self) -> impl Iterator<Item = &Cover> {
        self.rows.iter().flat_map(|r| &r.covers)
    }

    /// The solid fractions of the cells of span `s` of row `y`.
    #[inline]
    pub fn span_eps(&self, y: usize, s: &Span) -> &[f64] {
        &self.rows[y].eps[s.offset..s.offset + s.len]
    }

    /// The solid fractions of all runs of row `y`, one block.
    #[inline]
    pub fn row_eps(&self, y: usize) -> &[f64] {
        self.rows.get(y).map_or(&[], |r| &r.eps)
    }

    /// The solid fractions of the cells from the first of `spans` (consecutive spans of
    /// row `y` at most [`MAX_GAP`] cells apart, `span::clusters`) to the end of the last,
    /// zero in the gaps.
    #[inline]
    pub fn run_eps(&self, y: usize, spans: &[Span]) -> &[f64] {
        match (spans.first(), spans.last()) {
            (Some(a), Some(b)) => &self.rows[y].eps[a.offset..b.offset + b.len],
            _ => &[],
        }
    }

    /// Per cell of [`Self::run_eps`]`(y, spans)`, the index in `spans` of the cell's span
    /// (a gap cell: of the span before it).
    #[inline]
    pub fn run_spans(&self, y: usize, spans: &[Span]) -> &[u8] {
        match (spans.first(), spans.last()) {
            (Some(a), Some(b)) => &self.rows[y].run_span[a.offset..b.offset + b.len],
            _ => &[],
        }
    }

    /// Every covered cell of the map as `(node, particle, ε)`: span cells row by row, then
    /// the covers. `nx` is the lattice width.
    pub fn cells(&self, nx: usize) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        let spans = self.rows.iter().enumerate().flat_map(move |(y, r)| {
            r.spans.iter().flat_map(move |s| {
                let eps = self.span_eps(y, s).iter().enumerate();
                eps.map(move |(c, &e)| (y * nx + s.x + c, s.particle, e))
            })
        });
        spans.chain(self.all_covers().map(|c| (c.node, c.particle, c.eps)))
    }

    /// Total solid fraction per node (row-major), for output.
    pub fn solid_fraction(&self, nx: usize, n_nodes: usize) -> Vec<f64> {
        let mut phi = vec![0.0; n_nodes];
        for (node, _, eps) in self.cells(nx) {
            phi[node] += eps;
        }
        phi
    }
}

/// The lattice row of unwrapped row `j`: wrapped across a periodic bottom and top, none
/// outside the lattice otherwise.
fn lattice_row(geo: &Geometry, j: i64) -> Option<usize> {
    let y = if geo.periodic_y() {
        j.rem_euclid(geo.ny as i64)
    } else {
        j
    };
    usize::try_from(y).ok().filter(|&y| y < geo.ny)
}

/// Raises the work of lattice row `j` (unwrapped, see [`lattice_row`]) to at least `w`.
fn raise(geo: &Geometry, work: &mut [Work], j: i64, w: Work) {
    if let Some(slot) = lattice_row(geo, j).map(|y| &mut work[y]) {
        if *slot < w {
            *slot = w;
        }
    }
}

/// Appends to the rows of `rows` (lattice rows `y0..y0 + rows.len()`) whose `work` is
/// `Relist` the runs of every footprint that meets them, taken in `order`, cut at periodic
/// seams into pieces that each lie in one image, with their fractions.
fn list_runs(
    geo: &Geometry,
    footprints: &[Footprint],
    extents: &[Extent],
    order: &[usize],
    y0: usize,
    rows: &mut [RowMap],
    work: &[Work],
) {
    let ny = geo.ny as i64;
    let (b0, b1) = (y0 as i64, (y0 + rows.len()) as i64);
    let images: &[i64] = if geo.periodic_y() {
        &[-ny, 0, ny]
    } else {
        &[0]
    };
    // Relisted rows below each row of the band: whether a footprint meets one is then
    // two lookups per image.
    let mut below = Vec::with_capacity(work.len() + 1);
    below.push(0);
    for w in work {
        below.push(below[below.len() - 1] + (*w == Work::Relist) as usize);
    }
    let meets = |lo: i64, hi: i64| {
        let (lo, hi) = (lo.max(b0), hi.min(b1));
        lo < hi && below[(hi - b0) as usize] > below[(lo - b0) as usize]
    };
    // The rows `r` of a footprint at rows `j0..j1` that lie on a relisted row of the
    // band, with the shift that brings them there.
    let relisted = |j0: i64, j1: i64| {
        images
            .iter()
            .filter(move |&&s| meets(j0 + s, j1 + s))
            .flat_map(move |&s| {
                let (first, last) = ((b0 - j0 - s).max(0), (b1 - j0 - s).min(j1 - j0));
                (first..last).map(move |r| (s, r as usize))
            })
            .filter(move |&(s, r)| work[(j0 + r as i64 + s - b0) as usize] == Work::Relist)
    };
    let band: Vec<usize> = order
        .iter()
        .copied()
        .filter(|&p| {
            let e = &extents[p];
            images.iter().any(|&s| meets(e.j0 + s, e.j1 + s))
        })
        .collect();
    for (k, &p) in band.iter().enumerate() {
        // The footprints lie apart in memory, each a record pointing to its rows and
        // fractions: fetch the record well ahead, and what it points to when it is there
        // (each cold access waits on memory: 260 ns per span fetched in turn).
        if let Some(&q) = band.get(k + 2 * AHEAD) {
            prefetch(&footprints[q]);
        }
        if let Some(&q) = band.get(k + AHEAD) {
            let (fp, e) = (&footprints[q], &extents[q]);
            for (_, r) in relisted(e.j0, e.j1) {
                prefetch(&fp.rows[r]);
                prefetch_all(&fp.eps[r * fp.width..(r + 1) * fp.width]);
            }
        }
        let fp = &footprints[p];
        let Extent { j0, j1, .. } = extents[p];
        for (shift, r) in relisted(j0, j1) {
            let j = j0 + r as i64;
            push_runs(geo, fp, p, r, j, &mut rows[(j + shift - b0) as usize]);
        }
    }
}

/// Appends to `row` the runs of row `r` of footprint `fp` (disk `p`), lattice row `j`
/// unwrapped, cut at a periodic seam into pieces that each lie in one image, with their
/// fractions.
fn push_runs(geo: &Geometry, fp: &Footprint, p: usize, r: usize, j: i64, row: &mut RowMap) {
    let (lo, hi) = fp.rows[r];
    let nx = geo.nx as i64;
    let (mut a, mut b) = (fp.i0 + lo as i64, fp.i0 + hi as i64);
    if !geo.periodic_x() {
        (a, b) = (a.max(0), b.min(nx));
    }
    while a < b {
        let (image, end) = if (0..nx).contains(&a) {
            (0, b.min(nx))
        } else {
            let image = a.div_euclid(nx) * nx;
            (image, b.min(image + nx))
        };
        let (from, len) = (r * fp.width + (a - fp.i0) as usize, (end - a) as usize);
        row.spans.push(Span {
            x: (a - image) as usize,
            len,
            particle: p,
            offset: row.eps.len(),
            col: a,
            row: j,
        });
        row.eps.extend_from_slice(&fp.eps[from..from + len]);
        a = end;
    }
}

/// How many disks ahead `list_runs` fetches footprints.
const AHEAD: usize = 8;

/// Running sums `0, n_0, n_0 + n_1, …` of `counts` into `out`.
fn offsets(counts: impl Iterator<Item = usize>, out: &mut Vec<usize>) {
    out.clear();
    out.push(0);
    for n in counts {
        out.push(out.last().copied().unwrap_or(0) + n);
    }
}

impl RowMap {
    /// Keeps the spans (and fractions) of the footprints the update left alone, and lists
    /// again the runs on this row, lattice row `y`, of the recomputed footprints
    /// `recomputed`: the same runs as a full listing, since a row without covers holds
    /// every run of its footprints as a span.
    fn merge(
        &mut self,
        geo: &Geometry,
        y: usize,
        footprints: &[Footprint],
        changes: &[Change],
        recomputed: impl Iterator<Item = usize>,
    ) {
        std::mem::swap(&mut self.spans, &mut self.spare_spans);
        std::mem::swap(&mut self.eps, &mut self.spare_eps);
        self.spans.clear();
        self.eps.clear();
        for s in self
            .spare_spans
            .iter()
            .filter(|s| changes[s.particle] == Change::None)
        {
            self.spans.push(Span {
                offset: self.eps.len(),
                ..*s
            });
            self.eps
                .extend_from_slice(&self.spare_eps[s.offset..s.offset + s.len]);
        }
        let ny = geo.ny as i64;
        let images: &[i64] = if geo.periodic_y() {
            &[-ny, 0, ny]
        } else {
            &[0]
        };
        for p in recomputed {
            let fp = &footprints[p];
            for &shift in images {
                let j = y as i64 - shift;
                if let Some(r) = usize::try_from(j - fp.j0)
                    .ok()
                    .filter(|&r| r < fp.rows.len())
                {
                    push_runs(geo, fp, p, r, j, self);
                }
            }
        }
    }

    /// Copies into place the fractions of the row's spans whose footprint was recomputed
    /// (over the same columns of this row, or the row would be listed again).
    fn patch(&mut self, footprints: &[Footprint], changes: &[Change]) {
        for s in &self.spans {
            if changes[s.particle] != Change::None {
                let fp = &footprints[s.particle];
                let from = (s.row - fp.j0) as usize * fp.width + (s.col - fp.i0) as usize;
                self.eps[s.offset..s.offset + s.len].copy_from_slice(&fp.eps[from..from + s.len]);
            }
        }
    }

    /// Sorts the row's runs and keeps as spans those of interior cells of a plain row that
    /// overlap no other run; every other run becomes per-cell covers.
    fn build(&mut self, geo: &Geometry, y: usize) {
        let nx = geo.nx;
        self.covers.clear();
        let spans = &mut self.spans;
        if !spans.is_sorted_by_key(|s| (s.x, s.particle)) {
            spans.sort_unstable_by_key(|s| (s.x, s.particle));
        }
        let plain = geo.plain_row[y] && nx > 2;
        // Clusters of mutually overlapping runs: sorted by start, a run belongs to the
        // current cluster while it starts before the cluster's furthest end.
        let general = &mut self.general;
        general.clear();
        general.resize(spans.len(), !plain);
        let (mut cluster, mut end) = (0, 0);
        for k in 0..spans.len() {
            let s = spans[k];
            if k > 0 && s.x < end {
                general[cluster..=k].iter_mut().for_each(|g| *g = true);
            } else {
                cluster = k;
            }
            end = end.max(s.x + s.len);
            // Edge columns take the side conditions: general path.
            if s.x == 0 || s.x + s.len >= nx {
                general[k] = true;
            }
        }
        let mut kept = 0;
        for k in 0..spans.len() {
            let s = spans[k];
            if !general[k] {
                spans[kept] = s;
                kept += 1;
                continue;
            }
            let eps = &self.eps[s.offset..s.offset + s.len];
            for (c, &e) in eps.iter().enumerate() {
                let node = y * nx + s.x + c;
                if !geo.solid[node] {
                    self.covers.push(Cover {
                        node,
                        particle: s.particle,
                        eps: e,
                        col: s.col + c as i64,
                        row: s.row,
                    });
                }
            }
        }
        spans.truncate(kept);
        // The block in the kernel's order: the spans of each run (`span::clusters`: gaps of
        // at most `MAX_GAP` cells) one after the other with their gaps as zeros, so that
        // the kernel reads a run's fractions in place.
        let (block, old, index) = (&mut self.spare_eps, &self.eps, &mut self.run_span);
        block.clear();
        index.clear();
        let mut prev: Option<Span> = None;
        let mut in_run = 0;
        for s in spans.iter_mut() {
            match prev.filter(|p| same_run(p, s, in_run)) {
                Some(p) => {
                    let gap = s.x - (p.x + p.len);
                    block.resize(block.len() + gap, 0.0);
                    index.resize(index.len() + gap, (in_run - 1) as u8);
                }
                None => in_run = 0,
            }
            prev = Some(*s);
            let from = s.offset;
            s.offset = block.len();
            block.extend_from_slice(&old[from..from + s.len]);
            index.resize(index.len() + s.len, in_run as u8);
            in_run += 1;
        }
        std::mem::swap(&mut self.eps, &mut self.spare_eps);
        self.covers.sort_unstable_by_key(|c| (c.node, c.particle));
        // Several disks overlapping one cell: scale their fractions to sum ≤ 1.
        for cell in self.covers.chunk_by_mut(|a, b| a.node == b.node) {
            let total: f64 = cell.iter().map(|c| c.eps).sum();
            if total > 1.0 {
                cell.iter_mut().for_each(|c| c.eps /= total);
            }
        }
    }
}

#[cfg(test)]
mod tests;
