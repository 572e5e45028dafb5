//! The partially saturated collision of a run of interior cells of a plain row, the
//! covered spans of one or more disks (see `map`) and the short fluid gaps between them.
//!
//! Same collision as [`super::collide_cell`] with one cover per cell, written as one
//! straight-line pass over the run: the populations are pulled from equal-length shifted
//! row slices (no per-link boundary tests, as in the kernel's fast path), the fluid
//! collision is computed for every cell and weighted by `1 − B` (zero in fully covered
//! cells, one in the gaps) rather than branched on, the solid fraction and the solid
//! velocity come from per-cell arrays, and the momentum exchanged in each cell is written
//! to an array that the caller sums per disk, so the cell loop carries no reduction and
//! the compiler vectorises it over the whole run rather than over one disk's few cells.
//!
//! Per opposite pair `(i, −i)` with `a = c_i·u_s`, `b = c_i·u`, the solid terms are
//! `Ω_{±i}^s = B [±(f_{−i} − f_i) + w_i ρ (E ± O)]` with `O = 3 (a + b)` and
//! `E = 9/2 (a² − b²) − 3/2 (u_s² − u²)`, the difference of the two equilibria expanded;
//! the pair gives the cell the momentum `2 B c_i (f_{−i} − f_i + w_i ρ O)`.

use std::cell::RefCell;
use std::ops::Range;

use super::map::{ParticleMap, Span};
use super::{weight, Disk};
use crate::collision::Collide;
use crate::lattice::{CX, CY, OPP, Q, W};
use crate::stream_collide::Geometry;

/// Spans at most this many fluid cells apart are collided as one run, the gap cells with
/// B = 0: a vector loop over a single disk's few cells spends most of its time in the
/// scalar remainder and the per-call set-up. On the S10 benchmark the kernel time falls by
/// about a third from 0 to 16 and is flat within the noise from 16 up to whole rows; 32
/// keeps rows of sparse particles from paying the solid term on long fluid stretches.
pub const MAX_GAP: usize = 32;

/// Consecutive runs of `spans` (sorted by x) whose gaps are at most [`MAX_GAP`] cells.
pub fn clusters(spans: &[Span]) -> impl Iterator<Item = Range<usize>> + '_ {
    let mut first = 0;
    std::iter::from_fn(move || {
        if first == spans.len() {
            return None;
        }
        let mut last = first + 1;
        while last < spans.len()
            && spans[last].x <= spans[last - 1].x + spans[last - 1].len + MAX_GAP
        {
            last += 1;
        }
        let range = first..last;
        first = last;
        Some(range)
    })
}

/// Asks the caches to fetch the solid fractions of the spans of a row ahead of its update:
/// the footprints of a row's hundred-odd disks lie in as many separate places, and waiting
/// for each in turn costs about a quarter of the covered-cell update (S10 benchmark).
pub fn prefetch_eps(map: &ParticleMap, spans: &[Span]) {
    for s in spans {
        let eps = map.span_eps(s);
        for e in [eps.first(), eps.last()].into_iter().flatten() {
            prefetch(e);
        }
    }
}

/// A cache hint for the line holding `value` (nothing off x86-64).
#[inline(always)]
fn prefetch(value: &f64) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint that neither faults nor changes memory; the pointer
    // comes from a live reference.
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>((value as *const f64).cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}

thread_local! {
    /// Per-thread per-cell arrays of one run: ε, u_s (x, y), exchanged momentum (x, y).
    static SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

/// Collides the cells of a cluster of `spans` of row `y` and the gaps between them, and
/// writes the force `[fx, fy]` and torque the fluid exerts on each span's disk through the
/// span's cells into `forces` (lattice units). Returns the columns `a..b` it updated.
#[allow(clippy::too_many_arguments)]
pub fn collide_spans<C: Collide>(
    op: C,
    force: [f64; 2],
    tau: f64,
    geo: &Geometry,
    src: &[f64],
    row: &mut [f64],
    y: usize,
    map: &ParticleMap,
    spans: &[Span],
    disks: &[Disk],
    forces: &mut [[f64; 3]],
) -> Range<usize> {
    let a = spans[0].x;
    let b = spans.last().map_or(a, |s| s.x + s.len);
    let n = b - a;
    SCRATCH.with_borrow_mut(|scratch| {
        scratch.clear();
        scratch.resize(5 * n, 0.0);
        let (eps, rest) = scratch.split_at_mut(n);
        let (usx, rest) = rest.split_at_mut(n);
        let (usy, rest) = rest.split_at_mut(n);
        let (px, py) = rest.split_at_mut(n);
        for s in spans {
            let d = &disks[s.particle];
            let at = s.x - a;
            eps[at..at + s.len].copy_from_slice(map.span_eps(s));
            usx[at..at + s.len].fill(d.vx - d.omega * s.ry);
            for (c, v) in usy[at..at + s.len].iter_mut().enumerate() {
                *v = d.vy + d.omega * (s.rx0 + c as f64);
            }
        }
        let cells = RunCells {
            eps,
            usx,
            usy,
            px,
            py,
        };
        collide_run(op, force, tau, geo, src, row, y, a, cells);
        for (s, out) in spans.iter().zip(forces.iter_mut()) {
            let at = s.x - a;
            let mut total = [0.0; 3];
            for c in 0..s.len {
                let (mx, my) = (px[at + c], py[at + c]);
                total[0] -= mx;
                total[1] -= my;
                total[2] += (s.rx0 + c as f64) * -my - s.ry * -mx;
            }
            *out = total;
        }
    });
    a..b
}

/// Per-cell inputs and outputs of one run, all of the run's length.
pub struct RunCells<'a> {
    /// Solid fraction ε (0 in gaps).
    pub eps: &'a [f64],
    /// Solid velocity, x.
    pub usx: &'a [f64],
    /// Solid velocity, y.
    pub usy: &'a [f64],
    /// Receives `Σ_i Ω_i^s c_i`, x: the momentum the solid term gives the cell.
    pub px: &'a mut [f64],
    /// Same, y.
    pub py: &'a mut [f64],
}

/// Collides cells `a..a + n` of row `y` (`n` the length of `cells`) from the streamed
/// populations of `src` into the row's post-collision populations `row`:
/// `f_i* = B f_i + (1 − B) f_i^fluid + Ω_i^s`, the same as `f_i + (1 − B) Ω_i^fluid + Ω_i^s`
/// but exact at B = 0 (a gap cell is bit for bit the fluid update) and at B = 1.
#[allow(clippy::too_many_arguments)]
pub fn collide_run<C: Collide>(
    op: C,
    force: [f64; 2],
    tau: f64,
    geo: &Geometry,
    src: &[f64],
    row: &mut [f64],
    y: usize,
    a: usize,
    cells: RunCells,
) {
    let (nx, n) = (geo.nx, cells.eps.len());
    let s: [&[f64]; Q] = std::array::from_fn(|i| {
        let sy = (y as isize - CY[i] as isize) as usize;
        let at = (geo.idx(a, sy, i) as isize - CX[i] as isize) as usize;
        &src[at..at + n]
    });
    let mut rows = row.chunks_exact_mut(nx).map(|r| &mut r[a..a + n]);
    let [d0, d1, d2, d3, d4, d5, d6, d7, d8]: [&mut [f64]; Q] =
        std::array::from_fn(|_| rows.next().expect("a row has nine population arrays"));
    let RunCells {
        eps,
        usx,
        usy,
        px,
        py,
    } = cells;
    let (usx, usy, px, py) = (&usx[..n], &usy[..n], &mut px[..n], &mut py[..n]);
    for k in 0..n {
        let f: [f64; Q] = std::array::from_fn(|i| s[i][k]);
        let rho: f64 = f.iter().sum();
        let mut post = f;
        let (ux, uy) = op.collide(&mut post, force[0], force[1]);
        let b = weight(eps[k], tau);
        let (vx, vy) = (usx[k], usy[k]);
        let du2 = 1.5 * (vx * vx + vy * vy - ux * ux - uy * uy);
        let mut out = [0.0; Q];
        // B f + (1 − B) f^fluid: exactly f^fluid in gap cells, f in fully covered ones.
        out[0] = b * f[0] + (1.0 - b) * post[0] - b * W[0] * rho * du2;
        let (mut mx, mut my) = (0.0, 0.0);
        for i in [1, 2, 5, 6] {
            let j = OPP[i];
            let (cx, cy) = (CX[i] as f64, CY[i] as f64);
            let (sa, fb) = (cx * vx + cy * vy, cx * ux + cy * uy);
            let wr = W[i] * rho;
            let odd = 3.0 * (sa + fb);
            let even = 4.5 * (sa * sa - fb * fb) - du2;
            let g = f[j] - f[i];
            let oi = b * (g + wr * (even + odd));
            let oj = b * (-g + wr * (even - odd));
            out[i] = b * f[i] + (1.0 - b) * post[i] + oi;
            out[j] = b * f[j] + (1.0 - b) * post[j] + oj;
            let m = oi - oj;
            mx += m * cx;
            my += m * cy;
        }
        d0[k] = out[0];
        d1[k] = out[1];
        d2[k] = out[2];
        d3[k] = out[3];
        d4[k] = out[4];
        d5[k] = out[5];
        d6[k] = out[6];
        d7[k] = out[7];
        d8[k] = out[8];
        px[k] = mx;
        py[k] = my;
    }
}

#[cfg(test)]
mod tests {
    use crate::boundary::Edge;
    use crate::collision::Mrt;
    use crate::lattice::{equilibrium, Q};
    use crate::psm::{collide_cell, Cover, Disk, ParticleMap};
    use crate::stream_collide::{gather, step_with, Geometry, Particles};
    use protocol::scene::coupling::SolidFraction;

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
                    w[0].x < x && x < w[1].x && w[1].x <= w[0].x + w[0].len + super::MAX_GAP
                })
            })
        });
        assert!(inside_a_run, "the walled case must put covers inside a run");
    }

    fn compare(geo: &Geometry, disks: &[Disk], min_spans: usize) {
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
        let (fx, fy, tau) = (1e-5, -2e-5, 0.7);
        let mut dst = vec![0.0; src.len()];
        let mut span_forces = vec![[0.0; 3]; map.all_spans().count()];
        let mut cover_forces = vec![[0.0; 3]; map.all_covers().count()];
        let particles = Particles {
            map: &map,
            disks,
            tau,
            span_forces: &mut span_forces,
            cover_forces: &mut cover_forces,
        };
        step_with(geo, op, fx, fy, &src, &mut dst, Some(particles));
        let mut expected = vec![[0.0; 3]; disks.len()];
        for y in 0..ny {
            for s in map.spans(y) {
                for (c, &eps) in map.span_eps(s).iter().enumerate() {
                    let x = s.x + c;
                    let mut f = gather(geo, &src, x, y).expect("fluid node");
                    let cover = Cover {
                        node: y * nx + x,
                        particle: s.particle,
                        eps,
                        rx: s.rx0 + c as f64,
                        ry: s.ry,
                    };
                    let mut out = [[0.0; 3]];
                    collide_cell(op, tau, [fx, fy], &mut f, &[cover], disks, &mut out);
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
                let mut f = gather(geo, &src, x, y).expect("fluid node");
                let mut out = vec![[0.0; 3]; cell.len()];
                collide_cell(op, tau, [fx, fy], &mut f, cell, disks, &mut out);
                for i in 0..Q {
                    assert_eq!(dst[geo.idx(x, y, i)], f[i], "cover ({x}, {y}) i = {i}");
                }
            }
        }
        // Uncovered cells, the gaps inside runs included, are the fluid update bit for bit.
        let mut fluid_only = vec![0.0; src.len()];
        crate::stream_collide::step(geo, op, fx, fy, &src, &mut fluid_only);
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
