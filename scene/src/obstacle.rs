//! `[[fluid.obstacle]]`: static solid obstacles, and the reference of their force
//! coefficients (`[fluid.force_coefficients]`).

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
