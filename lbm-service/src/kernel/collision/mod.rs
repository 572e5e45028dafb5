//! Collision operators. Each maps the nine populations at a node, together with the
//! lattice force density acting there (Guo, Zheng & Shi 2002 forcing), to post-collision
//! populations. They conserve mass exactly and change momentum by exactly the force.

pub mod bgk;
pub mod mrt;
pub mod partial;

use crate::kernel::lattice::Q;

pub use bgk::Bgk;
pub use mrt::Mrt;

/// `a·b + c` in one fused multiply–add where the target has the instruction (rounded
/// once), else as a product and a sum (rounded twice): a library `fma` would cost far more
/// than the second rounding. In the MRT collision it shortens the covered-cell loop's
/// dependency chains and instruction count; it rounds alike on every path, so a run's gap
/// cells stay the fluid update bit for bit.
#[inline(always)]
pub fn fma(a: f64, b: f64, c: f64) -> f64 {
    if cfg!(any(target_feature = "fma", target_arch = "aarch64")) {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// A collision operator at one node. Implementations are small `Copy` values holding their
/// relaxation rates so the fluid kernel can be monomorphised over them.
pub trait Collide: Copy + Send + Sync {
    /// Relaxes `f` (pre-collision) in place under the force density `(fx, fy)` and returns
    /// the fluid velocity `u = (Σ c_i f_i + F/2)/ρ` used in the equilibrium.
    fn collide(&self, f: &mut [f64; Q], fx: f64, fy: f64) -> (f64, f64);

    /// The partially saturated collision of a cell covered by one solid of weight `b`
    /// moving at `us` (`partial`): `f ← B f + (1 − B) f^fluid + B Ω^s`, exactly the
    /// fluid update at B = 0. Returns `Σ_i B Ω_i^s c_i`, the momentum the solid term gives
    /// the cell.
    #[inline(always)]
    fn collide_partial(&self, f: &mut [f64; Q], force: [f64; 2], b: f64, us: [f64; 2]) -> [f64; 2] {
        partial::by_directions(self, f, force, b, us)
    }
}
