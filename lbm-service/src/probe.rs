//! Line probes: bilinear interpolation of density and velocity between node centres.
//!
//! Node `(i, j)` has its centre at `((i + ½) h, (j + ½) h)`. A point between the outermost
//! node centres and the domain edge (within h/2 of a wall) takes the value of the nearest
//! centres along that axis (constant extrapolation), so wall values are not invented.

use crate::kernel::fluid::{Fluid, NodeState};

/// One sample of a line probe, in lattice units at lattice coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Position along x in units of h from the lower-left corner.
    pub x: f64,
    /// Position along y in units of h.
    pub y: f64,
    /// Interpolated state.
    pub state: NodeState,
}

/// Samples `points` equally spaced points from `a` to `b` (lattice coordinates, units of h).
pub fn sample_line(fluid: &Fluid, a: [f64; 2], b: [f64; 2], points: usize) -> Vec<Sample> {
    (0..points)
        .map(|k| {
            let t = if points > 1 {
                k as f64 / (points - 1) as f64
            } else {
                0.0
            };
            let x = a[0] + t * (b[0] - a[0]);
            let y = a[1] + t * (b[1] - a[1]);
            Sample {
                x,
                y,
                state: interpolate(fluid, x, y),
            }
        })
        .collect()
}

/// Bilinear interpolation at lattice coordinates `(x, y)` (units of h, corner origin).
pub fn interpolate(fluid: &Fluid, x: f64, y: f64) -> NodeState {
    let (nx, ny) = (fluid.geo.nx, fluid.geo.ny);
    let axis = |p: f64, n: usize| {
        let c = (p - 0.5).clamp(0.0, (n - 1) as f64);
        let i = (c.floor() as usize).min(n.saturating_sub(2));
        (i, c - i as f64)
    };
    let (i, tx) = axis(x, nx);
    let (j, ty) = axis(y, ny);
    let s = [
        fluid.node(i, j),
        fluid.node(i + 1, j),
        fluid.node(i, j + 1),
        fluid.node(i + 1, j + 1),
    ];
    let w = [
        (1.0 - tx) * (1.0 - ty),
        tx * (1.0 - ty),
        (1.0 - tx) * ty,
        tx * ty,
    ];
    let mix = |g: fn(&NodeState) -> f64| (0..4).map(|k| w[k] * g(&s[k])).sum::<f64>();
    NodeState {
        rho: mix(|s| s.rho),
        ux: mix(|s| s.ux),
        uy: mix(|s| s.uy),
    }
}
