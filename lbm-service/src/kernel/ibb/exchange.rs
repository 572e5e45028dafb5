//! The force and torque on each grain by momentum exchange along its links, in the
//! Galilean-invariant form of Wen, Zhang, Chen & Fang 2014 ("Galilean invariant fluid–solid
//! interfacial dynamics in lattice Boltzmann simulations", J. Comput. Phys. 266, 161,
//! doi:10.1016/j.jcp.2014.02.018, their Eq. 15):
//!
//! ```text
//! F = Σ_links [(c_o − u_w) f*_o(x) − (c_i − u_w) f_i(x, t+1)]
//!   = Σ_links [c_o (f*_o + f_i) − u_w (f*_o − f_i)]
//! ```
//!
//! over the links `i` of fluid nodes `x` that lead into the grain (`o = −i` leaves `x`
//! towards it, `f_i` is what `boundary::bouzidi` returns), `u_w` the wall velocity where
//! the link meets the wall. The first term is the momentum the fluid loses (Ladd's
//! exchange); the second counts the mass the interpolated rule creates on the link at the
//! wall's velocity, which makes the force the same in every frame (a grain moving with a
//! uniform flow takes none). The torque is taken about the grain's centre from the point
//! where the link meets the wall.

use rayon::prelude::*;

use crate::kernel::boundary::bouzidi;
use crate::kernel::fluid::Fluid;
use crate::kernel::geometry::Link;
use crate::kernel::lattice::{CX, CY, OPP, Q};
use crate::kernel::psm::Disk;

/// Table rows per parallel task: enough to amortise a task, few enough to balance them.
const ROWS_PER_TASK: usize = 1024;

/// One task's sums: per grain met, in the order first met, its force and torque; the
/// mass the links create and its Galilean correction.
#[derive(Default)]
struct Part {
    grains: Vec<(u32, [f64; 3])>,
    mass: f64,
    correction: [f64; 2],
}

/// Adds the exchange of every grain link of `fluid.geo.walls` (`owners[k][i]`, the grain
/// link `i` of table node `k` leads into) to `out`, from the current post-collision
/// populations, as the kernel's next step will apply the rule; returns the mass the links
/// create, `Σ (f_i − f*_o)`, and the Galilean correction `Σ u_w (f*_o − f_i)`. Each task
/// of [`ROWS_PER_TASK`] table rows sums its links in table order, per grain; the tasks'
/// sums are then added in table order, so the result does not depend on the number of
/// threads.
pub(super) fn link_forces(
    fluid: &Fluid,
    owners: &[[u32; Q]],
    disks: &[Disk],
    out: &mut [[f64; 3]],
) -> (f64, [f64; 2]) {
    let parts: Vec<Part> = owners
        .par_chunks(ROWS_PER_TASK)
        .enumerate()
        // Each grain's entry in the task's `part.grains`, `u32::MAX` before its first link:
        // one array per rayon job, reset after each task.
        .map_init(
            || vec![u32::MAX; disks.len()],
            |slot, (chunk, rows)| {
                let mut part = Part::default();
                for (r, owner) in rows.iter().enumerate() {
                    let k = chunk * ROWS_PER_TASK + r;
                    row_links(fluid, k, owner, disks, |g, load, mass, correction| {
                        let s = &mut slot[g as usize];
                        if *s == u32::MAX {
                            *s = part.grains.len() as u32;
                            part.grains.push((g, [0.0; 3]));
                        }
                        let sum = &mut part.grains[*s as usize].1;
                        sum[0] += load[0];
                        sum[1] += load[1];
                        sum[2] += load[2];
                        part.mass += mass;
                        part.correction[0] += correction[0];
                        part.correction[1] += correction[1];
                    });
                }
                for &(g, _) in &part.grains {
                    slot[g as usize] = u32::MAX;
                }
                part
            },
        )
        .collect();
    let (mut mass, mut correction) = (0.0, [0.0; 2]);
    for p in &parts {
        for (g, load) in &p.grains {
            let sum = &mut out[*g as usize];
            sum[0] += load[0];
            sum[1] += load[1];
            sum[2] += load[2];
        }
        mass += p.mass;
        correction[0] += p.correction[0];
        correction[1] += p.correction[1];
    }
    (mass, correction)
}

/// Gives `add` the contribution of each of table node `k`'s grain links (`owner`), in
/// link order: the grain, its force and torque, the mass the link creates and its
/// Galilean correction.
fn row_links(
    fluid: &Fluid,
    k: usize,
    owner: &[u32; Q],
    disks: &[Disk],
    mut add: impl FnMut(u32, [f64; 3], f64, [f64; 2]),
) {
    if owner.iter().all(|&g| g == u32::MAX) {
        return;
    }
    let geo = &fluid.geo;
    let walls = &geo.walls;
    let (x, y) = walls.node(k);
    let post = fluid.populations(x, y);
    let rho = bouzidi::density(|j| post[j]);
    for i in 1..Q {
        let g = owner[i];
        let Some(q) = walls.q(k)[i].filter(|_| g != u32::MAX) else {
            continue;
        };
        let o = OPP[i];
        let toward = post[o];
        let behind = match geo.link(x, y, o) {
            Link::Node(sx, sy) => Some(fluid.population(sx, sy, o)),
            _ => None,
        };
        let back = bouzidi::returning(q, toward, behind, post[i], walls.wall_term(k, i, rho));
        let uw = walls.wall_velocity(k, i);
        let c = [CX[o] as f64, CY[o] as f64];
        let fx = (c[0] - uw[0]) * toward - (-c[0] - uw[0]) * back;
        let fy = (c[1] - uw[1]) * toward - (-c[1] - uw[1]) * back;
        let d = &disks[g as usize];
        let [rx, ry] = super::arm(geo, d, x, y);
        let (rx, ry) = (rx + q * c[0], ry + q * c[1]);
        add(
            g,
            [fx, fy, rx * fy - ry * fx],
            back - toward,
            [uw[0] * (toward - back), uw[1] * (toward - back)],
        );
    }
}
