//! Stokes drag on a fixed disk in a square periodic array, the work–precision case of the
//! coupling: a body force density `g` on the fluid drives it through the array. It stands
//! for a mean pressure gradient `G = g`; the drag of Sangani & Acrivos is the whole force
//! on the cylinder, `F = G L²` (the disturbance drag `g (1 − c) L²` plus the buoyancy-like
//! force `G π R²` of the linear pressure), so `K = F / (μ U) = g L² / (μ U)` with `U` the
//! superficial velocity (the mean of `u_x` over the whole cell, solid included) is compared
//! with
//! Sangani & Acrivos (1982), Int. J. Multiphase Flow 8:193, doi:10.1016/0301-9322(82)90029-5,
//! square array: `4π / K = −½ ln c − 0.738 + c − 0.887 c² + 2.039 c³ + O(c⁴)`, c = π R²/L².

use std::time::Instant;

use protocol::scene::coupling::SolidFraction;

use crate::boundary::Edge;
use crate::fluid::Fluid;
use crate::geometry::Geometry;
use crate::psm::{Disk, ParticleMap};
use crate::stability::operator;

/// Sangani & Acrivos' dimensionless drag `K = F/(μU)` of a square array at solid fraction `c`.
pub fn sangani_acrivos(c: f64) -> f64 {
    4.0 * std::f64::consts::PI / (-0.5 * c.ln() - 0.738 + c - 0.887 * c * c + 2.039 * c * c * c)
}

/// One run of the study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DragResult {
    /// Grain radius in lattice spacings.
    pub r_over_h: f64,
    /// Cell side in nodes.
    pub cells: usize,
    /// Measured `K`.
    pub k_measured: f64,
    /// Reference `K` at the grain's solid fraction `π R²/L²` (L rounded to whole nodes).
    pub k_reference: f64,
    /// Steps to the steady criterion.
    pub steps: u64,
    /// Wall time (s).
    pub wall_s: f64,
}

/// Runs the array with grain radius `r_over_h` (lattice units) at solid fraction `c`, the
/// fluid seeing the hydraulic radius `k R`, with the given solid-fraction method, MRT at τ,
/// until the superficial velocity changes by less than `tol` (relative) per 500 steps.
pub fn run(r_over_h: f64, c: f64, k: f64, method: SolidFraction, tau: f64, tol: f64) -> DragResult {
    let l = (std::f64::consts::PI * r_over_h * r_over_h / c)
        .sqrt()
        .round() as usize;
    let p = Edge::Periodic;
    let geo = Geometry::open(l, l, p, p);
    let g = 1e-6 / (l as f64 / 50.0).powi(2);
    let mut fluid = Fluid::new(geo, operator(true, tau), [g, 0.0], [0.0, 0.0]);
    let centre = l as f64 / 2.0;
    let disks = [Disk {
        x: centre,
        y: centre,
        radius: k * r_over_h,
        ..Disk::default()
    }];
    let map = ParticleMap::new(&fluid.geo, &disks, method);
    let force = g * (l * l) as f64;
    let nu = (tau - 0.5) / 3.0;
    let superficial = |f: &Fluid| {
        let mut s = 0.0;
        for y in 0..l {
            for x in 0..l {
                s += f.node(x, y).ux;
            }
        }
        s / (l * l) as f64
    };
    let mut out = [[0.0; 3]];
    let t0 = Instant::now();
    let mut steps = 0u64;
    let mut last = f64::NAN;
    loop {
        for _ in 0..500 {
            fluid.step_with_particles(&map, &disks, &mut out);
        }
        steps += 500;
        let u = superficial(&fluid);
        if (u - last).abs() < tol * u.abs() || steps > 2_000_000 {
            last = u;
            break;
        }
        last = u;
    }
    // In the covered cells `u` is the fluid–solid mixture velocity; a fixed disk's is ≈ 0.
    DragResult {
        r_over_h,
        cells: l,
        k_measured: force / (nu * last),
        k_reference: sangani_acrivos(std::f64::consts::PI * r_over_h * r_over_h / (l * l) as f64),
        steps,
        wall_s: t0.elapsed().as_secs_f64(),
    }
}
