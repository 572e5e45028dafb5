//! Exact area of a lattice cell covered by a disk, for the solid fraction ε of the
//! partially saturated method.
//!
//! The cell of node `(i, j)` is the square `[i, i+1] × [j, j+1]` (lattice units, node centre
//! at `(i+½, j+½)`). The area of the disk `|p − c| ≤ R` inside the rectangle `[x0, x1] ×
//! [y0, y1]` follows by inclusion–exclusion from `Q(a, b)`, the area of the disk inside the
//! quadrant `{x ≤ a, y ≤ b}`:
//! `A = Q(x1, y1) − Q(x0, y1) − Q(x1, y0) + Q(x0, y0)`.
//! With the centre at the origin, `s(x) = √(R² − x²)` and `x_b = √(R² − b²)` for |b| < R,
//! `Q(a, b) = ∫_{−R}^{a} L(x) dx` where the chord below `y = b` is `L = 2s` (b ≥ s),
//! `b + s` (|b| < s) or 0 (b ≤ −s); the pieces integrate in closed form with
//! `∫ s dx = ½ (x s + R² asin(x/R))`. The result is exact to round-off (a property test
//! compares it with fine sampling), so the only modelling error of the solid fraction is the
//! partially saturated method's own: a cell is a uniform mixture of fluid and solid.

/// How the solid fraction of a lattice cell is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SolidFraction {
    /// Exact area of the cell inside the disk ([`cell_fraction`], default).
    #[default]
    Exact,
    /// 1 if the cell centre lies inside the disk, else 0 (a staircase boundary).
    CellCentre,
}

/// `∫_0^x √(R² − t²) dt = ½ (x s + R² asin(x/R))` for |x| ≤ R, `s = √(R² − x²)`, with the
/// arcsine taken as `atan2(x, s)` of the same computed `s`: near |x| = R, where `s` carries
/// a large relative round-off, the two terms' errors then cancel to first order (the
/// derivative in `s` is `x − R² x/(x² + s²) = 0`), where `asin(x/R)` left an error of order
/// `√ulp` (2e-8 in a cell touched by a disk of radius 3.7).
fn g(x: f64, r: f64) -> f64 {
    let x = x.clamp(-r, r);
    let s = (r * r - x * x).max(0.0).sqrt();
    0.5 * (x * s + r * r * x.atan2(s))
}

/// `∫_{lo}^{hi} L(x) dx` on a piece where `L = α·b + β·s(x)`.
fn piece(lo: f64, hi: f64, alpha: f64, b: f64, beta: f64, r: f64) -> f64 {
    if hi <= lo {
        0.0
    } else {
        alpha * b * (hi - lo) + beta * (g(hi, r) - g(lo, r))
    }
}

/// Area of the disk of radius `r` centred at the origin inside `{x ≤ a, y ≤ b}`.
fn quadrant(a: f64, b: f64, r: f64) -> f64 {
    let a = a.clamp(-r, r);
    if b >= r {
        return 2.0 * (g(a, r) - g(-r, r));
    }
    if b <= -r {
        return 0.0;
    }
    let xb = (r * r - b * b).sqrt();
    // Outer pieces |x| > x_b: full chord 2s if b > 0, nothing if b < 0.
    let outer = if b > 0.0 { 2.0 } else { 0.0 };
    piece(-r, a.min(-xb), 0.0, b, outer, r)
        + piece(-xb, a.min(xb), 1.0, b, 1.0, r)
        + piece(xb, a, 0.0, b, outer, r)
}

/// Area of the disk (centre `(cx, cy)`, radius `r`) inside `[x0, x1] × [y0, y1]`.
pub fn disk_rectangle_area(cx: f64, cy: f64, r: f64, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    let (x0, x1, y0, y1) = (x0 - cx, x1 - cx, y0 - cy, y1 - cy);
    let a = quadrant(x1, y1, r) - quadrant(x0, y1, r) - quadrant(x1, y0, r) + quadrant(x0, y0, r);
    a.max(0.0)
}

/// Fraction of the unit cell `[i, i+1] × [j, j+1]` covered by the disk: exactly 1 when
/// all four corners are inside, exactly 0 when the cell's nearest point is outside.
pub fn cell_fraction(cx: f64, cy: f64, r: f64, i: f64, j: f64) -> f64 {
    let (dx0, dx1, dy0, dy1) = (i - cx, i + 1.0 - cx, j - cy, j + 1.0 - cy);
    // Nearest point of the cell to the centre outside the disk: nothing covered.
    let nx = dx0.max(0.0).max(-dx1);
    let ny = dy0.max(0.0).max(-dy1);
    if nx * nx + ny * ny >= r * r {
        return 0.0;
    }
    let far_x = dx0.abs().max(dx1.abs());
    let far_y = dy0.abs().max(dy1.abs());
    if far_x * far_x + far_y * far_y <= r * r {
        return 1.0;
    }
    disk_rectangle_area(cx, cy, r, i, i + 1.0, j, j + 1.0).min(1.0)
}

/// Solid fractions of all cells `[i, i+1] × [j, j+1]`, `i0 ≤ i < i1`, `j0 ≤ j < j1`, of one
/// disk, row-major (`(j − j0)·(i1 − i0) + (i − i0)`). Same values as [`cell_fraction`] (to
/// round-off), but `Q` is evaluated once per cell corner and its transcendental parts once
/// per grid line: `g` at each column line `x = i` and at `±x_b` of each row line `y = j`,
/// so a disk costs `O(i1 − i0 + j1 − j0)` square roots and arcsines instead of a dozen
/// per cell.
pub fn disk_cells(cx: f64, cy: f64, r: f64, i0: i64, i1: i64, j0: i64, j1: i64) -> Vec<f64> {
    let mut eps = Vec::new();
    let cells = (i0, i1, j0, j1);
    disk_cells_into(cx, cy, r, cells, &mut LineScratch::default(), &mut eps);
    eps
}

/// Buffers of [`disk_cells_into`], kept between calls so that recomputing footprints in a
/// long run allocates nothing.
#[derive(Debug, Default)]
pub struct LineScratch {
    a: Vec<f64>,
    ga: Vec<f64>,
    b: Vec<f64>,
    xb: Vec<f64>,
    gxb: Vec<f64>,
    corner: Vec<f64>,
}

/// [`disk_cells`] of the cells `i0 ≤ i < i1`, `j0 ≤ j < j1` (`cells = (i0, i1, j0, j1)`)
/// into `eps` (cleared first), with the per-line values in `scratch`.
pub fn disk_cells_into(
    cx: f64,
    cy: f64,
    r: f64,
    cells: (i64, i64, i64, i64),
    scratch: &mut LineScratch,
    eps: &mut Vec<f64>,
) {
    let (i0, i1, j0, j1) = cells;
    let (ni, nj) = ((i1 - i0) as usize, (j1 - j0) as usize);
    let g_r = g(r, r);
    let LineScratch {
        a,
        ga,
        b,
        xb,
        gxb,
        corner,
    } = scratch;
    // Column lines: a = x − cx clamped, and g(a).
    a.clear();
    a.extend((i0..=i1).map(|i| (i as f64 - cx).clamp(-r, r)));
    ga.clear();
    ga.extend(a.iter().map(|&x| g(x, r)));
    // Row lines: b = y − cy, x_b and g(x_b).
    b.clear();
    b.extend((j0..=j1).map(|j| j as f64 - cy));
    xb.clear();
    xb.extend(b.iter().map(|&y| {
        if y.abs() < r {
            (r * r - y * y).sqrt()
        } else {
            0.0
        }
    }));
    gxb.clear();
    gxb.extend(xb.iter().map(|&x| g(x, r)));
    let q = |ci: usize, rj: usize| -> f64 {
        let (a, ga, b) = (a[ci], ga[ci], b[rj]);
        if b >= r {
            return 2.0 * (ga + g_r);
        }
        if b <= -r {
            return 0.0;
        }
        let (xb, gxb) = (xb[rj], gxb[rj]);
        let outer = if b > 0.0 { 2.0 } else { 0.0 };
        let mut area = 0.0;
        // x in [−r, min(a, −x_b)]: chord 2s (b > 0) or 0; g(−r) = −g(r).
        let (m1, gm1) = if a < -xb { (a, ga) } else { (-xb, -gxb) };
        if m1 > -r {
            area += outer * (gm1 + g_r);
        }
        // x in [−x_b, min(a, x_b)]: chord b + s.
        let (m2, gm2) = if a < xb { (a, ga) } else { (xb, gxb) };
        if m2 > -xb {
            area += b * (m2 + xb) + gm2 + gxb;
        }
        // x in [x_b, a]: chord 2s (b > 0) or 0.
        if a > xb {
            area += outer * (ga - gxb);
        }
        area
    };
    // Corners are evaluated on demand (NaN: not yet), only for cells the boundary crosses.
    corner.clear();
    corner.resize((ni + 1) * (nj + 1), f64::NAN);
    let mut at = |ci: usize, rj: usize| {
        let c = &mut corner[rj * (ni + 1) + ci];
        if c.is_nan() {
            *c = q(ci, rj);
        }
        *c
    };
    eps.clear();
    eps.resize(ni * nj, 0.0);
    for rj in 0..nj {
        for ci in 0..ni {
            let (i, j) = ((i0 + ci as i64) as f64, (j0 + rj as i64) as f64);
            let (dx0, dx1, dy0, dy1) = (i - cx, i + 1.0 - cx, j - cy, j + 1.0 - cy);
            let nx = dx0.max(0.0).max(-dx1);
            let ny = dy0.max(0.0).max(-dy1);
            let fx = dx0.abs().max(dx1.abs());
            let fy = dy0.abs().max(dy1.abs());
            eps[rj * ni + ci] = if nx * nx + ny * ny >= r * r {
                0.0
            } else if fx * fx + fy * fy <= r * r {
                1.0
            } else {
                (at(ci + 1, rj + 1) - at(ci, rj + 1) - at(ci + 1, rj) + at(ci, rj)).clamp(0.0, 1.0)
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn whole_disk_and_halves() {
        let r = 3.3;
        let pi_r2 = std::f64::consts::PI * r * r;
        assert!((disk_rectangle_area(0.0, 0.0, r, -5.0, 5.0, -5.0, 5.0) - pi_r2).abs() < 1e-12);
        assert!(
            (disk_rectangle_area(0.0, 0.0, r, 0.0, 5.0, -5.0, 5.0) - 0.5 * pi_r2).abs() < 1e-12
        );
        assert!(
            (disk_rectangle_area(0.0, 0.0, r, 0.0, 5.0, 0.0, 5.0) - 0.25 * pi_r2).abs() < 1e-12
        );
        assert_eq!(cell_fraction(10.0, 10.0, 1.0, 0.0, 0.0), 0.0);
        assert_eq!(cell_fraction(0.5, 0.5, 2.0, 0.0, 0.0), 1.0);
    }

    /// A disk whose edge touches a column line (x + R = 25 up to round-off): its cell
    /// fractions still sum to its area to round-off (`asin(x/R)` in `g` left 2.3e-8).
    #[test]
    fn disk_touching_a_cell_line_keeps_its_area() {
        let (cx, cy, r): (f64, f64, f64) = (21.3, 20.2, 3.7);
        let (i0, i1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
        let (j0, j1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
        let sum: f64 = disk_cells(cx, cy, r, i0, i1, j0, j1).iter().sum();
        let area = std::f64::consts::PI * r * r;
        assert!((sum - area).abs() < 1e-12, "{sum} vs {area}");
    }

    #[test]
    fn cell_fractions_sum_to_the_disk_area() {
        let (cx, cy, r) = (7.31, 5.77, 2.93);
        let mut sum = 0.0;
        for i in 0..16 {
            for j in 0..16 {
                sum += cell_fraction(cx, cy, r, i as f64, j as f64);
            }
        }
        assert!((sum - std::f64::consts::PI * r * r).abs() < 1e-11, "{sum}");
    }

    proptest! {
        #[test]
        fn per_line_evaluation_matches_the_per_cell_formula(cx in 3.0f64..5.0, cy in 3.0f64..5.0, r in 0.3f64..3.0) {
            let e = disk_cells(cx, cy, r, 0, 8, 0, 8);
            for j in 0..8 {
                for i in 0..8 {
                    let a = e[j * 8 + i];
                    let b = cell_fraction(cx, cy, r, i as f64, j as f64);
                    prop_assert!((a - b).abs() < 1e-12, "cell ({i}, {j}): {a} vs {b}");
                }
            }
        }

        #[test]
        fn matches_fine_sampling(cx in -1.5f64..2.5, cy in -1.5f64..2.5, r in 0.2f64..3.0) {
            let n = 400;
            let mut inside = 0usize;
            for a in 0..n {
                for b in 0..n {
                    let (x, y) = ((a as f64 + 0.5) / n as f64, (b as f64 + 0.5) / n as f64);
                    if (x - cx).hypot(y - cy) <= r { inside += 1; }
                }
            }
            let sampled = inside as f64 / (n * n) as f64;
            let exact = cell_fraction(cx, cy, r, 0.0, 0.0);
            // Midpoint sampling of an area bounded by a curve: error ≲ perimeter · spacing.
            prop_assert!((sampled - exact).abs() < 4.0 / n as f64, "{sampled} vs {exact}");
        }
    }
}
