//! Momentum balance of the partially saturated coupling, in process (the two-process
//! versions live in the workspace `tests/`).

mod common;

use common::max_or_nan;
use lbm::kernel::boundary::Edge;
use lbm::kernel::coverage::SolidFraction;
use lbm::kernel::fluid::Fluid;
use lbm::kernel::geometry::Geometry;
use lbm::kernel::momentum_balance::body_force_input;
use lbm::kernel::psm::{Disk, ParticleMap, Weighting};
use lbm::kernel::storage::Precision;
use lbm::stability::operator;

fn periodic_box(n: usize, mrt: bool, tau: f64, precision: Precision) -> Fluid {
    let p = Edge::Periodic;
    let geo = Geometry::open(n, n, p, p);
    Fluid::with_precision(geo, operator(mrt, tau), [0.0, 0.0], [0.0, 0.0], precision)
}

/// Closed periodic box, free disks moving through the fluid, no gravity: the total momentum
/// of fluid plus disks changes by no more than round-off per step and does not drift over
/// the run. The disks are advanced here with the hydrodynamic force (explicit Euler,
/// `m dV = F`): what is tested is that the force the coupling reports is exactly the
/// momentum it removed from the fluid.
///
/// The figure docs/validation.md records: a worst per-step
/// change of 4.2e-15 and a drift of 1.1e-15 over the 2000 steps, relative to the disks'
/// momentum scale. Bounds: 4e-14 per step, ten times the measured round-off of summing
/// 2304 nodes (another target's rounding or order of summation moves it by a small
/// factor); the drift bound is that per-step bound accumulated as a random walk over the
/// 2000 steps (√2000 × 4e-14 ≈ 1.8e-12, taken as 2e-12). A force that is not exactly the
/// momentum removed from the fluid shows at the size of the disks' momentum change, 1e-6
/// or more.
#[test]
fn periodic_box_conserves_total_momentum() {
    let (worst_step, drift) = box_momentum(Precision::F64);
    assert!(worst_step < 4e-14, "per-step change {worst_step}");
    assert!(drift < 2e-12, "drift {drift}");
}

/// The same box with the populations stored in f32: each store rounds a population's
/// deviation to 2⁻²⁴ of itself, and the fluid cells away from the disks collide in f32
/// arithmetic, which the momentum sum no longer cancels. Measured: a worst per-step change
/// of 1.3e-9 and a drift of 5.2e-9 over the 2000 steps (f64: 4e-15 and 1e-15); the
/// bounds are about twice and six times that, for the other rounding of a target without
/// fused multiply–add.
#[test]
fn periodic_box_in_f32_conserves_total_momentum_to_its_rounding() {
    let (worst_step, drift) = box_momentum(Precision::F32);
    assert!(worst_step < 3e-9, "per-step change {worst_step}");
    assert!(drift < 3e-8, "drift {drift}");
}

/// Worst per-step change and drift over 2000 steps of the total momentum of fluid and
/// disks in the closed box, relative to the disks' momentum scale.
fn box_momentum(precision: Precision) -> (f64, f64) {
    let n = 48;
    let mut fluid = periodic_box(n, true, 0.7, precision);
    let mut disks = vec![
        Disk {
            x: 12.3,
            y: 14.1,
            vx: 0.02,
            vy: -0.01,
            omega: 0.001,
            radius: 4.2,
        },
        Disk {
            x: 33.7,
            y: 30.2,
            vx: -0.015,
            vy: 0.012,
            omega: -0.002,
            radius: 5.1,
        },
        Disk {
            x: 20.0,
            y: 40.5,
            vx: 0.01,
            vy: 0.02,
            omega: 0.0,
            radius: 3.3,
        },
    ];
    // Mass per unit depth in lattice units: density ratio 2 to the fluid.
    let mass: Vec<f64> = disks
        .iter()
        .map(|d| 2.0 * std::f64::consts::PI * d.radius * d.radius)
        .collect();
    let total = |fluid: &Fluid, disks: &[Disk]| {
        let m = fluid.momentum();
        let px: f64 = disks.iter().zip(&mass).map(|(d, m)| m * d.vx).sum();
        let py: f64 = disks.iter().zip(&mass).map(|(d, m)| m * d.vy).sum();
        [m[0] + px, m[1] + py]
    };
    let scale: f64 = disks
        .iter()
        .zip(&mass)
        .map(|(d, m)| m * d.vx.hypot(d.vy))
        .sum();
    let start = total(&fluid, &disks);
    let mut out = vec![[0.0; 3]; disks.len()];
    let mut worst_step: f64 = 0.0;
    let mut prev = start;
    for _ in 0..2000 {
        let map = ParticleMap::new(&fluid.geo, &disks, SolidFraction::Exact);
        fluid.step_with_particles(&map, &disks, &mut out);
        for (k, d) in disks.iter_mut().enumerate() {
            d.vx += out[k][0] / mass[k];
            d.vy += out[k][1] / mass[k];
            d.x = (d.x + d.vx).rem_euclid(n as f64);
            d.y = (d.y + d.vy).rem_euclid(n as f64);
        }
        let now = total(&fluid, &disks);
        worst_step = max_or_nan([
            worst_step,
            (now[0] - prev[0]).abs() / scale,
            (now[1] - prev[1]).abs() / scale,
        ]);
        prev = now;
    }
    let drift = max_or_nan([
        (prev[0] - start[0]).abs() / scale,
        (prev[1] - start[1]).abs() / scale,
    ]);
    println!(
        "{precision:?}: worst step change {worst_step:.2e}, drift over 2000 steps {drift:.2e} (relative)"
    );
    (worst_step, drift)
}

/// A fixed disk in a force-driven channel (periodic in x, walls at y = 0 and H): at steady
/// state the momentum the body force puts into the fluid per step, `Σ_cells (1 − B) g`,
/// equals the drag on the disk plus the wall shear, both measured independently (the disk
/// force from the coupling, the wall force from the populations crossing the walls,
/// `momentum_balance::wall_force`).
///
/// The figure docs/validation.md records: imbalance −5.1e-12 of the body force after the
/// 40 000 steps (the transient left, which decays exponentially with the step count, plus
/// round-off of the sums over 3280 nodes). Bound 5e-11, ten times that, for another
/// target's rounding and order of summation; a missing or wrong term of the balance (the
/// wall's `2 c f*`, the `(1 − B)` weight of the body force in a covered cell) shows at 1e-3
/// of the body force or more.
#[test]
fn fixed_disk_in_channel_balances_body_force() {
    let nt = channel_balance(Weighting::NobleTorczynski);
    // B = ε gives the partly covered cells a larger solid share at τ = 0.8 (0.5 against
    // 0.19 at ε = ½), so the disk is seen larger and carries more of the load; the
    // balance must close with either weight.
    let fraction = channel_balance(Weighting::Fraction);
    assert!(
        fraction > nt * (1.0 + 1e-3),
        "B = ε drag {fraction:e} against Noble–Torczynski {nt:e}"
    );
}

/// The drag on the disk of `fixed_disk_in_channel_balances_body_force` with `weighting`,
/// after checking the balance.
fn channel_balance(weighting: Weighting) -> f64 {
    let (nx, ny) = (80, 41);
    let g = 2e-6;
    let geo = Geometry::open(nx, ny, Edge::Periodic, Edge::Wall);
    let tau = 0.8;
    let mut fluid = Fluid::new(geo, operator(true, tau), [g, 0.0], [0.0, 0.0]);
    fluid.weighting = weighting;
    let disks = [Disk {
        x: 40.0,
        y: 20.5,
        vx: 0.0,
        vy: 0.0,
        omega: 0.0,
        radius: 6.0,
    }];
    let map = ParticleMap::new(&fluid.geo, &disks, SolidFraction::Exact);
    let input = body_force_input(&fluid.geo, fluid.force, &map, fluid.solid_weight())[0];
    let mut out = [[0.0; 3]];
    for _ in 0..40_000 {
        fluid.step_with_particles(&map, &disks, &mut out);
    }
    let drag = out[0][0];
    let wall = fluid.wall_force()[0];
    let imbalance = (input - drag - wall) / input;
    println!(
        "{weighting:?}: body force {input:.6e}, drag {drag:.6e}, wall {wall:.6e}, imbalance {imbalance:.2e}"
    );
    assert!(
        drag > 0.1 * input,
        "the disk must carry a real share of the load"
    );
    assert!(
        imbalance.abs() < 5e-11,
        "{weighting:?}: imbalance {imbalance}"
    );
    drag
}

/// Stokes drag of a fixed disk (R = 10 h, exact solid fraction) in a square array at
/// c = 0.1 against Sangani & Acrivos' (1982) tabulated value: within 2 %, where the
/// coupling's own error at R/h = 10 is about 1 % (docs/validation.md, work–precision table).
#[test]
fn periodic_array_drag_matches_sangani_acrivos() {
    let d = lbm::periodic_array::run(10.0, 0.1, SolidFraction::Exact, 1.0, 1e-7).unwrap();
    assert!(d.converged, "not steady after {} steps", d.steps);
    let err = d.k_measured / d.k_reference - 1.0;
    println!(
        "K = {:.4}, Sangani–Acrivos {:.4}, error {:+.2} %",
        d.k_measured,
        d.k_reference,
        100.0 * err
    );
    assert!(err.abs() < 0.02, "relative error {err}");
}
