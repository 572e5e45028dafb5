//! Native cell list: a uniform grid of square cells at least as wide as the largest
//! interaction range `2 R_max + range`, filled by a counting sort; each disk is compared
//! with the disks of its own and the eight neighbouring cells. Cost O(N) per pass.

use super::{Candidates, ContactDetector};
use crate::walls::Wall;

/// The side of the grid's cells: at least `reach` (the largest interaction range), and
/// wide enough that the grid over `extent` has at most [`CELLS_PER_DISK`] cells per disk
/// (and 64 at least): disks spread far apart (a container of a kilometre, a disk thrown
/// away) then share coarser cells instead of filling memory with empty ones. Any cell at
/// least `reach` wide yields the same candidates.
fn grid_cell(reach: f64, extent: [f64; 2], n: usize) -> f64 {
    let limit = (CELLS_PER_DISK * n).max(64) as f64;
    let cells = |c: f64| ((extent[0] / c).floor() + 1.0) * ((extent[1] / c).floor() + 1.0);
    let mut cell = reach.max(f64::MIN_POSITIVE);
    // Doubling reaches any finite extent in at most about 2100 steps; NaN ends it at once.
    while cells(cell) > limit && cell.is_finite() {
        cell *= 2.0;
    }
    cell
}

/// The most cells per disk the grid has: the grids of the paper's beds, deposition grids
/// included, hold fewer, so that only a far-flung set of disks gets coarser cells.
const CELLS_PER_DISK: usize = 16;

/// The cell-list detector, with its buffers kept between passes.
#[derive(Debug, Default, Clone)]
pub struct CellList {
    cell_of: Vec<u32>,
    start: Vec<u32>,
    sorted: Vec<u32>,
    scratch: Vec<u32>,
}

impl ContactDetector for CellList {
    fn name(&self) -> &'static str {
        "cell_list"
    }

    fn candidates(
        &mut self,
        positions: &[[f64; 2]],
        radii: &[f64],
        walls: &[Wall],
        range: f64,
        out: &mut Candidates,
    ) {
        out.clear();
        let n = positions.len();
        if n == 0 {
            return;
        }
        let r_max = radii.iter().fold(0.0_f64, |a, &b| a.max(b));
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in positions {
            x0 = x0.min(p[0]);
            y0 = y0.min(p[1]);
            x1 = x1.max(p[0]);
            y1 = y1.max(p[1]);
        }
        let cell = grid_cell(2.0 * r_max + range, [x1 - x0, y1 - y0], n);
        // Cells along an axis: saturating, so that no extent overflows the count.
        let along = |extent: f64| ((extent / cell) as usize).saturating_add(1).min(1 << 14);
        let (nx, ny) = (along(x1 - x0), along(y1 - y0));
        let inv = 1.0 / cell;
        self.cell_of.resize(n, 0);
        self.start.clear();
        self.start.resize(nx * ny + 1, 0);
        for (k, p) in positions.iter().enumerate() {
            let cx = (((p[0] - x0) * inv) as usize).min(nx - 1);
            let cy = (((p[1] - y0) * inv) as usize).min(ny - 1);
            let c = (cy * nx + cx) as u32;
            self.cell_of[k] = c;
            self.start[c as usize + 1] += 1;
        }
        for c in 0..nx * ny {
            self.start[c + 1] += self.start[c];
        }
        self.sorted.resize(n, 0);
        {
            let mut fill: Vec<u32> = self.start[..nx * ny].to_vec();
            for k in 0..n {
                let c = self.cell_of[k] as usize;
                self.sorted[fill[c] as usize] = k as u32;
                fill[c] += 1;
            }
        }
        for i in 0..n {
            let c = self.cell_of[i] as usize;
            let (cx, cy) = (c % nx, c / nx);
            let pi = positions[i];
            let ri = radii[i];
            self.scratch.clear();
            for yy in cy.saturating_sub(1)..(cy + 2).min(ny) {
                for xx in cx.saturating_sub(1)..(cx + 2).min(nx) {
                    let cc = yy * nx + xx;
                    for &j in &self.sorted[self.start[cc] as usize..self.start[cc + 1] as usize] {
                        if (j as usize) <= i {
                            continue;
                        }
                        let pj = positions[j as usize];
                        let reach = ri + radii[j as usize] + range;
                        let dx = pi[0] - pj[0];
                        let dy = pi[1] - pj[1];
                        if dx * dx + dy * dy < reach * reach {
                            self.scratch.push(j);
                        }
                    }
                }
            }
            self.scratch.sort_unstable();
            out.pairs
                .extend(self.scratch.iter().map(|&j| [i as u32, j]));
            for (w, wall) in walls.iter().enumerate() {
                if wall.distance(pi) < ri + range {
                    out.walls.push([i as u32, w as u32]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression (issue 11): two disks 1e100 m apart made the cell count overflow (a grid
    /// of 0 cells, then an index out of bounds), and ones a kilometre apart a grid of 2^28
    /// cells (2 GB of counts). The grid now has at most 64 cells here, and the pair within
    /// reach is found as before.
    #[test]
    fn far_flung_disks_get_a_small_grid_and_the_same_candidates() {
        for far in [1e3, 1e7, 1e100, f64::MAX / 4.0] {
            let positions = [[0.0, 0.0], [0.0015, 0.0], [far, far]];
            let radii = [0.001; 3];
            let mut list = CellList::default();
            let mut out = Candidates::default();
            list.candidates(&positions, &radii, &[], 1e-4, &mut out);
            assert_eq!(out.pairs, vec![[0, 1]], "{far}");
            assert!(
                list.start.len() <= 65,
                "{far}: {} cells",
                list.start.len() - 1
            );
        }
    }

    /// The grid of a bed keeps cells as wide as the interaction range.
    #[test]
    fn a_bed_keeps_its_fine_grid() {
        let positions: Vec<[f64; 2]> = (0..100)
            .map(|k| [0.0021 * (k % 10) as f64, 0.0021 * (k / 10) as f64])
            .collect();
        assert_eq!(grid_cell(0.0022, [0.0189, 0.0189], positions.len()), 0.0022);
    }
}
