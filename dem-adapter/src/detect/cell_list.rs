//! Native cell list: a uniform grid of square cells at least as wide as the largest
//! interaction range `2 R_max + range`, filled by a counting sort; each disk is compared
//! with the disks of its own and the eight neighbouring cells. Cost O(N) per pass.

use super::{Candidates, ContactDetector};
use crate::walls::Wall;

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
        let cell = (2.0 * r_max + range).max(f64::MIN_POSITIVE);
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in positions {
            x0 = x0.min(p[0]);
            y0 = y0.min(p[1]);
            x1 = x1.max(p[0]);
            y1 = y1.max(p[1]);
        }
        // Guard against a degenerate or huge grid (a disk thrown far away): cap the cells.
        let nx = (((x1 - x0) / cell) as usize + 1).min(1 << 14);
        let ny = (((y1 - y0) / cell) as usize + 1).min(1 << 14);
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
