//! How the populations are stored: `f64` values as they are, or `f32` deviations from the
//! rest equilibrium, `f_i − w_i ρ_0` with `ρ_0 = 1`.
//!
//! A population is `w_i (1 + O(Ma, δρ))`: stored as it is in `f32`, its 24-bit mantissa
//! would spend its digits on the constant `w_i` and resolve the flow only to about
//! `6e-8 w_i`. The deviation is a few per cent of `w_i` or less, so the same mantissa
//! resolves it some hundred times finer (Skordos 1993, doi:10.1103/PhysRevE.48.4823;
//! Lehmann et al. 2022, doi:10.1103/PhysRevE.106.015308). The fluid kernel's fast path
//! collides f32 storage in f32 arithmetic on the deviations ([`Stored::collide`]; MRT);
//! every other path loads a population into f64 and stores it back, converting on the way.

use crate::kernel::collision::Collide;
use crate::kernel::lattice::{Q, W};

/// The precision of the stored populations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Precision {
    /// `f64` values.
    #[default]
    F64,
    /// `f32` deviations from `w_i`.
    F32,
}

impl Precision {
    /// `"f64"` or `"f32"`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F64 => "f64",
            Precision::F32 => "f32",
        }
    }

    /// Bytes per stored population.
    pub fn bytes(self) -> usize {
        match self {
            Precision::F64 => 8,
            Precision::F32 => 4,
        }
    }
}

/// A stored population of direction `i`.
pub trait Stored: Copy + Default + Send + Sync + std::fmt::Debug + 'static {
    /// The precision this type stores.
    const PRECISION: Precision;
    /// The population `f_i` this stored value holds.
    fn load(self, i: usize) -> f64;
    /// The stored form of population `f_i = value`.
    fn store(value: f64, i: usize) -> Self;
    /// The stored value itself, exactly, as `f64` (for checkpoints).
    fn raw(self) -> f64;
    /// The inverse of [`Stored::raw`] (exact for what `raw` returned).
    fn from_raw(raw: f64) -> Self;
    /// The collision of a node's nine stored values `s` (pre-collision, `s[i]` along `i`)
    /// in place, in the arithmetic this storage is fastest in: f64 for f64; for f32 the f32
    /// arithmetic of [`Collide::collide_f32`] where `op` has it, else f64.
    fn collide<C: Collide>(op: &C, s: &mut [Self; Q], fx: f64, fy: f64);
}

impl Stored for f64 {
    const PRECISION: Precision = Precision::F64;
    #[inline(always)]
    fn load(self, _: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn store(value: f64, _: usize) -> Self {
        value
    }
    fn raw(self) -> f64 {
        self
    }
    fn from_raw(raw: f64) -> Self {
        raw
    }
    #[inline(always)]
    fn collide<C: Collide>(op: &C, s: &mut [f64; Q], fx: f64, fy: f64) {
        op.collide(s, fx, fy);
    }
}

impl Stored for f32 {
    const PRECISION: Precision = Precision::F32;
    #[inline(always)]
    fn load(self, i: usize) -> f64 {
        W[i] + self as f64
    }
    #[inline(always)]
    fn store(value: f64, i: usize) -> Self {
        (value - W[i]) as f32
    }
    fn raw(self) -> f64 {
        self as f64
    }
    fn from_raw(raw: f64) -> Self {
        raw as f32
    }
    #[inline(always)]
    fn collide<C: Collide>(op: &C, s: &mut [f32; Q], fx: f64, fy: f64) {
        if !op.collide_f32(s, fx, fy) {
            let mut f = std::array::from_fn(|i| s[i].load(i));
            op.collide(&mut f, fx, fy);
            *s = std::array::from_fn(|i| f32::store(f[i], i));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::lattice::equilibrium;

    /// f64 storage is the identity; f32 storage keeps a population to half an f32 ulp of
    /// its deviation (2⁻²⁴ relative), and raw values round-trip exactly.
    #[test]
    fn stored_populations_keep_their_digits() {
        let f = equilibrium(1.003, 0.04, -0.02);
        for i in 0..Q {
            assert_eq!(<f64 as Stored>::store(f[i], i).load(i), f[i]);
            let s = <f32 as Stored>::store(f[i], i);
            let err = (s.load(i) - f[i]).abs();
            assert!(
                err <= 0.6e-7 * (f[i] - W[i]).abs(),
                "i = {i}: error {err:e}"
            );
            assert_eq!(<f32 as Stored>::from_raw(s.raw()).to_bits(), s.to_bits());
        }
    }
}
