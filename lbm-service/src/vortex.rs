//! The primary vortex of a lid-driven cavity: the minimum of the stream function
//! `ψ(x, y) = ∫₀^y u_x(x, y') dy'` (u = ∂ψ/∂y, ψ = 0 on the bottom wall), as tabulated by
//! Ghia, Ghia & Shin (1982), Table III. The integral runs by the midpoint rule from the
//! wall (ψ at node j = h (Σ_{k<j} u_k + u_j/2)); the minimum is refined to sub-node
//! accuracy by a parabola through the minimum node and its neighbours along each axis.

use crate::kernel::fluid::Fluid;

/// Location (lattice coordinates, units of h from the lower-left corner) and value
/// (lattice units, velocity × h) of the stream-function minimum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vortex {
    /// x of the centre.
    pub x: f64,
    /// y of the centre.
    pub y: f64,
    /// ψ at the centre.
    pub psi: f64,
}

/// Finds the stream-function minimum of the fluid.
pub fn primary_vortex(fluid: &Fluid) -> Vortex {
    let (nx, ny) = (fluid.geo.nx, fluid.geo.ny);
    let mut psi = vec![0.0; nx * ny];
    for x in 0..nx {
        let mut acc = 0.0;
        for y in 0..ny {
            let u = fluid.node(x, y).ux;
            psi[y * nx + x] = acc + 0.5 * u;
            acc += u;
        }
    }
    let (mut best, mut k) = (f64::INFINITY, 0);
    for (i, &p) in psi.iter().enumerate() {
        if p < best {
            best = p;
            k = i;
        }
    }
    let (i, j) = (k % nx, k / nx);
    // Vertex offset of the parabola through (−1, a), (0, b), (1, c).
    let refine = |a: f64, b: f64, c: f64| {
        let d = a - 2.0 * b + c;
        if d > 0.0 {
            (0.5 * (a - c) / d).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    };
    let dx = if i > 0 && i + 1 < nx {
        refine(psi[k - 1], best, psi[k + 1])
    } else {
        0.0
    };
    let dy = if j > 0 && j + 1 < ny {
        refine(psi[k - nx], best, psi[k + nx])
    } else {
        0.0
    };
    Vortex {
        x: i as f64 + 0.5 + dx,
        y: j as f64 + 0.5 + dy,
        psi: best,
    }
}
