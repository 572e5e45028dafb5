//! Inlet nodes of a periodic domain: a row segment of nodes whose fluid leaves upwards
//! into the row above at a prescribed mean velocity `U`, the injection aperture of the
//! paper's closure (Ngoma et al. 2018, Sec. III A), where no side of the lattice is there
//! to carry a Zou–He condition.
//!
//! After every step, the stored (post-collision) populations of each inlet node are
//! replaced by an equilibrium at the node's own density `ρ` and a vertical velocity `v`,
//! `f_i = f_i^eq(ρ, (0, v))` (an equilibrium velocity boundary, e.g. Mohamad, *Lattice
//! Boltzmann Method*, Springer 2011, Sec. 5.3), with `v` chosen so that the next streaming
//! moves exactly `ρ U` across the node's top face:
//!
//! ```text
//! Σ_{c_iy = 1} f_i^eq(ρ, v) − D = ρ U,   Σ_{c_iy = 1} f_i^eq(ρ, v) = ρ (1 + 3 v + 3 v²) / 6,
//! ```
//!
//! `D` being the populations the node pulls down from the row above. An equilibrium at
//! `v = U` alone carries less, since the jet's nodes above are not at equilibrium
//! (docs/fluidization.md gives the measured shortfall). The density is kept, so mass is
//! conserved node by node.

use crate::kernel::geometry::Geometry;
use crate::kernel::lattice::{equilibrium, CX, CY, Q};
use crate::kernel::storage::Stored;
use crate::kernel::stream_collide::InPlace;

/// A set of nodes of one row injecting upwards at one mean velocity.
#[derive(Debug, Clone, PartialEq)]
pub struct InletNodes {
    /// The nodes `(x, y)`.
    pub nodes: Vec<(usize, usize)>,
    /// Mean vertical lattice velocity `U` through the nodes' top faces.
    pub u: f64,
}

/// The velocity `v` of the equilibrium whose upward populations, less `down`, carry
/// `ρ u`: the root of `3 v² + 3 v + 1 − 6 (ρ u + down)/ρ = 0` near `u`.
fn equilibrium_velocity(rho: f64, u: f64, down: f64) -> f64 {
    let c = 1.0 - 6.0 * (rho * u + down) / rho;
    (-3.0 + (9.0 - 12.0 * c).max(0.0).sqrt()) / 6.0
}

impl InletNodes {
    /// Sets the nodes' post-collision populations in `f`, see the module doc.
    pub fn impose<S: Stored>(&self, geo: &Geometry, f: &mut InPlace<S>) {
        for &(x, y) in &self.nodes {
            // A node a grain of the interpolated coupling covers is no fluid node now.
            if geo.solid[y * geo.nx + x] {
                continue;
            }
            let rho: f64 = (0..Q).map(|i| f.post(geo, x, y, i)).sum();
            let above = (y + 1) % geo.ny;
            let down: f64 = (0..Q)
                .filter(|&i| CY[i] == -1)
                .filter_map(|i| {
                    let sx = x as isize - CX[i] as isize;
                    let sx = usize::try_from(sx).ok().filter(|&sx| sx < geo.nx)?;
                    (!geo.solid[above * geo.nx + sx]).then(|| f.post(geo, sx, above, i))
                })
                .sum();
            let v = equilibrium_velocity(rho, self.u, down);
            let feq = equilibrium(rho, 0.0, v);
            for (i, value) in feq.iter().enumerate() {
                f.set(geo, x, y, i, S::store(*value, i));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::boundary::Edge;

    #[test]
    fn keeps_the_density_and_moves_exactly_rho_u_across_the_top_face() {
        let (nx, ny) = (6, 4);
        let geo = Geometry::open(nx, ny, Edge::Periodic, Edge::Periodic);
        let before: Vec<f64> = (0..nx * ny * Q)
            .map(|k| 0.1 + 0.013 * (k % 11) as f64)
            .collect();
        let mut lattice = InPlace::new(&geo, |x, y, i| before[geo.idx(x, y, i)]);
        let inlet = InletNodes {
            nodes: vec![(2, 3), (3, 3)],
            u: 0.02,
        };
        inlet.impose(&geo, &mut lattice);
        let f = lattice.canonical(&geo);
        for &(x, y) in &inlet.nodes {
            let rho0: f64 = (0..Q).map(|i| before[geo.idx(x, y, i)]).sum();
            let rho: f64 = (0..Q).map(|i| f[geo.idx(x, y, i)]).sum();
            assert!((rho - rho0).abs() < 1e-14);
            // Up: this node's populations with c_y = 1; down: those it pulls from row 0.
            let up: f64 = (0..Q)
                .filter(|&i| CY[i] == 1)
                .map(|i| f[geo.idx(x, y, i)])
                .sum();
            let down: f64 = (0..Q)
                .filter(|&i| CY[i] == -1)
                .map(|i| f[geo.idx((x as i32 - CX[i]) as usize, 0, i)])
                .sum();
            assert!((up - down - rho * 0.02).abs() < 1e-14, "flux {}", up - down);
        }
        for i in 0..Q {
            assert_eq!(f[geo.idx(0, 0, i)], before[geo.idx(0, 0, i)]);
        }
    }

    #[test]
    fn fluid_at_rest_stays_at_rest() {
        assert!(equilibrium_velocity(1.0, 0.0, 1.0 / 6.0).abs() < 1e-15);
    }
}
