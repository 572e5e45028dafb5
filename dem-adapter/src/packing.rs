//! Packing files and the measurement of a deposited bed.
//!
//! The file format is shared with the LBM service and lives with the scene schema
//! ([`scene::packing`], re-exported here): `#` header lines, then
//! `id x_m y_m radius_m` per disk.
//!
//! Measurement (documented in docs/dem.md):
//! - bed height `H_0`: the width is cut into columns one mean diameter wide; in each column
//!   the highest disk centre marks the free surface; `H_0` is the mean over the columns
//!   of those heights (the surface through the centres of the top grains);
//! - solid fraction `Φ_0`: the area of the disks below `y = H_0` (disks cut by the line
//!   count with their circular segment) over `L·H_0`.

pub use scene::packing::{Packing, PackingError};

/// Bed height and solid fraction of a packing (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BedMeasure {
    /// `H_0` (m).
    pub bed_height: f64,
    /// `Φ_0`.
    pub solid_fraction: f64,
    /// Columns used for the surface.
    pub columns: usize,
}

/// Area of the part of a disk (centre height `y`, radius `r`) below the line `y = h`:
/// `r² (π/2 + u √(1 − u²) + asin u)` with `u = (h − y)/r` clamped to `[−1, 1]`.
pub fn disk_area_below(y: f64, r: f64, h: f64) -> f64 {
    let u = ((h - y) / r).clamp(-1.0, 1.0);
    r * r * (std::f64::consts::FRAC_PI_2 + u * (1.0 - u * u).sqrt() + u.asin())
}

/// Measures `H_0` and `Φ_0` of disks `[x, y, r]` in a container of width `width`, with
/// surface columns `column_width` wide (one mean diameter).
pub fn measure(disks: &[[f64; 3]], width: f64, column_width: f64) -> BedMeasure {
    let ncol = ((width / column_width).floor() as usize).max(1);
    let cw = width / ncol as f64;
    // The highest centre of each column that holds a disk, in column order: memory grows
    // with the disks, not with the container (a wide one has billions of columns).
    let mut top = std::collections::BTreeMap::<usize, f64>::new();
    for d in disks {
        let c = ((d[0] / cw).floor().max(0.0) as usize).min(ncol - 1);
        let t = top.entry(c).or_insert(d[1]);
        if t.is_nan() || d[1] > *t {
            *t = d[1];
        }
    }
    let used: Vec<f64> = top.into_values().filter(|t| !t.is_nan()).collect();
    let h = if used.is_empty() {
        0.0
    } else {
        used.iter().sum::<f64>() / used.len() as f64
    };
    let area: f64 = disks.iter().map(|d| disk_area_below(d[1], d[2], h)).sum();
    BedMeasure {
        bed_height: h,
        solid_fraction: if h > 0.0 { area / (width * h) } else { 0.0 },
        columns: used.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_area_limits_and_half() {
        let a = std::f64::consts::PI;
        assert!((disk_area_below(0.0, 1.0, 2.0) - a).abs() < 1e-15);
        assert_eq!(disk_area_below(0.0, 1.0, -2.0), 0.0);
        assert!((disk_area_below(0.0, 1.0, 0.0) - a / 2.0).abs() < 1e-15);
    }

    /// Regression (issue 11): a container of 1e7 m asked for 5e9 columns (a 40 GB
    /// allocation, aborted); the columns that hold no disk now take no memory, and the
    /// measure is that of the same bed in a narrow container.
    #[test]
    fn a_wide_container_measures_its_bed_without_a_column_per_grain_width() {
        let disks: Vec<[f64; 3]> = (0..10)
            .map(|k| [0.001 + 0.002 * k as f64, 0.001, 0.001])
            .collect();
        let wide = measure(&disks, 1e7 * 0.002, 0.002);
        let narrow = measure(&disks, 0.02, 0.002);
        assert_eq!(wide.bed_height, narrow.bed_height);
        assert_eq!(wide.columns, narrow.columns);
    }

    #[test]
    fn square_lattice_measure() {
        // Disks of radius r on a square lattice of pitch 2r touching: Φ below the line of
        // the top centres is π/4 for the full rows, the top row counting half.
        let r = 1.0;
        let mut d = Vec::new();
        for row in 0..10 {
            for col in 0..10 {
                d.push([r + 2.0 * r * col as f64, r + 2.0 * r * row as f64, r]);
            }
        }
        let m = measure(&d, 20.0, 2.0);
        assert_eq!(m.columns, 10);
        assert!((m.bed_height - 19.0).abs() < 1e-12);
        // Below y = 19: 9 full rows + half the top row = 9.5 rows of 10 disks.
        let expect = 95.0 * std::f64::consts::PI / (20.0 * 19.0);
        assert!((m.solid_fraction - expect).abs() < 1e-12);
    }
}
