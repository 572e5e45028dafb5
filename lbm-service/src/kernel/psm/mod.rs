//! Fluid–particle coupling by the partially saturated (immersed moving boundary) method of
//! Noble & Torczynski (1998), Int. J. Mod. Phys. C 9:1189, doi:10.1142/S0129183198001084,
//! with MRT or BGK as the fluid operator (paper Sec. II C).
//!
//! A cell covered to the fraction ε by the disk of hydraulic radius `R_h = k R` collides as
//! `f_i* = f_i + (1 − ΣB) Ω_i^fluid + Σ_s B_s Ω_i^s`, with the weight
//! `B = ε (τ − ½) / ((1 − ε) + (τ − ½))` (or `B = ε`, [`Weighting`]) and the solid collision (superposition form)
//! `Ω_i^s = f_{−i} − f_i + f_i^eq(ρ, u_s) − f_{−i}^eq(ρ, u)`, `u_s = V + ω × (x − X)` the
//! local solid velocity and `u` the fluid velocity. The force on the particle is the
//! momentum the solid term takes from the fluid, `F = −Σ_cells B Σ_i Ω_i^s c_i`, and the
//! torque `T = Σ_cells (x − X) × F_cell`. The work is done inside the fused kernel's row
//! pass, in proportion to the covered cells: a plain row's runs of cells covered by one disk
//! (`map::Span`, the common case) are collided by `span` in place of the fluid update
//! (together with fluid gaps of up to `map::MAX_GAP` cells between them, which then pay
//! the solid-term arithmetic with B = 0), and the remaining covered cells — edge rows and
//! columns, rows next to static obstacles, cells covered by several disks — are recomputed
//! by [`collide_cell`] after the row has been updated as fluid, from their arriving
//! populations gathered before the row's update overwrote them in place.
//!
//! ε is the exact area fraction of the cell inside the disk (`coverage`), or, as the
//! cruder alternative for the work–precision study, 1 or 0 as the cell centre lies inside
//! or outside, computed at a centre at most `coupling.remap_tolerance_cells` from the
//! current one (`map`). Several disks may cover a cell; their ε are scaled down together if
//! they sum above 1.

mod footprint;
mod map;
mod span;

pub use map::{Cover, ParticleMap, Span, MAX_GAP, MAX_RUN_SPANS};
pub use span::{clusters, collide_spans, prefetch_eps};

use crate::kernel::collision::Collide;
use crate::kernel::lattice::{equilibrium, CX, CY, OPP, Q};

/// A particle as the fluid sees it, lattice units (lengths in h from the lower-left corner
/// of the domain, velocities in c).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Disk {
    /// Centre x.
    pub x: f64,
    /// Centre y.
    pub y: f64,
    /// Velocity x.
    pub vx: f64,
    /// Velocity y.
    pub vy: f64,
    /// Angular velocity (rad per time step), counter-clockwise.
    pub omega: f64,
    /// Hydraulic radius `R_h`.
    pub radius: f64,
}

/// A cache hint for the line holding (the start of) `value` (nothing off x86-64).
#[inline(always)]
fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint that neither faults nor changes memory; the pointer
    // comes from a live reference.
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>((value as *const T).cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}

/// Cache hints for every line of `values`, as a plain stride loop (`step_by` compiled to
/// a call of `nth` per hint, which showed in the kernel's profile).
#[inline(always)]
fn prefetch_all(values: &[f64]) {
    let mut k = 0;
    while k < values.len() {
        prefetch(&values[k]);
        k += 8;
    }
}

/// How a covered cell's solid fraction ε becomes the weight `B` of its solid collision.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Weighting {
    /// `B = ε (τ − ½) / ((1 − ε) + (τ − ½))`, Noble & Torczynski (1998): the solid
    /// term's share falls below ε as τ → ½ (B → 0 for ε < 1), so that a partly covered
    /// cell's bounce-back does not dominate the weak viscous relaxation.
    #[default]
    NobleTorczynski,
    /// `B = ε`, independent of τ, the linear weighting that the partially saturated
    /// literature compares with Noble & Torczynski's: a partly covered cell stays as solid
    /// as its fraction at any τ.
    Fraction,
}

/// The weight `B(ε)` of one step's relaxation time, as `B = ε t / (a (1 − ε) + t)`:
/// `a = 1`, `t = τ − ½` for [`Weighting::NobleTorczynski`] (bit for bit its formula), `a =
/// 0`, `t = 1` for [`Weighting::Fraction`], so the kernels evaluate one expression with no
/// branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weight {
    a: f64,
    t: f64,
}

impl Weight {
    /// The weight of `rule` at relaxation time `tau`.
    pub fn new(rule: Weighting, tau: f64) -> Self {
        match rule {
            Weighting::NobleTorczynski => Weight {
                a: 1.0,
                t: tau - 0.5,
            },
            Weighting::Fraction => Weight { a: 0.0, t: 1.0 },
        }
    }

    /// `B(ε)`.
    #[inline]
    pub fn of(self, eps: f64) -> f64 {
        eps * self.t / (self.a * (1.0 - eps) + self.t)
    }
}

/// The partially saturated collision of one covered cell.
///
/// `f` holds the pre-collision (streamed) populations and receives the post-collision
/// ones; `covers` are the cell's (cell, particle) pairs and `forces[k]` receives the force
/// `[fx, fy]` on the particle of `covers[k]` and its torque about the particle centre.
#[inline]
pub fn collide_cell<C: Collide>(
    op: C,
    weight: Weight,
    force: [f64; 2],
    f: &mut [f64; Q],
    covers: &[Cover],
    disks: &[Disk],
    forces: &mut [[f64; 3]],
) {
    let pre = *f;
    let total_b: f64 = covers.iter().map(|c| weight.of(c.eps)).sum();
    // A fully covered cell (B = 1, the majority inside a disk) has no fluid collision
    // term: only the fluid velocity of the solid term is needed.
    let (ux, uy) = if total_b == 1.0 {
        let (rho, jx, jy) = crate::kernel::lattice::moments(&pre);
        ((jx + 0.5 * force[0]) / rho, (jy + 0.5 * force[1]) / rho)
    } else {
        op.collide(f, force[0], force[1])
    };
    let rho: f64 = pre.iter().sum();
    let feq_f = equilibrium(rho, ux, uy);
    let mut solid = [0.0; Q];
    for (c, out) in covers.iter().zip(forces.iter_mut()) {
        let d = &disks[c.particle];
        let bw = weight.of(c.eps);
        let [rx, ry] = c.arm(d);
        let (usx, usy) = (d.vx - d.omega * ry, d.vy + d.omega * rx);
        let feq_s = equilibrium(rho, usx, usy);
        let (mut px, mut py) = (0.0, 0.0);
        for i in 0..Q {
            let omega_s = bw * (pre[OPP[i]] - pre[i] + feq_s[i] - feq_f[OPP[i]]);
            solid[i] += omega_s;
            px += omega_s * CX[i] as f64;
            py += omega_s * CY[i] as f64;
        }
        *out = [-px, -py, rx * -py - ry * -px];
    }
    if total_b == 1.0 {
        for i in 0..Q {
            f[i] = pre[i] + solid[i];
        }
    } else {
        // B f + (1 − B) f^fluid, exact at B = 0 (the `span` runs blend the same way).
        for i in 0..Q {
            f[i] = total_b * pre[i] + (1.0 - total_b) * f[i] + solid[i];
        }
    }
}

/// Sums the per-span and per-cover forces into one `[fx, fy, torque]` per particle, spans
/// first, each in map order (deterministic for a given map).
pub fn sum_forces(
    map: &ParticleMap,
    span_forces: &[[f64; 3]],
    cover_forces: &[[f64; 3]],
    out: &mut [[f64; 3]],
) {
    out.iter_mut().for_each(|o| *o = [0.0; 3]);
    let mut add = |p: usize, f: &[f64; 3]| {
        let o = &mut out[p];
        o[0] += f[0];
        o[1] += f[1];
        o[2] += f[2];
    };
    let rows = map.span_start().len().saturating_sub(1);
    for y in 0..rows {
        let forces = &span_forces[map.span_start()[y]..map.span_start()[y + 1]];
        for (s, f) in map.spans(y).iter().zip(forces) {
            add(s.particle, f);
        }
    }
    for y in 0..rows {
        let forces = &cover_forces[map.cover_start()[y]..map.cover_start()[y + 1]];
        for (c, f) in map.covers(y).iter().zip(forces) {
            add(c.particle, f);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one expression of [`Weight::of`] is Noble & Torczynski's formula bit for bit
    /// (the kernels' results must not move with the refactoring), and `ε` itself for the
    /// linear rule; both are 0 and 1 at the ends.
    #[test]
    fn weights_are_the_published_formulas() {
        for tau in [0.50375, 0.59375, 0.8, 1.0, 1.7] {
            let nt = Weight::new(Weighting::NobleTorczynski, tau);
            let linear = Weight::new(Weighting::Fraction, tau);
            for k in 0..=64 {
                let eps = k as f64 / 64.0;
                let published = eps * (tau - 0.5) / ((1.0 - eps) + (tau - 0.5));
                assert_eq!(
                    nt.of(eps).to_bits(),
                    published.to_bits(),
                    "τ {tau}, ε {eps}"
                );
                assert_eq!(linear.of(eps), eps);
            }
            assert_eq!((nt.of(0.0), nt.of(1.0)), (0.0, 1.0));
        }
        // Set I's τ: the partly covered cell is nearly fluid under Noble–Torczynski.
        let b = Weight::new(Weighting::NobleTorczynski, 0.50375).of(0.5);
        assert!((b - 0.00373).abs() < 1e-5, "{b}");
    }
}
