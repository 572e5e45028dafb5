//! Error of the footprint tolerance δ (`coupling.remap_tolerance_cells`): a disk dragged at
//! a prescribed slow velocity along a channel, its solid fractions recomputed only when it
//! has moved by more than δ since the last recomputation, against the same run with δ = 0
//! (fractions recomputed every step). The reference is therefore the method's own δ = 0
//! result, not published data: what is measured is how much the shortcut changes it.

use lbm::boundary::Edge;
use lbm::fluid::Fluid;
use lbm::geometry::Geometry;
use lbm::psm::{Disk, ParticleMap};
use lbm::stability::operator;
use protocol::scene::coupling::SolidFraction;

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

/// δ = 1e-2 h (the default) changes the drag of the slowly dragged disk by less than 5e-4
/// of its mean, step by step over the last half of the run (measured 1.9e-4; the bound the
/// scene key's doc states, with a margin of 2.5 for other velocities and sizes); other δ
/// trade error for recomputations, printed as a table (docs/validation.md).
#[test]
fn default_tolerance_changes_the_drag_by_less_than_5e_4() {
    let steps = 12_000;
    let (reference, every) = dragged_disk(0.0, steps);
    assert_eq!(every, steps, "δ = 0 recomputes every step of a moving disk");
    let half = &reference[steps / 2..];
    let mean = half.iter().sum::<f64>() / half.len() as f64;
    assert!(mean < 0.0, "the fluid resists the dragged disk: {mean}");
    println!("| δ (h) | footprints recomputed / steps | max |ΔF| / |F̄| | mean ΔF / |F̄| |");
    println!("|---|---|---|---|");
    let mut at_default = f64::NAN;
    for tolerance in [1e-4, 1e-3, 1e-2, 3e-2, 0.1] {
        let (force, remapped) = dragged_disk(tolerance, steps);
        let diff: Vec<f64> = force[steps / 2..]
            .iter()
            .zip(half)
            .map(|(a, b)| (a - b) / mean.abs())
            .collect();
        let max = diff.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        let avg = diff.iter().sum::<f64>() / diff.len() as f64;
        println!(
            "| {tolerance:.0e} | {:.4} | {max:.2e} | {avg:+.2e} |",
            remapped as f64 / steps as f64
        );
        if tolerance == 1e-2 {
            at_default = max;
            assert!(remapped < steps / 10, "δ = 1e-2 must skip recomputations");
        }
    }
    assert!(
        at_default < 5e-4,
        "δ = 1e-2: max relative change {at_default:e}"
    );
}
