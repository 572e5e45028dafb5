//! A disk's footprint: the solid fractions ε of the cells of its bounding box, computed at
//! one centre, with the covered columns of each box row, and its extent, the centre, radius
//! and rows it was computed for (`map` keeps one of each per disk and decides when to
//! recompute them).

use std::cell::RefCell;

use super::Disk;
use crate::kernel::coverage::{disk_cells_into, LineScratch, SolidFraction};

/// Solid fractions of a disk's bounding box, computed at one centre.
#[derive(Debug, Clone, Default)]
pub(super) struct Footprint {
    /// Lower-left cell of the box (unwrapped) and its width.
    pub(super) i0: i64,
    pub(super) j0: i64,
    pub(super) width: usize,
    /// Row-major fractions, `width` per row.
    pub(super) eps: Vec<f64>,
    /// Per box row, the covered columns `lo..hi` (box-relative; empty if `lo == hi`).
    pub(super) rows: Vec<(usize, usize)>,
    /// `i0`, `j0` and `rows` before the last recomputation (for `map`'s `Change::Shape`).
    pub(super) was_i0: i64,
    pub(super) was_j0: i64,
    pub(super) was_rows: Vec<(usize, usize)>,
}

thread_local! {
    /// Per-thread line buffers of the exact fractions.
    static LINES: RefCell<LineScratch> = RefCell::new(LineScratch::default());
}

impl Footprint {
    /// Computes the footprint of `d` in place (reusing its buffers), keeping the shape it
    /// had before in `was_*`.
    pub(super) fn recompute(&mut self, d: &Disk, method: SolidFraction) {
        (self.was_i0, self.was_j0) = (self.i0, self.j0);
        std::mem::swap(&mut self.rows, &mut self.was_rows);
        let (i0, i1) = (
            (d.x - d.radius).floor() as i64,
            (d.x + d.radius).ceil() as i64,
        );
        let (j0, j1) = (
            (d.y - d.radius).floor() as i64,
            (d.y + d.radius).ceil() as i64,
        );
        let width = (i1 - i0) as usize;
        let eps = &mut self.eps;
        match method {
            SolidFraction::Exact => LINES.with_borrow_mut(|lines| {
                disk_cells_into(d.x, d.y, d.radius, (i0, i1, j0, j1), lines, eps)
            }),
            SolidFraction::CellCentre => {
                eps.clear();
                eps.extend((j0..j1).flat_map(|j| {
                    (i0..i1).map(move |i| {
                        let (rx, ry) = (i as f64 + 0.5 - d.x, j as f64 + 0.5 - d.y);
                        (rx.hypot(ry) <= d.radius) as u8 as f64
                    })
                }));
            }
        }
        // A disk meets a row strip in an interval, so its covered cells are contiguous.
        self.rows.clear();
        self.rows.extend(eps.chunks_exact(width.max(1)).map(|r| {
            match r.iter().position(|&e| e > 0.0) {
                Some(lo) => (
                    lo,
                    width - r.iter().rev().position(|&e| e > 0.0).unwrap_or(0),
                ),
                None => (0, 0),
            }
        }));
        (self.i0, self.j0, self.width) = (i0, j0, width);
    }

    /// Whether the last recomputation left the covered cells as they were (so that only
    /// the fractions differ).
    pub(super) fn same_shape_as_before(&self) -> bool {
        (self.i0, self.j0) == (self.was_i0, self.was_j0) && self.rows == self.was_rows
    }

    /// The covered columns `a..b` of lattice row `j` (unwrapped), if any.
    pub(super) fn columns(i0: i64, j0: i64, rows: &[(usize, usize)], j: i64) -> Option<(i64, i64)> {
        let &(lo, hi) = rows.get(usize::try_from(j - j0).ok()?)?;
        (lo < hi).then_some((i0 + lo as i64, i0 + hi as i64))
    }
}

/// Where a disk's footprint lies: the centre and radius it was computed for (NaN: never
/// computed) and its rows `j0..j1` (unwrapped). Kept in one small array apart from the
/// footprints, so that testing them for staleness, ordering the disks by x and finding
/// those that meet a band of rows read 40 bytes per disk instead of a scattered footprint
/// record each.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Extent {
    pub(super) x: f64,
    pub(super) y: f64,
    pub(super) radius: f64,
    pub(super) j0: i64,
    pub(super) j1: i64,
}

impl Default for Extent {
    fn default() -> Self {
        Extent {
            x: f64::NAN,
            y: f64::NAN,
            radius: f64::NAN,
            j0: 0,
            j1: 0,
        }
    }
}

impl Extent {
    pub(super) fn of(d: &Disk, fp: &Footprint) -> Self {
        Extent {
            x: d.x,
            y: d.y,
            radius: d.radius,
            j0: fp.j0,
            j1: fp.j0 + fp.rows.len() as i64,
        }
    }

    /// Whether the footprint no longer describes `d` within `tolerance` (a footprint never
    /// computed has a NaN centre: stale).
    pub(super) fn stale(&self, d: &Disk, tolerance: f64) -> bool {
        let moved2 = (d.x - self.x).powi(2) + (d.y - self.y).powi(2);
        self.x.is_nan() || self.radius != d.radius || moved2 > tolerance * tolerance
    }
}
