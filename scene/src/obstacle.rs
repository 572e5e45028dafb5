//! `[[fluid.obstacle]]`: static solid obstacles, the rule their walls take
//! (`[fluid] obstacle_boundary`), and the reference of their force coefficients
//! (`[fluid.force_coefficients]`).

use serde::{Deserialize, Serialize};

/// A static solid obstacle; nodes whose centre lies inside are solid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Obstacle {
    /// A disk.
    Circle {
        /// Centre.
        #[serde(deserialize_with = "crate::pair::exact")]
        center_m: [f64; 2],
        /// Radius.
        radius_m: f64,
    },
    /// An axis-aligned rectangle.
    Rectangle {
        /// Lower-left corner.
        #[serde(deserialize_with = "crate::pair::exact")]
        min_m: [f64; 2],
        /// Upper-right corner.
        #[serde(deserialize_with = "crate::pair::exact")]
        max_m: [f64; 2],
    },
}

impl Obstacle {
    /// The point torques are taken about: the disk's centre, the rectangle's.
    pub fn centre(&self) -> [f64; 2] {
        match *self {
            Obstacle::Circle { center_m, .. } => center_m,
            Obstacle::Rectangle { min_m, max_m } => {
                [0.5 * (min_m[0] + max_m[0]), 0.5 * (min_m[1] + max_m[1])]
            }
        }
    }

    /// Whether the point `p` (m) lies inside (boundary included); a node is solid when its
    /// centre does.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        match *self {
            Obstacle::Circle { center_m, radius_m } => {
                (p[0] - center_m[0]).hypot(p[1] - center_m[1]) <= radius_m
            }
            Obstacle::Rectangle { min_m, max_m } => {
                (0..2).all(|c| p[c] >= min_m[c] && p[c] <= max_m[c])
            }
        }
    }

    /// Where the segment from `a` to `b` (m) first meets the obstacle, as the fraction
    /// `t ∈ [0, 1]` of the way (`0` if `a` lies inside); `None` if it misses. Exact: for
    /// the circle the smaller root of `|a + t (b − a) − centre|² = R²`, in the form
    /// `t = 2 c₀ / (−β + √(β² − 4 α c₀))` that does not cancel when `a` lies near the
    /// circle; for the rectangle the entry of the slabs `min ≤ a + t (b − a) ≤ max`.
    pub fn entry(&self, a: [f64; 2], b: [f64; 2]) -> Option<f64> {
        if self.contains(a) {
            return Some(0.0);
        }
        let d = [b[0] - a[0], b[1] - a[1]];
        let t = match *self {
            Obstacle::Circle { center_m, radius_m } => {
                let r = [a[0] - center_m[0], a[1] - center_m[1]];
                let alpha = d[0] * d[0] + d[1] * d[1];
                let beta = 2.0 * (d[0] * r[0] + d[1] * r[1]);
                let c0 = r[0] * r[0] + r[1] * r[1] - radius_m * radius_m;
                let disc = beta * beta - 4.0 * alpha * c0;
                if beta >= 0.0 || disc < 0.0 {
                    return None;
                }
                2.0 * c0 / (-beta + disc.sqrt())
            }
            Obstacle::Rectangle { min_m, max_m } => {
                let (mut enter, mut leave) = (0.0f64, f64::INFINITY);
                for c in 0..2 {
                    if d[c] == 0.0 {
                        if a[c] < min_m[c] || a[c] > max_m[c] {
                            return None;
                        }
                        continue;
                    }
                    let (t0, t1) = ((min_m[c] - a[c]) / d[c], (max_m[c] - a[c]) / d[c]);
                    enter = enter.max(t0.min(t1));
                    leave = leave.min(t0.max(t1));
                }
                if enter > leave {
                    return None;
                }
                enter
            }
        };
        (t <= 1.0).then_some(t)
    }
}

/// `[fluid] obstacle_boundary`: the rule of the links from fluid nodes into the obstacles'
/// solid nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleBoundary {
    /// Half-way bounce-back on the solid nodes (those whose centre lies inside): the wall
    /// sits half a link from the fluid node whatever the shape, first order in `h`.
    #[default]
    Staircase,
    /// Bouzidi, Firdaouss & Lallemand (2001) linear interpolated bounce-back (paper Eqs.
    /// 22–23) with each link's exact wall distance: second order in `h`.
    Bouzidi,
}

impl ObstacleBoundary {
    /// Whether this is the default, [`ObstacleBoundary::Staircase`].
    pub fn is_staircase(&self) -> bool {
        *self == ObstacleBoundary::Staircase
    }
}

/// `[fluid.force_coefficients]`: each obstacle's force per unit depth `(F_x, F_y)` as the
/// drag and lift coefficients `c_D = 2 F_x / (ρ U² L)`, `c_L = 2 F_y / (ρ U² L)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceCoefficients {
    /// Reference velocity `U` (e.g. the mean inflow velocity).
    pub velocity_m_s: f64,
    /// Reference length `L` (e.g. a cylinder's diameter).
    pub length_m: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entry_is_the_exact_wall_crossing() {
        let circle = Obstacle::Circle {
            center_m: [0.0, 0.0],
            radius_m: 1.0,
        };
        // Along the axis from x = 1.3 to x = 0.3: the circle at x = 1, 0.3 of the way.
        let t = circle.entry([1.3, 0.0], [0.3, 0.0]).expect("a crossing");
        assert!((t - 0.3).abs() < 1e-15, "{t}");
        // Along a diagonal: |(1, 1) − t (1, 1)| = 1 at t = 1 − 1/√2.
        let t = circle.entry([1.0, 1.0], [0.0, 0.0]).expect("a crossing");
        assert!((t - (1.0 - 0.5f64.sqrt())).abs() < 1e-15, "{t}");
        assert_eq!(circle.entry([1.3, 0.0], [2.3, 0.0]), None);
        assert_eq!(circle.entry([1.3, 0.0], [1.1, 0.0]), None);
        assert_eq!(circle.entry([0.5, 0.0], [2.0, 0.0]), Some(0.0));

        let rect = Obstacle::Rectangle {
            min_m: [0.0, 0.0],
            max_m: [2.0, 1.2],
        };
        let t = rect.entry([0.5, 1.5], [0.5, 0.5]).expect("a crossing");
        assert!((t - 0.3).abs() < 1e-15, "{t}");
        // A diagonal past the corner enters through the right face, at y = 1 < 1.2.
        let t = rect.entry([2.5, 1.5], [1.5, 0.5]).expect("a crossing");
        assert!((t - 0.5).abs() < 1e-15, "{t}");
        assert_eq!(rect.entry([2.5, 1.5], [3.5, 0.5]), None);
    }
}
