//! Stokes drag on a fixed disk in a square periodic array, the work–precision case of the
//! coupling: a body force density `g` on the fluid drives it through the array. It stands
//! for a mean pressure gradient `G = g`; the drag of Sangani & Acrivos is the whole force
//! on the cylinder, `F = G L²` (the disturbance drag `g (1 − c) L²` plus the buoyancy-like
//! force `G π R²` of the linear pressure), so `K = F / (μ U) = g L² / (μ U)` with `U` the
//! superficial velocity (the mean of `u_x` over the whole cell, solid included) is compared
//! with the square-array values of
//! Sangani & Acrivos (1982), Int. J. Multiphase Flow 8:193, doi:10.1016/0301-9322(82)90029-5,
//! tabulated from c = 0.05 to 0.75 (`reference/sangani_acrivos1982_square_array.csv`).
//!
//! The disk's radius is adjusted so that a whole number of nodes per cell realises the
//! tabulated solid fraction exactly, and the body force is set for a Reynolds number
//! `U L / ν` of 0.01 at every τ and fraction, so that the case stays Stokes flow however
//! close to ½ the relaxation time is.

use std::f64::consts::PI;
use std::time::Instant;

use crate::kernel::coverage::SolidFraction;

use crate::kernel::boundary::Edge;
use crate::kernel::fluid::Fluid;
use crate::kernel::geometry::Geometry;
use crate::kernel::ibb::GrainWalls;
use crate::kernel::psm::{Disk, ParticleMap};
use crate::stability::operator;

/// The published table, `solid_fraction,k` rows under `#` comment lines.
const SQUARE_ARRAY: &str = include_str!("../../reference/sangani_acrivos1982_square_array.csv");

/// Reynolds number `U L / ν` the body force is chosen for (Stokes flow).
const REYNOLDS: f64 = 0.01;

/// The tabulated `(c, K)` pairs of Sangani & Acrivos' square array, by increasing c.
pub fn square_array_table() -> Vec<(f64, f64)> {
    SQUARE_ARRAY
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .skip(1)
        .filter_map(|l| {
            let (c, k) = l.split_once(',')?;
            Some((c.trim().parse().ok()?, k.trim().parse().ok()?))
        })
        .collect()
}

/// `K` at a tabulated solid fraction `c`, or `None` if `c` is not one of the table's.
pub fn reference_k(c: f64) -> Option<f64> {
    square_array_table()
        .into_iter()
        .find(|(tc, _)| (tc - c).abs() < 1e-9)
        .map(|(_, k)| k)
}

/// How the disk of the array meets the fluid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ArrayCoupling {
    /// Partially saturated cells with this solid-fraction method (`psm`).
    Psm(SolidFraction),
    /// Interpolated bounce-back on the exact circle (`ibb`, the disk held still).
    Bouzidi,
}

impl ArrayCoupling {
    /// The name the study's tables print: the solid-fraction method, or `Bouzidi`.
    pub fn name(&self) -> String {
        match self {
            ArrayCoupling::Psm(m) => format!("{m:?}"),
            ArrayCoupling::Bouzidi => "Bouzidi".to_string(),
        }
    }
}

/// One run of the study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DragResult {
    /// Radius of the disk the fluid sees, in lattice spacings, as realised.
    pub radius_h: f64,
    /// Cell side in nodes.
    pub cells: usize,
    /// Solid fraction the lattice realises, `Σ ε / L²` over the cell's nodes (the solid
    /// nodes over `L²` for the interpolated coupling, whose walls lie on the exact circle).
    pub covered_fraction: f64,
    /// Measured `K`.
    pub k_measured: f64,
    /// Sangani & Acrivos' `K` at the array's solid fraction `π R²/L²`.
    pub k_reference: f64,
    /// Measured Reynolds number `U L / ν`.
    pub reynolds: f64,
    /// Steps run.
    pub steps: u64,
    /// Whether the steady criterion was met before the step limit (100 viscous times of
    /// the cell's longest mode, `L² / (4π² ν)`).
    pub converged: bool,
    /// Wall time (s).
    pub wall_s: f64,
}

/// Runs the array at the tabulated solid fraction `c` with a disk of about `radius`
/// lattice spacings (adjusted to `L √(c/π)` with `L` the nearest whole cell side), the
/// given solid-fraction method, MRT at τ, until the superficial velocity changes by less
/// than `tol` (relative) per 500 steps.
pub fn run(
    radius: f64,
    c: f64,
    method: SolidFraction,
    tau: f64,
    tol: f64,
) -> Result<DragResult, String> {
    run_with(radius, c, ArrayCoupling::Psm(method), tau, None, tol)
}

/// [`run`] with either coupling, and MRT's energy-flux rate `s_q` if given (the scene's
/// default, `scene::fluid::default_s_q`, otherwise).
pub fn run_with(
    radius: f64,
    c: f64,
    coupling: ArrayCoupling,
    tau: f64,
    s_q: Option<f64>,
    tol: f64,
) -> Result<DragResult, String> {
    let k_reference = reference_k(c).ok_or_else(|| {
        let listed: Vec<String> = square_array_table()
            .iter()
            .map(|(c, _)| c.to_string())
            .collect();
        format!(
            "solid fraction {c} is not tabulated by Sangani & Acrivos (1982); pick one of {}",
            listed.join(", ")
        )
    })?;
    let l = (PI * radius * radius / c).sqrt().round().max(3.0) as usize;
    let radius_h = l as f64 * (c / PI).sqrt();
    let p = Edge::Periodic;
    let geo = Geometry::open(l, l, p, p);
    let nu = (tau - 0.5) / 3.0;
    let lf = l as f64;
    // U = g L² / (ν K) for unit density, so g sets U L / ν = REYNOLDS.
    let g = REYNOLDS * nu * nu * k_reference / (lf * lf * lf);
    let mut fluid = Fluid::new(
        geo,
        match s_q {
            None => operator(true, tau),
            Some(s_q) => crate::kernel::fluid::Operator::Mrt(crate::kernel::collision::Mrt::new(
                scene::fluid::DEFAULT_S_E,
                scene::fluid::DEFAULT_S_EPS,
                s_q,
                1.0 / tau,
            )),
        },
        [g, 0.0],
        [0.0, 0.0],
    );
    let centre = lf / 2.0;
    let disks = [Disk {
        x: centre,
        y: centre,
        radius: radius_h,
        ..Disk::default()
    }];
    let (map, mut walls) = match coupling {
        ArrayCoupling::Psm(method) => (ParticleMap::new(&fluid.geo, &disks, method), None),
        ArrayCoupling::Bouzidi => {
            let mut walls = GrainWalls::new(&fluid.geo, 1);
            walls.update(&mut fluid, &disks);
            (ParticleMap::default(), Some(walls))
        }
    };
    let covered_fraction = match walls {
        None => map.cells(l).map(|(_, _, eps)| eps).sum::<f64>() / (lf * lf),
        Some(_) => fluid.geo.solid.iter().filter(|&&s| s).count() as f64 / (lf * lf),
    };
    let superficial = |f: &Fluid| {
        let mut s = 0.0;
        for y in 0..l {
            for x in 0..l {
                s += f.node(x, y).ux;
            }
        }
        s / (lf * lf)
    };
    let max_steps = (100.0 * lf * lf / (4.0 * PI * PI * nu)).max(20_000.0) as u64;
    let mut out = [[0.0; 3]];
    let t0 = Instant::now();
    let mut steps = 0u64;
    let mut last = f64::NAN;
    let converged = loop {
        for _ in 0..500 {
            match walls.as_mut() {
                None => {
                    fluid.step_with_particles(&map, &disks, &mut out);
                }
                Some(w) => {
                    w.update(&mut fluid, &disks);
                    fluid.step();
                }
            }
        }
        steps += 500;
        let u = superficial(&fluid);
        let settled = (u - last).abs() < tol * u.abs();
        last = u;
        if settled {
            break true;
        }
        if steps >= max_steps || !u.is_finite() {
            break false;
        }
    };
    // In the covered cells `u` is the fluid–solid mixture velocity; a fixed disk's is ≈ 0.
    Ok(DragResult {
        radius_h,
        cells: l,
        covered_fraction,
        k_measured: g * lf * lf / (nu * last),
        k_reference,
        reynolds: last * lf / nu,
        steps,
        converged,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sangani & Acrivos' dilute series for the square array, valid as `c → 0`.
    fn dilute_series(c: f64) -> f64 {
        4.0 * PI / (-0.5 * c.ln() - 0.738 + c - 0.887 * c * c + 2.039 * c * c * c)
    }

    #[test]
    fn table_is_read_whole_and_agrees_with_the_dilute_series() {
        let t = square_array_table();
        assert_eq!(t.len(), 9);
        assert!(t.windows(2).all(|w| w[0].0 < w[1].0 && w[0].1 < w[1].1));
        // An independent check of the transcription: where the series holds, the two agree.
        for c in [0.05, 0.1] {
            let k = reference_k(c).unwrap();
            assert!((dilute_series(c) / k - 1.0).abs() < 1e-3, "c = {c}");
        }
    }

    #[test]
    fn an_untabulated_fraction_is_refused_with_the_tabulated_ones() {
        let e = run(5.0, 0.15, SolidFraction::Exact, 1.0, 1e-6).unwrap_err();
        assert!(e.contains("0.15") && e.contains("0.05, 0.1, 0.2"), "{e}");
    }
}
