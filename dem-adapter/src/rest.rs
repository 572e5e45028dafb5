//! `dem-adapter rest`: how still a settled bed stays. A DEM-only scene that loads a
//! deposited packing (`packing_file`, e.g. `scenarios/packings/S10_rest.toml`) runs from
//! rest; after `--from-s` of simulated time (the bed's readjustment to its packing file),
//! over the window up to `--to-s` it measures:
//!
//! - the kinetic-energy floor: the kinetic energy per particle over `m̄ |g_eff| d`
//!   ([`dem::deposit::kinetic_energy_ratio`], the ratio of docs/dem.md), sampled every
//!   `--every-steps` steps (median, mean and maximum over the window);
//! - the creep: each disk's displacement between the window's ends, over `d` (mean and
//!   maximum over the disks);
//! - the friction at the end of the window: the contacts whose tangential force sits on the
//!   Coulomb bound `μ F_n`, and those whose tangential force changes sign from one step to
//!   the next (both from [`Dem::contacts`], recomputed with the full-step velocities).
//!
//! `d` is the mean diameter of the packing.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use scene::Scene;

use dem::deposit::kinetic_energy_ratio;
use dem::setup;
use dem::Dem;

/// Arguments of `dem-adapter rest`.
#[derive(clap::Args)]
pub struct RestArgs {
    /// DEM-only scene with a `packing_file`.
    scene: PathBuf,
    /// Start of the measuring window (s of simulated time).
    #[arg(long, default_value_t = 0.2)]
    from_s: f64,
    /// End of the measuring window (s).
    #[arg(long, default_value_t = 0.5)]
    to_s: f64,
    /// Steps between two samples of the kinetic energy.
    #[arg(long, default_value_t = 100)]
    every_steps: u64,
    /// Contact detector (overrides `dem.backend`).
    #[arg(long)]
    backend: Option<String>,
}

/// Tangential forces of the current contacts, keyed by `(wall, i, j)`, with their
/// Coulomb bound.
fn tangential(dem: &Dem) -> HashMap<(bool, usize, usize), (f64, f64)> {
    let law = dem.params().law;
    dem.contacts()
        .iter()
        .map(|c| {
            let mu = if c.wall {
                law.wall_tangential.mu
            } else {
                law.tangential.mu
            };
            (
                (c.wall, c.i, c.j),
                (c.force.tangential, mu * c.force.normal.max(0.0)),
            )
        })
        .collect()
}

/// Runs the measurement and prints one block of results.
pub fn run(a: &RestArgs) -> Result<(), Box<dyn std::error::Error>> {
    if !(a.from_s >= 0.0 && a.to_s > a.from_s) {
        return Err(format!(
            "--from-s {} --to-s {}: need 0 <= from < to; fix: e.g. --from-s 0.2 --to-s 0.5",
            a.from_s, a.to_s
        )
        .into());
    }
    if a.every_steps == 0 {
        return Err("--every-steps 0: need at least 1".into());
    }
    let scene = Scene::load(&a.scene)?;
    let base = a.scene.parent().unwrap_or(Path::new("."));
    let backend = match &a.backend {
        None => None,
        Some(n) => Some(
            scene::dem::DemBackend::from_name(n)
                .ok_or_else(|| format!("--backend {n}: expected `cell_list` or `rapier`"))?,
        ),
    };
    let s = setup::load(&scene, base, backend)?;
    let mut dem = Dem::new(&s.disks, s.params)?;
    let dt = dem.dt();
    let d_mean = 2.0 * dem.radii().iter().sum::<f64>() / dem.len().max(1) as f64;
    let from = (a.from_s / dt).round() as u64;
    let to = (a.to_s / dt).round() as u64;
    dem.advance(from)?;
    let start = dem.positions().to_vec();
    let mut ke = Vec::new();
    while dem.step_count() < to {
        let n = a.every_steps.min(to - dem.step_count());
        dem.advance(n)?;
        ke.push(kinetic_energy_ratio(&dem, d_mean));
    }
    let disp: Vec<f64> = dem
        .positions()
        .iter()
        .zip(&start)
        .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() / d_mean)
        .collect();
    let before = tangential(&dem);
    dem.advance(1)?;
    let after = tangential(&dem);
    let loaded: Vec<_> = after.iter().filter(|(_, &(_, b))| b > 0.0).collect();
    let at_bound = loaded
        .iter()
        .filter(|(_, &(f, b))| f.abs() >= (1.0 - 1e-9) * b)
        .count();
    let flips = loaded
        .iter()
        .filter(|(k, &(f, _))| before.get(k).is_some_and(|&(g, _)| f * g < 0.0))
        .count();
    let mut sorted = ke.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN);
    let mean_ke = ke.iter().sum::<f64>() / ke.len().max(1) as f64;
    let max_ke = sorted.last().copied().unwrap_or(f64::NAN);
    let mean_disp = disp.iter().sum::<f64>() / disp.len().max(1) as f64;
    let max_disp = disp.iter().fold(0.0_f64, |m, &x| m.max(x));
    let n_loaded = loaded.len().max(1) as f64;
    println!(
        "{}: {} disks, dt = {dt:e} s, window {} - {} s ({} steps), d = {d_mean:e} m",
        a.scene.display(),
        dem.len(),
        a.from_s,
        a.to_s,
        to - from
    );
    println!(
        "  KE ratio over the window: median {median:.3e}, mean {mean_ke:.3e}, max {max_ke:.3e}"
    );
    println!("  displacement over the window / d: mean {mean_disp:.3e}, max {max_disp:.3e}");
    println!(
        "  loaded contacts at the end: {}, at the Coulomb bound {:.1} %, F_t changing sign in one step {:.1} %",
        loaded.len(),
        100.0 * at_bound as f64 / n_loaded,
        100.0 * flips as f64 / n_loaded
    );
    Ok(())
}
