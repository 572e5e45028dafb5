//! Collision operators. Each maps the nine populations at a node, together with the
//! lattice force density acting there (Guo, Zheng & Shi 2002 forcing), to post-collision
//! populations. They conserve mass exactly and change momentum by exactly the force.

pub mod bgk;
pub mod mrt;

use crate::lattice::Q;

pub use bgk::Bgk;
pub use mrt::Mrt;

/// A collision operator at one node. Implementations are small `Copy` values holding their
/// relaxation rates so the fluid kernel can be monomorphised over them.
pub trait Collide: Copy + Send + Sync {
    /// Relaxes `f` (pre-collision) in place under the force density `(fx, fy)` and returns
    /// the fluid velocity `u = (Σ c_i f_i + F/2)/ρ` used in the equilibrium.
    fn collide(&self, f: &mut [f64; Q], fx: f64, fy: f64) -> (f64, f64);
}
