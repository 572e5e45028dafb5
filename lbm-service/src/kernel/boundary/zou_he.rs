//! Zou & He (1997) velocity and pressure boundaries, doi:10.1063/1.869307.
//!
//! On a boundary node of a side with inward unit normal `n`, the populations with
//! `c_i·n > 0` come from outside and are unknown. With `S₀ = Σ_{c·n=0} f` and
//! `S₋ = Σ_{c·n<0} f`, mass and normal momentum give `ρ (1 − u·n) = S₀ + 2 S₋`; either `u`
//! is prescribed (velocity boundary, ρ follows) or `ρ` (pressure boundary, `u = u_n n`
//! follows). Bounce-back of the non-equilibrium part normal to the side then fixes the
//! unknowns: the normal one `f_n = f_{−n} + ⅔ ρ u_n`, and each diagonal `d` with tangential
//! component `c_d·t = ±1`:
//! `f_d = f_{−d} − ½ (c_d·t)(f_{+t} − f_{−t}) + ⅙ ρ u_n + ½ (c_d·t) ρ u_t`.
//! Written once for any side; Zou & He's Eqs. (19)–(21) are the left-side case.
//! A body force at boundary nodes is not included in the closure (standard practice).

use super::Edge;
use crate::kernel::lattice::{CX, CY, Q};

/// Direction index of a unit axis vector.
fn axis_index(cx: i32, cy: i32) -> usize {
    match (cx, cy) {
        (1, 0) => 1,
        (0, 1) => 2,
        (-1, 0) => 3,
        _ => 4,
    }
}

/// Completes the unknown populations of `f` for a node on a side with inward normal
/// `(nx, ny)` (a unit axis vector) under the Zou–He condition `edge`. Other edges are
/// left alone.
#[inline]
pub fn apply(f: &mut [f64; Q], nx: i32, ny: i32, edge: Edge) {
    let (mut s0, mut sm) = (0.0, 0.0);
    for i in 0..Q {
        match CX[i] * nx + CY[i] * ny {
            0 => s0 += f[i],
            c if c < 0 => sm += f[i],
            _ => {}
        }
    }
    let known = s0 + 2.0 * sm;
    let (tx, ty) = (-ny, nx);
    let (rho, un, ut) = match edge {
        Edge::Velocity { ux, uy } => {
            let un = ux * nx as f64 + uy * ny as f64;
            (known / (1.0 - un), un, ux * tx as f64 + uy * ty as f64)
        }
        Edge::Pressure { rho } => (rho, 1.0 - known / rho, 0.0),
        _ => return,
    };
    let tp = f[axis_index(tx, ty)];
    let tm = f[axis_index(-tx, -ty)];
    let normal = axis_index(nx, ny);
    f[normal] = f[axis_index(-nx, -ny)] + 2.0 / 3.0 * rho * un;
    for d in 5..Q {
        if CX[d] * nx + CY[d] * ny > 0 {
            let ct = (CX[d] * tx + CY[d] * ty) as f64;
            let opp = crate::kernel::lattice::OPP[d];
            f[d] = f[opp] - 0.5 * ct * (tp - tm) + rho * un / 6.0 + 0.5 * ct * rho * ut;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::lattice::{equilibrium, moments};

    /// Every side: starting from an equilibrium whose unknowns are scrambled, the closure
    /// restores the prescribed velocity (or density) exactly.
    #[test]
    fn closure_restores_prescribed_velocity_and_density_on_every_side() {
        for (nx, ny) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let (ux, uy) = (0.03 * nx as f64 + 0.01, 0.03 * ny as f64 - 0.02);
            let mut f = equilibrium(1.02, ux, uy);
            for i in 0..Q {
                if CX[i] * nx + CY[i] * ny > 0 {
                    f[i] = 7.0;
                }
            }
            apply(&mut f, nx, ny, Edge::Velocity { ux, uy });
            let (rho, jx, jy) = moments(&f);
            assert!((jx / rho - ux).abs() < 1e-14 && (jy / rho - uy).abs() < 1e-14);

            let mut g = equilibrium(0.98, 0.04 * nx as f64, 0.04 * ny as f64);
            for i in 0..Q {
                if CX[i] * nx + CY[i] * ny > 0 {
                    g[i] = -1.0;
                }
            }
            apply(&mut g, nx, ny, Edge::Pressure { rho: 0.98 });
            let (rho, jx, jy) = moments(&g);
            assert!((rho - 0.98).abs() < 1e-14);
            let ut = jx * (-ny) as f64 + jy * nx as f64;
            assert!(ut.abs() < 1e-14, "tangential velocity {ut}");
        }
    }
}
