//! The interpolated coupling's invariants: a grain held still is a static obstacle with
//! interpolated walls, to the bit; the momentum and mass balance of a closed periodic box
//! with moving grains; the in-place kernel against the two-lattice reference while the
//! grains move.

use super::*;
use crate::kernel::boundary::Edge;
use crate::kernel::collision::Mrt;
use crate::kernel::fluid::Operator;
use crate::kernel::momentum_balance::body_force_input;
use crate::kernel::psm::{ParticleMap, Weight, Weighting};
use crate::kernel::storage::{Precision, Stored};
use crate::kernel::stream_collide::aa::reference_step;

const TAU: f64 = 0.7;

fn mrt() -> Mrt {
    Mrt::new(1.64, 1.54, 1.2, 1.0 / TAU)
}

fn periodic(nx: usize, ny: usize) -> Geometry {
    Geometry::open(nx, ny, Edge::Periodic, Edge::Periodic)
}

fn disk(x: f64, y: f64, radius: f64, v: [f64; 3]) -> Disk {
    Disk {
        x,
        y,
        vx: v[0],
        vy: v[1],
        omega: v[2],
        radius,
    }
}

/// The solid mask of the nodes whose centres lie in the circle of `centre` and radius `r`.
fn circle_mask(nx: usize, ny: usize, centre: [f64; 2], r: f64) -> Vec<bool> {
    (0..nx * ny)
        .map(|n| {
            let (x, y) = ((n % nx) as f64 + 0.5, (n / nx) as f64 + 0.5);
            (x - centre[0]).hypot(y - centre[1]) <= r
        })
        .collect()
}

/// Moves each disk by its velocity for one step.
fn advance(disks: &mut [Disk]) {
    for d in disks {
        d.x += d.vx;
        d.y += d.vy;
    }
}

/// Fluid mass, `Σ ρ` over the fluid nodes.
fn mass(fluid: &Fluid) -> f64 {
    let geo = &fluid.geo;
    let mut m = 0.0;
    for y in 0..geo.ny {
        for x in 0..geo.nx {
            if !geo.solid[y * geo.nx + x] {
                m += bouzidi_density(fluid, x, y);
            }
        }
    }
    m
}

fn bouzidi_density(fluid: &Fluid, x: usize, y: usize) -> f64 {
    crate::kernel::boundary::bouzidi::density(|j| fluid.population(x, y, j))
}

/// A disk held still by the coupling is a `[[fluid.obstacle]]` circle with
/// `obstacle_boundary = "bouzidi"`: the same solid nodes and wall distances, and a wall
/// term that is exactly zero, so the populations agree to the bit over a driven run, and
/// the exchange force agrees with the static obstacle's (`momentum_balance`) to
/// round-off (the two sum the same terms in another order and form).
#[test]
fn a_grain_held_still_is_a_static_interpolated_obstacle() {
    let (nx, ny) = (60, 33);
    let (cx, cy, r) = (21.37, 16.08, 6.3);
    let static_geo = {
        let mut solid = vec![false; nx * ny];
        for y in 0..ny {
            for x in 0..nx {
                solid[y * nx + x] = (x as f64 + 0.5 - cx).hypot(y as f64 + 0.5 - cy) <= r;
            }
        }
        let p = Edge::Periodic;
        Geometry::new(
            nx,
            ny,
            solid,
            vec![p; ny],
            vec![p; ny],
            vec![Edge::Wall; nx],
            vec![Edge::Wall; nx],
        )
        .with_walls(|a, b| circle_entry([cx, cy], r, a, b))
    };
    let plain = {
        let mut g = static_geo.clone();
        g = Geometry::new(
            nx,
            ny,
            vec![false; nx * ny],
            g.left,
            g.right,
            g.bottom,
            g.top,
        );
        g
    };
    let force = [2e-6, 0.0];
    let op = Operator::Mrt(mrt());
    let mut obstacle = Fluid::new(static_geo, op, force, [0.0; 2]);
    let mut grain = Fluid::new(plain.clone(), op, force, [0.0; 2]);
    let disks = [disk(cx, cy, r, [0.0; 3])];
    let mut walls = GrainWalls::new(&grain.geo, 1);
    let mut out = [[0.0; 3]];
    let owner: Vec<u32> = obstacle
        .geo
        .solid
        .iter()
        .map(|&s| if s { 0 } else { u32::MAX })
        .collect();
    for step in 0..400 {
        walls.update(&mut grain, &disks);
        walls.forces(&grain, &disks, &mut out);
        let expected = on_static(&obstacle, &owner, [cx, cy]);
        for c in 0..3 {
            // Round-off of some 80 pushes of about 0.2 each; the static torque is taken
            // about the origin, some 30 spacings away, and moved to the centre.
            let arm = if c == 2 { 30.0 } else { 1.0 };
            let scale = (expected[0].abs() + expected[1].abs() + 1e-2) * arm;
            assert!(
                (out[0][c] - expected[c]).abs() <= 1e-12 * scale,
                "step {step}, component {c}: {} {}",
                out[0][c],
                expected[c]
            );
        }
        obstacle.step();
        grain.step();
        // A still grain is mapped once.
        assert_eq!(walls.record.remapped, usize::from(step == 0));
        if step == 0 {
            assert_eq!(grain.geo.solid, obstacle.geo.solid);
        }
    }
    assert!(out[0][0] > 1e-4, "the grain carries the load: {:?}", out[0]);
    assert_eq!(grain.stored_values(), obstacle.stored_values());
}

/// The static obstacle's load about `centre` (`momentum_balance::obstacle_forces`).
fn on_static(fluid: &Fluid, owner: &[u32], centre: [f64; 2]) -> [f64; 3] {
    let l = fluid.solid_loads(owner, 1)[0];
    [l[0], l[1], l[2] - (centre[0] * l[1] - centre[1] * l[0])]
}

/// A closed periodic box (no wall, a body force) with two grains that translate and
/// rotate, one across the periodic side: every step, the change of the fluid's momentum
/// plus the forces on the grains equals the body-force input less the Galilean correction
/// `Σ u_w (f*_o − f_i)` of the exchange (the momentum of the mass the interpolated links
/// create at the wall velocity), to round-off; and the change of the fluid's mass equals
/// the refilled less the covered nodes' mass plus the links' mass. The correction is the
/// level to which the method balances momentum without it; it is printed and must be
/// small beside the forces.
#[test]
fn a_closed_periodic_box_with_moving_grains_balances_momentum() {
    let (nx, ny) = (48, 40);
    let g = [1e-6, -5e-7];
    let mut fluid = Fluid::new(periodic(nx, ny), Operator::Mrt(mrt()), g, [0.0; 2]);
    let mut disks = vec![
        disk(12.3, 20.2, 6.1, [0.02, 0.005, 0.002]),
        disk(42.7, 15.9, 5.3, [0.015, -0.01, -0.003]),
    ];
    let mut walls = GrainWalls::new(&fluid.geo, disks.len());
    let mut out = vec![[0.0; 3]; 2];
    let (mut covered, mut uncovered) = (0, 0);
    let (mut worst_p, mut worst_m, mut largest_f, mut largest_c) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for _ in 0..300 {
        let (p0, m0) = (fluid.momentum(), mass(&fluid));
        walls.update(&mut fluid, &disks);
        walls.forces(&fluid, &disks, &mut out);
        let input = body_force_input(
            &fluid.geo,
            g,
            &ParticleMap::default(),
            Weight::new(Weighting::NobleTorczynski, TAU),
        );
        fluid.step();
        let (p1, m1) = (fluid.momentum(), mass(&fluid));
        let rec = walls.record;
        for c in 0..2 {
            let f: f64 = out.iter().map(|o| o[c]).sum();
            let residual = p1[c] - p0[c] + f + rec.wall_mass_momentum[c] - input[c];
            worst_p = worst_p.max(residual.abs());
            largest_f = largest_f.max(f.abs());
            largest_c = largest_c.max(rec.wall_mass_momentum[c].abs());
        }
        let dm = m1 - m0 - (rec.refill_mass - rec.covered_mass + rec.link_mass);
        worst_m = worst_m.max(dm.abs());
        covered += rec.covered;
        uncovered += rec.uncovered;
        advance(&mut disks);
    }
    println!(
        "momentum residual {worst_p:.2e} (largest total force {largest_f:.2e}, largest \
         Galilean correction {largest_c:.2e}); mass residual {worst_m:.2e}; {covered} nodes \
         covered, {uncovered} uncovered"
    );
    assert!(covered > 20 && uncovered > 20, "{covered} {uncovered}");
    assert!(largest_f > 1e-4, "{largest_f}");
    // Round-off of sums over the box (its mass is 1920, its momentum sums of about 300).
    assert!(worst_p < 1e-12, "momentum residual {worst_p:e}");
    assert!(worst_m < 1e-10, "mass residual {worst_m:e}");
    assert!(
        largest_c > 0.0 && largest_c < 0.05 * largest_f,
        "{largest_c:e}"
    );
}

/// The in-place kernel against a two-lattice step written node by node from the same
/// populations, every step while grains move fast enough to cover and uncover nodes each
/// step (both layouts of `aa`, the changed masks in between): moving-wall links of both
/// branches, a one-node gap between two grains (no node behind), a grain across the
/// periodic side, and a lattice large enough for the parallel bands; in both precisions.
#[test]
fn moving_grains_match_the_two_lattice_reference() {
    matches_reference::<f64>(Precision::F64);
    matches_reference::<f32>(Precision::F32);
}

fn matches_reference<S: Stored>(precision: Precision) {
    let (nx, ny) = (132, 128);
    let op = mrt();
    let force = [1e-6, 2e-6];
    let geo = periodic(nx, ny);
    let mut fluid = Fluid::with_precision(geo, Operator::Mrt(op), force, [0.01, 0.0], precision);
    let mut disks = vec![
        disk(30.2, 40.7, 9.3, [0.3, 0.1, 0.05]),
        disk(49.9, 41.1, 9.6, [0.3, 0.1, -0.04]),
        disk(128.4, 90.3, 7.7, [0.25, -0.2, 0.02]),
    ];
    let mut walls = GrainWalls::new(&fluid.geo, disks.len());
    let mut out = vec![[0.0; 3]; disks.len()];
    let mut changed = 0;
    for step in 0..7 {
        walls.update(&mut fluid, &disks);
        walls.forces(&fluid, &disks, &mut out);
        changed += walls.record.covered + walls.record.uncovered;
        let before: Vec<S> = fluid.stored_values().into_iter().map(S::from_raw).collect();
        let expected = reference_step(&fluid.geo, op, force[0], force[1], &before);
        fluid.step();
        let got = fluid.stored_values();
        let differ = got
            .iter()
            .zip(&expected)
            .filter(|(a, b)| a.to_bits() != b.raw().to_bits())
            .count();
        assert_eq!(
            differ, 0,
            "{precision:?}, step {step}: {differ} populations differ"
        );
        advance(&mut disks);
    }
    assert!(changed > 100, "{changed}");
    assert!(fluid.geo.walls.is_moving());
}

/// The exchange is evaluated in parallel and summed in table order: the forces, torques
/// and the record's sums are the same to the bit at one thread and at three, over a
/// table of more than one parallel task (64 moving grains, about 2 000 wall nodes).
#[test]
fn link_forces_do_not_depend_on_the_thread_count() {
    let (nx, ny) = (200, 128);
    let mut fluid = Fluid::new(
        periodic(nx, ny),
        Operator::Mrt(mrt()),
        [1e-6, 0.0],
        [0.0; 2],
    );
    let mut disks: Vec<Disk> = (0..64)
        .map(|k| {
            let (i, j) = ((k % 8) as f64, (k / 8) as f64);
            let v = [0.01 * (j - 3.5) / 4.0, 0.004 * (i - 3.5) / 4.0, 0.001];
            disk(12.5 + 24.0 * i + 0.3 * j, 8.2 + 15.6 * j, 5.2, v)
        })
        .collect();
    let mut walls = GrainWalls::new(&fluid.geo, disks.len());
    for _ in 0..5 {
        walls.update(&mut fluid, &disks);
        fluid.step();
        advance(&mut disks);
    }
    walls.update(&mut fluid, &disks);
    assert!(
        walls.link_owner.len() > 1024,
        "{} wall nodes",
        walls.link_owner.len()
    );
    let forces_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut w = walls.clone();
        let mut out = vec![[0.0; 3]; disks.len()];
        pool.install(|| w.forces(&fluid, &disks, &mut out));
        (out, w.record.link_mass, w.record.wall_mass_momentum)
    };
    let (one, three) = (forces_with(1), forces_with(3));
    let bits = |f: &(Vec<[f64; 3]>, f64, [f64; 2])| {
        let mut b: Vec<u64> = f.0.iter().flatten().map(|v| v.to_bits()).collect();
        b.push(f.1.to_bits());
        b.extend(f.2.iter().map(|v| v.to_bits()));
        b
    };
    assert!(one.0.iter().any(|l| l[1] != 0.0), "the grains take a force");
    assert_eq!(bits(&one), bits(&three));
}

/// The wall table built band by band in parallel is the one the simplest serial build
/// gives (the static walls first, then the grains in index order over their links, the
/// nearer wall kept, on a tie the earlier), at one thread and at three: grains across the
/// bands' edges, across the periodic seam, overlapping each other, and one whose links
/// share table nodes with a static obstacle's.
#[test]
fn the_wall_table_is_the_serial_one_at_any_thread_count() {
    let (nx, ny) = (90, 70);
    let (cx, cy, r) = (45.3, 40.2, 6.1);
    let solid = circle_mask(nx, ny, [cx, cy], r);
    let p = Edge::Periodic;
    let geo = Geometry::new(
        nx,
        ny,
        solid,
        vec![p; ny],
        vec![p; ny],
        vec![p; nx],
        vec![p; nx],
    )
    .with_walls(|a, b| circle_entry([cx, cy], r, a, b));
    let disks: Vec<Disk> = [
        (10.4, 15.9, 4.6), // across the edge of the first two bands (row 16)
        (18.7, 17.2, 4.4), // overlapping it
        (30.2, 1.3, 5.2),  // across the periodic seam in y
        (88.6, 68.9, 3.7), // across both seams
        (45.1, 49.6, 3.9), // next to the static obstacle, sharing table nodes
        (60.0, 32.0, 5.0), // on the edge of bands 1 and 2 (row 32)
        (61.2, 40.5, 5.0), // overlapping it
    ]
    .iter()
    .enumerate()
    .map(|(k, &(x, y, r))| disk(x, y, r, [1e-3 * k as f64, -2e-3, 1e-4 * k as f64]))
    .collect();
    let fluid = Fluid::new(geo, Operator::Mrt(mrt()), [0.0; 2], [0.0; 2]);
    let statics = fluid.geo.walls.clone();
    let table_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let (mut fluid, mut walls) = (fluid.clone(), GrainWalls::new(&fluid.geo, disks.len()));
        pool.install(|| walls.update(&mut fluid, &disks));
        (fluid, walls)
    };
    let (one, three) = (table_with(1), table_with(3));
    let (fluid, walls) = &one;
    // The serial build: (node, link) → (q, wall velocity, grain).
    let mut reference = std::collections::BTreeMap::new();
    for k in 0..statics.len() {
        let (x, y) = statics.node(k);
        if fluid.geo.solid[y * nx + x] {
            continue;
        }
        for (i, q) in statics.q(k).iter().enumerate() {
            if let Some(q) = q {
                reference.insert((y * nx + x, i), (*q, [0.0; 2], u32::MAX));
            }
        }
    }
    for (g, (grain, d)) in walls.grains.iter().zip(&disks).enumerate() {
        for l in grain.links.iter() {
            if fluid.geo.solid[l.node as usize] {
                continue;
            }
            let key = (l.node as usize, l.i as usize);
            if reference.get(&key).is_some_and(|&(q, _, _)| q <= l.q) {
                continue;
            }
            let uw = [d.vx - d.omega * l.arm[1], d.vy + d.omega * l.arm[0]];
            reference.insert(key, (l.q, uw, g as u32));
        }
    }
    let table = |(fluid, walls): &(Fluid, GrainWalls)| {
        let t = &fluid.geo.walls;
        let mut links = std::collections::BTreeMap::new();
        for k in 0..t.len() {
            let (x, y) = t.node(k);
            for (i, q) in t.q(k).iter().enumerate() {
                if let Some(q) = q {
                    let owner = walls.link_owner[k][i];
                    links.insert((y * nx + x, i), (*q, t.wall_velocity(k, i), owner));
                }
            }
        }
        links
    };
    let grain_links = reference.values().filter(|l| l.2 != u32::MAX).count();
    assert!(grain_links > 300, "{grain_links} grain links");
    assert!(
        reference.values().any(|l| l.2 == u32::MAX),
        "no static link kept"
    );
    assert_eq!(table(&one), reference);
    assert_eq!(table(&three), reference);
}
