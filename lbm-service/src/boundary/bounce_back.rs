//! Half-way bounce-back on static and moving walls (Ladd 1994, doi:10.1017/S0022112094001771).
//!
//! In the pull formulation the population arriving at fluid node `x` in direction `i` from
//! a wall or solid node is the one that left `x` towards it, reflected:
//! `f_i(x, t+1) = f*_{−i}(x, t) + 2 ω_i ρ_w (c_i·u_w) / c_s²`, the wall lying half a cell
//! from `x`. For a static wall `u_w = 0`. The moving-wall term uses the reference density
//! `ρ_w = 1`, which is exact for a wall moving tangentially (the term then carries no net
//! mass across the wall: contributions of the two diagonals cancel).

use crate::lattice::{CX, CY, W};

/// The population arriving in direction `i` after reflection of `f_opp` = `f*_{−i}` on a
/// wall moving with lattice velocity `(ux, uy)`.
#[inline(always)]
pub fn moving_wall(i: usize, f_opp: f64, ux: f64, uy: f64) -> f64 {
    f_opp + 6.0 * W[i] * (CX[i] as f64 * ux + CY[i] as f64 * uy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::OPP;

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
}
