//! The fused pull stream–collide kernel of the two-lattice scheme.
//!
//! Layout: for each row `y`, the nine population arrays of that row lie one after the
//! other (`[y][i][x]`, structure of arrays within a row), so a block of rows is one
//! contiguous slice that a thread owns while it writes. Each step reads the post-collision
//! populations of the previous step from `src`, pulls `f_i(x) = f*_i(x − c_i)`, collides,
//! and writes post-collision populations to `dst`: 9 loads and 9 stores per node, 144 bytes
//! in f64.
//!
//! Interior columns of rows whose neighbourhood holds no solid node take the fast path:
//! eighteen equal-length row slices passed as separate arguments, so the compiler knows
//! they do not alias and vectorises the loop. Edge columns, edge rows and rows next to
//! obstacles take the general path, which applies bounce-back, moving walls, periodicity
//! and Zou–He per link. With particles, the stretches of a plain row covered by disks
//! (and the short gaps between them) take the partially saturated run of `psm::span`
//! instead of the fast path, and the remaining covered cells are recomputed by the general
//! path's partially saturated collision after the row.

use rayon::prelude::*;

use crate::boundary::{bounce_back, zou_he, Edge};
use crate::collision::Collide;
use crate::lattice::{CX, CY, OPP, Q};
use crate::psm::{self, Disk, ParticleMap};

/// Static description of the lattice the kernel needs: size, solid nodes, side conditions.
#[derive(Debug, Clone)]
pub struct Geometry {
    /// Nodes along x.
    pub nx: usize,
    /// Nodes along y.
    pub ny: usize,
    /// `true` for solid (obstacle) nodes, row-major `y * nx + x`.
    pub solid: Vec<bool>,
    /// Rows whose interior columns can take the fast path.
    pub plain_row: Vec<bool>,
    /// Condition across the left side, per row.
    pub left: Vec<Edge>,
    /// Condition across the right side, per row.
    pub right: Vec<Edge>,
    /// Condition across the bottom side, per column.
    pub bottom: Vec<Edge>,
    /// Condition across the top side, per column.
    pub top: Vec<Edge>,
}

impl Geometry {
    /// Geometry with the given side conditions and solid mask; derives the fast rows.
    pub fn new(
        nx: usize,
        ny: usize,
        solid: Vec<bool>,
        left: Vec<Edge>,
        right: Vec<Edge>,
        bottom: Vec<Edge>,
        top: Vec<Edge>,
    ) -> Self {
        let row_has_solid: Vec<bool> = (0..ny)
            .map(|y| solid[y * nx..(y + 1) * nx].iter().any(|&s| s))
            .collect();
        let plain_row = (0..ny)
            .map(|y| {
                y > 0
                    && y + 1 < ny
                    && !(row_has_solid[y - 1] || row_has_solid[y] || row_has_solid[y + 1])
            })
            .collect();
        Geometry {
            nx,
            ny,
            solid,
            plain_row,
            left,
            right,
            bottom,
            top,
        }
    }

    /// A lattice of `nx × ny` nodes without solid nodes, whose left and right sides take
    /// `sides` and bottom and top sides `ends`.
    pub fn open(nx: usize, ny: usize, sides: Edge, ends: Edge) -> Self {
        let solid = vec![false; nx * ny];
        let (left, right) = (vec![sides; ny], vec![sides; ny]);
        Geometry::new(nx, ny, solid, left, right, vec![ends; nx], vec![ends; nx])
    }

    /// Where the population arriving at fluid node `(x, y)` along `c_i` comes from: the
    /// node `x − c_i` (wrapped across periodic sides), a static solid node there, or the
    /// side the link crosses (a link crossing two sides takes the rule of the top or
    /// bottom side).
    #[inline]
    pub fn link(&self, x: usize, y: usize, i: usize) -> Link {
        let (nx, ny) = (self.nx as isize, self.ny as isize);
        let mut sx = x as isize - CX[i] as isize;
        let mut sy = y as isize - CY[i] as isize;
        if self.periodic_x() {
            sx = sx.rem_euclid(nx);
        }
        if self.periodic_y() {
            sy = sy.rem_euclid(ny);
        }
        if sy < 0 {
            Link::Side(self.bottom[x])
        } else if sy >= ny {
            Link::Side(self.top[x])
        } else if sx < 0 {
            Link::Side(self.left[y])
        } else if sx >= nx {
            Link::Side(self.right[y])
        } else if self.solid[sy as usize * self.nx + sx as usize] {
            Link::Solid
        } else {
            Link::Node(sx as usize, sy as usize)
        }
    }

    /// Whether x wraps around.
    pub fn periodic_x(&self) -> bool {
        self.left[0] == Edge::Periodic
    }

    /// Whether y wraps around.
    pub fn periodic_y(&self) -> bool {
        self.bottom[0] == Edge::Periodic
    }

    /// Index of population `i` of node `(x, y)`.
    #[inline(always)]
    pub fn idx(&self, x: usize, y: usize, i: usize) -> usize {
        (y * Q + i) * self.nx + x
    }
}

/// Origin of a population arriving at a node; see [`Geometry::link`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Link {
    /// Streamed from this fluid node.
    Node(usize, usize),
    /// Bounced back from a static solid node.
    Solid,
    /// The link crosses a side with this condition.
    Side(Edge),
}

/// Particles seen by one step: the map of covered cells, the disks, the relaxation time of
/// the Noble–Torczynski weight, and one `[fx, fy, torque]` slot per span and per cover to
/// fill.
pub struct Particles<'a> {
    /// Covered cells.
    pub map: &'a ParticleMap,
    /// The disks (lattice units).
    pub disks: &'a [Disk],
    /// Relaxation time τ.
    pub tau: f64,
    /// Receives the force and torque of each span of `map`.
    pub span_forces: &'a mut [[f64; 3]],
    /// Receives the force and torque of each cover of `map`.
    pub cover_forces: &'a mut [[f64; 3]],
}

/// One step: `dst ← collide(stream(src))` with force density `(fx, fy)` on every node.
pub fn step<C: Collide>(geo: &Geometry, op: C, fx: f64, fy: f64, src: &[f64], dst: &mut [f64]) {
    step_with(geo, op, fx, fy, src, dst, None);
}

/// Splits `slots` into one slice per row, `start[y]..start[y + 1]`.
fn per_row<'a, T>(mut slots: &'a mut [T], start: &[usize]) -> Vec<&'a mut [T]> {
    let mut rows = Vec::with_capacity(start.len().saturating_sub(1));
    for w in start.windows(2) {
        let (head, tail) = slots.split_at_mut(w[1] - w[0]);
        rows.push(head);
        slots = tail;
    }
    rows
}

/// One step with particles: covered cells collide by the partially saturated method
/// (`psm`), inside the same row pass.
pub fn step_with<C: Collide>(
    geo: &Geometry,
    op: C,
    fx: f64,
    fy: f64,
    src: &[f64],
    dst: &mut [f64],
    particles: Option<Particles>,
) {
    let nx = geo.nx;
    // One slice of span and cover forces per row (both are sorted row-major).
    let (map, disks, tau, mut rows) = match particles {
        Some(p) => {
            assert!(
                p.map.span_start().len() == geo.ny + 1 && p.map.cover_start().len() == geo.ny + 1,
                "the particle map was not built for this lattice (ParticleMap::update first)"
            );
            let spans = per_row(p.span_forces, p.map.span_start());
            let covers = per_row(p.cover_forces, p.map.cover_start());
            (
                Some(p.map),
                p.disks,
                p.tau,
                spans.into_iter().zip(covers).collect(),
            )
        }
        None => (
            None,
            &[][..],
            0.0,
            (0..geo.ny)
                .map(|_| (&mut [][..], &mut [][..]))
                .collect::<Vec<_>>(),
        ),
    };
    dst.par_chunks_mut(Q * nx)
        .zip(rows.par_iter_mut())
        .enumerate()
        .for_each(|(y, (row, (span_forces, cover_forces)))| {
            if geo.plain_row[y] && nx > 2 {
                // Fluid runs between the spans, each span by the solid collision.
                let mut x = 1;
                if let Some(map) = map {
                    psm::prefetch_eps(map, y + 1);
                    let spans = map.spans(y);
                    for c in psm::clusters(spans) {
                        let cols = psm::collide_spans(
                            op,
                            [fx, fy],
                            tau,
                            geo,
                            src,
                            row,
                            y,
                            map,
                            &spans[c.clone()],
                            disks,
                            &mut span_forces[c],
                        );
                        fast_cols(geo, op, fx, fy, src, row, y, x, cols.start);
                        x = cols.end;
                    }
                }
                fast_cols(geo, op, fx, fy, src, row, y, x, nx - 1);
                general_node(geo, op, fx, fy, src, row, 0, y);
                general_node(geo, op, fx, fy, src, row, nx - 1, y);
            } else {
                for x in 0..nx {
                    general_node(geo, op, fx, fy, src, row, x, y);
                }
            }
            if let Some(map) = map {
                covered_cells(
                    geo,
                    op,
                    [fx, fy],
                    tau,
                    src,
                    row,
                    y,
                    map,
                    disks,
                    cover_forces,
                );
            }
        });
}

/// Recomputes the general-path covered cells of row `y` (`ParticleMap::covers`: edge
/// cells, rows next to obstacles, cells of several disks) by the partially saturated
/// collision.
#[allow(clippy::too_many_arguments)]
fn covered_cells<C: Collide>(
    geo: &Geometry,
    op: C,
    force: [f64; 2],
    tau: f64,
    src: &[f64],
    row: &mut [f64],
    y: usize,
    map: &ParticleMap,
    disks: &[Disk],
    forces: &mut [[f64; 3]],
) {
    let nx = geo.nx;
    let covers = map.covers(y);
    let mut a = 0;
    while a < covers.len() {
        let node = covers[a].node;
        let mut b = a + 1;
        while b < covers.len() && covers[b].node == node {
            b += 1;
        }
        let x = node - y * nx;
        if let Some(mut f) = gather(geo, src, x, y) {
            psm::collide_cell(
                op,
                tau,
                force,
                &mut f,
                &covers[a..b],
                disks,
                &mut forces[a..b],
            );
            for (i, v) in f.iter().enumerate() {
                row[i * nx + x] = *v;
            }
        }
        a = b;
    }
}

/// Interior columns `a..b` (`1 ≤ a ≤ b ≤ nx − 1`) of a plain row, as fluid.
#[allow(clippy::too_many_arguments)]
#[inline]
fn fast_cols<C: Collide>(
    geo: &Geometry,
    op: C,
    fx: f64,
    fy: f64,
    src: &[f64],
    row: &mut [f64],
    y: usize,
    a: usize,
    b: usize,
) {
    let nx = geo.nx;
    if b <= a {
        return;
    }
    let n = b - a;
    let s = |i: usize| {
        let sy = (y as isize - CY[i] as isize) as usize;
        let start = (geo.idx(a, sy, i) as isize - CX[i] as isize) as usize;
        &src[start..start + n]
    };
    let mut d = row.chunks_exact_mut(nx).map(|r| &mut r[a..b]);
    let mut next = || d.next().expect("a row has nine population arrays");
    let (d0, d1, d2, d3, d4, d5, d6, d7, d8) = (
        next(),
        next(),
        next(),
        next(),
        next(),
        next(),
        next(),
        next(),
        next(),
    );
    lanes(
        op,
        fx,
        fy,
        s(0),
        s(1),
        s(2),
        s(3),
        s(4),
        s(5),
        s(6),
        s(7),
        s(8),
        d0,
        d1,
        d2,
        d3,
        d4,
        d5,
        d6,
        d7,
        d8,
    );
}

/// The vectorisable inner loop over equal-length, non-aliasing slices.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn lanes<C: Collide>(
    op: C,
    fx: f64,
    fy: f64,
    s0: &[f64],
    s1: &[f64],
    s2: &[f64],
    s3: &[f64],
    s4: &[f64],
    s5: &[f64],
    s6: &[f64],
    s7: &[f64],
    s8: &[f64],
    d0: &mut [f64],
    d1: &mut [f64],
    d2: &mut [f64],
    d3: &mut [f64],
    d4: &mut [f64],
    d5: &mut [f64],
    d6: &mut [f64],
    d7: &mut [f64],
    d8: &mut [f64],
) {
    let n = d0.len();
    let (s0, s1, s2, s3, s4, s5, s6, s7, s8) = (
        &s0[..n],
        &s1[..n],
        &s2[..n],
        &s3[..n],
        &s4[..n],
        &s5[..n],
        &s6[..n],
        &s7[..n],
        &s8[..n],
    );
    let (d1, d2, d3, d4, d5, d6, d7, d8) = (
        &mut d1[..n],
        &mut d2[..n],
        &mut d3[..n],
        &mut d4[..n],
        &mut d5[..n],
        &mut d6[..n],
        &mut d7[..n],
        &mut d8[..n],
    );
    for k in 0..n {
        let mut f = [
            s0[k], s1[k], s2[k], s3[k], s4[k], s5[k], s6[k], s7[k], s8[k],
        ];
        op.collide(&mut f, fx, fy);
        d0[k] = f[0];
        d1[k] = f[1];
        d2[k] = f[2];
        d3[k] = f[3];
        d4[k] = f[4];
        d5[k] = f[5];
        d6[k] = f[6];
        d7[k] = f[7];
        d8[k] = f[8];
    }
}

/// Gathers the nine incoming populations of node `(x, y)`, applying the boundary rules to
/// links that leave the domain or end in a solid node. Returns `None` for solid nodes.
#[inline]
pub fn gather(geo: &Geometry, src: &[f64], x: usize, y: usize) -> Option<[f64; Q]> {
    if geo.solid[y * geo.nx + x] {
        return None;
    }
    let mut f = [0.0; Q];
    for (i, fi) in f.iter_mut().enumerate() {
        let reflected = src[geo.idx(x, y, OPP[i])];
        *fi = match geo.link(x, y, i) {
            Link::Node(sx, sy) => src[geo.idx(sx, sy, i)],
            Link::Solid => reflected,
            Link::Side(Edge::Moving { ux, uy }) => bounce_back::moving_wall(i, reflected, ux, uy),
            // Zou–He unknowns get a bounce-back value first and are replaced below.
            Link::Side(_) => reflected,
        };
    }
    let (last_x, last_y) = (geo.nx - 1, geo.ny - 1);
    for (on_side, edge, nxn, nyn) in [
        (x == 0, geo.left[y], 1, 0),
        (x == last_x, geo.right[y], -1, 0),
        (y == 0, geo.bottom[x], 0, 1),
        (y == last_y, geo.top[x], 0, -1),
    ] {
        if on_side && edge.is_zou_he() {
            zou_he::apply(&mut f, nxn, nyn, edge);
        }
    }
    Some(f)
}

#[allow(clippy::too_many_arguments)]
#[inline]
fn general_node<C: Collide>(
    geo: &Geometry,
    op: C,
    fx: f64,
    fy: f64,
    src: &[f64],
    row: &mut [f64],
    x: usize,
    y: usize,
) {
    let nx = geo.nx;
    match gather(geo, src, x, y) {
        Some(mut f) => {
            op.collide(&mut f, fx, fy);
            for (i, v) in f.iter().enumerate() {
                row[i * nx + x] = *v;
            }
        }
        None => {
            for i in 0..Q {
                row[i * nx + x] = src[geo.idx(x, y, i)];
            }
        }
    }
}
