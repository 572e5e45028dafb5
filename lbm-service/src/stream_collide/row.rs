//! The update of one row: stream (pull from the previous step's rows through a [`Window`]),
//! apply the boundary rules, collide, and write the row's post-collision populations.
//!
//! Interior columns of rows whose neighbourhood holds no solid node take the fast path:
//! eighteen equal-length row slices passed as separate arguments, so the compiler knows
//! they do not alias and vectorises the loop. Edge columns, edge rows and rows next to
//! obstacles take the general path, which applies bounce-back, moving walls, periodicity
//! and Zou–He per link. With particles, the stretches of a plain row covered by disks
//! (and the short gaps between them) take the partially saturated run of `psm::span`
//! instead of the fast path, and the remaining covered cells are recomputed by the general
//! path's partially saturated collision after the row.

use super::window::Window;
use super::RowParticles;
use crate::boundary::{bounce_back, zou_he, Edge};
use crate::collision::Collide;
use crate::geometry::{Geometry, Link};
use crate::lattice::{CY, OPP, Q};
use crate::psm::{self, Disk, ParticleMap};
use crate::storage::Stored;

/// Updates row `y` from `win` into `row` (`Q · nx` values, layout `[i][x]`) under the force
/// density `(fx, fy)`; with particles, their covered cells by the partially saturated
/// collision, the force and torque of each span and cover written to `particles`' slots.
#[allow(clippy::too_many_arguments)]
pub fn update<S: Stored, C: Collide>(
    geo: &Geometry,
    op: C,
    fx: f64,
    fy: f64,
    win: &Window<S>,
    row: &mut [S],
    y: usize,
    mut particles: Option<RowParticles>,
) {
    let nx = geo.nx;
    if geo.plain_row[y] && nx > 2 {
        // Fluid runs between the spans, each span by the solid collision.
        let mut x = 1;
        if let Some(p) = &mut particles {
            psm::prefetch_eps(p.map, y + 1);
            let spans = p.map.spans(y);
            for c in psm::clusters(spans) {
                let cols = psm::collide_spans(
                    op,
                    [fx, fy],
                    p.tau,
                    geo,
                    win,
                    row,
                    y,
                    p.map,
                    &spans[c.clone()],
                    p.disks,
                    &mut p.span_forces[c],
                );
                fast_cols(geo, op, fx, fy, win, row, x, cols.start);
                x = cols.end;
            }
        }
        fast_cols(geo, op, fx, fy, win, row, x, nx - 1);
        general_node(geo, op, fx, fy, win, row, 0, y);
        general_node(geo, op, fx, fy, win, row, nx - 1, y);
    } else {
        for x in 0..nx {
            general_node(geo, op, fx, fy, win, row, x, y);
        }
    }
    if let Some(p) = particles {
        covered_cells(
            geo,
            op,
            [fx, fy],
            p.tau,
            win,
            row,
            y,
            p.map,
            p.disks,
            p.cover_forces,
        );
    }
}

/// Recomputes the general-path covered cells of row `y` (`ParticleMap::covers`: edge
/// cells, rows next to obstacles, cells of several disks) by the partially saturated
/// collision.
#[allow(clippy::too_many_arguments)]
fn covered_cells<S: Stored, C: Collide>(
    geo: &Geometry,
    op: C,
    force: [f64; 2],
    tau: f64,
    win: &Window<S>,
    row: &mut [S],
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
        if let Some(mut f) = gather(geo, win, x, y) {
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
                row[i * nx + x] = S::store(*v, i);
            }
        }
        a = b;
    }
}

/// Interior columns `a..b` (`1 ≤ a ≤ b ≤ nx − 1`) of a plain row, as fluid.
#[allow(clippy::too_many_arguments)]
#[inline]
fn fast_cols<S: Stored, C: Collide>(
    geo: &Geometry,
    op: C,
    fx: f64,
    fy: f64,
    win: &Window<S>,
    row: &mut [S],
    a: usize,
    b: usize,
) {
    let nx = geo.nx;
    if b <= a {
        return;
    }
    let n = b - a;
    let s = |i: usize| win.incoming(i, a, n);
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
fn lanes<S: Stored, C: Collide>(
    op: C,
    fx: f64,
    fy: f64,
    s0: &[S],
    s1: &[S],
    s2: &[S],
    s3: &[S],
    s4: &[S],
    s5: &[S],
    s6: &[S],
    s7: &[S],
    s8: &[S],
    d0: &mut [S],
    d1: &mut [S],
    d2: &mut [S],
    d3: &mut [S],
    d4: &mut [S],
    d5: &mut [S],
    d6: &mut [S],
    d7: &mut [S],
    d8: &mut [S],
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
            s0[k].load(0),
            s1[k].load(1),
            s2[k].load(2),
            s3[k].load(3),
            s4[k].load(4),
            s5[k].load(5),
            s6[k].load(6),
            s7[k].load(7),
            s8[k].load(8),
        ];
        op.collide(&mut f, fx, fy);
        d0[k] = S::store(f[0], 0);
        d1[k] = S::store(f[1], 1);
        d2[k] = S::store(f[2], 2);
        d3[k] = S::store(f[3], 3);
        d4[k] = S::store(f[4], 4);
        d5[k] = S::store(f[5], 5);
        d6[k] = S::store(f[6], 6);
        d7[k] = S::store(f[7], 7);
        d8[k] = S::store(f[8], 8);
    }
}

/// Gathers the nine incoming populations of node `(x, y)`, applying the boundary rules to
/// links that leave the domain or end in a solid node. Returns `None` for solid nodes.
#[inline]
pub fn gather<S: Stored>(geo: &Geometry, win: &Window<S>, x: usize, y: usize) -> Option<[f64; Q]> {
    if geo.solid[y * geo.nx + x] {
        return None;
    }
    let mut f = [0.0; Q];
    for (i, fi) in f.iter_mut().enumerate() {
        let reflected = win.get(0, x, OPP[i]);
        *fi = match geo.link(x, y, i) {
            // The link's source row is `y − c_iy` (wrapped), the window's row `−c_iy`.
            Link::Node(sx, _) => win.get(-CY[i], sx, i),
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
fn general_node<S: Stored, C: Collide>(
    geo: &Geometry,
    op: C,
    fx: f64,
    fy: f64,
    win: &Window<S>,
    row: &mut [S],
    x: usize,
    y: usize,
) {
    let nx = geo.nx;
    match gather(geo, win, x, y) {
        Some(mut f) => {
            op.collide(&mut f, fx, fy);
            for (i, v) in f.iter().enumerate() {
                row[i * nx + x] = S::store(*v, i);
            }
        }
        None => {
            for i in 0..Q {
                row[i * nx + x] = win.stored(x, i);
            }
        }
    }
}
