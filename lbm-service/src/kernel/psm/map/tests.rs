use super::*;
use crate::kernel::boundary::Edge;

fn channel(nx: usize, ny: usize) -> Geometry {
    Geometry::open(nx, ny, Edge::Periodic, Edge::Wall)
}

fn disk(x: f64, y: f64, radius: f64) -> Disk {
    Disk {
        x,
        y,
        radius,
        ..Disk::default()
    }
}

/// Each cell appears once per disk covering it, with the exact fractions: the total is
/// the disks' area (one disk across the periodic seam), overlapping runs go to the
/// general path with their fractions scaled to sum at most 1.
#[test]
fn spans_and_covers_partition_the_covered_cells() {
    let geo = channel(60, 40);
    let disks = [
        disk(10.3, 12.6, 4.4),
        disk(58.2, 25.1, 5.3),
        disk(30.0, 20.0, 3.0),
    ];
    let map = ParticleMap::new(&geo, &disks, SolidFraction::Exact);
    let area: f64 = disks
        .iter()
        .map(|d| std::f64::consts::PI * d.radius * d.radius)
        .sum();
    let total: f64 = map.cells(geo.nx).map(|(_, _, e)| e).sum();
    assert!((total - area).abs() < 1e-10, "{total} vs {area}");
    let mut seen = std::collections::HashSet::new();
    for (node, p, _) in map.cells(geo.nx) {
        assert!(seen.insert((node, p)), "cell {node} of particle {p} twice");
    }
    // The seam-crossing disk's edge-column cells are covers.
    assert!(map
        .all_covers()
        .any(|c| c.node % geo.nx == 0 && c.particle == 1));

    // Two overlapping disks: their shared cells are covers, fractions sum to ≤ 1.
    let overlap = [disk(20.0, 20.0, 5.0), disk(27.5, 20.0, 5.0)];
    let map = ParticleMap::new(&geo, &overlap, SolidFraction::Exact);
    let mut per_node = std::collections::HashMap::new();
    for (node, _, e) in map.cells(geo.nx) {
        *per_node.entry(node).or_insert(0.0) += e;
    }
    assert!(per_node.values().all(|&e| e <= 1.0 + 1e-12));
    let shared = map.all_covers().filter(|c| c.node == 20 * 60 + 23).count();
    assert_eq!(shared, 2, "cell (23, 20) lies in both disks");
}

/// Periodic both ways: a disk across the corner seam and one across the top seam are
/// listed once per cell whichever row band a piece falls in, with their whole area.
#[test]
fn runs_wrap_both_periodic_seams() {
    let geo = Geometry::open(50, 44, Edge::Periodic, Edge::Periodic);
    let disks = [
        disk(48.7, 42.9, 4.2),
        disk(21.3, 1.2, 3.7),
        disk(30.5, 22.0, 5.1),
    ];
    let map = ParticleMap::new(&geo, &disks, SolidFraction::Exact);
    let mut seen = std::collections::HashSet::new();
    let mut area = [0.0; 3];
    for (node, p, e) in map.cells(geo.nx) {
        assert!(seen.insert((node, p)), "cell {node} of particle {p} twice");
        area[p] += e;
    }
    for (d, a) in disks.iter().zip(area) {
        let want = std::f64::consts::PI * d.radius * d.radius;
        assert!((a - want).abs() < 1e-10, "{a} vs {want}");
    }
    for y in 0..geo.ny {
        let spans = map.spans(y);
        assert!(
            spans.windows(2).all(|w| w[0].x + w[0].len <= w[1].x),
            "row {y} sorted"
        );
    }
}

/// With a tolerance δ a footprint is kept while its disk stays within δ of where it was
/// computed, then recomputed; the lever arms always follow the current centre.
#[test]
fn footprints_are_recomputed_beyond_the_tolerance() {
    let geo = channel(40, 40);
    let mut d = [disk(20.2, 20.3, 6.0)];
    let mut map = ParticleMap::default();
    map.update(&geo, &d, SolidFraction::Exact, 1e-3);
    assert_eq!(map.remapped, 1);
    d[0].x += 6e-4;
    map.update(&geo, &d, SolidFraction::Exact, 1e-3);
    assert_eq!(map.remapped, 0);
    let s = map.spans(20)[0];
    assert_eq!(s.arm(&d[0])[0], s.x as f64 + 0.5 - d[0].x);
    d[0].x += 6e-4;
    map.update(&geo, &d, SolidFraction::Exact, 1e-3);
    assert_eq!(map.remapped, 1);
    // δ = 0: any motion recomputes; none keeps.
    map.update(&geo, &d, SolidFraction::Exact, 0.0);
    assert_eq!(map.remapped, 0);
    d[0].y += 1e-12;
    map.update(&geo, &d, SolidFraction::Exact, 0.0);
    assert_eq!(map.remapped, 1);
}

/// The kernel's view of a run: its fractions and each cell's span.
type Run = (Vec<f64>, Vec<u8>);

/// Row by row: the spans (all but their place in the row's block), their fractions,
/// the covers and the runs.
type Rows = Vec<(
    Vec<(usize, usize, usize, i64, i64)>,
    Vec<f64>,
    Vec<Cover>,
    Vec<Run>,
)>;

fn rows(map: &ParticleMap, ny: usize) -> Rows {
    (0..ny)
        .map(|y| {
            let spans = map.spans(y);
            let eps = spans.iter().flat_map(|s| map.span_eps(y, s)).copied();
            let runs = crate::kernel::psm::clusters(spans).map(|c| {
                let run = &spans[c];
                (map.run_eps(y, run).to_vec(), map.run_spans(y, run).to_vec())
            });
            (
                spans
                    .iter()
                    .map(|s| (s.x, s.len, s.particle, s.col, s.row))
                    .collect(),
                eps.collect(),
                map.covers(y).to_vec(),
                runs.collect(),
            )
        })
        .collect()
}

/// Rows kept, patched or merged from step to step equal rows listed afresh from the
/// same footprints, for disks that drift, jump, overlap, cross periodic seams and
/// touch walls, and every kind of row work occurs.
#[test]
fn kept_and_patched_rows_equal_a_fresh_listing() {
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut uniform = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for geo in [
        Geometry::open(90, 70, Edge::Periodic, Edge::Periodic),
        Geometry::open(90, 70, Edge::Wall, Edge::Wall),
    ] {
        // Disks on a jittered 8 × 6 grid of 11-cell squares (rows of spans alone), one
        // in five moving by up to δ/2 per step; and four more laid over others (rows
        // with covers).
        let mut disks: Vec<Disk> = (0..52)
            .map(|k| {
                let speed = if k % 5 == 0 { 0.01 } else { 0.0 };
                let (x, y) = if k < 48 {
                    ((k % 8) as f64 * 11.0 + 5.5, (k / 8) as f64 * 11.0 + 5.5)
                } else {
                    (90.0 * uniform(), 70.0 * uniform())
                };
                Disk {
                    x: x + uniform() - 0.5,
                    y: y + uniform() - 0.5,
                    vx: speed * (uniform() - 0.5),
                    vy: speed * (uniform() - 0.5),
                    radius: 3.0 + 1.5 * uniform(),
                    ..Disk::default()
                }
            })
            .collect();
        let mut map = ParticleMap::default();
        let mut seen = [0; 4];
        for step in 0..80 {
            for d in disks.iter_mut() {
                d.x += d.vx;
                d.y += d.vy;
                // Now and then a jump of a few cells.
                if d.vx != 0.0 && uniform() < 0.02 {
                    d.x += 3.0 * (uniform() - 0.5);
                }
                if !geo.periodic_x() {
                    d.x = d.x.clamp(-2.0, 92.0);
                    d.y = d.y.clamp(-2.0, 72.0);
                }
            }
            map.update(&geo, &disks, SolidFraction::Exact, 1e-2);
            if step > 0 {
                for w in &map.work {
                    seen[*w as usize] += 1;
                }
            }
            let mut fresh = map.clone();
            fresh.list(&geo, true);
            assert!(
                rows(&map, geo.ny) == rows(&fresh, geo.ny),
                "step {step}: the kept rows differ from a fresh listing"
            );
            assert_eq!(map.span_start, fresh.span_start, "step {step}");
            assert_eq!(map.cover_start, fresh.cover_start, "step {step}");
        }
        assert!(
            seen.iter().all(|&n| n > 20),
            "rows kept, patched, merged, relisted: {seen:?}"
        );
        assert!(map.all_covers().count() > 0, "overlaps make covers");
    }
}

/// A map rebuilt from another's footprint disks (a restart from a checkpoint) lists
/// the same rows, and stays equal to it while both are updated with the same disks.
#[test]
fn map_rebuilt_from_footprint_disks_continues_identically() {
    let geo = Geometry::open(60, 50, Edge::Wall, Edge::Wall);
    let mut disks: Vec<Disk> = (0..20)
        .map(|k| Disk {
            x: (k % 5) as f64 * 11.0 + 6.0,
            y: (k / 5) as f64 * 11.0 + 6.0,
            vx: 0.004 * ((k % 3) as f64 - 1.0),
            vy: 0.003 * ((k % 4) as f64 - 1.5),
            radius: 4.2 + 0.1 * (k % 3) as f64,
            ..Disk::default()
        })
        .collect();
    let advance = |disks: &mut Vec<Disk>| {
        for d in disks.iter_mut() {
            d.x += d.vx;
            d.y += d.vy;
        }
    };
    let mut map = ParticleMap::default();
    for _ in 0..7 {
        advance(&mut disks);
        map.update(&geo, &disks, SolidFraction::Exact, 1e-2);
    }
    let mut back = ParticleMap::new(&geo, &map.footprint_disks(), SolidFraction::Exact);
    assert!(
        rows(&map, geo.ny) == rows(&back, geo.ny),
        "rebuilt rows differ"
    );
    for step in 0..30 {
        advance(&mut disks);
        map.update(&geo, &disks, SolidFraction::Exact, 1e-2);
        back.update(&geo, &disks, SolidFraction::Exact, 1e-2);
        assert_eq!(map.remapped, back.remapped, "step {step}");
        assert!(rows(&map, geo.ny) == rows(&back, geo.ny), "step {step}");
    }
}
