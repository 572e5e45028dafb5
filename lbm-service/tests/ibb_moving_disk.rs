//! A disk translating at constant velocity through a periodic box of fluid, with the
//! interpolated coupling (`lbm::kernel::ibb`): in the disk's frame this is Stokes flow through a
//! square periodic array of disks, driven by a body force, so the slip between fluid and
//! disk must give the drag coefficient of Sangani & Acrivos (1982), Int. J. Multiphase
//! Flow 8:193, doi:10.1016/0301-9322(82)90029-5 (`reference/sangani_acrivos1982_square_array.csv`,
//! read through `lbm::periodic_array::reference_k`), as the same disk held fixed does —
//! Galilean invariance of the moving boundary (the refill of uncovered nodes, the
//! covered nodes' momentum, the moving-wall term) — and the mean exchange force must
//! balance the body force on the fluid.

use lbm::kernel::boundary::Edge;
use lbm::kernel::collision::Mrt;
use lbm::kernel::fluid::{Fluid, Operator};
use lbm::kernel::geometry::Geometry;
use lbm::kernel::ibb::GrainWalls;
use lbm::kernel::psm::Disk;
use lbm::periodic_array::reference_k;

/// Solid fraction (tabulated by Sangani & Acrivos) and cell side: `R = L √(c/π) = 5.05 h`.
const C: f64 = 0.2;
const L: usize = 20;
const TAU: f64 = 0.8;

/// What a run measured, averaged over whole cells of the disk's travel.
struct Measured {
    /// `K = g L² / (ν U)`, `U` the superficial slip velocity of the fluid past the disk.
    k: f64,
    /// The mean exchange force on the disk over the body force on the fluid nodes.
    force_ratio: f64,
}

/// The disk moving at `ud` (lattice units, along x) through fluid that starts moving with
/// it, driven by the body force `g` along x; steady after `settle` steps, then averaged
/// over `average` steps.
fn run(ud: [f64; 2], settle: usize, average: usize) -> Measured {
    let p = Edge::Periodic;
    let geo = Geometry::open(L, L, p, p);
    let nu = (TAU - 0.5) / 3.0;
    let lf = L as f64;
    let radius = lf * (C / std::f64::consts::PI).sqrt();
    let k_ref = reference_k(C).unwrap();
    // U L / ν = 0.4 for the reference drag.
    let g = 0.4 * nu * nu * k_ref / (lf * lf * lf);
    let op = Operator::Mrt(Mrt::new(1.64, 1.54, 1.2, 1.0 / TAU));
    let mut fluid = Fluid::new(geo, op, [g, 0.0], ud);
    let mut disk = Disk {
        x: 7.3,
        y: 9.1,
        vx: ud[0],
        vy: ud[1],
        omega: 0.0,
        radius,
    };
    let mut walls = GrainWalls::new(&fluid.geo, 1);
    let mut force = [[0.0; 3]];
    let (mut slip, mut drag, mut input) = (0.0, 0.0, 0.0);
    for step in 0..settle + average {
        walls.update(&mut fluid, std::slice::from_ref(&disk));
        walls.forces(&fluid, std::slice::from_ref(&disk), &mut force);
        let fluid_nodes = fluid.geo.solid.iter().filter(|&&s| !s).count() as f64;
        fluid.step();
        if step >= settle {
            let mut s = 0.0;
            for y in 0..L {
                for x in 0..L {
                    if !fluid.geo.solid[y * L + x] {
                        s += fluid.node(x, y).ux - ud[0];
                    }
                }
            }
            slip += s / (lf * lf);
            drag += force[0][0];
            input += g * fluid_nodes;
        }
        disk.x = (disk.x + ud[0]).rem_euclid(lf);
        disk.y = (disk.y + ud[1]).rem_euclid(lf);
    }
    let slip = slip / average as f64;
    Measured {
        k: g * lf * lf / (nu * slip),
        force_ratio: drag / input,
    }
}

/// Tolerances, measured values in brackets (c = 0.2, R = 5.05 h, τ = 0.8, U L/ν = 0.4):
/// the fixed disk's `K` within 1 % of Sangani & Acrivos (+0.29 %, the interpolated
/// walls' second-order error at this resolution); the moving disk's `K` within 0.5 % of the
/// fixed disk's at 0.005 c along x (+0.12 %) and along a diagonal (−0.24 %), averaged over
/// ten cells of travel; the mean exchange force within 1e-3 of the body force on the fluid
/// (3e-5; a refill at rest instead of the wall velocity gives 3 %). About 2 s.
#[test]
fn a_disk_translating_through_a_periodic_box_keeps_the_fixed_arrays_drag() {
    let k_ref = reference_k(C).unwrap();
    let fixed = run([0.0, 0.0], 6000, 2000);
    println!(
        "c = {C}, R = {:.3} h, tau = {TAU}: Sangani-Acrivos K = {k_ref:.4}; fixed K = {:.4} \
         ({:+.2} %), force/input {:.6}",
        L as f64 * (C / std::f64::consts::PI).sqrt(),
        fixed.k,
        100.0 * (fixed.k / k_ref - 1.0),
        fixed.force_ratio
    );
    assert!((fixed.k / k_ref - 1.0).abs() < 1e-2, "fixed K {}", fixed.k);
    assert!(
        (fixed.force_ratio - 1.0).abs() < 1e-6,
        "{}",
        fixed.force_ratio
    );
    // 0.005 c = 1/200 of a cell per step: 2000 steps are ten cells of travel.
    for ud in [[0.005, 0.0], [0.004, 0.003]] {
        let m = run(ud, 6000, 2000);
        println!(
            "  moving at {ud:?}: K = {:.4} ({:+.2} % against fixed), force/input {:.6}",
            m.k,
            100.0 * (m.k / fixed.k - 1.0),
            m.force_ratio
        );
        assert!((m.k / fixed.k - 1.0).abs() < 5e-3, "{ud:?}: K {}", m.k);
        assert!(
            (m.force_ratio - 1.0).abs() < 1e-3,
            "{ud:?}: {}",
            m.force_ratio
        );
    }
}
