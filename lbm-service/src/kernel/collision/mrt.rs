//! Multiple-relaxation-time collision of Lallemand & Luo (2000), doi:10.1103/PhysRevE.61.6546,
//! with Guo forcing in moment space (Guo, Zheng & Shi 2002; Yu, Mei, Luo & Shyy 2003).
//!
//! Moments `m = M f` in the order `(ρ, e, ε, j_x, q_x, j_y, q_y, p_xx, p_xy)`; the rows of
//! `M` are `1`, `3|c|² − 4`, `4 − 21|c|²/2 + 9|c|⁴/2`, `c_x`, `(3|c|² − 5) c_x`, `c_y`,
//! `(3|c|² − 5) c_y`, `c_x² − c_y²`, `c_x c_y`. The rows are orthogonal, so
//! `M⁻¹ = Mᵀ diag(1/9, 1/36, 1/36, 1/6, 1/12, 1/6, 1/12, 1/4, 1/4)`.
//!
//! Collision in moment space: `m* = m − S (m − m^eq) + (I − S/2) M F̄` with
//! `m^eq = ρ (1, −2 + 3u², 1 − 3u², u_x, −u_x, u_y, −u_y, u_x² − u_y², u_x u_y)` — the
//! moments of the second-order equilibrium, so MRT with all rates `1/τ` is BGK — and the
//! forcing moments `M F̄ = (0, 6 u·F, −6 u·F, F_x, −F_x, F_y, −F_y, 2(u_xF_x − u_yF_y),
//! u_xF_y + u_yF_x)`, `u = (j + F/2)/ρ`. The viscosity is `ν = c_s² (1/s_ν − ½)`, paper
//! Eq. (10) with `τ = 1/s_ν`. Both transforms are written out by hand (no 9×9 product).

use super::{fma, Collide, Real};
use crate::kernel::lattice::Q;

/// MRT relaxation rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mrt {
    /// Energy rate `s_e` (bulk viscosity).
    pub s_e: f64,
    /// Energy-square rate `s_ε`.
    pub s_eps: f64,
    /// Energy-flux rate `s_q`.
    pub s_q: f64,
    /// Shear rate `s_ν = 1/τ` (stress moments `p_xx`, `p_xy`).
    pub s_nu: f64,
}

impl Mrt {
    /// MRT with all rates given.
    pub fn new(s_e: f64, s_eps: f64, s_q: f64, s_nu: f64) -> Self {
        Mrt {
            s_e,
            s_eps,
            s_q,
            s_nu,
        }
    }
}

/// The moments `m = M f` of a node's populations, in the order of the module doc.
#[derive(Clone, Copy)]
struct Moments<T> {
    rho: T,
    e: T,
    eps: T,
    jx: T,
    qx: T,
    jy: T,
    qy: T,
    pxx: T,
    pxy: T,
}

impl<T: Real> Moments<T> {
    #[inline(always)]
    fn of(f: &[T; Q]) -> Self {
        let [f0, f1, f2, f3, f4, f5, f6, f7, f8] = *f;
        let c = T::of;
        let axis = f1 + f2 + f3 + f4;
        let diag = f5 + f6 + f7 + f8;
        Moments {
            rho: f0 + axis + diag,
            e: c(-4.0) * f0 - axis + c(2.0) * diag,
            eps: c(4.0) * f0 - c(2.0) * axis + diag,
            jx: f1 - f3 + f5 - f6 - f7 + f8,
            qx: c(-2.0) * (f1 - f3) + f5 - f6 - f7 + f8,
            jy: f2 - f4 + f5 + f6 - f7 - f8,
            qy: c(-2.0) * (f2 - f4) + f5 + f6 - f7 - f8,
            pxx: f1 - f2 + f3 - f4,
            pxy: f5 - f6 + f7 - f8,
        }
    }
}

/// Changes `Δm_k / n_k` of the moments other than ρ (which no collision changes), in the
/// order `e, ε, j_x, q_x, j_y, q_y, p_xx, p_xy`, `n_k` the squared norms of `M`'s rows
/// (36, 36, 6, 12, 6, 12, 4, 4): the population change is `Mᵀ` of them.
type Change<T> = [T; 8];

/// The reciprocal norms as factors: a division by a constant stays a division (the
/// rounding differs), and divisions were the hottest instructions of the covered-run loop
/// (S10 profile, docs/benchmarks.md).
const INV_36: f64 = 1.0 / 36.0;
const INV_12: f64 = 1.0 / 12.0;
const INV_6: f64 = 1.0 / 6.0;

impl Mrt {
    /// The collision's moment change `Δm / n` at moments `m` under the force density
    /// `(fx, fy)`, and the velocity `u = (j + F/2)/ρ`, `rho` the density.
    ///
    /// `m` may be the moments of the populations or of their deviations `f_i − w_i` from
    /// the rest equilibrium, whose moments are `m − (1, −2, 1, 0, …, 0)`: the energies
    /// enter only as `e + 2ρ` and `ε − ρ`, which are the same for both, and the momenta and
    /// stresses are the same anyway; only `rho` must be the density itself.
    #[inline(always)]
    fn relax<T: Real>(&self, m: &Moments<T>, rho: T, fx: T, fy: T) -> (Change<T>, T, T) {
        let c = T::of;
        let inv = rho.recip();
        let ux = fma(c(0.5), fx, m.jx) * inv;
        let uy = fma(c(0.5), fy, m.jy) * inv;
        let (rux, ruy) = (rho * ux, rho * uy);
        let ru2 = fma(rux, ux, ruy * uy);
        let uf = fma(ux, fx, uy * fy);

        // The momentum changes by exactly F.
        let ke = c((1.0 - 0.5 * self.s_e) * 6.0);
        let de = fma(
            c(-self.s_e),
            fma(c(-3.0), ru2, fma(c(2.0), m.rho, m.e)),
            ke * uf,
        ) * c(INV_36);
        let keps = c((1.0 - 0.5 * self.s_eps) * 6.0);
        let deps = fma(
            c(-self.s_eps),
            fma(c(3.0), ru2, m.eps - m.rho),
            -(keps * uf),
        ) * c(INV_36);
        let kq = c(1.0 - 0.5 * self.s_q);
        let dqx = fma(c(-self.s_q), m.qx + rux, -(kq * fx)) * c(INV_12);
        let dqy = fma(c(-self.s_q), m.qy + ruy, -(kq * fy)) * c(INV_12);
        let kn2 = c((1.0 - 0.5 * self.s_nu) * 2.0);
        let kn = c(1.0 - 0.5 * self.s_nu);
        let pxx_eq = fma(rux, ux, -(ruy * uy));
        let dpxx = fma(c(-self.s_nu), m.pxx - pxx_eq, kn2 * fma(ux, fx, -(uy * fy))) * c(0.25);
        let dpxy = fma(c(-self.s_nu), m.pxy - rux * uy, kn * fma(ux, fy, uy * fx)) * c(0.25);
        let djx = fx * c(INV_6);
        let djy = fy * c(INV_6);
        ([de, deps, djx, dqx, djy, dqy, dpxx, dpxy], ux, uy)
    }

    /// The collision of the deviations `d_i = f_i − w_i` of a node's populations from the
    /// rest equilibrium, in `T` arithmetic: the same update as [`Collide::collide`], whose
    /// rounding errors are then relative to the deviations, not to the populations.
    #[inline(always)]
    pub fn collide_deviations<T: Real>(&self, d: &mut [T; Q], fx: T, fy: T) {
        let m = Moments::of(d);
        let (change, _, _) = self.relax(&m, T::of(1.0) + m.rho, fx, fy);
        add_change(d, &change);
    }
}

/// `f ← f + Mᵀ d`, summed left to right from `f_i`.
#[inline(always)]
fn add_change<T: Real>(f: &mut [T; Q], d: &Change<T>) {
    let [de, deps, djx, dqx, djy, dqy, dpxx, dpxy] = *d;
    let two = T::of(2.0);
    let axis_common = -de - two * deps;
    let diag_common = two * de + deps;
    f[0] = f[0] + T::of(4.0) * (deps - de);
    f[1] = f[1] + axis_common + djx - two * dqx + dpxx;
    f[2] = f[2] + axis_common + djy - two * dqy - dpxx;
    f[3] = f[3] + axis_common - djx + two * dqx + dpxx;
    f[4] = f[4] + axis_common - djy + two * dqy - dpxx;
    let xp = djx + dqx;
    let yp = djy + dqy;
    f[5] = f[5] + diag_common + xp + yp + dpxy;
    f[6] = f[6] + diag_common - xp + yp - dpxy;
    f[7] = f[7] + diag_common - xp - yp + dpxy;
    f[8] = f[8] + diag_common + xp - yp - dpxy;
}

impl Collide for Mrt {
    #[inline(always)]
    fn collide(&self, f: &mut [f64; Q], fx: f64, fy: f64) -> (f64, f64) {
        let m = Moments::of(f);
        let (d, ux, uy) = self.relax(&m, m.rho, fx, fy);
        add_change(f, &d);
        (ux, uy)
    }

    #[inline(always)]
    fn collide_f32(&self, d: &mut [f32; Q], fx: f64, fy: f64) -> bool {
        self.collide_deviations(d, fx as f32, fy as f32);
        true
    }

    /// The partially saturated collision in moment space, one transform for both terms:
    /// `f* = f + Mᵀ [(1 − B) Δm^fluid / n + B Δm^s / n]`, where the moments of
    /// `Ω^s = f_{−i} − f_i + f_i^eq(ρ, u_s) − f_i^eq(ρ, −u)` follow from those of `f`
    /// (the reversal flips the odd moments) and of the equilibrium (module doc):
    /// `Δm^s = (0, 3ρΔ, −3ρΔ, ρ(u_sx + u_x) − 2j_x, −ρ(u_sx + u_x) − 2q_x, (same in y),
    /// ρ[(u_sx² − u_sy²) − (u_x² − u_y²)], ρ(u_sx u_sy − u_x u_y))`, `Δ = u_s² − u²`.
    /// At B = 0 this is [`Self::collide`] bit for bit; the momentum the solid term gives
    /// the cell is `B` times the `j` components of `Δm^s`.
    #[inline(always)]
    fn collide_partial(&self, f: &mut [f64; Q], force: [f64; 2], b: f64, us: [f64; 2]) -> [f64; 2] {
        let m = Moments::of(f);
        let (fluid, ux, uy) = self.relax(&m, m.rho, force[0], force[1]);
        let [vx, vy] = us;
        let rho = m.rho;
        let de = rho * (fma(vx, vx, vy * vy) - fma(ux, ux, uy * uy)) * INV_12;
        let (sx, sy) = (rho * (vx + ux), rho * (vy + uy));
        let (jx, jy) = (fma(-2.0, m.jx, sx), fma(-2.0, m.jy, sy));
        let solid: Change<f64> = [
            de,
            -de,
            jx * INV_6,
            fma(-2.0, m.qx, -sx) * INV_12,
            jy * INV_6,
            fma(-2.0, m.qy, -sy) * INV_12,
            rho * (fma(vx, vx, -(vy * vy)) - fma(ux, ux, -(uy * uy))) * 0.25,
            rho * fma(vx, vy, -(ux * uy)) * 0.25,
        ];
        let d: Change<f64> = std::array::from_fn(|k| fma(b, solid[k], (1.0 - b) * fluid[k]));
        add_change(f, &d);
        [b * jx, b * jy]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::collision::{Bgk, Collide};
    use crate::kernel::lattice::{moments, CX, CY, W};
    use proptest::prelude::*;

    /// The moment basis of Lallemand & Luo (2000), Eq. (8), rows in this module's order.
    fn matrix() -> [[f64; Q]; Q] {
        let mut m = [[0.0; Q]; Q];
        for i in 0..Q {
            let (cx, cy) = (CX[i] as f64, CY[i] as f64);
            let c2 = cx * cx + cy * cy;
            m[0][i] = 1.0;
            m[1][i] = 3.0 * c2 - 4.0;
            m[2][i] = 4.0 - 10.5 * c2 + 4.5 * c2 * c2;
            m[3][i] = cx;
            m[4][i] = (3.0 * c2 - 5.0) * cx;
            m[5][i] = cy;
            m[6][i] = (3.0 * c2 - 5.0) * cy;
            m[7][i] = cx * cx - cy * cy;
            m[8][i] = cx * cy;
        }
        m
    }

    const NORM: [f64; Q] = [9.0, 36.0, 36.0, 6.0, 12.0, 6.0, 12.0, 4.0, 4.0];

    #[test]
    fn basis_is_the_published_integer_matrix() {
        let m = matrix();
        assert_eq!(m[1], [-4.0, -1.0, -1.0, -1.0, -1.0, 2.0, 2.0, 2.0, 2.0]);
        assert_eq!(m[2], [4.0, -2.0, -2.0, -2.0, -2.0, 1.0, 1.0, 1.0, 1.0]);
        assert_eq!(m[4], [0.0, -2.0, 0.0, 2.0, 0.0, 1.0, -1.0, -1.0, 1.0]);
    }

    #[test]
    fn moment_matrix_round_trips() {
        // M · Mᵀ diag(1/n) = I exactly: the rows are orthogonal with squared norms n.
        let m = matrix();
        for a in 0..Q {
            for b in 0..Q {
                let s: f64 = (0..Q).map(|i| m[a][i] * m[b][i]).sum::<f64>() / NORM[b];
                assert_eq!(s, if a == b { 1.0 } else { 0.0 }, "row {a} col {b}");
            }
        }
    }

    fn populations() -> impl Strategy<Value = [f64; Q]> {
        proptest::array::uniform9(0.001f64..0.5)
    }

    proptest! {
        #[test]
        fn collision_conserves_mass_and_changes_momentum_by_the_force(
            f in populations(), fx in -1e-3f64..1e-3, fy in -1e-3f64..1e-3,
            s_nu in 0.3f64..1.99,
        ) {
            for op in [&Mrt::new(1.64, 1.54, 1.2, s_nu) as &dyn Dyn, &Bgk::new(1.0 / s_nu)] {
                let (r0, jx0, jy0) = moments(&f);
                let mut g = f;
                op.apply(&mut g, fx, fy);
                let (r1, jx1, jy1) = moments(&g);
                let scale = r0;
                prop_assert!((r1 - r0).abs() <= 4.0 * f64::EPSILON * scale);
                prop_assert!((jx1 - jx0 - fx).abs() <= 8.0 * f64::EPSILON * scale);
                prop_assert!((jy1 - jy0 - fy).abs() <= 8.0 * f64::EPSILON * scale);
            }
        }

        #[test]
        fn mrt_with_equal_rates_is_bgk(f in populations(), fx in -1e-3f64..1e-3, fy in -1e-3f64..1e-3, s in 0.3f64..1.99) {
            let mut a = f;
            let mut b = f;
            Mrt::new(s, s, s, s).collide(&mut a, fx, fy);
            Bgk::new(1.0 / s).collide(&mut b, fx, fy);
            for i in 0..Q {
                prop_assert!((a[i] - b[i]).abs() < 1e-14, "direction {i}: {} vs {}", a[i], b[i]);
            }
        }

        #[test]
        fn hand_written_mrt_matches_the_matrix_form(f in populations(), fx in -1e-3f64..1e-3, fy in -1e-3f64..1e-3) {
            let (s_e, s_eps, s_q, s_nu) = (1.64, 1.54, 1.3, 1.1);
            let m = matrix();
            let mom: Vec<f64> = (0..Q).map(|k| (0..Q).map(|i| m[k][i] * f[i]).sum()).collect();
            let rho = mom[0];
            let (ux, uy) = ((mom[3] + 0.5 * fx) / rho, (mom[5] + 0.5 * fy) / rho);
            let u2 = ux * ux + uy * uy;
            let eq = [rho, rho * (-2.0 + 3.0 * u2), rho * (1.0 - 3.0 * u2), rho * ux, -rho * ux,
                      rho * uy, -rho * uy, rho * (ux * ux - uy * uy), rho * ux * uy];
            // Forcing moments computed from the population-space Guo term, not the closed form.
            let fbar: Vec<f64> = (0..Q).map(|i| {
                let (cx, cy) = (CX[i] as f64, CY[i] as f64);
                W[i] * (3.0 * ((cx - ux) * fx + (cy - uy) * fy) + 9.0 * (cx * ux + cy * uy) * (cx * fx + cy * fy))
            }).collect();
            let fm: Vec<f64> = (0..Q).map(|k| (0..Q).map(|i| m[k][i] * fbar[i]).sum()).collect();
            let s = [1.0, s_e, s_eps, 1.0, s_q, 1.0, s_q, s_nu, s_nu];
            let post: Vec<f64> = (0..Q).map(|k| mom[k] - s[k] * (mom[k] - eq[k]) + (1.0 - 0.5 * s[k]) * fm[k]).collect();
            let mut expect = [0.0; Q];
            for (i, e) in expect.iter_mut().enumerate() {
                *e = (0..Q).map(|k| m[k][i] * post[k] / NORM[k]).sum();
            }
            let mut g = f;
            Mrt::new(s_e, s_eps, s_q, s_nu).collide(&mut g, fx, fy);
            for i in 0..Q {
                prop_assert!((g[i] - expect[i]).abs() < 1e-14, "direction {i}: {} vs {}", g[i], expect[i]);
            }
        }
    }

    proptest! {
        /// The collision of the deviations from `w_i` is the collision of the populations:
        /// to round-off in f64 arithmetic, and in f32 to 2e-6, some 50 f32 ulps of the
        /// largest deviations drawn here (up to about 0.47); a wrong density or energy
        /// moment in the deviation form is off by the size of the deviations.
        #[test]
        fn collision_of_the_deviations_is_the_collision_of_the_populations(
            f in populations(), fx in -1e-3f64..1e-3, fy in -1e-3f64..1e-3,
            s_nu in 0.6f64..1.99,
        ) {
            let op = Mrt::new(1.64, 1.54, 1.2, s_nu);
            let mut full = f;
            op.collide(&mut full, fx, fy);
            let mut d64: [f64; Q] = std::array::from_fn(|i| f[i] - W[i]);
            op.collide_deviations(&mut d64, fx, fy);
            let mut d32: [f32; Q] = std::array::from_fn(|i| (f[i] - W[i]) as f32);
            prop_assert!(op.collide_f32(&mut d32, fx, fy));
            for i in 0..Q {
                let want = full[i] - W[i];
                prop_assert!((d64[i] - want).abs() < 1e-14, "f64, direction {i}: {} vs {want}", d64[i]);
                prop_assert!((d32[i] as f64 - want).abs() < 2e-6, "f32, direction {i}: {} vs {want}", d32[i]);
            }
        }
    }

    proptest! {
        #[test]
        fn moment_space_partial_collision_matches_the_per_direction_form(
            f in populations(), fx in -1e-3f64..1e-3, fy in -1e-3f64..1e-3,
            b in 0.0f64..1.0, vx in -0.1f64..0.1, vy in -0.1f64..0.1,
        ) {
            let op = Mrt::new(1.64, 1.54, 1.2, 1.3);
            for b in [b, 1.0] {
                let (mut moment, mut direction) = (f, f);
                let pm = op.collide_partial(&mut moment, [fx, fy], b, [vx, vy]);
                let pd = crate::kernel::collision::partial::by_directions(&op, &mut direction, [fx, fy], b, [vx, vy]);
                for i in 0..Q {
                    prop_assert!((moment[i] - direction[i]).abs() < 1e-15, "b = {b}, direction {i}: {} vs {}", moment[i], direction[i]);
                }
                for k in 0..2 {
                    prop_assert!((pm[k] - pd[k]).abs() < 1e-15, "b = {b}, momentum {k}: {} vs {}", pm[k], pd[k]);
                }
            }
            // B = 0 is the fluid collision bit for bit.
            let (mut partial, mut fluid) = (f, f);
            let p = op.collide_partial(&mut partial, [fx, fy], 0.0, [vx, vy]);
            op.collide(&mut fluid, fx, fy);
            prop_assert_eq!(partial, fluid);
            prop_assert_eq!(p, [0.0, 0.0]);
        }
    }

    /// Object-safe view of the operators, to loop over both in one property.
    trait Dyn {
        fn apply(&self, f: &mut [f64; Q], fx: f64, fy: f64);
    }
    impl<C: Collide> Dyn for C {
        fn apply(&self, f: &mut [f64; Q], fx: f64, fy: f64) {
            self.collide(f, fx, fy);
        }
    }
}
