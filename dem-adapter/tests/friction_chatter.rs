//! Regression: friction chatter of a loaded contact at rest. With the paper's `K_t`
//! (1600 N·s/m² per unit depth, docs/dem.md "Units"), `K_t Δt_D` is several times the
//! tangential mass of a contact, and the explicit viscous branch of Eq. (19) overshot: a
//! disk resting on the floor under a tangential load below `μ F_n` saw its friction flip
//! between `+μ F_n` and `−μ F_n` from one step to the next instead of balancing the load.
//! The viscous branch is now a backward-Euler step (`contact::regularized_coulomb`), so the
//! friction settles on the load, inside the Coulomb bound, with a constant sign.

use dem::contact::{ContactLaw, LinearSpringDashpot, RegularizedCoulomb};
use dem::detect::Backend;
use dem::walls::container;
use dem::{Dem, DemParams, Disk};

#[test]
fn loaded_contact_at_rest_does_not_chatter() {
    // The paper's parameters (Sec. III A, per unit depth): k_n = 5e7 N/m², K_t = 1600 N·s/m²,
    // e = 0.2, μ = 0.3, buoyant weight, λ = 0.1.
    let (r, k_n, k_t, mu) = (1e-3, 5e7, 1600.0, 0.3);
    let (rho_s, rho_f, g) = (2500.0, 1000.0, 9.81);
    let m = rho_s * std::f64::consts::PI * r * r;
    let dt = 0.1 * 2.0 * std::f64::consts::PI * (m / k_n).sqrt();
    let g_eff = g * (1.0 - rho_f / rho_s);
    let m_t = 1.0 / (1.0 / m + r * r * 2.0 / (m * r * r));
    assert!(
        k_t * dt / m_t > 2.0,
        "the explicit step would be stable here"
    );
    let params = DemParams {
        law: ContactLaw {
            normal: LinearSpringDashpot::new(k_n, 0.2, false),
            tangential: RegularizedCoulomb { k_t, mu },
            wall_tangential: RegularizedCoulomb { k_t, mu },
        },
        density: rho_s,
        buoyancy_density: rho_f,
        gravity: [0.0, -g],
        dt,
        skin: 1e-4,
        walls: vec![container(0.2, 0.1)[2].clone()],
        max_overlap_fraction: 0.5,
        backend: Backend::CellList,
    };
    // At rest on the floor with its static overlap, loaded sideways by half the Coulomb
    // bound, the torque of the friction at the contact point balanced, so that the disk
    // neither slides nor rolls once the friction holds the load.
    let f_n = m * g_eff;
    let delta0 = f_n / k_n;
    let load = 0.5 * mu * f_n;
    let mut dem = Dem::new(&[Disk::at_rest([0.1, r - delta0], r)], params).expect("builds");
    dem.set_external(&[[load, 0.0, (r - 0.5 * delta0) * load]])
        .expect("finite");
    let mut friction = Vec::new();
    for _ in 0..4000 {
        dem.advance(1).expect("stable");
        // The floor's normal is +y, its tangent −x: the friction is the contact force's x.
        friction.push(dem.contact_forces()[0][0]);
    }
    let settled = &friction[200..];
    let flips = settled.windows(2).filter(|w| w[0] * w[1] < 0.0).count();
    assert_eq!(
        flips, 0,
        "friction changed sign {flips} times between steps"
    );
    for &f in settled {
        assert!(
            f < 0.0 && f.abs() < mu * f_n,
            "friction {f} (load {load}, μF_n {})",
            mu * f_n
        );
    }
    let last = friction[friction.len() - 1];
    assert!(
        (last / -load - 1.0).abs() < 1e-3,
        "friction {last} vs load {load}"
    );
    // Still where it was put: the disk creeps at most at the regularized rate.
    assert!((dem.positions()[0][0] - 0.1).abs() < 1e-3 * r);
}
