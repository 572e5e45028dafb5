//! The arithmetic the collisions are written in: `f64`, and `f32` for the fluid kernel's
//! fast path over f32 storage (`crate::kernel::storage`).

use std::ops::{Add, Mul, Neg, Sub};

/// `a·b + c` in one fused multiply–add where the target has the instruction (rounded
/// once), else as a product and a sum (rounded twice): a library `fma` would cost far more
/// than the second rounding. In the MRT collision it shortens the covered-cell loop's
/// dependency chains and instruction count; it rounds alike on every path, so a run's gap
/// cells stay [`super::Collide::collide`] bit for bit.
#[inline(always)]
pub fn fma<T: Real>(a: T, b: T, c: T) -> T {
    a.mul_add_or_not(b, c)
}

/// A floating-point type a collision computes in.
pub trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    /// `x` rounded to this type.
    fn of(x: f64) -> Self;
    /// `1 / self`.
    fn recip(self) -> Self;
    /// [`fma`].
    fn mul_add_or_not(self, b: Self, c: Self) -> Self;
}

macro_rules! real {
    ($t:ty) => {
        impl Real for $t {
            #[inline(always)]
            fn of(x: f64) -> Self {
                x as $t
            }
            #[inline(always)]
            fn recip(self) -> Self {
                1.0 / self
            }
            #[inline(always)]
            fn mul_add_or_not(self, b: Self, c: Self) -> Self {
                if cfg!(any(target_feature = "fma", target_arch = "aarch64")) {
                    self.mul_add(b, c)
                } else {
                    self * b + c
                }
            }
        }
    };
}

real!(f64);
real!(f32);
