//! Error of the footprint tolerance δ (`coupling.remap_tolerance_cells`): a disk dragged at
//! a prescribed slow velocity along a channel, its solid fractions recomputed only when it
//! has moved by more than δ since the last recomputation, against the same run with δ = 0
//! (fractions recomputed every step). The reference is therefore the method's own δ = 0
//! result, not published data: what is measured is how much the shortcut changes it.

mod common;

use common::max_or_nan;
use lbm::kernel::boundary::Edge;
use lbm::kernel::coverage::SolidFraction;
use lbm::kernel::fluid::Fluid;
use lbm::kernel::geometry::Geometry;
use lbm::kernel::psm::{Disk, ParticleMap};
use lbm::stability::operator;

/// Force x on a disk (R = 6 h, centred between the walls of an 96 × 41 channel, periodic in
/// x) dragged at U = (2e-4, 2e-5) c from rest, per step, and the number of footprint
/// recomputations.
fn dragged_disk(tolerance: f64, steps: usize) -> (Vec<f64>, usize) {
    let (nx, ny) = (96, 41);
    let geo = Geometry::open(nx, ny, Edge::Periodic, Edge::Wall);
    let mut fluid = Fluid::new(geo, operator(true, 0.8), [0.0, 0.0], [0.0, 0.0]);
    let mut disk = [Disk {
        x: 40.3,
        y: 19.8,
        vx: 2e-4,
        vy: 2e-5,
        omega: 0.0,
        radius: 6.0,
    }];
    let mut map = ParticleMap::default();
    let mut out = [[0.0; 3]];
    let (mut force, mut remapped) = (Vec::with_capacity(steps), 0);
    for _ in 0..steps {
        map.update(&fluid.geo, &disk, SolidFraction::Exact, tolerance);
        remapped += map.remapped;
        fluid.step_with_particles(&map, &disk, &mut out);
        force.push(out[0][0]);
        disk[0].x += disk[0].vx;
        disk[0].y += disk[0].vy;
    }
    (force, remapped)
}

/// One row of the table in docs/validation.md: δ, footprints recomputed over the 12 000
/// steps, and the bounds on the largest and on the mean relative change of the drag.
struct Row {
    tolerance: f64,
    recomputed: usize,
    max_bound: f64,
    mean_bound: f64,
}

/// Every row of the table in docs/validation.md, asserted. The figures docs/validation.md
/// records: recomputations 12000 / 2400 / 240 / 80 / 25;
/// max |ΔF|/|F̄| 0 / 1.04e-5 / 1.89e-4 / 6.83e-4 / 3.04e-3; mean ΔF/|F̄| 0 / −1.49e-7 /
/// −1.96e-6 / −6.18e-6 / −1.99e-5.
///
/// The recomputation counts depend only on the disk's f64 path and are asserted exactly.
/// δ = 1e-4 h is below the disk's displacement per step (2.01e-4 h), so its run is the δ = 0
/// run bit for bit. The other bounds are the measured figure plus 10 %: the figures are
/// differences between two runs of the same f64 code, which another target's rounding (with
/// or without fused multiply–add) moves in their tenth digit, so the margin only absorbs
/// that and the rounding of the recorded figure; a change of the footprint logic that
/// moves the error by more than 10 % is meant to fail here and be re-measured. The
/// default δ = 1e-2 h must skip at least nine recomputations in ten.
#[test]
fn footprint_tolerance_table() {
    let steps = 12_000;
    let (reference, every) = dragged_disk(0.0, steps);
    assert_eq!(every, steps, "δ = 0 recomputes every step of a moving disk");
    let half = &reference[steps / 2..];
    let mean = half.iter().sum::<f64>() / half.len() as f64;
    assert!(mean < 0.0, "the fluid resists the dragged disk: {mean}");
    let rows = [
        Row {
            tolerance: 1e-4,
            recomputed: steps,
            max_bound: 0.0,
            mean_bound: 0.0,
        },
        Row {
            tolerance: 1e-3,
            recomputed: 2400,
            max_bound: 1.15e-5,
            mean_bound: 1.65e-7,
        },
        Row {
            tolerance: 1e-2,
            recomputed: 240,
            max_bound: 2.1e-4,
            mean_bound: 2.2e-6,
        },
        Row {
            tolerance: 3e-2,
            recomputed: 80,
            max_bound: 7.5e-4,
            mean_bound: 6.8e-6,
        },
        Row {
            tolerance: 0.1,
            recomputed: 25,
            max_bound: 3.35e-3,
            mean_bound: 2.2e-5,
        },
    ];
    println!("| δ (h) | footprints recomputed / steps | max |ΔF| / |F̄| | mean ΔF / |F̄| |");
    println!("|---|---|---|---|");
    let mut failures = Vec::new();
    for row in &rows {
        let (force, remapped) = dragged_disk(row.tolerance, steps);
        let diff: Vec<f64> = force[steps / 2..]
            .iter()
            .zip(half)
            .map(|(a, b)| (a - b) / mean.abs())
            .collect();
        let max = max_or_nan(diff.iter().map(|d| d.abs()));
        let avg = diff.iter().sum::<f64>() / diff.len() as f64;
        println!(
            "| {:.0e} | {:.4} ({remapped}) | {max:.2e} | {avg:+.2e} |",
            row.tolerance,
            remapped as f64 / steps as f64
        );
        // NaN fails.
        let exceeds = |x: f64, bound: f64| x.is_nan() || x > bound;
        if remapped != row.recomputed
            || exceeds(max, row.max_bound)
            || exceeds(avg.abs(), row.mean_bound)
        {
            failures.push(format!(
                "δ = {:e}: {remapped} recomputations (expected {}), max {max:e} (bound {:e}), \
                 mean {avg:e} (bound ±{:e})",
                row.tolerance, row.recomputed, row.max_bound, row.mean_bound
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
