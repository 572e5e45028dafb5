//! Boundary conditions, in lattice units, as the fluid kernel applies them to the
//! populations it pulls from outside the domain or from a solid node.

pub mod bounce_back;
pub mod bouzidi;
pub mod inlet;
pub mod zou_he;

/// The condition a boundary node sees across one side of the domain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Edge {
    /// Wraps to the opposite side.
    Periodic,
    /// Static wall, half-way bounce-back.
    Wall,
    /// Moving wall with lattice velocity `(ux, uy)`.
    Moving {
        /// Wall velocity, x.
        ux: f64,
        /// Wall velocity, y.
        uy: f64,
    },
    /// Zou–He velocity with lattice velocity `(ux, uy)`.
    Velocity {
        /// Velocity, x.
        ux: f64,
        /// Velocity, y.
        uy: f64,
    },
    /// Zou–He pressure with lattice density `rho`.
    Pressure {
        /// Density.
        rho: f64,
    },
}

impl Edge {
    /// Whether this is a Zou–He condition, applied after the pull.
    pub fn is_zou_he(&self) -> bool {
        matches!(self, Edge::Velocity { .. } | Edge::Pressure { .. })
    }
}
