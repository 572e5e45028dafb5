//! Validation: a solid disk launched sliding on the floor with `v₀` and no spin
//! decelerates under Coulomb friction `μ m g` while its spin grows, until it rolls at
//! `v = v₀ / (1 + I/(m R²)) = 2/3 v₀` at `t_r = v₀ / (3 μ g)` (classical mechanics, e.g.
//! Landau & Lifshitz; Eq. 19 in its Coulomb regime). With the regularization of Eq. (19)
//! the Coulomb phase ends slightly earlier, when the slip has fallen to
//! `s* = μ m g / K_t`, at `t* = (v₀ − s*)/(3 μ g)`. Tolerance 2 %.

mod common;

use dem::walls::container;
use dem::{Dem, Disk};

#[test]
fn sliding_disk_rolls_at_two_thirds() {
    let (r, v0, mu, g, k_t) = (1e-3, 0.1, 0.3, 9.81, 30.0);
    let m = 2500.0 * std::f64::consts::PI * r * r;
    let walls = vec![container(1.0, 1.0)[2].clone()];
    let omega0 = (1e5 / m).sqrt();
    let dt = 2.0 * std::f64::consts::PI / omega0 / 200.0;
    let mut p = common::params(0.2, mu, k_t, false, dt, walls);
    p.gravity = [0.0, -g];
    let y = r - m * g / 1e5;
    let mut dem = Dem::new(
        &[Disk {
            position: [0.1, y],
            radius: r,
            velocity: [v0, 0.0],
            omega: 0.0,
        }],
        p,
    )
    .expect("builds");
    let t_r = v0 / (3.0 * mu * g);
    let s_star = mu * m * g / k_t;
    let t_star = (v0 - s_star) / (3.0 * mu * g);
    let mut t_end_coulomb = None;
    let mut v_at_tr = None;
    while dem.time() < 3.0 * t_r {
        dem.advance(1).expect("stable");
        let slip = dem.velocities()[0][0] + dem.omegas()[0] * r;
        if t_end_coulomb.is_none() && slip <= s_star {
            t_end_coulomb = Some(dem.time());
        }
        if v_at_tr.is_none() && dem.time() >= t_r {
            v_at_tr = Some(dem.velocities()[0][0]);
        }
        // While sliding, the deceleration is μ g.
        if dem.time() < 0.5 * t_r && dem.time() > 0.1 * t_r {
            let expect = v0 - mu * g * dem.time();
            assert!((dem.velocities()[0][0] / expect - 1.0).abs() < 0.01);
        }
    }
    let v_end = dem.velocities()[0][0];
    assert!(
        (v_end / (2.0 / 3.0 * v0) - 1.0).abs() < 0.02,
        "final velocity {v_end}"
    );
    let v_tr = v_at_tr.expect("reached t_r");
    assert!(
        (v_tr / (2.0 / 3.0 * v0) - 1.0).abs() < 0.02,
        "velocity at t_r {v_tr}"
    );
    let t_c = t_end_coulomb.expect("Coulomb phase ended");
    assert!(
        (t_c / t_star - 1.0).abs() < 0.02,
        "Coulomb phase ended at {t_c}, predicted {t_star}"
    );
    // Rolling without slip at the end: v = −ω R within 1 %.
    assert!(((-dem.omegas()[0] * r) / v_end - 1.0).abs() < 0.01);
}
