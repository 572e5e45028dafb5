//! `lbm-service work-precision`: drag error against resolution and coupling choices for a
//! fixed disk in a periodic array, with the wall time of each run.

use clap::Args;
use lbm::kernel::coverage::SolidFraction;
use lbm::periodic_array::{run_with, ArrayCoupling};

/// Options of `lbm-service work-precision`.
#[derive(Args)]
pub struct StudyArgs {
    /// Solid fraction of the array, c = π R² / L², one of Sangani & Acrivos' tabulated
    /// values (0.05, 0.1, 0.2, … 0.75).
    #[arg(long, default_value_t = 0.1)]
    c: f64,
    /// Relaxation time.
    #[arg(long, default_value_t = 1.0)]
    tau: f64,
    /// Steady criterion: relative change of the superficial velocity per 500 steps.
    #[arg(long, default_value_t = 1e-7)]
    tol: f64,
    /// Largest resolution R/h of the sweep (4, 5, 8, 10, 20, 40 by default).
    #[arg(long, default_value_t = 40.0)]
    max_r: f64,
    /// Also run each resolution with the interpolated bounce-back coupling
    /// (`[coupling] method = "bouzidi"`), rows named `Bouzidi`.
    #[arg(long)]
    bouzidi: bool,
    /// MRT's energy-flux rate s_q instead of the scene default
    /// (`8 (2 − s_ν)/(8 − s_ν)`, held at 0.8 or above); `magic` for that expression
    /// unclamped, which puts a bounce-back wall of a straight channel exactly half-way
    /// (Λ = 3/16) at any τ.
    #[arg(long)]
    s_q: Option<String>,
}

pub fn study(a: &StudyArgs) -> Result<(), String> {
    if !(a.tau > 0.5 && a.tau <= 10.0) {
        return Err(format!("--tau {} must lie in (0.5, 10]", a.tau));
    }
    if !(a.tol > 0.0 && a.tol < 1.0) {
        return Err(format!("--tol {} must lie in (0, 1)", a.tol));
    }
    let s_nu = 1.0 / a.tau;
    let s_q = match a.s_q.as_deref() {
        None => None,
        Some("magic") => Some(8.0 * (2.0 - s_nu) / (8.0 - s_nu)),
        Some(v) => match v.parse::<f64>() {
            Ok(s) if s > 0.0 && s < 2.0 => Some(s),
            _ => return Err(format!("--s-q {v} must be `magic` or a rate in (0, 2)")),
        },
    };
    println!(
        "Fixed disk in a square periodic array, c = {}, MRT τ = {}{}, Re = U L/ν = 0.01, \
         against Sangani & Acrivos (1982), square array:",
        a.c,
        a.tau,
        s_q.map_or(String::new(), |s| format!(", s_q = {s:.6}"))
    );
    println!();
    println!("| R/h | L (nodes) | solid fraction | covered fraction | K = F/(μU) | K_ref | error | Re | steps | wall time (s) |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut cases = Vec::new();
    for r in [4.0, 5.0, 8.0, 10.0, 20.0, 40.0]
        .into_iter()
        .filter(|r| *r <= a.max_r)
    {
        cases.push((r, ArrayCoupling::Psm(SolidFraction::Exact)));
        // The hydraulic radii 0.8 R of R = 5 h and 10 h are resolution cases of the
        // exact fractions only.
        if r != 4.0 && r != 8.0 {
            cases.push((r, ArrayCoupling::Psm(SolidFraction::CellCentre)));
        }
        if a.bouzidi {
            cases.push((r, ArrayCoupling::Bouzidi));
        }
    }
    for (r, coupling) in cases {
        let d = run_with(r, a.c, coupling, a.tau, s_q, a.tol)?;
        let m = coupling.name();
        let error = if d.converged {
            format!("{:+.2} %", 100.0 * (d.k_measured / d.k_reference - 1.0))
        } else {
            "not converged".to_string()
        };
        println!(
            "| {:.2} | {} | {m} | {:.4} | {:.4} | {:.4} | {error} | {:.1e} | {} | {:.2} |",
            d.radius_h,
            d.cells,
            d.covered_fraction,
            d.k_measured,
            d.k_reference,
            d.reynolds,
            d.steps,
            d.wall_s
        );
    }
    Ok(())
}
