//! The D2Q9 velocity set (Qian, d'Humières & Lallemand 1992): directions, weights and the
//! second-order equilibrium, paper Eq. (7).
//!
//! Numbering: 0 rest; 1 E, 2 N, 3 W, 4 S; 5 NE, 6 NW, 7 SW, 8 SE.

/// Number of discrete velocities.
pub const Q: usize = 9;
/// x components of the discrete velocities (lattice units).
pub const CX: [i32; Q] = [0, 1, 0, -1, 0, 1, -1, -1, 1];
/// y components of the discrete velocities (lattice units).
pub const CY: [i32; Q] = [0, 0, 1, 0, -1, 1, 1, -1, -1];
/// Weights `ω_i`: 4/9 rest, 1/9 axis, 1/36 diagonal.
pub const W: [f64; Q] = [
    4.0 / 9.0,
    1.0 / 9.0,
    1.0 / 9.0,
    1.0 / 9.0,
    1.0 / 9.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
];
/// The opposite direction `−i`.
pub const OPP: [usize; Q] = [0, 3, 4, 1, 2, 7, 8, 5, 6];
/// Squared lattice speed of sound, `c_s² = 1/3`.
pub const CS2: f64 = 1.0 / 3.0;

/// Equilibrium `f_i^eq = ω_i ρ [1 + 3 c_i·u + 9/2 (c_i·u)² − 3/2 u²]`, paper Eq. (7).
#[inline(always)]
pub fn equilibrium(rho: f64, ux: f64, uy: f64) -> [f64; Q] {
    let u2 = 1.5 * (ux * ux + uy * uy);
    let mut f = [0.0; Q];
    for i in 0..Q {
        let cu = 3.0 * (CX[i] as f64 * ux + CY[i] as f64 * uy);
        f[i] = W[i] * rho * (1.0 + cu + 0.5 * cu * cu - u2);
    }
    f
}

/// Density and momentum `(ρ, j_x, j_y)` of a set of populations.
#[inline(always)]
pub fn moments(f: &[f64; Q]) -> (f64, f64, f64) {
    let rho = f.iter().sum();
    let jx = f[1] - f[3] + f[5] - f[6] - f[7] + f[8];
    let jy = f[2] - f[4] + f[5] + f[6] - f[7] - f[8];
    (rho, jx, jy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_set_is_symmetric_and_isotropic() {
        let sum_w: f64 = W.iter().sum();
        assert!((sum_w - 1.0).abs() < 1e-15);
        for i in 0..Q {
            assert_eq!(CX[OPP[i]], -CX[i]);
            assert_eq!(CY[OPP[i]], -CY[i]);
        }
        // Second moment Σ ω c_a c_b = c_s² δ_ab.
        let sxx: f64 = (0..Q).map(|i| W[i] * (CX[i] * CX[i]) as f64).sum();
        let sxy: f64 = (0..Q).map(|i| W[i] * (CX[i] * CY[i]) as f64).sum();
        assert!((sxx - CS2).abs() < 1e-15 && sxy.abs() < 1e-15);
    }

    #[test]
    fn equilibrium_has_the_prescribed_moments() {
        let f = equilibrium(1.1, 0.05, -0.02);
        let (rho, jx, jy) = moments(&f);
        assert!((rho - 1.1).abs() < 1e-14);
        assert!((jx - 1.1 * 0.05).abs() < 1e-15);
        assert!((jy + 1.1 * 0.02).abs() < 1e-15);
    }
}
