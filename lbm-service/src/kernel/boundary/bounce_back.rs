//! Half-way bounce-back on static and moving walls (Ladd 1994, doi:10.1017/S0022112094001771).
//!
//! In the pull formulation the population arriving at fluid node `x` in direction `i` from
//! a wall or solid node is the one that left `x` towards it, reflected:
//! `f_i(x, t+1) = f*_{−i}(x, t) + 2 ω_i ρ_w (c_i·u_w) / c_s²`, the wall lying half a cell
//! from `x`. For a static wall `u_w = 0`. The moving-wall term uses the reference density
//! `ρ_w = 1`, which is exact for a wall moving tangentially (the term then carries no net
//! mass across the wall: contributions of the two diagonals cancel).

use super::Edge;
use crate::kernel::lattice::{CX, CY, W};

/// The rule of a diagonal link that leaves the lattice through a corner, crossing the top
/// or bottom side (`end`) and the left or right side (`side`) at the corner point itself:
/// the wall at rest where a moving wall meets one, `end` otherwise.
///
/// Half-way bounce-back places the wall of each link at its midpoint and imposes there
/// the velocity of the wall it crosses, `f_i = f*_{−i} + 6 ω_i ρ_w (c_i·u_w)`. The corner
/// link's midpoint is the corner, where a lid meets a side wall at rest and the wall
/// velocity jumps from `U` to 0 (the lid-driven cavity's corner singularity, Botella &
/// Peyret 1998, doi:10.1016/S0045-7930(98)00002-4). Giving that link the lid's velocity
/// drives the fluid over one link more at each end of the lid; the error that adds falls
/// only as `h`: on the Re 1000 cavity it put the centreline extrema 6.2 % low on 65² and
/// 3.4 % on 129² (first order), half the lid velocity on the link gave half the error, and
/// the wall at rest removes it (docs/validation.md, cavity convergence). The lid's term is
/// then left on one diagonal of each corner node, so `ρ_w U/6` of mass per step passes
/// from the upstream corner node to the downstream one; the total is conserved.
#[inline]
pub fn corner(end: Edge, side: Edge) -> Edge {
    match (end, side) {
        (Edge::Moving { .. }, Edge::Wall) => Edge::Wall,
        _ => end,
    }
}

/// The population arriving in direction `i` after reflection of `f_opp` = `f*_{−i}` on a
/// wall moving with lattice velocity `(ux, uy)`.
#[inline(always)]
pub fn moving_wall(i: usize, f_opp: f64, ux: f64, uy: f64) -> f64 {
    f_opp + 6.0 * W[i] * (CX[i] as f64 * ux + CY[i] as f64 * uy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::lattice::OPP;

    #[test]
    fn tangential_wall_adds_momentum_but_no_mass() {
        // Top wall moving in +x: the populations arriving from it are 4, 7, 8 (c_y = −1).
        let (ux, uy) = (0.1, 0.0);
        let (mut dm, mut djx) = (0.0, 0.0);
        for i in [4usize, 7, 8] {
            let d = moving_wall(i, 0.0, ux, uy);
            dm += d;
            djx += d * CX[i] as f64;
        }
        assert!(dm.abs() < 1e-17);
        // Momentum flux 2·(6/36)·u = u/3 per node and step, i.e. wall shear at rest density.
        assert!((djx - ux / 3.0).abs() < 1e-15);
        assert_eq!(moving_wall(OPP[2], 0.25, 0.0, 0.0), 0.25);
    }

    #[test]
    fn a_corner_between_a_lid_and_a_wall_at_rest_is_at_rest() {
        // The corner link of the lid-driven cavity used to take the lid's velocity, which
        // left the Re 1000 extrema first-order accurate (3.4 % low on 129²).
        let lid = Edge::Moving { ux: 0.1, uy: 0.0 };
        assert_eq!(corner(lid, Edge::Wall), Edge::Wall);
        assert_eq!(corner(Edge::Wall, lid), Edge::Wall);
        assert_eq!(corner(lid, lid), lid);
        let inlet = Edge::Velocity { ux: 0.1, uy: 0.0 };
        assert_eq!(corner(Edge::Wall, inlet), Edge::Wall);
        assert_eq!(corner(lid, inlet), lid);
    }
}
