//! `lbm-service work-precision`: drag error against resolution and coupling choices for a
//! fixed disk in a periodic array, with the wall time of each run.

use clap::Args;
use lbm::periodic_array::run;
use protocol::scene::coupling::SolidFraction;

/// Options of `lbm-service work-precision`.
#[derive(Args)]
pub struct StudyArgs {
    /// Solid fraction of the array, c = π R² / L².
    #[arg(long, default_value_t = 0.1)]
    c: f64,
    /// Relaxation time.
    #[arg(long, default_value_t = 1.0)]
    tau: f64,
    /// Steady criterion: relative change of the superficial velocity per 500 steps.
    #[arg(long, default_value_t = 1e-7)]
    tol: f64,
    /// Largest resolution R/h of the sweep (5, 10, 20, 40 by default).
    #[arg(long, default_value_t = 40.0)]
    max_r: f64,
}

pub fn study(a: &StudyArgs) -> Result<(), String> {
    if !(a.c > 0.0 && a.c < 0.5) || a.tau <= 0.5 {
        return Err("--c must lie in (0, 0.5) and --tau exceed 0.5".into());
    }
    println!("Fixed disk in a square periodic array, c = {}, MRT τ = {}, Sangani & Acrivos (1982) reference:", a.c, a.tau);
    println!();
    println!("| R/h | L (nodes) | hydraulic k | solid fraction | K = F/(μU) | K_ref | error | steps | wall time (s) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut cases = Vec::new();
    for r in [5.0, 10.0, 20.0, 40.0]
        .into_iter()
        .filter(|r| *r <= a.max_r)
    {
        cases.push((r, 1.0, SolidFraction::Exact));
        cases.push((r, 1.0, SolidFraction::CellCentre));
        if r == 10.0 {
            cases.push((r, 0.8, SolidFraction::Exact));
        }
    }
    for (r, k, m) in cases {
        let d = run(r, a.c, k, m, a.tau, a.tol);
        println!(
            "| {} | {} | {k} | {m:?} | {:.4} | {:.4} | {:+.2} % | {} | {:.2} |",
            r,
            d.cells,
            d.k_measured,
            d.k_reference,
            100.0 * (d.k_measured / d.k_reference - 1.0),
            d.steps,
            d.wall_s
        );
    }
    Ok(())
}
