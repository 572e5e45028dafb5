//! Stability study of the lid-driven cavity: for each collision operator, lattice lid
//! velocity and relaxation time, run a fixed number of lid transits and record whether and
//! when the guards declare divergence.

use crate::boundary::Edge;
use crate::collision::{Bgk, Mrt};
use crate::fluid::{Fluid, Operator};
use crate::geometry::Geometry;
use crate::guard;
use crate::storage::Precision;

/// Result of one stability run.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// `"bgk"` or `"mrt"`.
    pub collision: &'static str,
    /// Nodes per side.
    pub n: usize,
    /// Lattice lid velocity.
    pub u_lid: f64,
    /// Relaxation time.
    pub tau: f64,
    /// Reynolds number `u N / ν`.
    pub re: f64,
    /// Steps run.
    pub steps: u64,
    /// Step at which a guard fired, if any.
    pub diverged_at: Option<u64>,
}

/// The operator of a trial: BGK, or MRT with the default rates.
pub fn operator(mrt: bool, tau: f64) -> Operator {
    let s = 1.0 / tau;
    if mrt {
        Operator::Mrt(Mrt::new(
            protocol::scene::fluid::DEFAULT_S_E,
            protocol::scene::fluid::DEFAULT_S_EPS,
            protocol::scene::fluid::default_s_q(s),
            s,
        ))
    } else {
        Operator::Bgk(Bgk::new(tau))
    }
}

/// Runs the cavity of `n²` nodes for `steps` steps, scanning every `check` steps with the
/// Mach guard at 1 (|u| = c_s, far beyond any prescribed velocity: only a blow-up fires it).
pub fn trial(mrt: bool, n: usize, u_lid: f64, tau: f64, steps: u64, check: u64) -> Trial {
    let mut fluid = cavity(n, n, operator(mrt, tau), u_lid, Precision::F64);
    let mut diverged_at = None;
    let mut done = 0;
    while done < steps {
        fluid.step();
        done += 1;
        if done % check == 0 || done == steps {
            if let Err(d) = guard::scan(&fluid, done, 1.0) {
                diverged_at = Some(d.step);
                break;
            }
        }
    }
    Trial {
        collision: if mrt { "mrt" } else { "bgk" },
        n,
        u_lid,
        tau,
        re: u_lid * n as f64 / ((tau - 0.5) / 3.0),
        steps: done,
        diverged_at,
    }
}

/// A lid-driven cavity of `nx × ny` nodes: three static walls and a lid moving at lattice
/// velocity `u_lid` in +x, fluid at rest, its populations stored in `precision`.
pub fn cavity(nx: usize, ny: usize, op: Operator, u_lid: f64, precision: Precision) -> Fluid {
    let geo = Geometry::new(
        nx,
        ny,
        vec![false; nx * ny],
        vec![Edge::Wall; ny],
        vec![Edge::Wall; ny],
        vec![Edge::Wall; nx],
        vec![Edge::Moving { ux: u_lid, uy: 0.0 }; nx],
    );
    Fluid::with_precision(geo, op, [0.0, 0.0], [0.0, 0.0], precision)
}
