//! Stability study of the lid-driven cavity: for each collision operator, lattice lid
//! velocity and relaxation time, run a fixed number of lid transits and record whether and
//! when the guards declare divergence.

use crate::guard;
use crate::kernel::boundary::Edge;
use crate::kernel::collision::{Bgk, Mrt};
use crate::kernel::fluid::{Fluid, Operator};
use crate::kernel::geometry::Geometry;
use crate::kernel::storage::Precision;

/// Largest cell Reynolds number `u/ν` (lattice units) at which the 65² cavity of the
/// stability study stayed stable at every lid Mach number it tried (docs/stability.md,
/// where the cell Reynolds numbers of its runs are listed).
pub fn stable_cell_reynolds(mrt: bool) -> f64 {
    if mrt {
        52.0
    } else {
        15.0
    }
}

/// Where the speed of a [`cell_reynolds_warning`] comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpeedSource {
    /// The largest speed a boundary or an inlet prescribes.
    Prescribed,
    /// The largest speed of the initial flow (uniform, analytic or from a file).
    InitialField,
    /// The plane Poiseuille peak that the body force drives between the walls across it
    /// ([`poiseuille_peak`]).
    BodyForce,
}

impl SpeedSource {
    fn describe(self) -> &'static str {
        match self {
            SpeedSource::Prescribed => "the peak prescribed speed",
            SpeedSource::InitialField => "the initial flow's peak speed",
            SpeedSource::BodyForce => {
                "the body force's plane Poiseuille speed between the walls across it \
                 (g W² / 8ν, the unobstructed channel's peak: an estimate where obstacles \
                 change the flow)"
            }
        }
    }
}

/// The centreline speed of plane Poiseuille flow driven by the force density `g` between
/// two no-slip walls `width` apart, `u = g W² / (8 ρ ν)` (e.g. White, *Viscous Fluid Flow*,
/// 3rd ed., Eq. 3-42, with the pressure gradient replaced by the body force), in lattice
/// units with ρ = 1: the steady speed a force-driven channel reaches, and the largest one a
/// body force can drive there.
pub fn poiseuille_peak(g: f64, width: f64, nu: f64) -> f64 {
    g.abs() * width * width / (8.0 * nu)
}

/// A warning when a lattice speed `u` (from `source`) at lattice viscosity `nu` lies beyond
/// the cell Reynolds number the cavity study found stable for the collision, naming the
/// numbers and where they come from; `None` within it.
pub fn cell_reynolds_warning(mrt: bool, u: f64, nu: f64, source: SpeedSource) -> Option<String> {
    let re_cell = u / nu;
    let limit = stable_cell_reynolds(mrt);
    (re_cell > limit).then(|| {
        format!(
            "{} gives a cell Reynolds number u/ν = {re_cell:.0} \
             (lattice units, τ = {:.5}), beyond {limit:.0}, the largest at which the \
             lid-driven cavity stayed stable with {} (docs/stability.md); grain beds are \
             more forgiving, and the guards stop a run that diverges. The cell Reynolds \
             number is U h / ν whatever the lattice speed: to stay within it, refine \
             `fluid.spacing_m`{}",
            source.describe(),
            0.5 + 3.0 * nu,
            if mrt { "MRT" } else { "BGK" },
            if mrt {
                ""
            } else {
                ", or use `collision = \"mrt\"`"
            }
        )
    })
}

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
            scene::fluid::DEFAULT_S_E,
            scene::fluid::DEFAULT_S_EPS,
            scene::fluid::default_s_q(s),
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The warning sides with the cavity study's outcomes at τ = 0.50375 (docs/stability.md,
    /// "The cavity at this τ"): MRT ran at lid 0.05 and diverged at 0.1; BGK diverged at both.
    #[test]
    fn the_warning_follows_the_cavity_outcomes() {
        let nu = (0.50375 - 0.5) / 3.0;
        let lid = SpeedSource::Prescribed;
        assert!(cell_reynolds_warning(true, 0.05, nu, lid).is_none());
        let w = cell_reynolds_warning(true, 0.1, nu, lid).expect("MRT at lid 0.1 diverged");
        assert!(w.contains("u/ν = 80") && w.contains("spacing_m"), "{w}");
        let w = cell_reynolds_warning(false, 0.05, nu, lid).expect("BGK at lid 0.05 diverged");
        assert!(w.contains("collision = \"mrt\""), "{w}");
    }

    /// The Poiseuille estimate is the force-driven channel's steady centreline speed
    /// u = g N² / (8ν), which the channel test (`lbm-service/tests/channel.rs`) reaches to
    /// 2.4e-7 (relative L2), and the warning names its source.
    #[test]
    fn the_body_force_estimate_is_the_poiseuille_peak() {
        let nu = (0.8 - 0.5) / 3.0;
        let u = poiseuille_peak(-1e-6, 32.0, nu);
        assert!((u - 1e-6 * 1024.0 / (8.0 * nu)).abs() < 1e-18, "{u}");
        let w =
            cell_reynolds_warning(true, 60.0 * nu, nu, SpeedSource::BodyForce).expect("beyond 52");
        assert!(
            w.starts_with("the body force's plane Poiseuille speed"),
            "{w}"
        );
    }
}
