//! The partially saturated collision of a cell covered by one solid (Noble & Torczynski
//! 1998, doi:10.1142/S0129183198001084; `crate::kernel::psm`), written per lattice direction:
//! `f_i* = B f_i + (1 − B) f_i^fluid + B Ω_i^s`, the same as `f_i + (1 − B) Ω_i^fluid + B Ω_i^s`
//! but exact at B = 0 (the fluid update bit for bit) and at B = 1, with
//! `Ω_i^s = f_{−i} − f_i + f_i^eq(ρ, u_s) − f_{−i}^eq(ρ, u)`.
//!
//! Per opposite pair `(i, −i)` with `a = c_i·u_s`, `b = c_i·u`, the solid terms are
//! `Ω_{±i}^s = ±(f_{−i} − f_i) + w_i ρ (E ± O)` with `O = 3 (a + b)` and
//! `E = 9/2 (a² − b²) − 3/2 (u_s² − u²)`, the difference of the two equilibria expanded;
//! the pair gives the cell the momentum `2 B c_i (f_{−i} − f_i + w_i ρ O)`.
//!
//! This is [`super::Collide::collide_partial`]'s definition for any fluid operator; MRT
//! overrides it with the same update in moment space (`super::mrt`).

use super::Collide;
use crate::kernel::lattice::{CX, CY, OPP, Q, W};

/// `f ← B f + (1 − B) f^fluid + B Ω^s` for the solid weight `b` and solid velocity `us`
/// under the force density `force`; returns `Σ_i B Ω_i^s c_i`, the momentum the solid term
/// gives the cell.
#[inline(always)]
pub fn by_directions<C: Collide>(
    op: &C,
    f: &mut [f64; Q],
    force: [f64; 2],
    b: f64,
    us: [f64; 2],
) -> [f64; 2] {
    let pre = *f;
    let rho: f64 = pre.iter().sum();
    let (ux, uy) = op.collide(f, force[0], force[1]);
    let [vx, vy] = us;
    let du2 = 1.5 * (vx * vx + vy * vy - ux * ux - uy * uy);
    f[0] = b * pre[0] + (1.0 - b) * f[0] - b * W[0] * rho * du2;
    let (mut mx, mut my) = (0.0, 0.0);
    for i in [1, 2, 5, 6] {
        let j = OPP[i];
        let (cx, cy) = (CX[i] as f64, CY[i] as f64);
        let (sa, fb) = (cx * vx + cy * vy, cx * ux + cy * uy);
        let wr = W[i] * rho;
        let odd = 3.0 * (sa + fb);
        let even = 4.5 * (sa * sa - fb * fb) - du2;
        let g = pre[j] - pre[i];
        let oi = b * (g + wr * (even + odd));
        let oj = b * (-g + wr * (even - odd));
        f[i] = b * pre[i] + (1.0 - b) * f[i] + oi;
        f[j] = b * pre[j] + (1.0 - b) * f[j] + oj;
        let m = oi - oj;
        mx += m * cx;
        my += m * cy;
    }
    [mx, my]
}
