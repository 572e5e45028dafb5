//! Interpolated bounce-back coupling of moving disks (`[coupling] method = "bouzidi"`), the
//! alternative to the partially saturated cells of `psm` (paper Sec. II C, Eqs. 22–24).
//!
//! Each step, for the disks as the fluid sees them (lattice units, hydraulic radius):
//!
//! 1. **Mask.** A node whose centre lies inside a disk (boundary included, as for a static
//!    `[[fluid.obstacle]]`) is a solid node of that grain (`Geometry::grain`). The nodes
//!    and links of a grain are recomputed only when its centre or radius changed since
//!    the last step (a fixed grain never is); a grain that only changed its velocity keeps
//!    them and takes the new wall velocities.
//! 2. **Covered nodes** (fluid at the last step, solid now): their populations leave the
//!    fluid, and so does their momentum `Σ c_i f*_i`, which is given to the grain that
//!    covers them (added to its force of the step); their slots are set to the rest
//!    equilibrium, as a static solid node's. The mass they held is dropped.
//! 3. **Uncovered nodes** (solid at the last step, fluid now): refilled with the
//!    equilibrium `f^eq(ρ̄, u_w)` at the grain's rigid-body velocity at the node,
//!    `u_w = u + ω × (x − x_c)`, and the mean density `ρ̄` of their neighbours that were
//!    fluid already (1 where there is none); the grain that uncovered them loses the
//!    momentum `ρ̄ u_w` the fluid gains. This is the refill of Fang, Wang & Chen 2002 /
//!    Lallemand & Luo 2003 (J. Comput. Phys. 184, 406) without their extrapolation; it
//!    is first order in the grain's displacement per step, which at the Mach numbers of
//!    these scenes is far below a cell, so a node is refilled only once per crossing.
//! 4. **Links.** Every link from a fluid node into a grain's node gets its exact wall
//!    distance `q` from the circle and the wall velocity `u + ω × r` at the point where it
//!    meets the wall (paper Eq. 24 takes the link's midpoint; the wall point is where the
//!    rule reflects). The links of the static obstacles and of the grains form one table,
//!    `Geometry::walls`, which the kernel applies (`boundary::bouzidi`); where two grains'
//!    disks overlap, a link takes the nearer wall.
//! 5. **Force** (`exchange`): momentum exchange along each grain's links in the Galilean
//!    invariant form of Wen et al. 2014, plus the covered and uncovered nodes' momentum.
//!
//! What the fluid loses is then what the grains receive, up to one term: a link returns
//! `f_i − f*_o` more mass than it took (`boundary::bouzidi` conserves mass only at
//! `q = ½`), and the Galilean correction counts that mass at the wall velocity,
//! `u_w (f_i − f*_o)`, which is neither fluid nor grain momentum. The balance
//! `ΔP_fluid + Σ F_grains − G = −Σ u_w (f*_o − f_i)` therefore holds to round-off, with
//! the right side reported per step ([`StepRecord::wall_mass_momentum`]); it vanishes for
//! grains at rest. The plain exchange `c_o (f*_o + f_i)` would close the balance exactly
//! but makes the force on a moving grain depend on the frame.

mod exchange;

use rayon::prelude::*;

use crate::kernel::boundary::bouzidi::{split_ranges, WallLinks};
use crate::kernel::fluid::Fluid;
use crate::kernel::geometry::{wrap, Geometry};
use crate::kernel::lattice::{equilibrium, CX, CY, Q};
use crate::kernel::psm::Disk;

/// One link of a grain: fluid node `node` (row-major) pulls population `i` from the
/// grain's node `node − c_i`, whose wall lies at fraction `q` of the link from the fluid
/// node; `arm` is the point where the link meets the wall, from the disk's centre.
#[derive(Debug, Clone, Copy, PartialEq)]
struct GrainLink {
    node: u32,
    i: u8,
    q: f64,
    arm: [f64; 2],
}

/// Rows of the lattice per task of the wall table's build: a band's part of the table
/// (about 300 B per node with links) stays in a core's cache while it is filled, and a
/// tall lattice gives enough bands to balance the threads.
const BAND_ROWS: usize = 16;

/// One grain's nodes and links, for the disk they were computed for.
#[derive(Debug, Clone, Default)]
struct Grain {
    /// `(x, y, radius)` of the disk the nodes and links are for; `None` before the first.
    at: Option<[f64; 3]>,
    /// The grain's solid nodes (row-major), static solid nodes excluded.
    cells: Vec<u32>,
    /// Its links from nodes outside the disk (which may be another grain's nodes: the
    /// table keeps only those from fluid nodes).
    links: Vec<GrainLink>,
}

/// What one step's [`GrainWalls::update`] and [`GrainWalls::forces`] did, lattice units.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepRecord {
    /// Grains whose nodes and links were recomputed.
    pub remapped: usize,
    /// Nodes that became solid.
    pub covered: usize,
    /// Nodes that became fluid and were refilled.
    pub uncovered: usize,
    /// Mass the fluid lost with the covered nodes.
    pub covered_mass: f64,
    /// Mass the refill put in.
    pub refill_mass: f64,
    /// `Σ_links (f_i − f*_o)` of the grains' links: the mass the interpolated rule creates
    /// in the step.
    pub link_mass: f64,
    /// `Σ_links u_w (f*_o − f_i)`: the Galilean correction of the exchange, the momentum
    /// that closes the balance of fluid and grains (module doc).
    pub wall_mass_momentum: [f64; 2],
}

/// The state of the interpolated coupling: each grain's nodes and links, which node is
/// covered by which grain, and the static walls to merge the grains' links with.
#[derive(Debug, Clone)]
pub struct GrainWalls {
    /// The static obstacles' links (`Geometry::with_walls`), kept to merge with the grains'.
    static_walls: WallLinks,
    /// The static solid nodes.
    static_solid: Vec<bool>,
    grains: Vec<Grain>,
    /// Each grain's solid nodes before its last remapping (storage reused by the next).
    previous: Vec<Vec<u32>>,
    /// How many grains cover each node.
    cover: Vec<u16>,
    /// The grain that last covered each node.
    owner: Vec<u32>,
    /// Scratch marks, one per node, all `false` between calls.
    mark: Vec<bool>,
    /// Scratch of the wall table's build: the grains with links in each band of rows.
    members: Vec<Vec<u32>>,
    /// Scratch of the wall table's build: each band's nodes with links.
    band_nodes: Vec<Vec<(u32, u32)>>,
    /// Scratch of the wall table's build: each marked node's index among its band's nodes.
    row_of: Vec<u32>,
    /// The velocities `(vx, vy, ω)` the wall table was built with, per grain.
    table_velocities: Vec<[f64; 3]>,
    /// The links of `Geometry::walls`' nodes that lead into a grain: its index, per link
    /// (`u32::MAX` for a static wall or no link).
    link_owner: Vec<[u32; Q]>,
    /// Momentum `[px, py, torque]` given to each grain by the last update's covered and
    /// uncovered nodes, part of its force of the step.
    impulse: Vec<[f64; 3]>,
    /// The last step's record.
    pub record: StepRecord,
}

impl GrainWalls {
    /// The coupling of `n` grains on `geo` (which holds the static obstacles only).
    pub fn new(geo: &Geometry, n: usize) -> Self {
        let nodes = geo.nx * geo.ny;
        GrainWalls {
            static_walls: geo.walls.clone(),
            static_solid: geo.solid.clone(),
            grains: vec![Grain::default(); n],
            previous: vec![Vec::new(); n],
            cover: vec![0; nodes],
            owner: vec![u32::MAX; nodes],
            mark: vec![false; nodes],
            members: Vec::new(),
            band_nodes: Vec::new(),
            row_of: vec![0; nodes],
            table_velocities: vec![[f64::NAN; 3]; n],
            link_owner: Vec::new(),
            impulse: vec![[0.0; 3]; n],
            record: StepRecord::default(),
        }
    }

    /// Moves the grains to `disks` before a step: the mask, the covered and uncovered
    /// nodes and the link table of `fluid.geo` (module doc, items 1–4).
    pub fn update(&mut self, fluid: &mut Fluid, disks: &[Disk]) {
        let mut record = StepRecord::default();
        self.impulse.iter_mut().for_each(|p| *p = [0.0; 3]);
        let changes = self.remap(&fluid.geo, disks, &mut record);
        let geo = &fluid.geo;
        // 2. The covered nodes' momentum goes to their grain.
        for &(n, _) in changes.iter().filter(|c| c.1) {
            let (x, y) = (n % geo.nx, n / geo.nx);
            let (rho, px, py) = crate::kernel::lattice::moments(&fluid.populations(x, y));
            let g = self.owner[n] as usize;
            let [rx, ry] = arm(geo, &disks[g], x, y);
            let p = &mut self.impulse[g];
            p[0] += px;
            p[1] += py;
            p[2] += rx * py - ry * px;
            record.covered += 1;
            record.covered_mass += rho;
        }
        fluid.move_solids(&changes);
        let rest = equilibrium(1.0, 0.0, 0.0);
        for &(n, _) in changes.iter().filter(|c| c.1) {
            fluid.set_node(n % fluid.geo.nx, n / fluid.geo.nx, &rest);
        }
        // 3. The uncovered nodes are refilled at their grain's velocity.
        let geo = &fluid.geo;
        for &(n, _) in changes.iter().filter(|c| !c.1) {
            self.mark[n] = true;
        }
        let mark = &self.mark;
        let is_new = |n: usize| mark[n];
        let refills: Vec<(usize, [f64; Q])> = changes
            .iter()
            .filter(|c| !c.1)
            .map(|&(n, _)| {
                let (x, y) = (n % geo.nx, n / geo.nx);
                let (mut sum, mut count) = (0.0, 0u32);
                for i in 1..Q {
                    let Some((a, b)) = geo.neighbour(x, y, CX[i], CY[i]) else {
                        continue;
                    };
                    let m = b * geo.nx + a;
                    if !geo.solid[m] && !is_new(m) {
                        sum += crate::kernel::boundary::bouzidi::density(|j| {
                            fluid.population(a, b, j)
                        });
                        count += 1;
                    }
                }
                let rho = if count > 0 { sum / count as f64 } else { 1.0 };
                let g = self.owner[n] as usize;
                let d = &disks[g];
                let [rx, ry] = arm(geo, d, x, y);
                let (ux, uy) = (d.vx - d.omega * ry, d.vy + d.omega * rx);
                let p = &mut self.impulse[g];
                p[0] -= rho * ux;
                p[1] -= rho * uy;
                p[2] -= rho * (rx * uy - ry * ux);
                record.uncovered += 1;
                record.refill_mass += rho;
                (n, equilibrium(rho, ux, uy))
            })
            .collect();
        for (n, f) in &refills {
            self.mark[*n] = false;
            fluid.set_node(n % fluid.geo.nx, n / fluid.geo.nx, f);
        }
        // 4. The link table, when a grain moved or changed its velocity.
        let velocities_changed = disks
            .iter()
            .zip(&self.table_velocities)
            .any(|(d, v)| *v != [d.vx, d.vy, d.omega]);
        if record.remapped > 0 || velocities_changed {
            self.build_table(&mut fluid.geo, disks);
            for (v, d) in self.table_velocities.iter_mut().zip(disks) {
                *v = [d.vx, d.vy, d.omega];
            }
        }
        self.record = record;
    }

    /// Continues a run from a checkpoint: maps the grains at `disks`, the disks of the
    /// step the checkpoint follows ([`GrainWalls::disks`]), on a fresh coupling and marks
    /// their nodes solid in `fluid.geo`, leaving every population as it is (restore the
    /// checkpoint's populations after, in the layout this mask gives). The next
    /// [`GrainWalls::update`] then covers, uncovers and builds the link table as the
    /// uninterrupted run did: the owners it reads (of the nodes a step covers or uncovers)
    /// depend only on that step's disks and the cover counts, which the restore rebuilds.
    pub fn restore(&mut self, fluid: &mut Fluid, disks: &[Disk]) {
        let changes = self.remap(&fluid.geo, disks, &mut StepRecord::default());
        fluid.move_solids(&changes);
    }

    /// The disks `(x, y, radius)` the grains' nodes and links are for (velocities zero),
    /// one per grain: what [`GrainWalls::restore`] needs. A grain not mapped yet gives a
    /// NaN disk, which covers no node and which the next update remaps.
    pub fn disks(&self) -> Vec<Disk> {
        self.grains
            .iter()
            .map(|g| g.at.unwrap_or([f64::NAN; 3]))
            .map(|[x, y, radius]| Disk {
                x,
                y,
                radius,
                ..Disk::default()
            })
            .collect()
    }

    /// Item 1 of the module doc: remaps the grains whose disk moved, updates the cover
    /// counts and owners, and returns the nodes whose solidity changes, `(n, solid now)`.
    fn remap(
        &mut self,
        geo: &Geometry,
        disks: &[Disk],
        record: &mut StepRecord,
    ) -> Vec<(usize, bool)> {
        assert_eq!(disks.len(), self.grains.len(), "one disk per grain");
        // 1. The nodes of the grains that moved.
        let mut touched: Vec<u32> = Vec::new();
        let mark = &mut self.mark;
        let mut touch = |n: u32| {
            if !std::mem::replace(&mut mark[n as usize], true) {
                touched.push(n);
            }
        };
        // Each grain maps itself, in parallel, keeping its last nodes in `previous`; the
        // counts and owners then change in grain order, as one thread would change them.
        let static_solid = &self.static_solid;
        let moved: Vec<bool> = self
            .grains
            .par_iter_mut()
            .zip(self.previous.par_iter_mut())
            .zip(disks.par_iter())
            .map(|((grain, previous), d)| {
                if grain.at == Some([d.x, d.y, d.radius]) {
                    return false;
                }
                std::mem::swap(previous, &mut grain.cells);
                map_grain(geo, static_solid, d, grain);
                true
            })
            .collect();
        for (g, _) in moved.iter().enumerate().filter(|m| *m.1) {
            record.remapped += 1;
            let cells = &self.grains[g].cells;
            // A grain that moved by less than it takes to cover or uncover a node (the
            // common case) keeps its counts; it still takes its nodes' ownership, as the
            // grain covering them last in grain order.
            if self.previous[g] == *cells {
                for &n in cells {
                    self.owner[n as usize] = g as u32;
                }
                continue;
            }
            for &n in &self.previous[g] {
                let n = n as usize;
                self.cover[n] -= 1;
                // The grain that uncovers a node is the last one to leave it.
                if self.cover[n] == 0 {
                    self.owner[n] = g as u32;
                }
                touch(n as u32);
            }
            for &n in cells {
                self.cover[n as usize] += 1;
                self.owner[n as usize] = g as u32;
                touch(n);
            }
        }
        for &n in &touched {
            self.mark[n as usize] = false;
        }
        touched
            .iter()
            .map(|&n| (n as usize, self.cover[n as usize] > 0))
            .filter(|&(n, solid)| geo.solid[n] != solid)
            .collect()
    }

    /// Merges the static walls' links with the grains' links from fluid nodes into
    /// `geo.walls`, and records which grain each link leads into. The lattice is cut into
    /// bands of [`BAND_ROWS`] rows, each built by one task with its part of the table in
    /// cache: the band's nodes with links are marked and numbered in row-major order, then
    /// their links filled. A link leads into a static solid node or into a grain's, never
    /// both (a grain's nodes exclude the static ones); where two grains give the same link
    /// the nearer wall (smaller `q`) is kept, on a tie the grain of lower index, so the
    /// table does not depend on the order the links are visited in.
    fn build_table(&mut self, geo: &mut Geometry, disks: &[Disk]) {
        let (nx, ny) = (geo.nx, geo.ny);
        let bands = ny.div_ceil(BAND_ROWS);
        let band_of = |node: u32| node as usize / (nx * BAND_ROWS);
        let solid = &geo.solid;
        let GrainWalls {
            static_walls,
            grains,
            mark,
            row_of,
            link_owner,
            members,
            band_nodes,
            ..
        } = self;
        // The grains with a link in each band.
        members.resize_with(bands, Vec::new);
        members.iter_mut().for_each(Vec::clear);
        for (g, grain) in grains.iter().enumerate() {
            for l in &grain.links {
                let b = &mut members[band_of(l.node)];
                if b.last() != Some(&(g as u32)) {
                    b.push(g as u32);
                }
            }
        }
        let statics = |rows: std::ops::Range<usize>| {
            static_walls.row_range(rows).filter(|&k| {
                let (x, y) = static_walls.node(k);
                !solid[y * nx + x]
            })
        };
        let band_rows = |b: usize| b * BAND_ROWS..((b + 1) * BAND_ROWS).min(ny);
        let in_band = |b: usize| {
            let rows = band_rows(b);
            let nodes = (rows.start * nx) as u32..(rows.end * nx) as u32;
            move |l: &&GrainLink| nodes.contains(&l.node) && !solid[l.node as usize]
        };
        // 1. Each band's nodes with links, numbered within the band.
        band_nodes.resize_with(bands, Vec::new);
        mark.par_chunks_mut(BAND_ROWS * nx)
            .zip(row_of.par_chunks_mut(BAND_ROWS * nx))
            .zip(band_nodes.par_iter_mut())
            .enumerate()
            .for_each(|(b, ((mark, row_of), nodes))| {
                let first = b * BAND_ROWS * nx;
                for k in statics(band_rows(b)) {
                    let (x, y) = static_walls.node(k);
                    mark[y * nx + x - first] = true;
                }
                for &g in &members[b] {
                    for l in grains[g as usize].links.iter().filter(in_band(b)) {
                        mark[l.node as usize - first] = true;
                    }
                }
                nodes.clear();
                for (n, m) in mark.iter_mut().enumerate() {
                    if std::mem::take(m) {
                        row_of[n] = nodes.len() as u32;
                        nodes.push((((first + n) % nx) as u32, ((first + n) / nx) as u32));
                    }
                }
            });
        let table = &mut geo.walls;
        let all = band_nodes.iter().flatten();
        table.reset_moving(ny, all.map(|&(x, y)| (x as usize, y as usize)));
        link_owner.resize(table.len(), [u32::MAX; Q]);
        let ranges: Vec<_> = (0..bands).map(|b| table.row_range(band_rows(b))).collect();
        let owners = split_ranges(link_owner, &ranges);
        let links = table.bands_mut(&ranges);
        // 2. Their links: the static walls', then the grains'.
        links
            .into_par_iter()
            .zip(owners)
            .enumerate()
            .for_each(|(b, (mut links, owners))| {
                links.clear();
                owners.fill([u32::MAX; Q]);
                for k in statics(band_rows(b)) {
                    let (x, y) = static_walls.node(k);
                    let r = row_of[y * nx + x] as usize;
                    for (i, &q) in static_walls.q(k).iter().enumerate() {
                        links.set(r, i, q, [0.0; 2]);
                    }
                }
                for &g in &members[b] {
                    let d = &disks[g as usize];
                    for l in grains[g as usize].links.iter().filter(in_band(b)) {
                        let r = row_of[l.node as usize] as usize;
                        let i = l.i as usize;
                        let kept = links.q(r)[i]
                            .is_some_and(|q| q < l.q || (q == l.q && owners[r][i] < g));
                        if kept {
                            continue;
                        }
                        let uw = [d.vx - d.omega * l.arm[1], d.vy + d.omega * l.arm[0]];
                        links.set(r, i, Some(l.q), uw);
                        owners[r][i] = g;
                    }
                }
            });
    }

    /// `out` (one `[fx, fy, torque]` per grain, lattice units) receives the force and
    /// torque the fluid exerts on each grain in the step about to be taken, from the
    /// current populations (module doc, item 5); call after [`GrainWalls::update`].
    pub fn forces(&mut self, fluid: &Fluid, disks: &[Disk], out: &mut [[f64; 3]]) {
        out.copy_from_slice(&self.impulse);
        let (mass, correction) = exchange::link_forces(fluid, &self.link_owner, disks, out);
        self.record.link_mass = mass;
        self.record.wall_mass_momentum = correction;
    }

    /// The solid fraction of every node (row-major) as the grains give it: 1 on their
    /// nodes, 0 elsewhere.
    pub fn solid_fraction(&self, geo: &Geometry) -> Vec<f64> {
        (0..geo.nx * geo.ny)
            .map(|n| if geo.is_grain(n) { 1.0 } else { 0.0 })
            .collect()
    }
}

/// Node `(x, y)`'s centre from disk `d`'s centre, lattice units, the nearest image across
/// periodic sides.
fn arm(geo: &Geometry, d: &Disk, x: usize, y: usize) -> [f64; 2] {
    let near = |v: f64, n: usize, periodic: bool| {
        let n = n as f64;
        if periodic {
            v - n * (v / n).round()
        } else {
            v
        }
    };
    [
        near(x as f64 + 0.5 - d.x, geo.nx, geo.periodic_x()),
        near(y as f64 + 0.5 - d.y, geo.ny, geo.periodic_y()),
    ]
}

/// Where the segment from `a` to `b` (lattice coordinates, `a` outside the circle of
/// `centre` and `radius`, `b` inside) meets the circle, as the fraction of the way: the
/// smaller root of `|a + t (b − a) − centre|² = R²`, in the form
/// `t = 2 c₀ / (−β + √(β² − 4 α c₀))` that does not cancel when `a` lies near the circle
/// (the same root as `scene::obstacle::Obstacle::entry` for a static circle).
fn circle_entry(centre: [f64; 2], radius: f64, a: [f64; 2], b: [f64; 2]) -> Option<f64> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let r = [a[0] - centre[0], a[1] - centre[1]];
    let alpha = d[0] * d[0] + d[1] * d[1];
    let beta = 2.0 * (d[0] * r[0] + d[1] * r[1]);
    let c0 = r[0] * r[0] + r[1] * r[1] - radius * radius;
    let disc = beta * beta - 4.0 * alpha * c0;
    if beta >= 0.0 || disc < 0.0 {
        return None;
    }
    let t = 2.0 * c0 / (-beta + disc.sqrt());
    (t <= 1.0).then_some(t)
}

/// Fills `grain` with the nodes and links of disk `d` on `geo` (static solid nodes
/// excluded from both), for the disk's position and radius.
fn map_grain(geo: &Geometry, static_solid: &[bool], d: &Disk, grain: &mut Grain) {
    grain.at = Some([d.x, d.y, d.radius]);
    grain.cells.clear();
    grain.links.clear();
    let r = d.radius;
    let r2 = r * r;
    let inside = |px: f64, py: f64| {
        let (dx, dy) = (px - d.x, py - d.y);
        dx * dx + dy * dy <= r2
    };
    // The node of unwrapped lattice coordinates (ix, iy), wrapped; None outside.
    let wrapped = |v: isize, n: usize, periodic: bool| -> Option<usize> {
        let v = if periodic { wrap(v, n) } else { v };
        (0..n as isize).contains(&v).then_some(v as usize)
    };
    let (px, py) = (geo.periodic_x(), geo.periodic_y());
    let node = |ix: isize, iy: isize| -> Option<usize> {
        Some(wrapped(iy, geo.ny, py)? * geo.nx + wrapped(ix, geo.nx, px)?)
    };
    // A node closer to the centre than this has its eight neighbours inside too (with a
    // margin far above the rounding of the test).
    let deep = (r - std::f64::consts::SQRT_2 - 1e-9).max(0.0);
    let deep2 = deep * deep;
    let (x0, x1) = (
        (d.x - r - 0.5).floor() as isize,
        (d.x + r - 0.5).ceil() as isize,
    );
    let (y0, y1) = (
        (d.y - r - 0.5).floor() as isize,
        (d.y + r - 0.5).ceil() as isize,
    );
    for iy in y0..=y1 {
        for ix in x0..=x1 {
            let b = [ix as f64 + 0.5, iy as f64 + 0.5];
            if !inside(b[0], b[1]) {
                continue;
            }
            let Some(n) = node(ix, iy) else { continue };
            if static_solid[n] {
                continue;
            }
            grain.cells.push(n as u32);
            let (dx, dy) = (b[0] - d.x, b[1] - d.y);
            if dx * dx + dy * dy < deep2 {
                continue;
            }
            for i in 1..Q {
                let a = [b[0] + CX[i] as f64, b[1] + CY[i] as f64];
                if inside(a[0], a[1]) {
                    continue;
                }
                let Some(m) = node(ix + CX[i] as isize, iy + CY[i] as isize) else {
                    continue;
                };
                if static_solid[m] {
                    continue;
                }
                let q = circle_entry([d.x, d.y], r, a, b)
                    .unwrap_or(0.5)
                    .clamp(f64::MIN_POSITIVE, 1.0);
                let wall = [a[0] - q * CX[i] as f64, a[1] - q * CY[i] as f64];
                grain.links.push(GrainLink {
                    node: m as u32,
                    i: i as u8,
                    q,
                    arm: [wall[0] - d.x, wall[1] - d.y],
                });
            }
        }
    }
}

#[cfg(test)]
mod tests;
