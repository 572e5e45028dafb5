//! The in-place kernel against a two-lattice reference written node by node, over odd and
//! even numbers of steps (both layouts of `aa`).

use super::*;
use crate::kernel::boundary::Edge;
use crate::kernel::collision::{Bgk, Mrt};
use crate::kernel::lattice::{equilibrium, Q};
use crate::kernel::storage::Stored;
use aa::reference_step;

/// A non-uniform field off equilibrium, so that streaming and collision both matter.
fn field<S: Stored>(geo: &Geometry) -> Vec<S> {
    let mut f = vec![S::default(); geo.nx * geo.ny * Q];
    for y in 0..geo.ny {
        for x in 0..geo.nx {
            let (a, b) = (x as f64 * 0.37, y as f64 * 0.21);
            let feq = equilibrium(1.0 + 0.01 * a.sin(), 0.03 * b.cos(), 0.02 * (a + b).sin());
            for i in 0..Q {
                let v = feq[i] * (1.0 + 0.01 * ((i + x * 3 + y) as f64).sin());
                f[geo.idx(x, y, i)] = S::store(v, i);
            }
        }
    }
    f
}

/// Runs `steps` in-place steps on pools of 1, 2 and 3 threads (different band cuts) and
/// compares every stored population with the reference by its bits, in both precisions.
fn matches_reference<C: Collide>(geo: &Geometry, op: C, force: [f64; 2], steps: usize) {
    matches_reference_in::<f64, C>(geo, op, force, steps);
    matches_reference_in::<f32, C>(geo, op, force, steps);
}

fn matches_reference_in<S: Stored, C: Collide>(
    geo: &Geometry,
    op: C,
    force: [f64; 2],
    steps: usize,
) {
    let mut expected = field::<S>(geo);
    for _ in 0..steps {
        expected = reference_step(geo, op, force[0], force[1], &expected);
    }
    for threads in 1..=3 {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool");
        let start = field::<S>(geo);
        let mut f = InPlace::new(geo, |x, y, i| start[geo.idx(x, y, i)]);
        pool.install(|| {
            for _ in 0..steps {
                step(geo, op, force[0], force[1], &mut f);
            }
        });
        for (k, (got, want)) in f.canonical(geo).iter().zip(&expected).enumerate() {
            let (row, i, x) = (k / (Q * geo.nx), k / geo.nx % Q, k % geo.nx);
            assert_eq!(
                got.raw().to_bits(),
                want.raw().to_bits(),
                "{:?}, {threads} threads, node ({x}, {row}), i = {i}: {got:?} vs {want:?}",
                S::PRECISION
            );
        }
    }
}

#[test]
fn periodic_lattice_matches_the_two_lattice_reference() {
    let geo = Geometry::open(37, 23, Edge::Periodic, Edge::Periodic);
    matches_reference(&geo, Mrt::new(1.64, 1.54, 1.2, 1.0 / 0.7), [1e-5, -2e-5], 4);
    matches_reference(&geo, Bgk::new(0.8), [0.0, 3e-5], 3);
}

#[test]
fn walls_and_moving_lid_match_the_two_lattice_reference() {
    let (nx, ny) = (31, 26);
    let geo = Geometry::new(
        nx,
        ny,
        vec![false; nx * ny],
        vec![Edge::Wall; ny],
        vec![Edge::Wall; ny],
        vec![Edge::Wall; nx],
        vec![Edge::Moving { ux: 0.05, uy: 0.0 }; nx],
    );
    matches_reference(&geo, Mrt::new(1.64, 1.54, 1.2, 1.0 / 0.6), [0.0, 0.0], 4);
}

/// A channel with Zou–He velocity and pressure ends, walls, and a square obstacle (solid
/// nodes, rows off the fast path); and a lattice periodic along y whose top row is a wall
/// with a gap, as the periodic closure of the fluidization scenes.
#[test]
fn open_ends_and_obstacles_match_the_two_lattice_reference() {
    let (nx, ny) = (40, 21);
    let mut solid = vec![false; nx * ny];
    for y in 8..13 {
        for x in 15..19 {
            solid[y * nx + x] = true;
        }
    }
    let geo = Geometry::new(
        nx,
        ny,
        solid,
        vec![Edge::Velocity { ux: 0.02, uy: 0.0 }; ny],
        vec![Edge::Pressure { rho: 1.0 }; ny],
        vec![Edge::Wall; nx],
        vec![Edge::Wall; nx],
    );
    let op = Mrt::new(1.64, 1.54, 1.2, 1.0 / 0.55);
    matches_reference(&geo, op, [2e-6, 0.0], 5);
    let mut solid = vec![false; nx * ny];
    for x in (0..nx).filter(|x| !(17..23).contains(x)) {
        solid[(ny - 1) * nx + x] = true;
    }
    let (w, p) = (Edge::Wall, Edge::Periodic);
    let geo = Geometry::new(
        nx,
        ny,
        solid,
        vec![w; ny],
        vec![w; ny],
        vec![p; nx],
        vec![p; nx],
    );
    matches_reference(&geo, op, [0.0, -1e-5], 5);
}

/// Rows fewer than the bands a pool would cut: every band is one row.
#[test]
fn one_row_bands_match_the_two_lattice_reference() {
    let geo = Geometry::open(12, 5, Edge::Periodic, Edge::Periodic);
    matches_reference(&geo, Mrt::new(1.64, 1.54, 1.2, 1.0 / 0.7), [1e-5, 1e-5], 3);
    let geo = Geometry::open(12, 3, Edge::Wall, Edge::Wall);
    matches_reference(&geo, Bgk::new(0.9), [1e-5, 0.0], 3);
}

/// A lattice above `PARALLEL_MIN_NODES`, so that its bands run on the pool's threads.
#[test]
fn parallel_bands_match_the_two_lattice_reference() {
    let (nx, ny) = (160, 110);
    assert!(nx * ny >= PARALLEL_MIN_NODES);
    let mut solid = vec![false; nx * ny];
    for y in 40..52 {
        for x in 70..83 {
            solid[y * nx + x] = true;
        }
    }
    let (w, p) = (Edge::Wall, Edge::Periodic);
    let geo = Geometry::new(
        nx,
        ny,
        solid,
        vec![w; ny],
        vec![w; ny],
        vec![p; nx],
        vec![p; nx],
    );
    matches_reference(&geo, Mrt::new(1.64, 1.54, 1.2, 1.0 / 0.7), [1e-5, -1e-5], 2);
}

/// Wall distances in `(0, 1]` that vary from link to link, both branches of the
/// interpolated rule among them.
fn scattered_q(a: [f64; 2], b: [f64; 2]) -> Option<f64> {
    let s = (a[0] * 12.9898 + a[1] * 78.233 + b[0] * 3.17 + b[1] * 0.731).sin();
    Some(0.02 + 0.98 * (s * 43_758.545).rem_euclid(1.0))
}

/// Interpolated bounce-back (`boundary::bouzidi`) on every link into a solid node: a disk,
/// a one-node gap between two blocks (whose `q < ½` links have no fluid node behind and
/// fall back to half-way bounce-back), and solid nodes across a periodic side. The far
/// branch reads the node's own populations of the previous step, which the in-place
/// array has handed to the neighbour (the side buffer of `aa`): bit for bit against the
/// two-lattice reference over odd and even step counts, i.e. from both layouts.
#[test]
fn interpolated_walls_match_the_two_lattice_reference() {
    let (nx, ny) = (40, 21);
    let mut solid = vec![false; nx * ny];
    for y in 0..ny {
        for x in 0..nx {
            let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
            let disk = (px - 14.3).hypot(py - 10.6) <= 4.2;
            let blocks = (7..13).contains(&y) && (x == 29 || x == 31);
            let across = (3..6).contains(&y) && (x == 0 || x == nx - 1);
            solid[y * nx + x] = disk || blocks || across;
        }
    }
    let (w, p) = (Edge::Wall, Edge::Periodic);
    let geo = Geometry::new(
        nx,
        ny,
        solid,
        vec![p; ny],
        vec![p; ny],
        vec![w; nx],
        vec![Edge::Moving { ux: 0.03, uy: 0.0 }; nx],
    )
    .with_walls(scattered_q);
    assert!(geo.walls.len() > 40);
    let op = Mrt::new(1.64, 1.54, 1.2, 1.0 / 0.6);
    for steps in [4, 5] {
        matches_reference(&geo, op, [2e-6, -1e-6], steps);
    }
    matches_reference(&geo, Bgk::new(0.7), [0.0, 0.0], 3);
}
