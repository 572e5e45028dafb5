//! The update of one row: read the populations arriving at its nodes (`aa`), apply the
//! boundary rules, collide, and store the post-collision populations into the slots read.
//!
//! Interior columns of rows whose neighbourhood holds no solid node take the fast path:
//! nine equal-length slot slices passed as separate arguments, so the compiler knows they
//! do not alias and vectorises the loop; in rows next to obstacles or grains, so do the
//! runs of interior columns with no solid neighbour. Edge columns, edge rows and the
//! columns next to solid nodes take the general path, which applies bounce-back, moving walls, periodicity
//! and Zou–He per link. With particles, the stretches of a plain row covered by disks
//! (and the short gaps between them) take the partially saturated run of `psm::span`
//! instead of the fast path, and the remaining covered cells are recomputed by the general
//! path's partially saturated collision after the row, from their arriving populations
//! gathered before it.

use std::cell::RefCell;

use super::aa::{Shared, Source};
use super::RowParticles;
use crate::kernel::boundary::{bounce_back, bouzidi, zou_he, Edge};
use crate::kernel::collision::Collide;
use crate::kernel::geometry::{Geometry, Link};
use crate::kernel::lattice::{OPP, Q};
use crate::kernel::psm::{self, Disk, ParticleMap, Weight};
use crate::kernel::storage::Stored;

thread_local! {
    /// The arriving populations of a row's general-path covered cells, gathered before the
    /// row's update overwrites their slots.
    static COVERED: RefCell<Vec<Option<[f64; Q]>>> = const { RefCell::new(Vec::new()) };
}

/// Updates row `y` of `lattice` under the force density `(fx, fy)`; with particles, their
/// covered cells by the partially saturated collision, the force and torque of each span
/// and cover written to `particles`' slots.
#[allow(clippy::too_many_arguments)]
pub fn update<S: Stored, C: Collide>(
    geo: &Geometry,
    op: C,
    fx: f64,
    fy: f64,
    lattice: &Shared<S>,
    y: usize,
    particles: Option<RowParticles>,
) {
    COVERED.with_borrow_mut(|covered| {
        covered.clear();
        if let Some(p) = &particles {
            gather_covered(geo, lattice, y, p.map, covered);
        }
        update_row(geo, op, fx, fy, lattice, y, particles, covered);
    });
}

/// [`update`] with the covered cells' arriving populations in `covered`.
#[allow(clippy::too_many_arguments)]
fn update_row<S: Stored, C: Collide>(
    geo: &Geometry,
    op: C,
    fx: f64,
    fy: f64,
    lattice: &Shared<S>,
    y: usize,
    mut particles: Option<RowParticles>,
    covered: &[Option<[f64; Q]>],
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
                    p.weight,
                    lattice,
                    y,
                    p.map,
                    &spans[c.clone()],
                    p.disks,
                    &mut p.span_forces[c],
                );
                fast_cols(op, fx, fy, lattice, y, x, cols.start);
                x = cols.end;
            }
        }
        fast_cols(op, fx, fy, lattice, y, x, nx - 1);
        general_node(geo, op, fx, fy, lattice, 0, y);
        general_node(geo, op, fx, fy, lattice, nx - 1, y);
    } else if y > 0 && y + 1 < geo.ny && nx > 2 {
        // Rows next to solid nodes: the runs of interior columns with no solid node among
        // their eight neighbours take the fast path, the other columns the general one.
        let solid = |x: usize, y: usize| geo.solid[y * nx + x];
        let column = |x: usize| solid(x, y - 1) || solid(x, y) || solid(x, y + 1);
        let near = |x: usize| column(x - 1) || column(x) || column(x + 1);
        general_node(geo, op, fx, fy, lattice, 0, y);
        let mut x = 1;
        while x < nx - 1 {
            if near(x) {
                general_node(geo, op, fx, fy, lattice, x, y);
                x += 1;
                continue;
            }
            let a = x;
            while x < nx - 1 && !near(x) {
                x += 1;
            }
            fast_cols(op, fx, fy, lattice, y, a, x);
        }
        general_node(geo, op, fx, fy, lattice, nx - 1, y);
    } else {
        for x in 0..nx {
            general_node(geo, op, fx, fy, lattice, x, y);
        }
    }
    if let Some(p) = particles {
        covered_cells(
            geo,
            op,
            [fx, fy],
            p.weight,
            lattice,
            y,
            p.map,
            p.disks,
            covered,
            p.cover_forces,
        );
    }
}

/// The distinct nodes of row `y`'s covers (`ParticleMap::covers`), each with the covers of
/// that node: `covers[a..b]` for consecutive equal nodes.
fn cover_cells(map: &ParticleMap, y: usize) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
    let covers = map.covers(y);
    let mut a = 0;
    std::iter::from_fn(move || {
        if a == covers.len() {
            return None;
        }
        let mut b = a + 1;
        while b < covers.len() && covers[b].node == covers[a].node {
            b += 1;
        }
        let cell = a..b;
        a = b;
        Some(cell)
    })
}

/// Gathers the arriving populations of row `y`'s general-path covered cells into
/// `covered`, one entry per cell (`None` for a solid node, which is not updated).
fn gather_covered<S: Stored>(
    geo: &Geometry,
    lattice: &Shared<S>,
    y: usize,
    map: &ParticleMap,
    covered: &mut Vec<Option<[f64; Q]>>,
) {
    let covers = map.covers(y);
    for cell in cover_cells(map, y) {
        let x = covers[cell.start].node - y * geo.nx;
        covered.push(gather(geo, lattice, x, y));
    }
}

/// Recomputes the general-path covered cells of row `y` (`ParticleMap::covers`: edge
/// cells, rows next to obstacles, cells of several disks) by the partially saturated
/// collision, from their arriving populations `covered`.
#[allow(clippy::too_many_arguments)]
fn covered_cells<S: Stored, C: Collide>(
    geo: &Geometry,
    op: C,
    force: [f64; 2],
    weight: Weight,
    lattice: &Shared<S>,
    y: usize,
    map: &ParticleMap,
    disks: &[Disk],
    covered: &[Option<[f64; Q]>],
    forces: &mut [[f64; 3]],
) {
    let covers = map.covers(y);
    for (cell, arriving) in cover_cells(map, y).zip(covered) {
        let Some(mut f) = *arriving else { continue };
        let x = covers[cell.start].node - y * geo.nx;
        psm::collide_cell(
            op,
            weight,
            force,
            &mut f,
            &covers[cell.clone()],
            disks,
            &mut forces[cell],
        );
        lattice.put(x, y, &f);
    }
}

/// Interior columns `a..b` (`1 ≤ a ≤ b ≤ nx − 1`) of plain row `y`, as fluid.
#[inline]
fn fast_cols<S: Stored, C: Collide>(
    op: C,
    fx: f64,
    fy: f64,
    lattice: &Shared<S>,
    y: usize,
    a: usize,
    b: usize,
) {
    if b <= a {
        return;
    }
    // SAFETY: these nodes are updated here only, and the slices end with this call.
    let [p0, p1, p2, p3, p4, p5, p6, p7, p8] = unsafe { lattice.lanes(y, a, b - a) };
    lanes(op, fx, fy, p0, p1, p2, p3, p4, p5, p6, p7, p8);
}

/// The vectorisable inner loop over equal-length, non-aliasing slot slices: element `k`
/// of `p_i` holds the population arriving along `i` and receives `f*_{−i}`. The nodes are
/// collided by [`Stored::collide`], in f32 arithmetic for f32 storage with MRT.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn lanes<S: Stored, C: Collide>(
    op: C,
    fx: f64,
    fy: f64,
    p0: &mut [S],
    p1: &mut [S],
    p2: &mut [S],
    p3: &mut [S],
    p4: &mut [S],
    p5: &mut [S],
    p6: &mut [S],
    p7: &mut [S],
    p8: &mut [S],
) {
    let n = p0.len();
    let (p1, p2, p3, p4, p5, p6, p7, p8) = (
        &mut p1[..n],
        &mut p2[..n],
        &mut p3[..n],
        &mut p4[..n],
        &mut p5[..n],
        &mut p6[..n],
        &mut p7[..n],
        &mut p8[..n],
    );
    for k in 0..n {
        let mut s = [
            p0[k], p1[k], p2[k], p3[k], p4[k], p5[k], p6[k], p7[k], p8[k],
        ];
        S::collide(&op, &mut s, fx, fy);
        // f*_i goes where f_{−i} came from (OPP = 0, 3, 4, 1, 2, 7, 8, 5, 6).
        p0[k] = s[0];
        p1[k] = s[3];
        p2[k] = s[4];
        p3[k] = s[1];
        p4[k] = s[2];
        p5[k] = s[7];
        p6[k] = s[8];
        p7[k] = s[5];
        p8[k] = s[6];
    }
}

/// Gathers the nine incoming populations of node `(x, y)` from `src`, applying the
/// boundary rules to links that leave the domain or end in a solid node (half-way
/// bounce-back, or the interpolated rule on the links of `geo.walls`). Returns `None` for
/// solid nodes.
#[inline]
pub fn gather(geo: &Geometry, src: &impl Source, x: usize, y: usize) -> Option<[f64; Q]> {
    if geo.solid[y * geo.nx + x] {
        return None;
    }
    let mut f = [0.0; Q];
    let links: [Link; Q] = std::array::from_fn(|i| geo.link(x, y, i));
    let mut solid = false;
    for (i, (fi, &link)) in f.iter_mut().zip(&links).enumerate() {
        solid |= link == Link::Solid;
        // A streamed population, or the node's own f*_{−i} where the link ends in no node.
        let arriving = src.arriving(x, y, i, link);
        *fi = match link {
            Link::Side(Edge::Moving { ux, uy }) => bounce_back::moving_wall(i, arriving, ux, uy),
            // Zou–He unknowns get a bounce-back value first and are replaced below.
            _ => arriving,
        };
    }
    if let Some(k) = solid.then(|| geo.walls.find(x, y)).flatten() {
        let arrived = f;
        // The node's density for the moving-wall term (none on walls at rest).
        let rho = if geo.walls.is_moving() {
            bouzidi::density(|j| src.wall_node_post(k, j))
        } else {
            0.0
        };
        for (i, q) in geo.walls.q(k).iter().enumerate() {
            let Some(q) = *q else { continue };
            let o = OPP[i];
            // f*_o(x) came back along i; f*_o(x + c_i) arrived along o.
            let behind = matches!(links[o], Link::Node(..)).then_some(arrived[o]);
            let wall = geo.walls.wall_term(k, i, rho);
            f[i] = bouzidi::returning(q, arrived[i], behind, src.wall_node_post(k, i), wall);
        }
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

/// The general path at node `(x, y)`: gather, collide, store (solid nodes keep their slots).
#[inline]
fn general_node<S: Stored, C: Collide>(
    geo: &Geometry,
    op: C,
    fx: f64,
    fy: f64,
    lattice: &Shared<S>,
    x: usize,
    y: usize,
) {
    if let Some(mut f) = gather(geo, lattice, x, y) {
        op.collide(&mut f, fx, fy);
        lattice.put(x, y, &f);
    }
}
