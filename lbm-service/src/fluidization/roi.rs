//! The region of interest above the aperture (paper Fig. 13a) and its void-fraction
//! profile: per lattice row, one minus the mean solid fraction of the ROI's cells, the
//! solid fraction being that of the coupling (the paper's "pixel values given by the LBM
//! calculation"), capped at 1 where disks overlap: the covered fraction of each cell for
//! the partially saturated cells, 1 on a grain's solid nodes and 0 elsewhere for the
//! interpolated bounce-back (the paper's own coupling).

use std::ops::Range;

use crate::kernel::geometry::Geometry;
use crate::kernel::psm::ParticleMap;

/// Where a coupling keeps its grains' solid fraction.
#[derive(Debug, Clone, Copy)]
pub enum Solids<'a> {
    /// The partially saturated cells of the step.
    Cells {
        /// The step's map of covered cells.
        map: &'a ParticleMap,
        /// Nodes per lattice row.
        nx: usize,
    },
    /// The interpolated coupling's grain nodes (`Geometry::grain`).
    Nodes(&'a Geometry),
}

impl Solids<'_> {
    /// Adds the solid fraction of row `y`'s nodes `x0..x0 + row.len()` to `row`.
    fn add_row(&self, y: usize, x0: usize, row: &mut [f64]) {
        let x1 = x0 + row.len();
        match *self {
            Solids::Cells { map, nx } => {
                for s in map.spans(y) {
                    let lo = s.x.max(x0);
                    let hi = (s.x + s.len).min(x1);
                    let eps = map.span_eps(y, s);
                    for x in lo..hi {
                        row[x - x0] += eps[x - s.x];
                    }
                }
                for c in map.covers(y) {
                    let x = c.node - y * nx;
                    if (x0..x1).contains(&x) {
                        row[x - x0] += c.eps;
                    }
                }
            }
            Solids::Nodes(geo) => {
                for (x, r) in (x0..x1).zip(row.iter_mut()) {
                    if geo.is_grain(y * geo.nx + x) {
                        *r += 1.0;
                    }
                }
            }
        }
    }
}

/// Columns and rows of the ROI: the aperture's columns, rows from the bottom up.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Roi {
    /// Lattice columns.
    pub columns: Range<usize>,
    /// Number of rows from the bottom.
    pub rows: usize,
}

impl Roi {
    /// The void fraction of each of the ROI's rows in `solids`.
    pub fn void_profile(&self, solids: Solids) -> Vec<f64> {
        let width = self.columns.len();
        let mut row = vec![0.0; width];
        (0..self.rows)
            .map(|y| {
                row.fill(0.0);
                solids.add_row(y, self.columns.start, &mut row);
                1.0 - row.iter().map(|&p| p.min(1.0)).sum::<f64>() / width.max(1) as f64
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::boundary::Edge;
    use crate::kernel::coverage::SolidFraction;
    use crate::kernel::geometry::Geometry;
    use crate::kernel::psm::Disk;

    #[test]
    fn profile_matches_the_solid_fraction_field() {
        let (nx, ny) = (120, 80);
        let geo = Geometry::open(nx, ny, Edge::Wall, Edge::Wall);
        let disks: Vec<Disk> = (0..12)
            .map(|k| Disk {
                x: 20.0 + 8.3 * k as f64,
                y: 10.0 + 4.1 * (k % 5) as f64,
                radius: 3.7,
                ..Disk::default()
            })
            .collect();
        let map = ParticleMap::new(&geo, &disks, SolidFraction::Exact);
        let roi = Roi {
            columns: 30..70,
            rows: 40,
        };
        let profile = roi.void_profile(Solids::Cells { map: &map, nx });
        let phi = map.solid_fraction(nx, nx * ny);
        for (y, &v) in profile.iter().enumerate() {
            let solid: f64 = (30..70).map(|x| phi[y * nx + x].min(1.0)).sum();
            assert!((v - (1.0 - solid / 40.0)).abs() < 1e-12, "row {y}");
        }
        assert!(profile.iter().any(|&v| v < 0.9));
        assert_eq!(profile[39], 1.0);
    }
}
