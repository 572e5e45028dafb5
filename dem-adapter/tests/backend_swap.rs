//! Backend swap: on random packings both detectors find every touching pair (the cell
//! list through the shared geometry, rapier through its own narrow phase: same contact
//! set, overlaps and normals to 1e-12), and, with the canonical contact order, a
//! deposition with the production contact law follows the same path, bit for bit at every
//! step, with either backend.

mod common;

use dem::contact::disk_disk_geometry;
use dem::detect::{Candidates, CellList, ContactDetector, RapierDetector};
use dem::setup;
use dem::walls::container;
use dem::Dem;
use proptest::prelude::*;
use scene::dem::DemBackend;
use scene::Scene;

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

/// The README's "both give bit-identical trajectories", as stated: the whole path, every
/// step's positions, velocities and spins by their bits, with the production contact law.
/// The scene is `scenarios/packings/mini.toml` (150 disks of d = 2 mm ± 20 % deposited
/// from its grid: k_n = 5e7 N/m², e = 0.2, μ = 0.3, K_t = 1600 N s/m², Δt = 0.1 Δt_cr),
/// loaded through the same setup as `dem-adapter`, stepped with either backend in lockstep
/// for 20 000 steps (0.13 s: the grid falls onto the floor and piles up).
#[test]
fn deposition_bit_identical_between_backends_at_every_step() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/packings");
    let scene = Scene::load(&dir.join("mini.toml")).expect("scene");
    let make = |backend: DemBackend| {
        let s = setup::load(&scene, &dir, Some(backend)).expect("setup");
        assert_eq!(s.params.law.tangential.k_t, 1600.0, "the scene's K_t");
        Dem::new(&s.disks, s.params).expect("builds")
    };
    let mut a = make(DemBackend::CellList);
    let mut b = make(DemBackend::Rapier);
    assert_eq!(
        (a.backend_name(), b.backend_name()),
        ("cell_list", "rapier")
    );
    let mut most_contacts = 0;
    for step in 1..=20_000u64 {
        a.advance(1).expect("stable");
        b.advance(1).expect("stable");
        most_contacts = most_contacts.max(a.stats().contacts);
        let bits = |d: &Dem| -> Vec<u64> {
            d.positions()
                .iter()
                .zip(d.velocities())
                .zip(d.omegas())
                .flat_map(|((p, v), w)| [p[0], p[1], v[0], v[1], *w])
                .map(f64::to_bits)
                .collect()
        };
        let (x, y) = (bits(&a), bits(&b));
        if x != y {
            let k = x.iter().zip(&y).position(|(p, q)| p != q).unwrap_or(0);
            panic!(
                "step {step}: particle {} differs ({} of x, y, vx, vy, ω)",
                k / 5,
                k % 5
            );
        }
    }
    assert_eq!(a.stats().contacts, b.stats().contacts);
    assert!(
        most_contacts > 150,
        "the bed must have formed: at most {most_contacts} contacts"
    );
}
