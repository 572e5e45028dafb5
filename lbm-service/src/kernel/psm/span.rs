//! The partially saturated collision of a run of interior cells of a plain row, the
//! covered spans of one or more disks (see `map`) and the short fluid gaps between them.
//!
//! Same collision as [`super::collide_cell`] with one cover per cell, written as one
//! straight-line pass over the run: the populations are read from and written back to the
//! run's nine equal-length slot slices (no per-link boundary tests, as in the kernel's
//! fast path), the fluid
//! collision is computed for every cell and weighted by `1 − B` (zero in fully covered
//! cells, one in the gaps) rather than branched on, the solid fraction comes from the
//! map's block of the run, the solid velocity from the rigid motion of the cell's span
//! (one byte per cell tells which, `ParticleMap::run_spans`; three values per span, read
//! by vector gathers), and the momentum exchanged in each cell is written to an array that
//! the caller sums per disk, so the cell loop carries no reduction and the compiler
//! vectorises it over the whole run rather than over one disk's few cells. Writing each
//! span's solid velocities into per-cell arrays instead, a short loop per span, cost more
//! than the gathers (S10 benchmark, docs/benchmarks.md).
//!
//! The cell update is the operator's [`Collide::collide_partial`] (for MRT one moment
//! transform for the fluid and solid terms together), `f ← f + (1 − B) Ω^f + B Ω^s`, in
//! every cell of the run: fully covered cells (B = 1) also pay for the fluid collision
//! and gap cells (B = 0) for the solid term. Cutting the run into segments by kind so that
//! each cell computed only the term its weight keeps cost more than it saved, because the
//! cuts come every few cells and the run loop is not bound by that arithmetic
//! (docs/benchmarks.md, "Covered cells by kind").

use std::cell::RefCell;
use std::ops::Range;

use super::map::{same_run, ParticleMap, Span, MAX_RUN_SPANS};
use super::{prefetch_all, Disk, Weight};
use crate::kernel::collision::Collide;
use crate::kernel::lattice::Q;
use crate::kernel::storage::Stored;
use crate::kernel::stream_collide::aa::Shared;

/// Consecutive runs of `spans` (sorted by x) whose gaps are at most [`super::MAX_GAP`]
/// cells, each of at most [`super::MAX_RUN_SPANS`] spans (`map::same_run`).
pub fn clusters(spans: &[Span]) -> impl Iterator<Item = Range<usize>> + '_ {
    let mut first = 0;
    std::iter::from_fn(move || {
        if first == spans.len() {
            return None;
        }
        let mut last = first + 1;
        while last < spans.len() && same_run(&spans[last - 1], &spans[last], last - first) {
            last += 1;
        }
        let range = first..last;
        first = last;
        Some(range)
    })
}

/// Asks the caches to fetch the solid fractions of row `y` ahead of its update (one
/// block per row, `ParticleMap::row_eps`): waiting for them line by line costs a visible
/// part of the covered-cell update (S10 benchmark).
pub fn prefetch_eps(map: &ParticleMap, y: usize) {
    prefetch_all(map.row_eps(y));
}

/// The solid velocity of each span of a run, indexed by the span's position in the run
/// (`ParticleMap::run_spans`): at cell `k` of the run, `u_s = (ux[j], uy[j] + omega[j]·k)`
/// for its span `j`, the rigid motion `u_s = v + ω × r` along the row.
struct RunMotion {
    /// `v_x − ω r_y`, constant along the span.
    ux: [f64; MAX_RUN_SPANS],
    /// `v_y + ω r_x` extrapolated to the run's first cell.
    uy: [f64; MAX_RUN_SPANS],
    /// ω.
    omega: [f64; MAX_RUN_SPANS],
}

/// Per-thread arrays of one run: the spans' motion and the exchanged momentum per cell.
struct Scratch {
    motion: RunMotion,
    px: Vec<f64>,
    py: Vec<f64>,
}

thread_local! {
    static SCRATCH: RefCell<Box<Scratch>> = RefCell::new(Box::new(Scratch {
        motion: RunMotion {
            ux: [0.0; MAX_RUN_SPANS],
            uy: [0.0; MAX_RUN_SPANS],
            omega: [0.0; MAX_RUN_SPANS],
        },
        px: Vec::new(),
        py: Vec::new(),
    }));
}

/// Collides the cells of a cluster of `spans` of row `y` and the gaps between them, and
/// writes the force `[fx, fy]` and torque the fluid exerts on each span's disk through the
/// span's cells into `forces` (lattice units). Returns the columns `a..b` it updated.
#[allow(clippy::too_many_arguments)]
pub fn collide_spans<S: Stored, C: Collide>(
    op: C,
    force: [f64; 2],
    weight: Weight,
    lattice: &Shared<S>,
    y: usize,
    map: &ParticleMap,
    spans: &[Span],
    disks: &[Disk],
    forces: &mut [[f64; 3]],
) -> Range<usize> {
    let a = spans[0].x;
    let b = spans.last().map_or(a, |s| s.x + s.len);
    let n = b - a;
    // The map lays out a run's fractions contiguous, zero in the gaps, and tells each
    // cell's span.
    let eps = map.run_eps(y, spans);
    let span_of = map.run_spans(y, spans);
    debug_assert_eq!(eps.len(), n);
    debug_assert!(spans.len() <= MAX_RUN_SPANS);
    SCRATCH.with_borrow_mut(|scratch| {
        let Scratch { motion, px, py } = &mut **scratch;
        if px.len() < n {
            px.resize(n, 0.0);
            py.resize(n, 0.0);
        }
        for (j, s) in spans.iter().enumerate() {
            let d = &disks[s.particle];
            let [rx0, ry] = s.arm(d);
            motion.ux[j] = d.vx - d.omega * ry;
            motion.uy[j] = d.vy + d.omega * (rx0 - (s.x - a) as f64);
            motion.omega[j] = d.omega;
        }
        let cells = RunCells {
            eps,
            span_of,
            px,
            py,
        };
        // SAFETY: the run's cells are updated here only, and the slices end with the call.
        let slots = unsafe { lattice.lanes(y, a, n) };
        collide_run(op, force, weight, slots, motion, cells);
        for (s, out) in spans.iter().zip(forces.iter_mut()) {
            let [rx0, ry] = s.arm(&disks[s.particle]);
            let cells = s.x - a..s.x - a + s.len;
            let [sx, sy, sc] = span_sums(&px[cells.clone()], &py[cells]);
            // T = Σ_c (rx0 + c, ry) × (−m_c) = −(rx0 Σ my + Σ c·my) + ry Σ mx.
            *out = [-sx, -sy, ry * sx - (rx0 * sy + sc)];
        }
    });
    a..b
}

/// `[Σ mx, Σ my, Σ c·my]` over the cells `c` of a span, each in two interleaved partial
/// sums: a single chain of additions per sum made this loop wait on the adder's latency,
/// the hottest part of the per-span work in the S10 profile.
#[inline]
fn span_sums(mx: &[f64], my: &[f64]) -> [f64; 3] {
    let n = mx.len().min(my.len());
    let mut acc = [[0.0; 2]; 3];
    let mut c = 0;
    while c + 2 <= n {
        for l in 0..2 {
            acc[0][l] += mx[c + l];
            acc[1][l] += my[c + l];
            acc[2][l] += (c + l) as f64 * my[c + l];
        }
        c += 2;
    }
    if c < n {
        acc[0][0] += mx[c];
        acc[1][0] += my[c];
        acc[2][0] += c as f64 * my[c];
    }
    acc.map(|[a, b]| a + b)
}

/// Per-cell inputs and outputs of one run, all of the run's length.
struct RunCells<'a> {
    /// Solid fraction ε (0 in gaps).
    eps: &'a [f64],
    /// The cell's span in the run.
    span_of: &'a [u8],
    /// Receives `Σ_i Ω_i^s c_i`, x: the momentum the solid term gives the cell.
    px: &'a mut [f64],
    /// Same, y.
    py: &'a mut [f64],
}

/// Collides the cells of a run (`n` the length of `cells`) in their slot slices `slots`
/// (element `k` of `slots[i]` holds the population arriving at cell `k` along `i` and
/// receives `f*_{−i}`, `aa`) by [`Collide::collide_partial`] (a gap cell, B = 0, is bit
/// for bit [`Collide::collide`]: in f64 storage the fluid update itself; in f32 storage
/// the fast path's cells compute in f32 where MRT can, and gap cells in f64), the solid
/// velocity of each cell from its span's `motion`.
///
/// Not inlined: `motion` must reach the loop as a reference argument of its own, which the
/// compiler knows no store of the loop can change; without that knowledge (inlined into
/// the caller) it cannot vectorise the indexed loads of `motion`.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn collide_run<S: Stored, C: Collide>(
    op: C,
    force: [f64; 2],
    weight: Weight,
    slots: [&mut [S]; Q],
    motion: &RunMotion,
    cells: RunCells,
) {
    let n = cells.eps.len();
    let [p0, p1, p2, p3, p4, p5, p6, p7, p8] = slots;
    let (p0, p1, p2, p3, p4, p5, p6, p7, p8) = (
        &mut p0[..n],
        &mut p1[..n],
        &mut p2[..n],
        &mut p3[..n],
        &mut p4[..n],
        &mut p5[..n],
        &mut p6[..n],
        &mut p7[..n],
        &mut p8[..n],
    );
    let RunCells {
        eps,
        span_of,
        px,
        py,
    } = cells;
    let (span_of, px, py) = (&span_of[..n], &mut px[..n], &mut py[..n]);
    for k in 0..n {
        let mut out = [
            p0[k].load(0),
            p1[k].load(1),
            p2[k].load(2),
            p3[k].load(3),
            p4[k].load(4),
            p5[k].load(5),
            p6[k].load(6),
            p7[k].load(7),
            p8[k].load(8),
        ];
        let j = span_of[k] as usize;
        let us = [motion.ux[j], motion.uy[j] + motion.omega[j] * k as f64];
        let [mx, my] = op.collide_partial(&mut out, force, weight.of(eps[k]), us);
        // f*_i goes where f_{−i} came from.
        p0[k] = S::store(out[0], 0);
        p1[k] = S::store(out[3], 3);
        p2[k] = S::store(out[4], 4);
        p3[k] = S::store(out[1], 1);
        p4[k] = S::store(out[2], 2);
        p5[k] = S::store(out[7], 7);
        p6[k] = S::store(out[8], 8);
        p7[k] = S::store(out[5], 5);
        p8[k] = S::store(out[6], 6);
        px[k] = mx;
        py[k] = my;
    }
}

#[cfg(test)]
mod tests {
    use crate::kernel::boundary::Edge;
    use crate::kernel::collision::Mrt;
    use crate::kernel::coverage::SolidFraction;
    use crate::kernel::geometry::Geometry;
    use crate::kernel::lattice::{equilibrium, Q};
    use crate::kernel::psm::{collide_cell, Cover, Disk, ParticleMap, Weight, Weighting};
    use crate::kernel::stream_collide::{
        gather, step, step_with, InPlace, Layout, Particles, Pull,
    };

    /// Every span cell of a step equals the general path's collision of the same cell
    /// (gather, then `collide_cell` with the span's single cover), and the span forces sum
    /// to the general path's, for moving, rotating disks on a sheared, non-uniform fluid; the
    /// other cells are the fluid-only step's, bit for bit.
    #[test]
    fn spans_match_the_general_path() {
        let geo = Geometry::open(48, 30, Edge::Periodic, Edge::Wall);
        let disks = [
            Disk {
                x: 12.3,
                y: 10.7,
                vx: 0.01,
                vy: -0.02,
                omega: 0.003,
                radius: 5.2,
            },
            // Across the periodic seam.
            Disk {
                x: 46.1,
                y: 19.4,
                vx: -0.015,
                vy: 0.0,
                omega: -0.002,
                radius: 4.6,
            },
            Disk {
                x: 27.9,
                y: 15.2,
                vx: 0.0,
                vy: 0.01,
                omega: 0.0,
                radius: 3.1,
            },
        ];
        compare(&geo, &disks, 10);
        // Walls on all sides; two overlapping disks between the spans of two others (their
        // cells on the general path inside a run), one disk cut by the left wall.
        let walled = Geometry::open(48, 30, Edge::Wall, Edge::Wall);
        let disk = |x, y, vx, omega, radius| Disk {
            x,
            y,
            vx,
            vy: 0.005,
            omega,
            radius,
        };
        let disks = [
            disk(20.0, 14.6, 0.01, 0.002, 5.0),
            disk(27.5, 15.3, -0.01, 0.0, 4.0),
            disk(36.2, 14.1, 0.0, -0.001, 4.5),
            disk(1.5, 8.3, 0.02, 0.0, 4.0),
            disk(9.0, 15.0, 0.0, 0.003, 3.0),
        ];
        compare(&walled, &disks, 5);
        let map = ParticleMap::new(&walled, &disks, SolidFraction::Exact);
        let inside_a_run = (0..walled.ny).any(|y| {
            let spans = map.spans(y);
            map.covers(y).iter().any(|c| {
                let x = c.node % walled.nx;
                spans.windows(2).any(|w| {
                    w[0].x < x
                        && x < w[1].x
                        && w[1].x <= w[0].x + w[0].len + crate::kernel::psm::MAX_GAP
                })
            })
        });
        assert!(inside_a_run, "the walled case must put covers inside a run");
        // One row of 300 small moving, spinning disks a few cells apart: more spans than
        // one run holds (`MAX_RUN_SPANS`), so the row's runs are cut by count.
        let long = Geometry::open(1300, 12, Edge::Periodic, Edge::Wall);
        let disks: Vec<Disk> = (0..300)
            .map(|k| Disk {
                x: 3.0 + 4.3 * k as f64,
                y: 5.6,
                vx: 0.01 * ((k % 7) as f64 - 3.0),
                vy: -0.002 * (k % 5) as f64,
                omega: 0.001 * ((k % 3) as f64 - 1.0),
                radius: 1.4,
            })
            .collect();
        let map = ParticleMap::new(&long, &disks, SolidFraction::Exact);
        let longest = (0..long.ny)
            .flat_map(|y| crate::kernel::psm::clusters(map.spans(y)).map(|c| c.len()))
            .max();
        assert_eq!(longest, Some(crate::kernel::psm::MAX_RUN_SPANS));
        compare(&long, &disks, 600);
    }

    /// [`compare_in`] from both layouts of the in-place array (`aa`).
    fn compare(geo: &Geometry, disks: &[Disk], min_spans: usize) {
        compare_in(geo, disks, min_spans, Layout::Streamed);
        compare_in(geo, disks, min_spans, Layout::Swapped);
    }

    /// `values` (layout of `Geometry::idx`) in an in-place array whose populations are in
    /// `layout`.
    fn in_layout(geo: &Geometry, values: &[f64], layout: Layout) -> InPlace<f64> {
        let mut lattice = InPlace::new(geo, |x, y, i| values[geo.idx(x, y, i)]);
        if layout == Layout::Swapped {
            step(geo, Mrt::new(1.0, 1.0, 1.0, 1.0), 0.0, 0.0, &mut lattice);
            for y in 0..geo.ny {
                for x in 0..geo.nx {
                    for i in 0..Q {
                        lattice.set(geo, x, y, i, values[geo.idx(x, y, i)]);
                    }
                }
            }
        }
        lattice
    }

    fn compare_in(geo: &Geometry, disks: &[Disk], min_spans: usize, layout: Layout) {
        let (nx, ny) = (geo.nx, geo.ny);
        let mut src = vec![0.0; nx * ny * Q];
        for y in 0..ny {
            for x in 0..nx {
                let (a, b) = (x as f64 * 0.37, y as f64 * 0.21);
                let feq = equilibrium(1.0 + 0.01 * a.sin(), 0.03 * b.cos(), 0.02 * (a + b).sin());
                for i in 0..Q {
                    // Off-equilibrium parts so that the collision matters.
                    src[geo.idx(x, y, i)] = feq[i] * (1.0 + 0.01 * ((i + x * 3 + y) as f64).sin());
                }
            }
        }
        let map = ParticleMap::new(geo, disks, SolidFraction::Exact);
        assert!(
            map.all_spans().count() > min_spans,
            "the disks make spans: {} spans, {} covers",
            map.all_spans().count(),
            map.all_covers().count()
        );
        let op = Mrt::new(1.64, 1.54, 1.2, 1.0 / 0.7);
        let (fx, fy) = (1e-5, -2e-5);
        let weight = Weight::new(Weighting::NobleTorczynski, 0.7);
        let mut dst = in_layout(geo, &src, layout);
        let mut span_forces = vec![[0.0; 3]; map.all_spans().count()];
        let mut cover_forces = vec![[0.0; 3]; map.all_covers().count()];
        let particles = Particles {
            map: &map,
            disks,
            weight,
            span_forces: &mut span_forces,
            cover_forces: &mut cover_forces,
        };
        step_with(geo, op, fx, fy, &mut dst, Some(particles));
        let dst = dst.canonical(geo);
        let pull = Pull { f: &src, geo };
        let mut expected = vec![[0.0; 3]; disks.len()];
        for y in 0..ny {
            for s in map.spans(y) {
                for (c, &eps) in map.span_eps(y, s).iter().enumerate() {
                    let x = s.x + c;
                    let mut f = gather(geo, &pull, x, y).expect("fluid node");
                    let cover = Cover {
                        node: y * nx + x,
                        particle: s.particle,
                        eps,
                        col: s.col + c as i64,
                        row: s.row,
                    };
                    let mut out = [[0.0; 3]];
                    collide_cell(op, weight, [fx, fy], &mut f, &[cover], disks, &mut out);
                    for i in 0..Q {
                        let got = dst[geo.idx(x, y, i)];
                        assert!(
                            (got - f[i]).abs() < 1e-15,
                            "({x}, {y}) i = {i}: {got} vs {}",
                            f[i]
                        );
                    }
                    for k in 0..3 {
                        expected[s.particle][k] += out[0][k];
                    }
                }
            }
        }
        // General-path cells (edges, shared cells, also inside a run) are `collide_cell`'s.
        for y in 0..ny {
            for cell in map.covers(y).chunk_by(|a, b| a.node == b.node) {
                let x = cell[0].node - y * nx;
                let mut f = gather(geo, &pull, x, y).expect("fluid node");
                let mut out = vec![[0.0; 3]; cell.len()];
                collide_cell(op, weight, [fx, fy], &mut f, cell, disks, &mut out);
                for i in 0..Q {
                    assert_eq!(dst[geo.idx(x, y, i)], f[i], "cover ({x}, {y}) i = {i}");
                }
            }
        }
        // Uncovered cells, the gaps inside runs included, are the fluid update bit for bit.
        let mut fluid_only = in_layout(geo, &src, layout);
        step(geo, op, fx, fy, &mut fluid_only);
        let fluid_only = fluid_only.canonical(geo);
        let covered: std::collections::HashSet<usize> = map.cells(nx).map(|c| c.0).collect();
        for node in (0..nx * ny).filter(|n| !covered.contains(n)) {
            let (x, y) = (node % nx, node / nx);
            for i in 0..Q {
                let (got, want) = (dst[geo.idx(x, y, i)], fluid_only[geo.idx(x, y, i)]);
                assert_eq!(got, want, "fluid ({x}, {y}) i = {i}");
            }
        }
        let mut got = vec![[0.0; 3]; disks.len()];
        for (s, f) in map.all_spans().zip(&span_forces) {
            for k in 0..3 {
                got[s.particle][k] += f[k];
            }
        }
        for p in 0..disks.len() {
            for k in 0..3 {
                let scale = expected[p][k].abs().max(1e-12);
                assert!(
                    (got[p][k] - expected[p][k]).abs() < 1e-12 * scale.max(1.0),
                    "particle {p} component {k}: {} vs {}",
                    got[p][k],
                    expected[p][k]
                );
            }
        }
    }
}
