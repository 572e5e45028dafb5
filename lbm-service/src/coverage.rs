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

/// `∫_0^x √(R² − t²) dt` for |x| ≤ R.
fn g(x: f64, r: f64) -> f64 {
    let x = x.clamp(-r, r);
    0.5 * (x * (r * r - x * x).max(0.0).sqrt() + r * r * (x / r).clamp(-1.0, 1.0).asin())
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
/// all four corners are inside, exactly 0 when the cell misses the disk's bounding box.
pub fn cell_fraction(cx: f64, cy: f64, r: f64, i: f64, j: f64) -> f64 {
    let (dx0, dx1, dy0, dy1) = (i - cx, i + 1.0 - cx, j - cy, j + 1.0 - cy);
    if dx0 >= r || dx1 <= -r || dy0 >= r || dy1 <= -r {
        return 0.0;
    }
    let far_x = dx0.abs().max(dx1.abs());
    let far_y = dy0.abs().max(dy1.abs());
    if far_x * far_x + far_y * far_y <= r * r {
        return 1.0;
    }
    disk_rectangle_area(cx, cy, r, i, i + 1.0, j, j + 1.0).min(1.0)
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
