//! Newton's third law and angular momentum: a cluster of disks colliding without gravity
//! and without walls conserves total momentum and angular momentum to round-off through
//! many collisions (every contact adds equal and opposite forces at a common contact
//! point); with walls, momentum changes only at steps with a wall contact.

mod common;

use dem::rng::SplitMix64;
use dem::walls::container;
use dem::{Dem, Disk};

fn cluster(n: usize, seed: u64, box_size: f64) -> Vec<Disk> {
    let mut g = SplitMix64::new(seed);
    let side = (n as f64).sqrt().ceil() as usize;
    let pitch = box_size / side as f64;
    (0..n)
        .map(|k| {
            let (i, j) = (k % side, k / side);
            Disk {
                position: [(i as f64 + 0.5) * pitch, (j as f64 + 0.5) * pitch],
                radius: 0.8e-3 + 0.4e-3 * g.uniform(),
                velocity: [0.5 * (g.uniform() - 0.5), 0.5 * (g.uniform() - 0.5)],
                omega: 100.0 * (g.uniform() - 0.5),
            }
        })
        .collect()
}

#[test]
fn momentum_and_angular_momentum_conserved_without_walls() {
    let disks = cluster(100, 3, 0.03);
    let mut dem =
        Dem::new(&disks, common::params(0.5, 0.3, 3.2, false, 2e-5, vec![])).expect("builds");
    let p0 = dem.momentum();
    let l0 = dem.angular_momentum();
    let scale_p: f64 = dem
        .masses()
        .iter()
        .zip(dem.velocities())
        .map(|(m, v)| m * v[0].abs().max(v[1].abs()))
        .sum();
    let scale_l: f64 = dem
        .masses()
        .iter()
        .zip(dem.positions())
        .zip(dem.velocities())
        .map(|((m, r), v)| m * (r[0].abs() + r[1].abs()) * (v[0].abs() + v[1].abs()))
        .sum();
    let mut collisions = 0;
    for _ in 0..4000 {
        dem.advance(1).expect("stable");
        collisions += dem.stats().contacts;
        // Action–reaction: the contact forces of all disks sum to zero.
        let fsum = dem
            .contact_forces()
            .iter()
            .fold([0.0; 2], |a, f| [a[0] + f[0], a[1] + f[1]]);
        let fscale: f64 = dem
            .contact_forces()
            .iter()
            .map(|f| f[0].abs() + f[1].abs())
            .sum::<f64>()
            + 1e-300;
        assert!(fsum[0].abs() <= 1e-13 * fscale && fsum[1].abs() <= 1e-13 * fscale);
    }
    assert!(
        collisions > 1000,
        "too few contacts to test anything: {collisions}"
    );
    let p = dem.momentum();
    let l = dem.angular_momentum();
    assert!(
        (p[0] - p0[0]).abs() <= 1e-12 * scale_p,
        "px {} → {}",
        p0[0],
        p[0]
    );
    assert!(
        (p[1] - p0[1]).abs() <= 1e-12 * scale_p,
        "py {} → {}",
        p0[1],
        p[1]
    );
    assert!((l - l0).abs() <= 1e-12 * scale_l, "L {l0} → {l}");
    // Dissipation happened (the test is not trivially elastic).
    assert!(
        dem.kinetic_energy()
            < 0.999
                * Dem::new(&disks, common::params(0.5, 0.3, 3.2, false, 2e-5, vec![]))
                    .expect("builds")
                    .kinetic_energy()
    );
}

#[test]
fn closed_box_momentum_changes_only_through_walls() {
    let disks = cluster(64, 5, 0.02);
    let mut dem = Dem::new(
        &disks,
        common::params(0.9, 0.3, 3.2, false, 2e-5, container(0.02, 0.02)),
    )
    .expect("builds");
    let scale: f64 = dem.masses().iter().map(|m| m * 0.5).sum();
    let mut checked = 0;
    let mut wall_steps = 0;
    let mut prev_wall = dem.stats().wall_contacts;
    for _ in 0..4000 {
        let p0 = dem.momentum();
        dem.advance(1).expect("stable");
        let w = dem.stats().wall_contacts;
        if w == 0 && prev_wall == 0 {
            let p = dem.momentum();
            assert!((p[0] - p0[0]).abs() <= 1e-13 * scale && (p[1] - p0[1]).abs() <= 1e-13 * scale);
            checked += 1;
        } else {
            wall_steps += 1;
        }
        prev_wall = w;
    }
    assert!(
        checked > 100 && wall_steps > 10,
        "checked {checked}, wall steps {wall_steps}"
    );
}
