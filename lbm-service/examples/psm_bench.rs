//! The fluid side of a coupled step in one process, on the S10 packing in the paper's
//! domain (the scene of the coupled-step benchmark), without the DEM or the exchange:
//!
//! ```text
//! cargo run --release -p lbm-service --example psm_bench [-- STEPS]
//! ```
//!
//! Each step moves the disks, maps them (`ParticleMap::update`) and runs the coupled fluid
//! step (kernel with the covered cells, then the force summation); blocks of
//! [`BLOCK`] such steps alternate with blocks of as many fluid-only steps of the same
//! lattice, so that the kernels' ratio holds while the shared host's memory speed drifts.
//! The fluid-only steps run on the same arrays: stepping a second copy of the lattice in
//! turn with the first made both kernels slower (fluid-only 4.3 → 5.5–5.8 ms, two lattices
//! of 160 MB each instead of one), and the memory-bound fluid-only kernel more so than
//! the coupled one, whose covered runs are bound by their arithmetic. Every disk drifts
//! by `δ/30` per step in its own direction (δ the scene's remap tolerance), with
//! staggered starts, so that about 3 % of the footprints are recomputed per step, as in
//! the coupled run (2.8 %). Prints the median [min, max] time of each part, the share
//! of rows the mapping merged or listed again, and how the cells of the covered runs
//! (`psm::clusters`) divide into fully covered (ε = 1), partly covered and gap (ε = 0)
//! cells.

use std::path::Path;
use std::time::Instant;

use lbm::bench::median;
use lbm::kernel::fluid::Fluid;
use lbm::kernel::psm::{Disk, ParticleMap};
use scene::Scene;

/// Steps per block of coupled or fluid-only steps.
const BLOCK: usize = 10;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let steps: usize = match std::env::args().nth(1) {
        Some(s) => s
            .parse()
            .map_err(|_| format!("STEPS must be a count, got {s:?}"))?,
        None => 100,
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let scene = Scene::load(&root.join("scenarios/fluidization/s10_bench.toml"))?;
    let fl = scene
        .fluid
        .as_ref()
        .ok_or("the benchmark scene has a [fluid] table")?;
    let coupling = scene.coupling_or_default();
    let geo = Fluid::from_scene(fl).geo;
    let h = fl.spacing_m;
    let packing = std::fs::read_to_string(root.join("scenarios/packings/S10.txt"))?;
    let mut disks: Vec<Disk> = packing
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l
                .split_whitespace()
                .filter_map(|t| t.parse().ok())
                .collect();
            Disk {
                x: v[1] / h,
                y: v[2] / h,
                vx: 0.0,
                vy: 0.0,
                omega: 0.0,
                radius: coupling.hydraulic_radius_factor * v[3] / h,
            }
        })
        .collect();
    let tolerance = coupling.remap_tolerance_cells;
    let drift = tolerance / 30.0;
    // Direction and stagger of each disk's drift from the golden-ratio sequence.
    let golden = 0.618_033_988_749_895;
    let moves: Vec<[f64; 2]> = (0..disks.len())
        .map(|k| {
            let a = std::f64::consts::TAU * (k as f64 * golden).fract();
            [a.cos() * drift, a.sin() * drift]
        })
        .collect();
    let mut fluid = Fluid::from_scene(fl);
    let method = lbm::coupled::solid_fraction(coupling.solid_fraction);
    let mut map = ParticleMap::default();
    map.update(&geo, &disks, method, tolerance);
    for (k, d) in disks.iter_mut().enumerate() {
        let stagger = (k as f64 * golden * 7.0).fract() * 30.0;
        d.x += moves[k][0] * stagger;
        d.y += moves[k][1] * stagger;
    }
    map.update(&geo, &disks, method, tolerance);
    let mut forces = vec![[0.0; 3]; disks.len()];
    let mut parts: [Vec<f64>; 4] = Default::default();
    let (mut remapped, mut relisted) = (0, 0);
    for _ in 0..steps {
        for (d, m) in disks.iter_mut().zip(&moves) {
            d.x += m[0];
            d.y += m[1];
        }
        let t = Instant::now();
        map.update(&geo, &disks, method, tolerance);
        parts[0].push(t.elapsed().as_secs_f64());
        remapped += map.remapped;
        relisted += map.relisted;
        let (kernel, sum) = fluid.step_with_particles(&map, &disks, &mut forces);
        parts[1].push(kernel.as_secs_f64());
        parts[2].push(sum.as_secs_f64());
        if parts[1].len().is_multiple_of(BLOCK) {
            for _ in 0..BLOCK {
                let t = Instant::now();
                fluid.step();
                parts[3].push(t.elapsed().as_secs_f64());
            }
        }
    }
    println!(
        "{} disks on {} x {}, {} threads, {steps} steps, footprints recomputed {:.1} %/step, \
         rows merged or listed again {:.1} %/step, {} spans, {} covers",
        disks.len(),
        geo.nx,
        geo.ny,
        rayon::current_num_threads(),
        100.0 * remapped as f64 / (steps * disks.len()) as f64,
        100.0 * relisted as f64 / (steps * geo.ny) as f64,
        map.all_spans().count(),
        map.all_covers().count(),
    );
    let [full, partial, gap, stretches] = run_cells(&map, geo.ny);
    let cells = (full + partial + gap) as f64;
    println!(
        "  run cells {cells}: fully covered {:.1} %, partly covered {:.1} %, gaps {:.1} %; \
         {stretches} stretches of fully covered cells, {:.2} cells each",
        100.0 * full as f64 / cells,
        100.0 * partial as f64 / cells,
        100.0 * gap as f64 / cells,
        full as f64 / stretches as f64,
    );
    let names = [
        "mapping",
        "coupled kernel",
        "force summation",
        "fluid-only kernel",
    ];
    let mut medians = [0.0; 4];
    for (k, (name, times)) in names.iter().zip(parts).enumerate() {
        let (lo, hi) = times
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &t| (a.min(t), b.max(t)));
        medians[k] = median(times);
        println!(
            "  {name:<18} {:7.3} ms [{:.3}, {:.3}]",
            medians[k] * 1e3,
            lo * 1e3,
            hi * 1e3
        );
    }
    let coupled = medians[0] + medians[1] + medians[2];
    println!(
        "  coupled kernel / fluid-only {:.3}; fluid-only / (mapping + kernel + summation) {:.3}",
        medians[1] / medians[3],
        medians[3] / coupled
    );
    Ok(())
}

/// `[fully covered, partly covered, gap, stretches of fully covered]` cells of the covered
/// runs of the map's `rows` rows, by their solid fraction ε (1, between, 0).
fn run_cells(map: &ParticleMap, rows: usize) -> [usize; 4] {
    let mut counts = [0; 4];
    for y in 0..rows {
        let spans = map.spans(y);
        for c in lbm::kernel::psm::clusters(spans) {
            let mut previous_full = false;
            for &eps in map.run_eps(y, &spans[c]) {
                let full = eps == 1.0;
                counts[if full {
                    0
                } else if eps == 0.0 {
                    2
                } else {
                    1
                }] += 1;
                counts[3] += (full && !previous_full) as usize;
                previous_full = full;
            }
        }
    }
    counts
}
