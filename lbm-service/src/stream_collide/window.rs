//! What the update of one row reads: the post-collision populations of the previous step on
//! that row and its two neighbours.

use crate::geometry::Geometry;
use crate::lattice::{CX, CY, Q};
use crate::storage::Stored;

/// The previous step's populations of rows `y − 1`, `y` and `y + 1`, each `Q · nx` stored
/// values in the row layout `[i][x]`. Across a periodic bottom or top the neighbour is the wrapped row;
/// across a closed one no link reads it, and the row itself stands in.
#[derive(Debug, Clone, Copy)]
pub struct Window<'a, S = f64> {
    rows: [&'a [S]; 3],
    nx: usize,
}

impl<'a, S: Stored> Window<'a, S> {
    /// The window of rows `below`, `here`, `above`, each of `Q · nx` values.
    pub fn new(below: &'a [S], here: &'a [S], above: &'a [S], nx: usize) -> Self {
        debug_assert!([below, here, above].iter().all(|r| r.len() == Q * nx));
        Window {
            rows: [below, here, above],
            nx,
        }
    }

    /// The window of row `y` of a whole lattice `f` (layout `[y][i][x]`).
    pub fn of_lattice(geo: &Geometry, f: &'a [S], y: usize) -> Self {
        let len = Q * geo.nx;
        let row = |y: usize| &f[y * len..(y + 1) * len];
        let wrap = geo.periodic_y();
        let below = match y {
            0 if wrap => row(geo.ny - 1),
            0 => row(0),
            _ => row(y - 1),
        };
        let above = if y + 1 < geo.ny {
            row(y + 1)
        } else if wrap {
            row(0)
        } else {
            row(y)
        };
        Window::new(below, row(y), above, geo.nx)
    }

    /// Stored populations `i` streaming into columns `a..a + n` of the row: `f*_i` of row `y − c_iy`
    /// at columns `a − c_ix ..`, which must lie inside the row (`1 ≤ a`, `a + n < nx` for
    /// the directions with `c_ix ≠ 0`).
    #[inline(always)]
    pub fn incoming(&self, i: usize, a: usize, n: usize) -> &'a [S] {
        let start = (i * self.nx + a) as isize - CX[i] as isize;
        let start = start as usize;
        &self.rows[(1 - CY[i]) as usize][start..start + n]
    }

    /// `f*_i` at column `x` of row `y + dy`, `dy ∈ {−1, 0, 1}`.
    #[inline(always)]
    pub fn get(&self, dy: i32, x: usize, i: usize) -> f64 {
        self.rows[(1 + dy) as usize][i * self.nx + x].load(i)
    }

    /// The stored value of `f*_i` at column `x` of the row itself.
    #[inline(always)]
    pub fn stored(&self, x: usize, i: usize) -> S {
        self.rows[1][i * self.nx + x]
    }

    /// Columns along x.
    pub fn nx(&self) -> usize {
        self.nx
    }
}
