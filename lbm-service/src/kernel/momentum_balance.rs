//! The two outside terms of the fluid's momentum balance that are not particle forces: what
//! the body force puts in and what the bounce-back walls take out, per step, lattice units
//! (a force per unit depth; `LatticeUnits::force_to_si` gives N/m). At steady state with
//! no open boundaries, body-force input = Σ hydrodynamic forces on the particles + wall
//! force.

use crate::kernel::boundary::{bounce_back, bouzidi, Edge};
use crate::kernel::geometry::{Geometry, Link};
use crate::kernel::lattice::{CX, CY, OPP};
use crate::kernel::psm::{ParticleMap, Weight};
use crate::kernel::storage::Stored;
use crate::kernel::stream_collide::InPlace;

/// Momentum the body force `g` puts into the fluid in one step:
/// `Σ_fluid nodes (1 − Σ_s B_s) g = g (N_fluid − Σ_covered cells B(ε))`, the solid
/// weights `B` of the covered cells in `map` (the covered part of a cell collides without the
/// fluid operator that carries the force). Static solid nodes take no force.
pub fn body_force_input(
    geo: &Geometry,
    g: [f64; 2],
    map: &ParticleMap,
    weight: Weight,
) -> [f64; 2] {
    let fluid_nodes = geo.solid.iter().filter(|&&s| !s).count() as f64;
    let covered: f64 = map.cells(geo.nx).map(|(_, _, eps)| weight.of(eps)).sum();
    g.map(|gi| gi * (fluid_nodes - covered))
}

/// Momentum the fluid gives to the bounce-back walls in one streaming step, taken from the
/// post-collision populations `f`.
///
/// Every population `f*_o` that leaves a fluid node through a `Wall` or `Moving` side, or
/// towards a static solid node, comes back as `f_i = f*_o + 6 w_i ρ_w (c_i·u_w)`
/// (`i = −o`, `u_w = 0` for static walls and solid nodes, half-way bounce-back), or, on the
/// interpolated links of `geo.walls`, as `boundary::bouzidi` returns it; either way the
/// wall receives `c_o (f*_o + f_i)` (`2 c_o f*_o − 6 w_o c_o (c_o·u_w)` half-way). Links whose
/// returning population a Zou–He side replaces, and periodic links, carry nothing to a
/// wall. A link crossing two sides takes the rule of the top or bottom side, as in
/// `stream_collide::gather`. Links into the solid nodes of moving grains (`ibb`) are no
/// wall: their momentum is the grains' force.
pub fn wall_force<S: Stored>(geo: &Geometry, f: &InPlace<S>) -> [f64; 2] {
    let mut force = [0.0; 2];
    for (x, y, i, link) in outer_links(geo) {
        // `i` arrives from `x − c_i`, where the outgoing `o = −i` went.
        let (ux, uy) = match link {
            // A moving grain's node takes its load as a particle force (`ibb`).
            Link::Solid if geo.is_grain(solid_node(geo, x, y, i)) => continue,
            Link::Solid | Link::Side(Edge::Wall) => (0.0, 0.0),
            Link::Side(Edge::Moving { ux, uy }) => (ux, uy),
            Link::Node(..) | Link::Side(_) => continue,
        };
        if zou_he_replaces(geo, x, y, i) {
            continue;
        }
        let o = OPP[i];
        let leaving = f.post(geo, x, y, o);
        let back = match link {
            Link::Solid => solid_return(geo, f, x, y, i).0,
            _ => bounce_back::moving_wall(i, leaving, ux, uy),
        };
        force[0] += CX[o] as f64 * (leaving + back);
        force[1] += CY[o] as f64 * (leaving + back);
    }
    force
}

/// The force `(F_x, F_y)` the fluid exerts on each static obstacle in one streaming step,
/// and its moment `M = Σ p × F` about the lattice origin (node `(x, y)` centred at
/// `(x + ½, y + ½)`), lattice units: `owner` gives each solid node's obstacle (`u32::MAX`
/// for none) of `n` obstacles. Momentum exchange (Ladd 1994, J. Fluid Mech. 271, 285): a
/// population `f*_o` that leaves fluid node `x` towards a solid node comes back as `f_i`
/// (`i = −o`), so the solid takes `c_o (f*_o + f_i)`, applied where the link meets the
/// wall, `x + q c_o`. Half-way bounce-back returns `f_i = f*_o` at `q = ½` (the solid takes
/// `2 c_o f*_o` at the link's midpoint); on the interpolated links of `geo.walls`,
/// `boundary::bouzidi` gives `f_i` and `q` is the link's exact wall distance. The wall is
/// at rest, so the exchange needs no Galilean correction (Wen et al. 2014, J. Comput.
/// Phys. 266, 161, add one for moving walls).
pub fn obstacle_forces<S: Stored>(
    geo: &Geometry,
    f: &InPlace<S>,
    owner: &[u32],
    n: usize,
) -> Vec<[f64; 3]> {
    let mut out = vec![[0.0; 3]; n];
    let (nx, ny) = (geo.nx as isize, geo.ny as isize);
    for (x, y, i, link) in outer_links(geo) {
        if link != Link::Solid {
            continue;
        }
        let o = OPP[i];
        let sx = (x as isize + CX[o] as isize).rem_euclid(nx) as usize;
        let sy = (y as isize + CY[o] as isize).rem_euclid(ny) as usize;
        let Some(load) = out.get_mut(owner[sy * geo.nx + sx] as usize) else {
            continue;
        };
        let (back, q) = solid_return(geo, f, x, y, i);
        let push = f.post(geo, x, y, o) + back;
        let (fx, fy) = (CX[o] as f64 * push, CY[o] as f64 * push);
        let px = x as f64 + 0.5 + q * CX[o] as f64;
        let py = y as f64 + 0.5 + q * CY[o] as f64;
        load[0] += fx;
        load[1] += fy;
        load[2] += px * fy - py * fx;
    }
    out
}

/// The node (row-major) that link `i` of node `(x, y)` comes from, `x − c_i`, wrapped.
fn solid_node(geo: &Geometry, x: usize, y: usize, i: usize) -> usize {
    let sx = (x as isize - CX[i] as isize).rem_euclid(geo.nx as isize) as usize;
    let sy = (y as isize - CY[i] as isize).rem_euclid(geo.ny as isize) as usize;
    sy * geo.nx + sx
}

/// The population a solid node returns along link `i` (`Link::Solid`) of fluid node
/// `(x, y)` in the next streaming step, computed from the post-collision populations `f`
/// as `stream_collide::gather` will, and the fraction `q` of the link where the wall lies:
/// `(f*_o(x), ½)` for half-way bounce-back, `boundary::bouzidi`'s value on the links of
/// `geo.walls`.
fn solid_return<S: Stored>(
    geo: &Geometry,
    f: &InPlace<S>,
    x: usize,
    y: usize,
    i: usize,
) -> (f64, f64) {
    let o = OPP[i];
    let toward = f.post(geo, x, y, o);
    let Some((k, q)) = geo
        .walls
        .find(x, y)
        .and_then(|k| geo.walls.q(k)[i].map(|q| (k, q)))
    else {
        return (toward, 0.5);
    };
    let behind = match geo.link(x, y, o) {
        Link::Node(sx, sy) => Some(f.post(geo, sx, sy, o)),
        _ => None,
    };
    let away = f.post(geo, x, y, i);
    let rho = if geo.walls.is_moving() {
        bouzidi::density(|j| f.post(geo, x, y, j))
    } else {
        0.0
    };
    let wall = geo.walls.wall_term(k, i, rho);
    (bouzidi::returning(q, toward, behind, away, wall), q)
}

/// Every link `i` of the fluid nodes that may end outside the fluid, with its
/// [`Geometry::link`]: all links of the edge columns and of the rows that are not plain
/// (the interior columns of plain rows have no link to a side or a solid node).
fn outer_links(geo: &Geometry) -> impl Iterator<Item = (usize, usize, usize, Link)> + '_ {
    (0..geo.ny).flat_map(move |y| {
        let plain = geo.plain_row[y];
        (0..geo.nx)
            .filter(move |&x| (!plain || x == 0 || x + 1 == geo.nx) && !geo.solid[y * geo.nx + x])
            .flat_map(move |x| {
                (1..crate::kernel::lattice::Q).map(move |i| (x, y, i, geo.link(x, y, i)))
            })
    })
}

/// Whether a Zou–He side at node `(x, y)` overwrites the arriving population `i`.
fn zou_he_replaces(geo: &Geometry, x: usize, y: usize, i: usize) -> bool {
    [
        (x == 0, geo.left[y], CX[i] > 0),
        (x + 1 == geo.nx, geo.right[y], CX[i] < 0),
        (y == 0, geo.bottom[x], CY[i] > 0),
        (y + 1 == geo.ny, geo.top[x], CY[i] < 0),
    ]
    .iter()
    .any(|&(on_side, edge, inward)| on_side && inward && edge.is_zou_he())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::lattice::equilibrium;
    use crate::kernel::psm::Weighting;

    fn fill(geo: &Geometry, rho: f64, ux: f64, uy: f64) -> InPlace<f64> {
        let e = equilibrium(rho, ux, uy);
        InPlace::new(geo, |_, _, i| e[i])
    }

    /// Fluid at rest in a closed box: each wall receives the pressure `ρ c_s²` per unit
    /// length (`Σ_{c·n<0} 2 c f = 2 ρ (w_n + 2 w_d) = ρ/3` per node) and the four cancel.
    /// With the top side open (Zou–He pressure) the bottom's push is left over; a row of
    /// static solid nodes under the open side takes the top's share back.
    #[test]
    fn fluid_at_rest_pushes_each_wall_with_its_pressure() {
        let (nx, ny) = (6, 5);
        let w = Edge::Wall;
        let geo = Geometry::open(nx, ny, w, w);
        let f = fill(&geo, 1.2, 0.0, 0.0);
        let [fx, fy] = wall_force(&geo, &f);
        assert!(fx.abs() < 1e-14 && fy.abs() < 1e-14, "{fx} {fy}");
        // Top side open (Zou–He pressure): the bottom wall's push is left over.
        let p = Edge::Pressure { rho: 1.2 };
        let open = Geometry::new(
            nx,
            ny,
            vec![false; nx * ny],
            vec![w; ny],
            vec![w; ny],
            vec![w; nx],
            vec![p; nx],
        );
        let [fx, fy] = wall_force(&open, &f);
        assert!(fx.abs() < 1e-14, "{fx}");
        assert!((fy - -1.2 / 3.0 * nx as f64).abs() < 1e-13, "{fy}");
        // A solid top row instead of the open side: it takes the top wall's push back.
        let mut solid = vec![false; nx * ny];
        solid[(ny - 1) * nx..].iter_mut().for_each(|s| *s = true);
        let capped = Geometry::new(
            nx,
            ny,
            solid,
            vec![w; ny],
            vec![w; ny],
            vec![w; nx],
            vec![p; nx],
        );
        let [fx, fy] = wall_force(&capped, &f);
        assert!(fx.abs() < 1e-14 && fy.abs() < 1e-14, "{fx} {fy}");
    }

    /// A lid moving at `u` over fluid at rest takes `−u/3` per node along x (the fluid is
    /// dragged forward, the lid held back), as `bounce_back::moving_wall` adds `u/3`.
    #[test]
    fn moving_lid_over_fluid_at_rest() {
        let (nx, ny) = (4, 4);
        let p = Edge::Periodic;
        let u = 0.05;
        let geo = Geometry::new(
            nx,
            ny,
            vec![false; nx * ny],
            vec![p; ny],
            vec![p; ny],
            vec![Edge::Wall; nx],
            vec![Edge::Moving { ux: u, uy: 0.0 }; nx],
        );
        let f = fill(&geo, 1.0, 0.0, 0.0);
        let [fx, fy] = wall_force(&geo, &f);
        assert!((fx - -u / 3.0 * nx as f64).abs() < 1e-15, "{fx}");
        assert!(fy.abs() < 1e-14, "{fy}");
    }

    #[test]
    fn body_force_input_counts_fluid_nodes_less_the_covered_weight() {
        let (nx, ny) = (5, 4);
        let p = Edge::Periodic;
        let mut solid = vec![false; nx * ny];
        solid[7] = true;
        let geo = Geometry::new(
            nx,
            ny,
            solid,
            vec![p; ny],
            vec![p; ny],
            vec![p; nx],
            vec![p; nx],
        );
        let map = ParticleMap::default();
        let [gx, gy] = body_force_input(
            &geo,
            [2.0, -1.0],
            &map,
            Weight::new(Weighting::NobleTorczynski, 0.8),
        );
        assert_eq!((gx, gy), (38.0, -19.0));
    }
}
