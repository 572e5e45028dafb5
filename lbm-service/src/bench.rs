//! Throughput measurement: the machine's copy bandwidth and the fluid kernel's MLUPS.
//!
//! The fluid kernel is memory-bound: each node update moves 9 loads and 9 stores of f64,
//! 144 bytes. Its roofline is `bandwidth / 144 B`, with `bandwidth` the measured rate of a
//! plain copy between two large arrays counted as bytes read plus bytes written (both
//! counts include the same write-allocate traffic, so the fraction is like for like).

use std::time::Instant;

use rayon::prelude::*;

use crate::boundary::Edge;
use crate::fluid::{Fluid, Operator};
use crate::geometry::Geometry;

/// Bytes moved per node update by the two-lattice f64 kernel.
pub const BYTES_PER_NODE: f64 = 144.0;

/// How the copy stores its data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stores {
    /// Ordinary stores (the cache line is read before it is written).
    Ordinary,
    /// Non-temporal (streaming) stores that bypass the cache.
    NonTemporal,
}

/// Median of a sample.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn copy_chunk(src: &[f64], dst: &mut [f64], stores: Stores) {
    match stores {
        Stores::Ordinary => dst.copy_from_slice(src),
        Stores::NonTemporal => stream_copy(src, dst),
    }
}

#[cfg(target_arch = "x86_64")]
fn stream_copy(src: &[f64], dst: &mut [f64]) {
    use std::arch::x86_64::{_mm_loadu_pd, _mm_sfence, _mm_stream_pd};
    let n = dst.len().min(src.len());
    // Align the destination to 16 bytes for the streaming store.
    let head = !(dst.as_ptr() as usize).is_multiple_of(16) as usize;
    dst[..head].copy_from_slice(&src[..head]);
    let body = (n - head) / 2 * 2;
    for k in (head..head + body).step_by(2) {
        // SAFETY: k + 1 < n for both slices; dst[k] is 16-byte aligned (checked above, and
        // k − head is even); SSE2 is part of the x86_64 baseline.
        unsafe {
            let v = _mm_loadu_pd(src.as_ptr().add(k));
            _mm_stream_pd(dst.as_mut_ptr().add(k), v);
        }
    }
    dst[head + body..n].copy_from_slice(&src[head + body..n]);
    // SAFETY: a store fence has no preconditions; it orders the streaming stores.
    unsafe { _mm_sfence() };
}

#[cfg(not(target_arch = "x86_64"))]
fn stream_copy(src: &[f64], dst: &mut [f64]) {
    dst.copy_from_slice(src);
}

/// Copy bandwidth in GB/s (bytes read + written) between two arrays of `len` f64 with the
/// current rayon pool, median of `reps` copies.
pub fn copy_bandwidth(len: usize, reps: usize, stores: Stores) -> f64 {
    let src = vec![1.0f64; len];
    let mut dst = vec![0.0f64; len];
    let chunk = (len / (4 * rayon::current_num_threads())).max(4096);
    let run = |dst: &mut Vec<f64>| {
        dst.par_chunks_mut(chunk)
            .zip(src.par_chunks(chunk))
            .for_each(|(d, s)| copy_chunk(s, d, stores));
    };
    run(&mut dst);
    let times = (0..reps)
        .map(|_| {
            let t = Instant::now();
            run(&mut dst);
            t.elapsed().as_secs_f64()
        })
        .collect();
    std::hint::black_box(&dst);
    16.0 * len as f64 / median(times) / 1e9
}

/// Boundary setting of a benchmark lattice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Walls {
    /// Periodic in both directions.
    Periodic,
    /// Closed box: three static walls and a moving lid.
    Cavity,
}

/// A lid-driven cavity of `nx × ny` nodes: three static walls and a lid moving at lattice
/// velocity `u_lid` in +x, fluid at rest.
pub fn cavity(nx: usize, ny: usize, op: Operator, u_lid: f64) -> Fluid {
    let geo = Geometry::new(
        nx,
        ny,
        vec![false; nx * ny],
        vec![Edge::Wall; ny],
        vec![Edge::Wall; ny],
        vec![Edge::Wall; nx],
        vec![Edge::Moving { ux: u_lid, uy: 0.0 }; nx],
    );
    Fluid::new(geo, op, [0.0, 0.0], [0.0, 0.0])
}

/// A benchmark lattice of `nx × ny` nodes at τ = 0.6 (MRT with the default rates).
pub fn bench_fluid(nx: usize, ny: usize, mrt: bool, walls: Walls) -> Fluid {
    let op = crate::stability::operator(mrt, 0.6);
    match walls {
        Walls::Cavity => cavity(nx, ny, op, 0.05),
        Walls::Periodic => {
            let p = Edge::Periodic;
            let geo = Geometry::open(nx, ny, p, p);
            Fluid::new(geo, op, [0.0, 0.0], [0.01, 0.0])
        }
    }
}

/// MLUPS of `fluid` with the current rayon pool: median over `reps` timings of `steps`
/// steps each, after one warm-up step.
pub fn mlups(fluid: &mut Fluid, steps: usize, reps: usize) -> f64 {
    let nodes = (fluid.geo.nx * fluid.geo.ny) as f64;
    fluid.step();
    let times = (0..reps)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..steps {
                fluid.step();
            }
            t.elapsed().as_secs_f64()
        })
        .collect();
    nodes * steps as f64 / median(times) / 1e6
}
