//! Backend swap: on random packings both detectors find every touching pair (the cell
//! list through the shared geometry, rapier through its own narrow phase: same contact
//! set, overlaps and normals to 1e-12), and, with the canonical contact order, a
//! 2000-step deposition gives bit-identical trajectories with either backend.

mod common;

use dem::contact::disk_disk_geometry;
use dem::detect::{Candidates, CellList, ContactDetector, RapierDetector};
use dem::walls::container;
use dem::{Dem, Disk};
use proptest::prelude::*;
use protocol::scene::dem::DemBackend;

/// Exact contacts by brute force through the shared geometry: (wall, i, j, overlap, n).
fn brute(
    pos: &[[f64; 2]],
    r: &[f64],
    walls: &[dem::walls::Wall],
) -> Vec<(bool, u32, u32, f64, [f64; 2])> {
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            if let Some((n, d)) = disk_disk_geometry(pos[i], pos[j], r[i], r[j]) {
                out.push((false, i as u32, j as u32, d, n));
            }
        }
    }
    for i in 0..pos.len() {
        for (w, wall) in walls.iter().enumerate() {
            if let Some((n, d)) = wall.geometry(pos[i], r[i]) {
                out.push((true, i as u32, w as u32, d, n));
            }
        }
    }
    out
}

fn covers(c: &Candidates, exact: &[(bool, u32, u32, f64, [f64; 2])]) -> bool {
    exact.iter().all(|&(w, i, j, _, _)| {
        if w {
            c.walls.contains(&[i, j])
        } else {
            c.pairs.contains(&[i, j])
        }
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn detectors_agree_on_random_packings(
        seed in any::<u64>(),
        n in 10usize..300,
        density in 0.3f64..1.2,
    ) {
        let mut g = dem::rng::SplitMix64::new(seed);
        // Box sized for the requested area fraction (may exceed 1: heavy overlaps).
        let side = ((n as f64) * std::f64::consts::PI * 1e-6 / density).sqrt();
        let pos: Vec<[f64; 2]> = (0..n).map(|_| [side * (0.001 + 0.998 * g.uniform()), side * (0.001 + 0.998 * g.uniform())]).collect();
        let r: Vec<f64> = (0..n).map(|_| 0.8e-3 + 0.4e-3 * g.uniform()).collect();
        let walls = container(side, side);
        let exact = brute(&pos, &r, &walls);
        let range = 1e-4;
        let mut c1 = Candidates::default();
        CellList::default().candidates(&pos, &r, &walls, range, &mut c1);
        let mut rap = RapierDetector::default();
        let mut c2 = Candidates::default();
        rap.candidates(&pos, &r, &walls, range, &mut c2);
        prop_assert!(covers(&c1, &exact), "cell list missed a contact");
        prop_assert!(covers(&c2, &exact), "rapier missed a contact");
        let native = rap.contacts(&pos, &r, &walls);
        let mut want: Vec<_> = exact.clone();
        want.sort_by_key(|a| (a.0, a.1, a.2));
        prop_assert_eq!(native.len(), want.len(), "contact counts differ");
        for (a, b) in native.iter().zip(&want) {
            prop_assert_eq!((a.wall, a.i, a.j), (b.0, b.1, b.2));
            prop_assert!((a.overlap - b.3).abs() <= 1e-12, "overlap {} vs {}", a.overlap, b.3);
            prop_assert!((a.normal[0] - b.4[0]).abs() <= 1e-12 && (a.normal[1] - b.4[1]).abs() <= 1e-12,
                "normal {:?} vs {:?}", a.normal, b.4);
        }
    }
}

#[test]
fn deposition_2000_steps_bit_identical_between_backends() {
    let width = 0.03;
    let mut g = dem::rng::SplitMix64::new(11);
    let mut disks = Vec::new();
    for row in 0..12 {
        for col in 0..11 {
            let d = 2e-3 * (0.8 + 0.4 * g.uniform());
            disks.push(Disk::at_rest(
                [
                    (col as f64 + 0.5) * width / 11.0 + 2e-4 * (g.uniform() - 0.5),
                    1.4e-3 + row as f64 * 2.7e-3,
                ],
                0.5 * d,
            ));
        }
    }
    let run = |backend: DemBackend| {
        let mut p = common::params(0.2, 0.3, 3.2, false, 5e-5, container(width, 0.1));
        p.gravity = [0.0, -9.81];
        p.buoyancy_density = 1000.0;
        p.backend = backend;
        let mut dem = Dem::new(&disks, p).expect("builds");
        dem.advance(2000).expect("stable");
        assert!(dem.stats().contacts > 100, "the bed must have formed");
        (
            dem.positions().to_vec(),
            dem.velocities().to_vec(),
            dem.omegas().to_vec(),
            dem.backend_name(),
        )
    };
    let a = run(DemBackend::CellList);
    let b = run(DemBackend::Rapier);
    assert_eq!((a.3, b.3), ("cell_list", "rapier"));
    for k in 0..disks.len() {
        assert_eq!(
            a.0[k][0].to_bits(),
            b.0[k][0].to_bits(),
            "x of particle {k}"
        );
        assert_eq!(
            a.0[k][1].to_bits(),
            b.0[k][1].to_bits(),
            "y of particle {k}"
        );
        assert_eq!(a.1[k], b.1[k], "velocity of particle {k}");
        assert_eq!(a.2[k].to_bits(), b.2[k].to_bits(), "spin of particle {k}");
    }
}
