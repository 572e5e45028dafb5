//! Validation: two-disk head-on collision (paper Eqs. 18, 21). For the unclipped law the
//! restitution is exactly `e` and the contact lasts `π/ω`, `ω = ω₀√(1 − ζ²)`; for the
//! clipped law the force vanishes at `ω t_c = π − atan2(2βω, ω₀² − 2β²)` and the
//! restitution is larger (derived in `contact::linear_spring_dashpot`). Tolerance 1 %.

mod common;

use dem::contact::effective_mass;
use dem::{Dem, Disk};

/// Returns (measured restitution, measured force duration, analytic e, analytic duration).
fn collide(e: f64, clip: bool) -> (f64, f64, f64, f64) {
    let r = 1e-3;
    let v0 = 0.05;
    let probe = common::params(e, 0.3, 3.2, clip, 1.0, vec![]);
    let m = 2500.0 * std::f64::consts::PI * r * r;
    let m_eff = effective_mass(1.0 / m, 1.0 / m);
    let t_c = probe.law.normal.contact_duration(m_eff);
    let e_expected = probe.law.normal.effective_restitution();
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
        assert!(
            (em / ee - 1.0).abs() < 0.01,
            "e = {e}: measured {em}, expected {ee}"
        );
        assert!(
            (tm / te - 1.0).abs() < 0.01,
            "e = {e}: duration {tm}, expected {te}"
        );
    }
}

#[test]
fn restitution_and_duration_clipped_law() {
    for e in [0.2, 0.5, 0.9] {
        let (em, tm, ee, te) = collide(e, true);
        assert!(ee > e, "clipping must raise the restitution");
        assert!(
            (em / ee - 1.0).abs() < 0.01,
            "e = {e}: measured {em}, expected {ee}"
        );
        assert!(
            (tm / te - 1.0).abs() < 0.01,
            "e = {e}: duration {tm}, expected {te}"
        );
    }
}
