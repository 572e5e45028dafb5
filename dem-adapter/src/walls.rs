//! Walls as line segments. A disk of radius `R` centred at `c` touches the segment `[a, b]`
//! when its distance to the closest point `p` of the segment is below `R`: the overlap is
//! `δ = R − |c − p|` and the normal `n = (c − p)/|c − p|` points from the wall to the disk.
//! The container of a scene has three walls: left (x = 0), right (x = width) and bottom
//! (y = 0, continuous for the grains), in that order; wall ids are indices into that list.

/// One wall segment.
#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    /// First end.
    pub a: [f64; 2],
    /// Second end.
    pub b: [f64; 2],
    /// Name used in messages (`left`, `right`, `bottom`).
    pub name: &'static str,
}

impl Wall {
    /// Closest point of the segment to `c`.
    #[inline]
    pub fn closest_point(&self, c: [f64; 2]) -> [f64; 2] {
        let ex = self.b[0] - self.a[0];
        let ey = self.b[1] - self.a[1];
        let len2 = ex * ex + ey * ey;
        let s = if len2 > 0.0 {
            (((c[0] - self.a[0]) * ex + (c[1] - self.a[1]) * ey) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        [self.a[0] + s * ex, self.a[1] + s * ey]
    }

    /// Distance from `c` to the segment.
    #[inline]
    pub fn distance(&self, c: [f64; 2]) -> f64 {
        let p = self.closest_point(c);
        ((c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2)).sqrt()
    }

    /// `Some((n, δ))` when a disk of radius `r` at `c` overlaps the wall.
    #[inline]
    pub fn geometry(&self, c: [f64; 2], r: f64) -> Option<([f64; 2], f64)> {
        let p = self.closest_point(c);
        let dx = c[0] - p[0];
        let dy = c[1] - p[1];
        let d2 = dx * dx + dy * dy;
        if d2 >= r * r || d2 == 0.0 {
            return None;
        }
        let d = d2.sqrt();
        Some(([dx / d, dy / d], r - d))
    }
}

/// The three walls of a container `width × height` with its lower-left corner at the origin.
pub fn container(width: f64, height: f64) -> Vec<Wall> {
    vec![
        Wall {
            a: [0.0, 0.0],
            b: [0.0, height],
            name: "left",
        },
        Wall {
            a: [width, 0.0],
            b: [width, height],
            name: "right",
        },
        Wall {
            a: [0.0, 0.0],
            b: [width, 0.0],
            name: "bottom",
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_contact_normal_points_up() {
        let w = container(1.0, 1.0);
        let (n, d) = w[2].geometry([0.5, 0.09], 0.1).expect("overlap");
        assert_eq!(n, [0.0, 1.0]);
        assert!((d - 0.01).abs() < 1e-15);
        assert!(w[2].geometry([0.5, 0.11], 0.1).is_none());
        let (n, _) = w[1].geometry([0.95, 0.5], 0.1).expect("overlap");
        assert_eq!(n, [-1.0, 0.0]);
    }
}
