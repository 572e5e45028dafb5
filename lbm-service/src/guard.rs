//! Divergence guards: a scan of the fields for NaN, non-positive density and a Mach
//! number above the scene's limit. The run stops at the first violation with an error that
//! names the step, the node, the value, the limit and the scene key that controls it.

use crate::kernel::fluid::{Fluid, Operator};
use crate::kernel::lattice::CS2;

/// Global quantities of one scan, in lattice units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scan {
    /// Total mass `Σ ρ` over fluid nodes.
    pub mass: f64,
    /// Largest speed `|u|`.
    pub max_speed: f64,
}

/// Why the fluid was declared diverged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "the fluid diverged at step {step}: {quantity} = {value:.6e} at node ({x}, {y}) (limit {limit}); \
     `series.csv` and `summary.json` up to the last good check and the fields at the \
     divergence (`fluid_diverged.vti`) are kept; {fix}"
)]
pub struct Divergence {
    /// Step at which the violation was found.
    pub step: u64,
    /// Node column.
    pub x: usize,
    /// Node row.
    pub y: usize,
    /// `density`, `velocity` or `Mach number`.
    pub quantity: &'static str,
    /// The offending value.
    pub value: f64,
    /// The limit that was crossed.
    pub limit: f64,
    /// What to change in the scene.
    pub fix: String,
}

/// What to change in the scene after a divergence, for the scene's collision operator.
fn advice(op: &Operator) -> String {
    let tau = match op {
        Operator::Bgk(_) => "for τ near ½ use `fluid.collision = \"mrt\"` or a finer lattice",
        Operator::Mrt(_) => "for τ near ½ (MRT already) a finer lattice: τ − ½ = 3ν/(h c)",
    };
    format!(
        "lower the velocities, or raise `fluid.lattice_speed_m_s` (smaller lattice velocity), \
         or raise `fluid.guards.max_mach`; {tau}"
    )
}

/// Scans every fluid node; `max_mach` is `|u|/c_s`.
pub fn scan(fluid: &Fluid, step: u64, max_mach: f64) -> Result<Scan, Divergence> {
    let (nx, ny) = (fluid.geo.nx, fluid.geo.ny);
    let mut mass = 0.0;
    let mut max_speed: f64 = 0.0;
    for y in 0..ny {
        for x in 0..nx {
            if fluid.geo.solid[y * nx + x] {
                continue;
            }
            let s = fluid.node(x, y);
            let speed = s.ux.hypot(s.uy);
            let bad = |quantity, value, limit| Divergence {
                step,
                x,
                y,
                quantity,
                value,
                limit,
                fix: advice(&fluid.op),
            };
            if !s.rho.is_finite() || s.rho <= 0.0 {
                return Err(bad("density", s.rho, 0.0));
            }
            if !speed.is_finite() {
                return Err(bad("velocity", speed, f64::INFINITY));
            }
            let mach = speed / CS2.sqrt();
            if mach > max_mach {
                return Err(bad("Mach number", mach, max_mach));
            }
            mass += s.rho;
            max_speed = max_speed.max(speed);
        }
    }
    Ok(Scan { mass, max_speed })
}
