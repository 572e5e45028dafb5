//! Collision operators. Each maps the nine populations at a node, together with the
//! lattice force density acting there (Guo, Zheng & Shi 2002 forcing), to post-collision
//! populations. They conserve mass exactly and change momentum by exactly the force.

pub mod bgk;
pub mod mrt;
pub mod partial;
mod real;

use crate::kernel::lattice::Q;

pub use bgk::Bgk;
pub use mrt::Mrt;

pub use real::{fma, Real};

/// A collision operator at one node. Implementations are small `Copy` values holding their
/// relaxation rates so the fluid kernel can be monomorphised over them.
pub trait Collide: Copy + Send + Sync {
    /// Relaxes `f` (pre-collision) in place under the force density `(fx, fy)` and returns
    /// the fluid velocity `u = (Σ c_i f_i + F/2)/ρ` used in the equilibrium.
    fn collide(&self, f: &mut [f64; Q], fx: f64, fy: f64) -> (f64, f64);

    /// [`Self::collide`] in f32 arithmetic of the deviations `d_i = f_i − w_i` of a node's
    /// populations, in place, where the operator has such a form; returns whether it did.
    /// MRT does (`Mrt::collide_deviations`: twice the SIMD lanes, rounding errors relative
    /// to the deviations; docs/benchmarks.md has the error it adds); by default nothing is
    /// done and the caller collides the populations in f64.
    #[inline(always)]
    fn collide_f32(&self, _d: &mut [f32; Q], _fx: f64, _fy: f64) -> bool {
        false
    }

    /// The partially saturated collision of a cell covered by one solid of weight `b`
    /// moving at `us` (`partial`): `f ← B f + (1 − B) f^fluid + B Ω^s`, exactly the
    /// fluid update at B = 0. Returns `Σ_i B Ω_i^s c_i`, the momentum the solid term gives
    /// the cell.
    #[inline(always)]
    fn collide_partial(&self, f: &mut [f64; Q], force: [f64; 2], b: f64, us: [f64; 2]) -> [f64; 2] {
        partial::by_directions(self, f, force, b, us)
    }
}
