//! BGK single-relaxation-time collision, paper Eq. (8), with Guo forcing:
//! `f_i* = f_i − (f_i − f_i^eq)/τ + (1 − 1/(2τ)) F_i`,
//! `F_i = ω_i [3 (c_i − u) + 9 (c_i·u) c_i]·F` (Guo, Zheng & Shi 2002,
//! doi:10.1103/PhysRevE.65.046308), `u = (Σ c_i f_i + F/2)/ρ`.

use super::Collide;
use crate::kernel::lattice::{equilibrium, moments, CX, CY, Q, W};

/// BGK with relaxation time τ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bgk {
    /// `1/τ`.
    pub omega: f64,
}

impl Bgk {
    /// BGK for relaxation time `tau`.
    pub fn new(tau: f64) -> Self {
        Bgk { omega: 1.0 / tau }
    }
}

impl Collide for Bgk {
    #[inline(always)]
    fn collide(&self, f: &mut [f64; Q], fx: f64, fy: f64) -> (f64, f64) {
        let (rho, jx, jy) = moments(f);
        let inv = 1.0 / rho;
        let ux = (jx + 0.5 * fx) * inv;
        let uy = (jy + 0.5 * fy) * inv;
        let feq = equilibrium(rho, ux, uy);
        let k = 1.0 - 0.5 * self.omega;
        for i in 0..Q {
            let (cx, cy) = (CX[i] as f64, CY[i] as f64);
            let cu = cx * ux + cy * uy;
            let fi =
                W[i] * (3.0 * ((cx - ux) * fx + (cy - uy) * fy) + 9.0 * cu * (cx * fx + cy * fy));
            f[i] += self.omega * (feq[i] - f[i]) + k * fi;
        }
        (ux, uy)
    }
}
