//! `dem-adapter bench`: time per DEM step (detection + forces + integration) on dense
//! deposited packs, for each backend; median of several runs; particle-steps per second.
//!
//! The 5 000-disk pack is sample S10 (`scenarios/packings/S10.txt`); larger packs tile it
//! side by side in a proportionally wider container (the seams are resting disks that
//! touched the former side walls). The pack rests under gravity with the S10 scene's
//! contact law and time step, so the timing is that of a static dense bed, where the
//! candidate lists are rarely rebuilt; the cost of one rebuild (one detection pass) is
//! timed separately.

use std::path::{Path, PathBuf};
use std::time::Instant;

use scene::dem::DemBackend;
use scene::Scene;

use dem::model::Disk;
use dem::packing::Packing;
use dem::setup;
use dem::Dem;

/// Arguments of `dem-adapter bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// Scene whose contact law and time step are used.
    #[arg(long, default_value = "scenarios/packings/S10.toml")]
    scene: PathBuf,
    /// Packing tiled to the requested sizes.
    #[arg(long, default_value = "scenarios/packings/S10.txt")]
    packing: PathBuf,
    /// Numbers of disks.
    #[arg(long, value_delimiter = ',', default_value = "5000,50000")]
    sizes: Vec<usize>,
    /// Backends.
    #[arg(long, value_delimiter = ',', default_value = "cell_list,rapier")]
    backends: Vec<String>,
    /// Timed runs per case (the median is reported).
    #[arg(long, default_value_t = 5)]
    runs: usize,
    /// Steps per timed run.
    #[arg(long, default_value_t = 200)]
    steps: u64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

/// Runs the benchmark and prints its table.
pub fn run(a: &BenchArgs) -> Result<(), Box<dyn std::error::Error>> {
    let scene = Scene::load(&a.scene)?;
    let dem_s = scene.dem.clone().ok_or("bench scene has no [dem] table")?;
    let base: &Path = a.scene.parent().unwrap_or(Path::new("."));
    let _ = base;
    let pack = Packing::read(&a.packing).map_err(|e| {
        format!("{e}; generate it with `dem-adapter deposit scenarios/packings/S10.toml --out scenarios/packings/S10.txt`")
    })?;
    let w0 = pack
        .get("container_width_m")
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(dem_s.container.width_m);
    println!(
        "# dem-adapter bench: {} (1 thread), pack {} tiled, {} runs × {} steps, median",
        cpu_model(),
        a.packing.display(),
        a.runs,
        a.steps
    );
    println!("# anchor: LAMMPS granular (spring–dashpot) ≈ 2e7 particle-steps/s per core");
    println!(
        "{:>7} {:>10} {:>12} {:>14} {:>10} {:>12} {:>9}",
        "disks", "backend", "µs/step", "p-steps/s", "contacts", "pass (ms)", "rebuilds"
    );
    for &n in &a.sizes {
        let tiles = n.div_ceil(pack.disks.len().max(1));
        let mut disks = Vec::with_capacity(n);
        'fill: for t in 0..tiles {
            for d in &pack.disks {
                if disks.len() == n {
                    break 'fill;
                }
                disks.push(Disk::at_rest([d[0] + t as f64 * w0, d[1]], d[2]));
            }
        }
        let mut sec = dem_s.clone();
        sec.container.width_m = w0 * tiles as f64;
        let radii: Vec<f64> = disks.iter().map(|d| d.radius).collect();
        for b in &a.backends {
            let backend = DemBackend::from_name(b).ok_or_else(|| format!("unknown backend {b}"))?;
            let (params, _) = setup::params(&sec, None, &radii, Some(backend))?;
            let mut dem = Dem::new(&disks, params)?;
            dem.advance(20)?;
            let r0 = dem.stats().rebuilds;
            let mut times = Vec::new();
            for _ in 0..a.runs {
                let t = Instant::now();
                dem.advance(a.steps)?;
                times.push(t.elapsed().as_secs_f64() / a.steps as f64);
            }
            let rebuilds = dem.stats().rebuilds - r0;
            let mut passes = Vec::new();
            for _ in 0..a.runs.max(3) {
                let t = Instant::now();
                dem.rebuild();
                passes.push(t.elapsed().as_secs_f64());
            }
            let per_step = median(times);
            println!(
                "{:>7} {:>10} {:>12.1} {:>14.3e} {:>10} {:>12.3} {:>9}",
                n,
                backend.name(),
                per_step * 1e6,
                n as f64 / per_step,
                dem.stats().contacts,
                median(passes) * 1e3,
                rebuilds
            );
        }
    }
    Ok(())
}
