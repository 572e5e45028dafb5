//! The committed packings `scenarios/packings/S*.txt` (samples S1–S10 of Ngoma et al.
//! 2018, Table I): each has exactly the paper's particle count, lies in its container, and
//! its disks, measured here, give Table I's bed height and solid fraction within the
//! project's tolerances (the headers, which the deposition wrote, are checked for
//! consistency only). Each is re-deposited from its scene and must match the committed
//! file bit for bit (deposition is deterministic from the seed), so that a change of the
//! contact law or the deposition that leaves a file stale fails: S1 in the default suite,
//! S2–S10 `#[ignore]`d (minutes each, up to 385 s for S10 on the 2-core machine):
//! `cargo test --release -p dem-adapter --test packings -- --ignored --test-threads 1`.

use std::path::{Path, PathBuf};

use dem::deposit;
use dem::packing::{measure, Packing};
use dem::setup;
use dem::Dem;
use scene::Scene;

/// Table I of the paper: (N, H_0 in mm, Φ_0).
const TABLE_I: [(usize, f64, f64); 10] = [
    (504, 8.0, 0.79),
    (1022, 17.2, 0.81),
    (1539, 26.3, 0.81),
    (2068, 36.9, 0.80),
    (2578, 45.4, 0.81),
    (3096, 53.8, 0.82),
    (3606, 62.7, 0.82),
    (4126, 72.2, 0.82),
    (4644, 79.9, 0.83),
    (5000, 85.8, 0.83),
];

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/packings")
}

fn header_f64(p: &Packing, key: &str) -> f64 {
    p.get(key)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("header key {key} missing or not a number"))
}

#[test]
fn committed_packings_match_table_i_counts_and_their_headers() {
    for (k, &(n, _, _)) in TABLE_I.iter().enumerate() {
        let path = dir().join(format!("S{}.txt", k + 1));
        let p = Packing::read(&path).expect("packing file readable");
        assert_eq!(p.disks.len(), n, "{}: particle count", path.display());
        let scene = Scene::load(&dir().join(format!("S{}.toml", k + 1))).expect("scene");
        let width = scene.dem.as_ref().expect("dem").container.width_m;
        // Inside the container up to the blow-up guard's overlap with a wall.
        let guard = scene.dem.as_ref().expect("dem").guards.max_overlap_fraction;
        for d in &p.disks {
            let slack = guard * d[2];
            assert!(d[0] - d[2] > -slack && d[0] + d[2] < width + slack && d[1] - d[2] > -slack);
            assert!(d[2] >= 0.8e-3 && d[2] <= 1.2e-3);
        }
        let m = measure(&p.disks, width, 2e-3);
        let h = header_f64(&p, "bed_height_m");
        let phi = header_f64(&p, "solid_fraction");
        assert!(
            (m.bed_height - h).abs() < 1e-8,
            "{}: H_0 {} vs header {h}",
            path.display(),
            m.bed_height
        );
        assert!(
            (m.solid_fraction - phi).abs() < 2e-6,
            "{}: Φ_0 {} vs header {phi}",
            path.display(),
            m.solid_fraction
        );
    }
}

/// Set K's packing (`S10_d4.txt`, 4 mm grains to the H_0 of S10; docs/fluidization.md,
/// "Set K"): its count, its grains in the container and in [0.8 d, 1.2 d], its header as
/// re-measured, and S10's H_0 of Table I within 1 %.
#[test]
fn set_k_packing_has_s10_height_with_4_mm_grains() {
    let p = Packing::read(&dir().join("S10_d4.txt")).expect("packing file readable");
    let scene = Scene::load(&dir().join("S10_d4.toml")).expect("scene");
    let dem_s = scene.dem.as_ref().expect("dem");
    let dep = dem_s.deposit.as_ref().expect("deposit table");
    assert_eq!((p.disks.len(), dep.mean_diameter_m), (dep.count, 4e-3));
    let width = dem_s.container.width_m;
    let slack = dem_s.guards.max_overlap_fraction;
    for d in &p.disks {
        assert!(d[0] - d[2] > -slack * d[2] && d[0] + d[2] < width + slack * d[2]);
        assert!(d[1] - d[2] > -slack * d[2]);
        assert!(d[2] >= 1.6e-3 && d[2] <= 2.4e-3);
    }
    let m = measure(&p.disks, width, 4e-3);
    assert!((m.bed_height - header_f64(&p, "bed_height_m")).abs() < 1e-8);
    assert!((m.solid_fraction - header_f64(&p, "solid_fraction")).abs() < 2e-6);
    let (_, h0, _) = TABLE_I[9];
    assert!(
        (m.bed_height * 1e3 / h0 - 1.0).abs() < 0.01,
        "H_0 {}",
        m.bed_height
    );
}

/// Re-deposits sample `k` from `S<k>.toml` and compares every disk with `S<k>.txt` bit for
/// bit, and the step count with its header.
fn redeposit_matches_committed(k: usize) {
    let scene_path = dir().join(format!("S{k}.toml"));
    let scene = Scene::load(&scene_path).expect("scene");
    let s = setup::load(&scene, &dir(), None).expect("setup");
    let dem_s = scene.dem.as_ref().expect("dem");
    let mut dem = Dem::new(&s.disks, s.params).expect("builds");
    let dep = dem_s.deposit.as_ref().expect("deposit table");
    deposit::settle(&mut dem, dep, dem_s.container.width_m, |_, _| {}).expect("settles");
    let committed = Packing::read(&dir().join(format!("S{k}.txt"))).expect("packing");
    assert_eq!(
        committed.get("steps").and_then(|v| v.parse::<u64>().ok()),
        Some(dem.step_count()),
        "S{k}: deposition steps; regenerate the packings (docs/dem.md)"
    );
    assert_eq!(dem.positions().len(), committed.disks.len());
    for (i, (p, d)) in dem.positions().iter().zip(&committed.disks).enumerate() {
        assert_eq!(
            (p[0].to_bits(), p[1].to_bits()),
            (d[0].to_bits(), d[1].to_bits()),
            "S{k}: particle {i}; regenerate the packings (docs/dem.md)"
        );
    }
}

#[test]
fn s1_deposition_is_reproducible_bit_for_bit() {
    redeposit_matches_committed(1);
}

macro_rules! redeposit_tests {
    ($($test:ident => $k:literal),* $(,)?) => {$(
        #[test]
        #[ignore = "long: re-deposits a Table I packing (minutes); docs/dem.md"]
        fn $test() {
            redeposit_matches_committed($k);
        }
    )*};
}

redeposit_tests! {
    s2_deposition_is_reproducible_bit_for_bit => 2,
    s3_deposition_is_reproducible_bit_for_bit => 3,
    s4_deposition_is_reproducible_bit_for_bit => 4,
    s5_deposition_is_reproducible_bit_for_bit => 5,
    s6_deposition_is_reproducible_bit_for_bit => 6,
    s7_deposition_is_reproducible_bit_for_bit => 7,
    s8_deposition_is_reproducible_bit_for_bit => 8,
    s9_deposition_is_reproducible_bit_for_bit => 9,
    s10_deposition_is_reproducible_bit_for_bit => 10,
}

/// The project's targets against the paper's Table I: H_0 within 5 % and Φ_0 within 0.02,
/// measured from the committed packings' disks (`packing::measure`: H_0 the mean over
/// 1-diameter columns of the highest disk centre, Φ_0 the disk area below H_0 over L H_0;
/// the paper does not define its measure). Table I gives H_0 to 0.1 mm and Φ_0 to two
/// decimals, so 0.02 is two units of its last digit; the worst samples measured
/// (docs/dem.md, 2026-12) are S4 at −3.9 % and +0.019. Regenerate the packings with the
/// command in docs/dem.md after any change to the contact law or the deposition.
#[test]
fn table_i_within_paper_tolerances() {
    let mut misses = Vec::new();
    for (k, &(n, h0, phi0)) in TABLE_I.iter().enumerate() {
        let p = Packing::read(&dir().join(format!("S{}.txt", k + 1))).expect("packing");
        let scene = Scene::load(&dir().join(format!("S{}.toml", k + 1))).expect("scene");
        let width = scene.dem.as_ref().expect("dem").container.width_m;
        assert_eq!(p.disks.len(), n);
        let m = measure(&p.disks, width, 2e-3);
        let (h, phi) = (m.bed_height * 1e3, m.solid_fraction);
        println!(
            "S{}: H_0 {h:.2} mm (paper {h0}, {:+.1} %), Φ_0 {phi:.4} (paper {phi0}, {:+.3})",
            k + 1,
            100.0 * (h / h0 - 1.0),
            phi - phi0
        );
        if !((h / h0 - 1.0).abs() <= 0.05 && (phi - phi0).abs() <= 0.02) {
            misses.push(format!(
                "S{}: H_0 {h:.2} mm (paper {h0}), Φ_0 {phi:.4} (paper {phi0})",
                k + 1
            ));
        }
    }
    assert!(
        misses.is_empty(),
        "outside the Table I tolerances:\n{}",
        misses.join("\n")
    );
}
