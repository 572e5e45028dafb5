//! The population arrays of a lattice, in memory advised for transparent huge pages.
//!
//! The fused kernel streams the array of a lattice every step (80 MB in f64 on the paper's
//! 1385 × 801 lattice): with 4 KiB pages that is some 20 000 TLB misses per array and
//! step, each a page walk, two-dimensional under a hypervisor. On Linux the arrays are
//! advised with `madvise(MADV_HUGEPAGE)` before they are first touched, so that the kernel
//! backs them with 2 MiB pages where it can (`/sys/kernel/mm/transparent_hugepage/enabled`
//! set to `madvise` or `always`); elsewhere, or if the advice is refused, they are plain
//! memory and nothing else changes.

use std::ops::{Deref, DerefMut};

/// A population array of stored values (`f64`, or `f32` as `storage` says), their memory
/// advised for huge pages (clones too).
#[derive(Debug)]
pub struct Populations<S = f64>(Vec<S>);

impl<S: Copy> Populations<S> {
    /// `len` copies of `value`.
    pub fn filled(value: S, len: usize) -> Self {
        let mut v = advised(len);
        v.resize(len, value);
        Populations(v)
    }

    /// A copy of `values`.
    pub fn copied(values: &[S]) -> Self {
        let mut v = advised(values.len());
        v.extend_from_slice(values);
        Populations(v)
    }
}

impl<S: Copy> Clone for Populations<S> {
    fn clone(&self) -> Self {
        Populations::copied(self)
    }
}

impl<S> Deref for Populations<S> {
    type Target = [S];
    fn deref(&self) -> &[S] {
        &self.0
    }
}

impl<S> DerefMut for Populations<S> {
    fn deref_mut(&mut self) -> &mut [S] {
        &mut self.0
    }
}

/// An empty vector with room for `len` values, the 2 MiB-aligned part of that room
/// advised for huge pages (a hint: its failure changes nothing but the page size).
fn advised<S>(len: usize) -> Vec<S> {
    let v: Vec<S> = Vec::with_capacity(len);
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 1 << 21;
        let start = (v.as_ptr() as usize).next_multiple_of(HUGE);
        let end = (v.as_ptr() as usize + len * std::mem::size_of::<S>()) / HUGE * HUGE;
        if end > start {
            // SAFETY: the range lies inside the vector's own allocation, which is not yet
            // touched; MADV_HUGEPAGE changes how pages are backed, never their contents.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Filled and copied arrays hold their values; a clone is a copy, not a view.
    #[test]
    fn arrays_hold_their_values() {
        let mut a = Populations::filled(0.25, 3 << 18);
        assert!(a.iter().all(|&v| v == 0.25));
        a[7] = 1.5;
        let b = a.clone();
        a[7] = 2.0;
        assert_eq!((b.len(), b[7], b[8]), (3 << 18, 1.5, 0.25));
        assert_eq!(&Populations::copied(&[1.0, 2.0])[..], &[1.0, 2.0]);
    }
}
