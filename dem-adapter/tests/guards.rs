//! The time-step check of paper Eq. (20) refuses a scene with a message giving the largest
//! admissible step, and a blow-up stops the run with an error naming the particle, the
//! step and the scene key.

mod common;

use std::path::Path;

use dem::model::BlowUpKind;
use dem::setup::{self, SetupError};
use dem::{Dem, Disk};
use scene::Scene;

fn scene(extra: &str) -> Scene {
    let text = format!(
        r#"
        [run]
        steps = 10
        [dem]
        density_kg_m3 = 2500.0
        {extra}
        [dem.contact]
        normal_stiffness_n_m2 = 1.0e5
        restitution = 0.2
        friction = 0.3
        [dem.container]
        width_m = 0.05
        height_m = 0.1
        [dem.deposit]
        count = 40
        mean_diameter_m = 0.002
        seed = 1
        "#
    );
    Scene::from_toml_str(&text, Path::new("test.toml")).expect("valid scene")
}

#[test]
fn too_large_time_step_is_refused_with_the_admissible_step() {
    let s = scene("time_step_s = 1.0e-3");
    let err = setup::load(&s, Path::new("."), None).unwrap_err();
    let SetupError::TimeStep {
        limit,
        dt_cr,
        m_min,
        ..
    } = err
    else {
        panic!("expected TimeStep, got {err}")
    };
    // m_min of the smallest possible disk is near ρ π (0.8 mm)²; Δt_cr = 2π √(m/k).
    assert!((dt_cr - 2.0 * std::f64::consts::PI * (m_min / 1e5).sqrt()).abs() < 1e-15);
    assert!((limit - 0.1 * dt_cr).abs() < 1e-18);
    let msg = err.to_string();
    assert!(
        msg.contains("dem.time_step_s") && msg.contains(&format!("{limit:e}")),
        "{msg}"
    );
    // The admissible step itself is accepted.
    let ok = scene(&format!("time_step_s = {limit:e}"));
    assert!(setup::load(&ok, Path::new("."), None).is_ok());
}

#[test]
fn blow_up_names_particle_step_and_key() {
    // λ = 0.9: far beyond the stability limit of velocity Verlet (docs/stability.md).
    let r = 1e-3;
    let m = 2500.0 * std::f64::consts::PI * r * r;
    let dt = 0.9 * 2.0 * std::f64::consts::PI * (m / 1e5).sqrt();
    let mut p = common::params(0.9, 0.3, 3.2, false, dt, vec![]);
    p.max_overlap_fraction = 0.2;
    let disks = [
        Disk {
            position: [0.0, 0.0],
            radius: r,
            velocity: [0.2, 0.0],
            omega: 0.0,
        },
        Disk {
            position: [2.05e-3, 0.0],
            radius: r,
            velocity: [-0.2, 0.0],
            omega: 0.0,
        },
    ];
    let mut dem = Dem::new(&disks, p).expect("builds");
    let e = dem.advance(1000).unwrap_err();
    assert!(matches!(
        e.kind,
        BlowUpKind::Overlap { .. } | BlowUpKind::NotFinite
    ));
    assert!(e.step > 0 && e.step < 1000 && e.particle < 2);
    let msg = e.to_string();
    assert!(
        msg.contains(&format!("step {}", e.step))
            && msg.contains(&format!("particle {}", e.particle)),
        "{msg}"
    );
    assert!(msg.contains("dem.time_step_s"), "{msg}");
}

#[test]
fn external_forces_are_checked_and_held() {
    let p = common::params(0.5, 0.3, 3.2, false, 1e-5, vec![]);
    let mut dem = Dem::new(&[Disk::at_rest([0.0, 0.0], 1e-3)], p).expect("builds");
    assert!(dem.set_external(&[]).is_err());
    assert!(dem.set_external(&[[f64::NAN, 0.0, 0.0]]).is_err());
    let m = dem.masses()[0];
    let inertia = 0.5 * m * 1e-6;
    dem.set_external(&[[m * 2.0, 0.0, inertia * 10.0]])
        .expect("valid");
    dem.advance(100).expect("stable");
    // Constant force: v = a t, ω = α t, exactly for velocity Verlet.
    let t = dem.time();
    assert!((dem.velocities()[0][0] - 2.0 * t).abs() < 1e-12);
    assert!((dem.omegas()[0] - 10.0 * t).abs() < 1e-10);
    assert!((dem.positions()[0][0] - t * t).abs() < 1e-12);
}

/// An absurd stiffness (1e300 N/m², Δt_D ≈ 1e-152 s) would run forever: refused with the
/// step count and the keys to check.
#[test]
fn a_run_of_absurdly_many_steps_is_refused() {
    let text = r#"
        [run]
        duration_s = 1.0
        [dem]
        density_kg_m3 = 2500.0
        [dem.contact]
        normal_stiffness_n_m2 = 1.0e300
        restitution = 0.2
        friction = 0.3
        [dem.container]
        width_m = 0.05
        height_m = 0.1
        [dem.deposit]
        count = 40
        mean_diameter_m = 0.002
        seed = 1
        "#;
    let s = Scene::from_toml_str(text, Path::new("test.toml")).expect("valid scene");
    let err = setup::load(&s, Path::new("."), None).unwrap_err();
    assert!(matches!(err, SetupError::TooManySteps { .. }), "{err}");
    let msg = err.to_string();
    assert!(msg.contains("dem.contact.normal_stiffness_n_m2"), "{msg}");
}
