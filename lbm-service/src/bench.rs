//! Throughput measurement: the machine's copy bandwidth and the fluid kernel's MLUPS.
//!
//! The fluid kernel is memory-bound: each node update loads and stores its nine
//! populations once (`stream_collide`), 144 bytes in f64 and 72 in f32, with no
//! write-allocate traffic (the stores hit lines the loads brought in). Its roofline is
//! `bandwidth / bytes`, with `bandwidth` the memory traffic of a copy between two large
//! arrays: a copy with ordinary stores moves 24 bytes per 8 copied (the destination's line
//! is read before it is written), one with non-temporal stores 16; the larger of the two
//! traffics is the machine's measured limit ([`traffic_limit`]).

use std::time::Instant;

use rayon::prelude::*;

use crate::kernel::boundary::Edge;
use crate::kernel::fluid::Fluid;
use crate::kernel::geometry::Geometry;
use crate::kernel::storage::Precision;
use crate::stability::{cavity, operator};

/// Bytes moved per node update by the in-place kernel storing `precision`: nine loads and
/// nine stores.
pub fn bytes_per_node(precision: Precision) -> f64 {
    (18 * precision.bytes()) as f64
}

/// The streaming pattern of the kernel (`stream_collide`), as the bench reports it.
pub const PATTERN: &str = "in-place, AA";

/// Memory traffic (GB/s) of the copies measured as bytes read plus written: an ordinary
/// copy also reads each destination line before writing it (× 3/2), a non-temporal one
/// does not; the larger is the limit.
pub fn traffic_limit(ordinary_gbs: f64, non_temporal_gbs: f64) -> f64 {
    (1.5 * ordinary_gbs).max(non_temporal_gbs)
}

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

/// A benchmark lattice of `nx × ny` nodes at τ = 0.6 (MRT with the default rates), its
/// populations stored in `precision`.
pub fn bench_fluid(nx: usize, ny: usize, mrt: bool, walls: Walls, precision: Precision) -> Fluid {
    let op = operator(mrt, 0.6);
    match walls {
        Walls::Cavity => cavity(nx, ny, op, 0.05, precision),
        Walls::Periodic => {
            let p = Edge::Periodic;
            let geo = Geometry::open(nx, ny, p, p);
            Fluid::with_precision(geo, op, [0.0, 0.0], [0.01, 0.0], precision)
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
