//! Fluid–particle coupling by the partially saturated (immersed moving boundary) method of
//! Noble & Torczynski (1998), Int. J. Mod. Phys. C 9:1189, doi:10.1142/S0129183198001084,
//! with MRT or BGK as the fluid operator (paper Sec. II C).
//!
//! A cell covered to the fraction ε by the disk of hydraulic radius `R_h = k R` collides as
//! `f_i* = f_i + (1 − ΣB) Ω_i^fluid + Σ_s B_s Ω_i^s`, with the weight
//! `B = ε (τ − ½) / ((1 − ε) + (τ − ½))` and the solid collision (superposition form)
//! `Ω_i^s = f_{−i} − f_i + f_i^eq(ρ, u_s) − f_{−i}^eq(ρ, u)`, `u_s = V + ω × (x − X)` the
//! local solid velocity and `u` the fluid velocity. The force on the particle is the
//! momentum the solid term takes from the fluid, `F = −Σ_cells B Σ_i Ω_i^s c_i`, and the
//! torque `T = Σ_cells (x − X) × F_cell`. Only covered cells pay: inside the fused kernel's
//! row pass, after a row has been updated as fluid, its covered cells are recomputed from
//! the same pre-collision populations, so the extra cost is proportional to the covered
//! cells and the populations are not read twice from memory.
//!
//! ε is the exact area fraction of the cell inside the disk (`coverage`), or, as the
//! cruder alternative for the work–precision study, 1 or 0 as the cell centre lies inside
//! or outside. Several disks may
//! cover a cell; their ε are scaled down together if they sum above 1.

use protocol::scene::coupling::SolidFraction;
use rayon::prelude::*;

use crate::collision::Collide;
use crate::coverage::disk_cells;
use crate::lattice::{equilibrium, CX, CY, OPP, Q};
use crate::stream_collide::Geometry;

/// A particle as the fluid sees it, lattice units (lengths in h from the lower-left corner
/// of the domain, velocities in c).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Disk {
    /// Centre x.
    pub x: f64,
    /// Centre y.
    pub y: f64,
    /// Velocity x.
    pub vx: f64,
    /// Velocity y.
    pub vy: f64,
    /// Angular velocity (rad per time step), counter-clockwise.
    pub omega: f64,
    /// Hydraulic radius `R_h`.
    pub radius: f64,
}

/// One (cell, particle) pair of the map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cover {
    /// Node index `y · nx + x`.
    pub node: usize,
    /// Particle index.
    pub particle: usize,
    /// Solid fraction of the cell due to this particle.
    pub eps: f64,
    /// Position of the cell centre relative to the particle centre (unwrapped across
    /// periodic sides), x.
    pub rx: f64,
    /// Same, y.
    pub ry: f64,
}

/// The cells covered by particles, in increasing node order (row-major), so that the
/// covers of one lattice row are one contiguous range.
#[derive(Debug, Clone, Default)]
pub struct ParticleMap {
    /// All pairs, sorted by node then particle.
    pub covers: Vec<Cover>,
    /// `row_start[y]..row_start[y + 1]` are the covers of row `y` (`ny + 1` entries).
    pub row_start: Vec<usize>,
}

/// Noble–Torczynski weight `B(ε, τ)`.
#[inline]
pub fn weight(eps: f64, tau: f64) -> f64 {
    eps * (tau - 0.5) / ((1.0 - eps) + (tau - 0.5))
}

impl ParticleMap {
    /// Maps `disks` onto the lattice with the given solid-fraction method. Static solid
    /// nodes are skipped; periodic sides wrap.
    pub fn new(geo: &Geometry, disks: &[Disk], method: SolidFraction) -> Self {
        let (nx, ny) = (geo.nx as isize, geo.ny as isize);
        let per_disk: Vec<Vec<Cover>> = disks
            .par_iter()
            .enumerate()
            .map(|(p, d)| {
                let mut v = Vec::new();
                let (i0, i1) = (
                    (d.x - d.radius).floor() as isize,
                    (d.x + d.radius).ceil() as isize,
                );
                let (j0, j1) = (
                    (d.y - d.radius).floor() as isize,
                    (d.y + d.radius).ceil() as isize,
                );
                let exact = match method {
                    SolidFraction::Exact => disk_cells(
                        d.x, d.y, d.radius, i0 as i64, i1 as i64, j0 as i64, j1 as i64,
                    ),
                    SolidFraction::CellCentre => Vec::new(),
                };
                let width = (i1 - i0) as usize;
                for j in j0..j1 {
                    let jw = if geo.periodic_y() {
                        j.rem_euclid(ny)
                    } else {
                        j
                    };
                    if jw < 0 || jw >= ny {
                        continue;
                    }
                    for i in i0..i1 {
                        let iw = if geo.periodic_x() {
                            i.rem_euclid(nx)
                        } else {
                            i
                        };
                        if iw < 0 || iw >= nx {
                            continue;
                        }
                        let node = (jw * nx + iw) as usize;
                        if geo.solid[node] {
                            continue;
                        }
                        let (rx, ry) = (i as f64 + 0.5 - d.x, j as f64 + 0.5 - d.y);
                        let eps = match method {
                            SolidFraction::Exact => {
                                exact[(j - j0) as usize * width + (i - i0) as usize]
                            }
                            SolidFraction::CellCentre => (rx.hypot(ry) <= d.radius) as u8 as f64,
                        };
                        if eps > 0.0 {
                            v.push(Cover {
                                node,
                                particle: p,
                                eps,
                                rx,
                                ry,
                            });
                        }
                    }
                }
                v
            })
            .collect();
        // Counting sort by row, then a small sort within each row (in parallel).
        let width = geo.nx;
        let mut row_start = vec![0usize; geo.ny + 1];
        for c in per_disk.iter().flatten() {
            row_start[c.node / width + 1] += 1;
        }
        for y in 0..geo.ny {
            row_start[y + 1] += row_start[y];
        }
        let mut fill = row_start.clone();
        let total = row_start[geo.ny];
        let mut covers = vec![
            Cover {
                node: 0,
                particle: 0,
                eps: 0.0,
                rx: 0.0,
                ry: 0.0
            };
            total
        ];
        for c in per_disk.into_iter().flatten() {
            let y = c.node / width;
            covers[fill[y]] = c;
            fill[y] += 1;
        }
        let mut rows = Vec::with_capacity(geo.ny);
        let mut rest = &mut covers[..];
        for y in 0..geo.ny {
            let (head, tail) = rest.split_at_mut(row_start[y + 1] - row_start[y]);
            rows.push(head);
            rest = tail;
        }
        rows.par_iter_mut().for_each(|r| {
            r.sort_unstable_by_key(|c| (c.node, c.particle));
            // Several disks overlapping one cell: scale their fractions to sum ≤ 1.
            for cell in r.chunk_by_mut(|a, b| a.node == b.node) {
                let total: f64 = cell.iter().map(|c| c.eps).sum();
                if total > 1.0 {
                    cell.iter_mut().for_each(|c| c.eps /= total);
                }
            }
        });
        ParticleMap { covers, row_start }
    }

    /// Total solid fraction per node (row-major), for output.
    pub fn solid_fraction(&self, n_nodes: usize) -> Vec<f64> {
        let mut phi = vec![0.0; n_nodes];
        for c in &self.covers {
            phi[c.node] += c.eps;
        }
        phi
    }
}

/// The partially saturated collision of one covered cell.
///
/// `f` holds the pre-collision (streamed) populations and receives the post-collision
/// ones; `covers` are the cell's (cell, particle) pairs and `forces[k]` receives the force
/// `[fx, fy]` on the particle of `covers[k]` and its torque about the particle centre.
#[inline]
pub fn collide_cell<C: Collide>(
    op: C,
    tau: f64,
    force: [f64; 2],
    f: &mut [f64; Q],
    covers: &[Cover],
    disks: &[Disk],
    forces: &mut [[f64; 3]],
) {
    let pre = *f;
    let total_b: f64 = covers.iter().map(|c| weight(c.eps, tau)).sum();
    // A fully covered cell (B = 1, the majority inside a disk) has no fluid collision
    // term: only the fluid velocity of the solid term is needed.
    let (ux, uy) = if total_b == 1.0 {
        let (rho, jx, jy) = crate::lattice::moments(&pre);
        ((jx + 0.5 * force[0]) / rho, (jy + 0.5 * force[1]) / rho)
    } else {
        op.collide(f, force[0], force[1])
    };
    let rho: f64 = pre.iter().sum();
    let feq_f = equilibrium(rho, ux, uy);
    let mut solid = [0.0; Q];
    for (c, out) in covers.iter().zip(forces.iter_mut()) {
        let d = &disks[c.particle];
        let bw = weight(c.eps, tau);
        let (usx, usy) = (d.vx - d.omega * c.ry, d.vy + d.omega * c.rx);
        let feq_s = equilibrium(rho, usx, usy);
        let (mut px, mut py) = (0.0, 0.0);
        for i in 0..Q {
            let omega_s = bw * (pre[OPP[i]] - pre[i] + feq_s[i] - feq_f[OPP[i]]);
            solid[i] += omega_s;
            px += omega_s * CX[i] as f64;
            py += omega_s * CY[i] as f64;
        }
        *out = [-px, -py, c.rx * -py - c.ry * -px];
    }
    if total_b == 1.0 {
        for i in 0..Q {
            f[i] = pre[i] + solid[i];
        }
    } else {
        for i in 0..Q {
            f[i] = pre[i] + (1.0 - total_b) * (f[i] - pre[i]) + solid[i];
        }
    }
}

/// Sums the per-cover forces into one `[fx, fy, torque]` per particle, in cover order
/// (deterministic for a given map).
pub fn sum_forces(map: &ParticleMap, cover_forces: &[[f64; 3]], out: &mut [[f64; 3]]) {
    out.iter_mut().for_each(|o| *o = [0.0; 3]);
    for (c, f) in map.covers.iter().zip(cover_forces) {
        let o = &mut out[c.particle];
        o[0] += f[0];
        o[1] += f[1];
        o[2] += f[2];
    }
}
