//! `dem-adapter stability`: a sweep of the time step factor λ (`Δt_D = λ Δt_cr`, paper
//! Eq. 20) and of the stiffness `k_n`, each point a deposition of a packing scene (by
//! default S2, 1 022 disks, released from the grid), run for a fixed simulated time. A
//! point is stable when no guard fired (overlap above `dem.guards.max_overlap_fraction`
//! of the radius, or a NaN); the table gives the largest overlap reached, or the step
//! and the particle at which the run was stopped, and the kinetic energy per particle
//! over `m̄ |g_eff| d` at the end (the deposition's rest criterion is 1e-7).

use std::path::PathBuf;

use scene::Scene;

use dem::setup;
use dem::Dem;

/// Arguments of `dem-adapter stability`.
#[derive(clap::Args)]
pub struct StabilityArgs {
    /// Deposition scene.
    #[arg(long, default_value = "scenarios/packings/S2.toml")]
    scene: PathBuf,
    /// Time step factors λ.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.02,0.05,0.1,0.15,0.2,0.25,0.3,0.4"
    )]
    lambdas: Vec<f64>,
    /// Stiffnesses k_n (N/m²).
    #[arg(long, value_delimiter = ',', default_value = "1e4,1e5,1e6")]
    stiffness: Vec<f64>,
    /// Simulated time per point (s).
    #[arg(long, default_value_t = 0.6)]
    duration_s: f64,
}

/// Runs the sweep and prints a Markdown table.
pub fn run(a: &StabilityArgs) -> Result<(), Box<dyn std::error::Error>> {
    let scene = Scene::load(&a.scene)?;
    let base = a.scene.parent().unwrap_or(std::path::Path::new("."));
    let dem0 = scene.dem.clone().ok_or("no [dem] table")?;
    let d_mean = dem0.deposit.as_ref().map_or(2e-3, |d| d.mean_diameter_m);
    println!(
        "Scene `{}`, {} s simulated per point, guard `max_overlap_fraction` = {}.\n",
        a.scene.display(),
        a.duration_s,
        dem0.guards.max_overlap_fraction
    );
    println!("| k_n (N/m²) | λ | Δt_D (s) | result | max overlap / r | KE ratio at end |");
    println!("|---|---|---|---|---|---|");
    for &k in &a.stiffness {
        for &lambda in &a.lambdas {
            let mut s = scene.clone();
            if let Some(d) = s.dem.as_mut() {
                d.contact.normal_stiffness_n_m2 = k;
                d.time_step_factor = lambda.min(1.0);
                d.time_step_s = None;
            }
            let setup = setup::load(&s, base, None)?;
            let dt = setup.params.dt;
            let steps = (a.duration_s / dt).ceil() as u64;
            let mut max_frac = 0.0_f64;
            let mut ke = f64::NAN;
            let result = match Dem::new(&setup.disks, setup.params.clone()) {
                Err(e) => format!("refused at start: {e}"),
                Ok(mut dem) => {
                    let mut out = String::from("stable");
                    for _ in 0..steps {
                        if let Err(e) = dem.advance(1) {
                            out = format!(
                                "**blew up** at step {} ({})",
                                e.step,
                                match e.kind {
                                    dem::model::BlowUpKind::Overlap { fraction, .. } =>
                                        format!("overlap {fraction:.2} r, particle {}", e.particle),
                                    dem::model::BlowUpKind::NotFinite =>
                                        format!("NaN, particle {}", e.particle),
                                }
                            );
                            break;
                        }
                        max_frac = max_frac.max(dem.stats().max_overlap_fraction);
                    }
                    ke = dem::deposit::kinetic_energy_ratio(&dem, d_mean);
                    out
                }
            };
            println!("| {k:e} | {lambda} | {dt:.3e} | {result} | {max_frac:.4} | {ke:.1e} |");
        }
    }
    Ok(())
}
