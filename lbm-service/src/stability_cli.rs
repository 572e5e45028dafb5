//! `lbm-service stability`: the cavity stability sweep as a Markdown table.

use clap::Args;
use lbm::stability::{trial, Trial};

/// Options of `lbm-service stability`.
#[derive(Args)]
pub struct StabilityArgs {
    /// Nodes per cavity side in the sweep.
    #[arg(long, default_value_t = 65)]
    n: usize,
    /// Lid transits `L/U` each sweep run lasts.
    #[arg(long, default_value_t = 20.0)]
    transits: f64,
    /// Lattice lid velocities of the sweep.
    #[arg(long, value_delimiter = ',', default_value = "0.05,0.1,0.173")]
    lids: Vec<f64>,
    /// Relaxation times τ of the sweep (e.g. 0.50375: set I of the fluidization scenes).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.52,0.51,0.505,0.502,0.5005"
    )]
    taus: Vec<f64>,
    /// Steps of the Re 10000, 257² contrast run (0 skips it).
    #[arg(long, default_value_t = 60_000)]
    contrast_steps: u64,
}

fn row(t: &Trial) -> String {
    format!(
        "| {} | {} | {:.3} | {:.3} | {:.4} | {:.0} | {} |",
        t.collision,
        t.n,
        t.u_lid,
        t.u_lid * 3f64.sqrt(),
        t.tau,
        t.re,
        match t.diverged_at {
            Some(s) => format!("diverged at step {s}"),
            None => format!("stable ({} steps)", t.steps),
        }
    )
}

pub fn stability(args: &StabilityArgs) -> Result<(), String> {
    if args.n < 5 || args.transits <= 0.0 {
        return Err("--n needs at least 5 and --transits must be positive".into());
    }
    if let Some(u) = args.lids.iter().find(|&&u| !(u > 0.0 && u < 0.5)) {
        return Err(format!(
            "--lids: {u} is not a lattice velocity in (0, 0.5); give e.g. --lids 0.05,0.1"
        ));
    }
    if let Some(t) = args.taus.iter().find(|&&t| !(t > 0.5 && t.is_finite())) {
        return Err(format!(
            "--taus: {t} is not a relaxation time above 1/2; give e.g. --taus 0.51,0.505"
        ));
    }
    println!("| collision | N | lid u (lattice) | Ma = u/c_s | τ | Re = uN/ν | outcome |");
    println!("|---|---|---|---|---|---|---|");
    for mrt in [false, true] {
        for &u in &args.lids {
            for &tau in &args.taus {
                let steps = (args.transits * args.n as f64 / u).ceil() as u64;
                println!("{}", row(&trial(mrt, args.n, u, tau, steps, 50)));
            }
        }
    }
    if args.contrast_steps > 0 {
        // Re 10000 on 257² at lid velocity 0.1: τ = ½ + 3 · 0.1 · 257 / 10000.
        let tau = 0.5 + 3.0 * 0.1 * 257.0 / 10_000.0;
        println!();
        println!(
            "Re 10000 cavity, 257², lid velocity 0.1 (τ = {tau:.5}), {} steps:",
            args.contrast_steps
        );
        println!();
        println!("| collision | N | lid u (lattice) | Ma = u/c_s | τ | Re = uN/ν | outcome |");
        println!("|---|---|---|---|---|---|---|");
        for mrt in [false, true] {
            println!(
                "{}",
                row(&trial(mrt, 257, 0.1, tau, args.contrast_steps, 50))
            );
        }
    }
    Ok(())
}
