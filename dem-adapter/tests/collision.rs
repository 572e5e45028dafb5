//! Validation: two-disk head-on collision (paper Eqs. 18, 21). The expected restitution
//! and force duration are computed here, independently of the code under test: from the
//! closed form of the damped linear oscillator for the unclipped law (restitution exactly
//! `e`, duration `π/ω`, `ω = ω₀√(1 − ζ²)`, `ζ = −ln e/√((ln e)² + π²)` from Eq. 21), and by
//! a fine RK4 integration of `m_eff δ̈ = −max(k_n δ + γ_n δ̇, 0)` for the clipped law (the
//! force ends when it would turn attractive; the disks then fly apart freely).
//! Tolerance 1 % (see [`TOLERANCE`]).

mod common;

use dem::{Dem, Disk};

/// Relative tolerance on restitution and duration. The DEM resolves the contact with 2000
/// steps (velocity Verlet, error O((Δt/t_c)²) ≈ 1e-7) and counts the duration in whole steps
/// (quantization 1/2000 = 5e-4); the reference integration is exact to 1e-9. The
/// deviations measured on 2026-12-17 are printed by the tests (below 6e-4 for both laws);
/// the bound is 1 %, which the quantization alone cannot reach, while a damping 2 % off
/// Eq. 21 moves e by 1.5–4 % at e = 0.5–0.2 (d ln e / d ln ζ = ln e / (1 − ζ²)) and fails.
const TOLERANCE: f64 = 0.01;

/// Mass per unit depth of the disks of [`collide`]: radius 1 mm, 2500 kg/m³.
const RADIUS: f64 = 1e-3;

fn pair_mass() -> f64 {
    let m = 2500.0 * std::f64::consts::PI * RADIUS * RADIUS;
    m * m / (m + m)
}

/// Independent reference: (restitution, duration of a nonzero normal force) of a head-on
/// collision at approach speed `2 v0` with the law of stiffness `k` and restitution
/// parameter `e`, for effective mass `m`. Unclipped: closed form. Clipped: RK4 with
/// 10⁶ steps per contact, the end located by linear interpolation within the last step.
fn reference(k: f64, e: f64, clip: bool, m: f64) -> (f64, f64) {
    let pi = std::f64::consts::PI;
    let zeta = -e.ln() / (e.ln().powi(2) + pi * pi).sqrt();
    let w0 = (k / m).sqrt();
    let w = w0 * (1.0 - zeta * zeta).sqrt();
    if !clip {
        return (e, pi / w);
    }
    let gamma = 2.0 * zeta * (k * m).sqrt();
    let force = |d: f64, u: f64| k * d + gamma * u;
    let acc = |d: f64, u: f64| -force(d, u).max(0.0) / m;
    let h = (pi / w) / 1e6;
    let (mut d, mut u, mut t) = (0.0f64, 1.0f64, 0.0f64); // approach speed scaled to 1
    loop {
        let (k1d, k1u) = (u, acc(d, u));
        let (k2d, k2u) = (u + 0.5 * h * k1u, acc(d + 0.5 * h * k1d, u + 0.5 * h * k1u));
        let (k3d, k3u) = (u + 0.5 * h * k2u, acc(d + 0.5 * h * k2d, u + 0.5 * h * k2u));
        let (k4d, k4u) = (u + h * k3u, acc(d + h * k3d, u + h * k3u));
        let (nd, nu) = (
            d + h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d),
            u + h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u),
        );
        let (f0, f1) = (force(d, u), force(nd, nu));
        if t > 0.0 && f1 <= 0.0 {
            // The force crosses zero within this step.
            let s = f0 / (f0 - f1);
            return (-(u + s * (nu - u)), t + s * h);
        }
        (d, u, t) = (nd, nu, t + h);
        assert!(t < 10.0 * pi / w, "the reference contact does not end");
    }
}

/// Returns (measured restitution, measured force duration, expected e, expected duration).
fn collide(e: f64, clip: bool) -> (f64, f64, f64, f64) {
    let r = RADIUS;
    let v0 = 0.05;
    let k_n = common::params(e, 0.3, 3.2, clip, 1.0, vec![])
        .law
        .normal
        .k_n;
    let (e_expected, t_c) = reference(k_n, e, clip, pair_mass());
    let dt = t_c / 2000.0;
    let params = common::params(e, 0.3, 3.2, clip, dt, vec![]);
    let disks = [
        Disk {
            position: [0.0, 0.0],
            radius: r,
            velocity: [v0, 0.0],
            omega: 0.0,
        },
        Disk {
            position: [2.0 * r + 0.5 * v0 * 10.0 * dt + 1e-9, 0.0],
            radius: r,
            velocity: [-v0, 0.0],
            omega: 0.0,
        },
    ];
    let mut dem = Dem::new(&disks, params).expect("builds");
    let mut force_steps = 0u64;
    let mut touched = false;
    for _ in 0..200_000 {
        dem.advance(1).expect("stable");
        let c = dem.contacts();
        if c.iter().any(|c| c.force.normal != 0.0) {
            force_steps += 1;
            touched = true;
        } else if touched && dem.stats().contacts == 0 {
            break;
        }
    }
    let v = dem.velocities();
    let e_meas = (v[1][0] - v[0][0]) / (2.0 * v0);
    (e_meas, force_steps as f64 * dt, e_expected, t_c)
}

#[test]
fn restitution_and_duration_unclipped_law() {
    for e in [0.2, 0.5, 0.9] {
        let (em, tm, ee, te) = collide(e, false);
        println!(
            "unclipped e = {e}: restitution {:+.1e}, duration {:+.1e} (relative)",
            em / ee - 1.0,
            tm / te - 1.0
        );
        assert!(
            (em / ee - 1.0).abs() < TOLERANCE,
            "e = {e}: measured {em}, expected {ee}"
        );
        assert!(
            (tm / te - 1.0).abs() < TOLERANCE,
            "e = {e}: duration {tm}, expected {te}"
        );
    }
}

#[test]
fn restitution_and_duration_clipped_law() {
    for e in [0.2, 0.5, 0.9] {
        let (em, tm, ee, te) = collide(e, true);
        println!(
            "clipped e = {e}: reference restitution {ee:.5}, measured {:+.1e}, duration {:+.1e} (relative)",
            em / ee - 1.0,
            tm / te - 1.0
        );
        assert!(ee > e, "clipping must raise the restitution");
        assert!(
            (em / ee - 1.0).abs() < TOLERANCE,
            "e = {e}: measured {em}, expected {ee}"
        );
        assert!(
            (tm / te - 1.0).abs() < TOLERANCE,
            "e = {e}: duration {tm}, expected {te}"
        );
    }
}
