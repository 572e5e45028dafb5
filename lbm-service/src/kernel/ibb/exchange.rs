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

use crate::kernel::boundary::bouzidi;
use crate::kernel::fluid::Fluid;
use crate::kernel::geometry::Link;
use crate::kernel::lattice::{CX, CY, OPP, Q};
use crate::kernel::psm::Disk;

/// Adds the exchange of every grain link of `fluid.geo.walls` (`owners[k][i]`, the grain
/// link `i` of table node `k` leads into) to `out`, from the current post-collision
/// populations, as the kernel's next step will apply the rule; returns the mass the links
/// create, `Σ (f_i − f*_o)`, and the Galilean correction `Σ u_w (f*_o − f_i)`.
pub(super) fn link_forces(
    fluid: &Fluid,
    owners: &[[u32; Q]],
    disks: &[Disk],
    out: &mut [[f64; 3]],
) -> (f64, [f64; 2]) {
    let geo = &fluid.geo;
    let walls = &geo.walls;
    let (mut mass, mut correction) = (0.0, [0.0; 2]);
    for (k, owner) in owners.iter().enumerate() {
        if owner.iter().all(|&g| g == u32::MAX) {
            continue;
        }
        let (x, y) = walls.node(k);
        let post: [f64; Q] = std::array::from_fn(|j| fluid.population(x, y, j));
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
            let load = &mut out[g as usize];
            load[0] += fx;
            load[1] += fy;
            load[2] += rx * fy - ry * fx;
            mass += back - toward;
            correction[0] += uw[0] * (toward - back);
            correction[1] += uw[1] * (toward - back);
        }
    }
    (mass, correction)
}
