//! Which lattice cells each disk covers, and by how much, rebuilt every coupling step.
//!
//! Each disk keeps a footprint: the solid fractions ε of the cells of its bounding box,
//! computed at some centre. The footprint is recomputed when the disk has moved by more
//! than a tolerance δ (lattice units) from that centre, or its radius or the solid-fraction
//! method changed; δ = 0 recomputes on any motion. With exact fractions a cell's fraction
//! changes by about `ℓ δ` when its disk moves by δ, ℓ the length of the boundary arc in the
//! cell (≤ √2 for R ≫ h, 1.42 at R = 6 h, 1.57 at R = h), which bounds the error a kept
//! footprint carries to first order in δ; with cell-centre fractions a cell whose centre
//! lies within δ of the boundary may flip from 0 to 1 (or back) up to δ late. The solid
//! velocity and lever arm of each cell always use the current centre.
//!
//! A disk meets a lattice row in one run of contiguous cells. The map stores these runs as
//! spans when they lie in the interior of a plain row (no static solids, no side
//! conditions) and share no cell with another disk, the common case: the kernel updates
//! a span by the partially saturated collision in one straight-line pass (`span`). Every
//! other covered cell — cells of edge rows and columns, rows next to obstacles, and cells
//! covered by several disks — is a [`Cover`] for the general per-cell path, where the
//! fractions of several disks covering one cell are scaled together to sum at most 1.

use protocol::scene::coupling::SolidFraction;
use rayon::prelude::*;

use super::Disk;
use crate::coverage::disk_cells;
use crate::stream_collide::Geometry;

/// One (cell, particle) pair of the general path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cover {
    /// Node index `y · nx + x`.
    pub node: usize,
    /// Particle index.
    pub particle: usize,
    /// Solid fraction of the cell due to this particle.
    pub eps: f64,
    /// Position of the cell centre relative to the particle centre (unwrapped across
    /// periodic sides), x.
    pub rx: f64,
    /// Same, y.
    pub ry: f64,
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
    /// Index of the first cell's ε in the particle's footprint.
    pub offset: usize,
    /// Position of the first cell centre relative to the particle centre, x.
    pub rx0: f64,
    /// Same, y (one value for the row).
    pub ry: f64,
}

/// Solid fractions of a disk's bounding box, computed at one centre.
#[derive(Debug, Clone, Default)]
struct Footprint {
    /// Centre, radius and method the fractions were computed for (NaN: never computed).
    x: f64,
    y: f64,
    radius: f64,
    method: SolidFraction,
    /// Lower-left cell of the box (unwrapped) and its width.
    i0: i64,
    j0: i64,
    width: usize,
    /// Row-major fractions, `width` per row.
    eps: Vec<f64>,
    /// Per box row, the covered columns `lo..hi` (box-relative; empty if `lo == hi`).
    rows: Vec<(usize, usize)>,
}

impl Footprint {
    fn new(d: &Disk, method: SolidFraction) -> Self {
        let (i0, i1) = (
            (d.x - d.radius).floor() as i64,
            (d.x + d.radius).ceil() as i64,
        );
        let (j0, j1) = (
            (d.y - d.radius).floor() as i64,
            (d.y + d.radius).ceil() as i64,
        );
        let width = (i1 - i0) as usize;
        let eps = match method {
            SolidFraction::Exact => disk_cells(d.x, d.y, d.radius, i0, i1, j0, j1),
            SolidFraction::CellCentre => (j0..j1)
                .flat_map(|j| {
                    (i0..i1).map(move |i| {
                        let (rx, ry) = (i as f64 + 0.5 - d.x, j as f64 + 0.5 - d.y);
                        (rx.hypot(ry) <= d.radius) as u8 as f64
                    })
                })
                .collect(),
        };
        // A disk meets a row strip in an interval, so its covered cells are contiguous.
        let rows = eps
            .chunks_exact(width.max(1))
            .map(|r| match r.iter().position(|&e| e > 0.0) {
                Some(lo) => (
                    lo,
                    width - r.iter().rev().position(|&e| e > 0.0).unwrap_or(0),
                ),
                None => (0, 0),
            })
            .collect();
        Footprint {
            x: d.x,
            y: d.y,
            radius: d.radius,
            method,
            i0,
            j0,
            width,
            eps,
            rows,
        }
    }

    /// Whether the footprint no longer describes `d` within `tolerance`.
    fn stale(&self, d: &Disk, method: SolidFraction, tolerance: f64) -> bool {
        let moved2 = (d.x - self.x).powi(2) + (d.y - self.y).powi(2);
        // A footprint never computed has a NaN centre: stale.
        self.x.is_nan()
            || self.radius != d.radius
            || self.method != method
            || moved2 > tolerance * tolerance
    }
}

/// The covered cells of one lattice row.
#[derive(Debug, Clone, Default)]
pub struct RowMap {
    /// Spans, by increasing x.
    pub spans: Vec<Span>,
    /// General-path pairs, sorted by node then particle.
    pub covers: Vec<Cover>,
    /// Per run while building: whether it goes to the general path.
    general: Vec<bool>,
}

/// The covered cells of one step: spans and general-path covers, row by row.
#[derive(Debug, Clone, Default)]
pub struct ParticleMap {
    footprints: Vec<Footprint>,
    rows: Vec<RowMap>,
    /// `span_start[y]` spans lie in the rows below `y` (`ny + 1` entries).
    span_start: Vec<usize>,
    /// Same for covers.
    cover_start: Vec<usize>,
    /// Footprints recomputed by the last update.
    pub remapped: usize,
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
    /// `tolerance` (lattice units) since they were computed. Static solid nodes are
    /// skipped; periodic sides wrap.
    pub fn update(
        &mut self,
        geo: &Geometry,
        disks: &[Disk],
        method: SolidFraction,
        tolerance: f64,
    ) {
        self.footprints.resize_with(disks.len(), || Footprint {
            x: f64::NAN,
            ..Footprint::default()
        });
        self.footprints.truncate(disks.len());
        self.remapped = self
            .footprints
            .par_iter_mut()
            .zip(disks)
            .map(|(fp, d)| {
                let stale = fp.stale(d, method, tolerance);
                if stale {
                    *fp = Footprint::new(d, method);
                }
                stale as usize
            })
            .sum();
        self.rows.resize_with(geo.ny, RowMap::default);
        self.rows.iter_mut().for_each(|r| r.spans.clear());
        // Serially, in disk order (each footprint read once, front to back): every run.
        let (nx, ny) = (geo.nx as i64, geo.ny as i64);
        for (p, (fp, d)) in self.footprints.iter().zip(disks).enumerate() {
            for (r, &(lo, hi)) in fp.rows.iter().enumerate() {
                let j = fp.j0 + r as i64;
                let jw = if geo.periodic_y() {
                    j.rem_euclid(ny)
                } else {
                    j
                };
                if lo == hi || !(0..ny).contains(&jw) {
                    continue;
                }
                let (mut a, mut b) = (fp.i0 + lo as i64, fp.i0 + hi as i64);
                if !geo.periodic_x() {
                    (a, b) = (a.max(0), b.min(nx));
                }
                // Cut at the periodic seams into pieces that each lie in one image.
                while a < b {
                    let end = b.min((a.div_euclid(nx) + 1) * nx);
                    self.rows[jw as usize].spans.push(Span {
                        x: a.rem_euclid(nx) as usize,
                        len: (end - a) as usize,
                        particle: p,
                        offset: r * fp.width + (a - fp.i0) as usize,
                        rx0: a as f64 + 0.5 - d.x,
                        ry: j as f64 + 0.5 - d.y,
                    });
                    a = end;
                }
            }
        }
        let footprints = &self.footprints;
        self.rows
            .par_iter_mut()
            .enumerate()
            .for_each(|(y, row)| row.build(geo, y, footprints));
        offsets(
            self.rows.iter().map(|r| r.spans.len()),
            &mut self.span_start,
        );
        offsets(
            self.rows.iter().map(|r| r.covers.len()),
            &mut self.cover_start,
        );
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

    /// The solid fractions of a span's cells.
    #[inline]
    pub fn span_eps(&self, s: &Span) -> &[f64] {
        &self.footprints[s.particle].eps[s.offset..s.offset + s.len]
    }

    /// Every covered cell of the map as `(node, particle, ε)`: span cells row by row, then
    /// the covers. `nx` is the lattice width.
    pub fn cells(&self, nx: usize) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        let spans = self.rows.iter().enumerate().flat_map(move |(y, r)| {
            r.spans.iter().flat_map(move |s| {
                let eps = self.span_eps(s).iter().enumerate();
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

/// Running sums `0, n_0, n_0 + n_1, …` of `counts` into `out`.
fn offsets(counts: impl Iterator<Item = usize>, out: &mut Vec<usize>) {
    out.clear();
    out.push(0);
    for n in counts {
        out.push(out.last().copied().unwrap_or(0) + n);
    }
}

impl RowMap {
    /// Sorts the row's runs and keeps as spans those of interior cells of a plain row that
    /// overlap no other run; every other run becomes per-cell covers.
    fn build(&mut self, geo: &Geometry, y: usize, footprints: &[Footprint]) {
        let nx = geo.nx;
        self.covers.clear();
        let spans = &mut self.spans;
        spans.sort_unstable_by_key(|s| (s.x, s.particle));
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
            let eps = &footprints[s.particle].eps[s.offset..s.offset + s.len];
            for (c, &e) in eps.iter().enumerate() {
                let node = y * nx + s.x + c;
                if !geo.solid[node] {
                    self.covers.push(Cover {
                        node,
                        particle: s.particle,
                        eps: e,
                        rx: s.rx0 + c as f64,
                        ry: s.ry,
                    });
                }
            }
        }
        spans.truncate(kept);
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
mod tests {
    use super::*;
    use crate::boundary::Edge;

    fn channel(nx: usize, ny: usize) -> Geometry {
        Geometry::open(nx, ny, Edge::Periodic, Edge::Wall)
    }

    fn disk(x: f64, y: f64, radius: f64) -> Disk {
        Disk {
            x,
            y,
            radius,
            ..Disk::default()
        }
    }

    /// Each cell appears once per disk covering it, with the exact fractions: the total is
    /// the disks' area (one disk across the periodic seam), overlapping runs go to the
    /// general path with their fractions scaled to sum at most 1.
    #[test]
    fn spans_and_covers_partition_the_covered_cells() {
        let geo = channel(60, 40);
        let disks = [
            disk(10.3, 12.6, 4.4),
            disk(58.2, 25.1, 5.3),
            disk(30.0, 20.0, 3.0),
        ];
        let map = ParticleMap::new(&geo, &disks, SolidFraction::Exact);
        let area: f64 = disks
            .iter()
            .map(|d| std::f64::consts::PI * d.radius * d.radius)
            .sum();
        let total: f64 = map.cells(geo.nx).map(|(_, _, e)| e).sum();
        assert!((total - area).abs() < 1e-10, "{total} vs {area}");
        let mut seen = std::collections::HashSet::new();
        for (node, p, _) in map.cells(geo.nx) {
            assert!(seen.insert((node, p)), "cell {node} of particle {p} twice");
        }
        // The seam-crossing disk's edge-column cells are covers.
        assert!(map
            .all_covers()
            .any(|c| c.node % geo.nx == 0 && c.particle == 1));

        // Two overlapping disks: their shared cells are covers, fractions sum to ≤ 1.
        let overlap = [disk(20.0, 20.0, 5.0), disk(27.5, 20.0, 5.0)];
        let map = ParticleMap::new(&geo, &overlap, SolidFraction::Exact);
        let mut per_node = std::collections::HashMap::new();
        for (node, _, e) in map.cells(geo.nx) {
            *per_node.entry(node).or_insert(0.0) += e;
        }
        assert!(per_node.values().all(|&e| e <= 1.0 + 1e-12));
        let shared = map.all_covers().filter(|c| c.node == 20 * 60 + 23).count();
        assert_eq!(shared, 2, "cell (23, 20) lies in both disks");
    }

    /// With a tolerance δ a footprint is kept while its disk stays within δ of where it was
    /// computed, then recomputed; the lever arms always follow the current centre.
    #[test]
    fn footprints_are_recomputed_beyond_the_tolerance() {
        let geo = channel(40, 40);
        let mut d = [disk(20.2, 20.3, 6.0)];
        let mut map = ParticleMap::default();
        map.update(&geo, &d, SolidFraction::Exact, 1e-3);
        assert_eq!(map.remapped, 1);
        d[0].x += 6e-4;
        map.update(&geo, &d, SolidFraction::Exact, 1e-3);
        assert_eq!(map.remapped, 0);
        let s = map.spans(20)[0];
        assert_eq!(s.rx0, s.x as f64 + 0.5 - d[0].x);
        d[0].x += 6e-4;
        map.update(&geo, &d, SolidFraction::Exact, 1e-3);
        assert_eq!(map.remapped, 1);
        // δ = 0: any motion recomputes; none keeps.
        map.update(&geo, &d, SolidFraction::Exact, 0.0);
        assert_eq!(map.remapped, 0);
        d[0].y += 1e-12;
        map.update(&geo, &d, SolidFraction::Exact, 0.0);
        assert_eq!(map.remapped, 1);
    }
}
