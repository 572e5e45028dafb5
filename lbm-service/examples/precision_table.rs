//! f32 against f64 storage of the populations (`fluid.precision`) on two in-process
//! validation cases: the error each precision leaves and the drift of the total mass, the
//! table by which a user chooses (docs/benchmarks.md, "f32 storage"). The run time of each
//! precision is `lbm-service bench`'s.
//!
//! `cargo run --release -p lbm-service --example precision_table [-- MASS_STEPS]`
//! (default 1 000 000 steps of the channel for the mass drift).

use lbm::kernel::boundary::Edge;
use lbm::kernel::fluid::Fluid;
use lbm::kernel::geometry::Geometry;
use lbm::kernel::storage::Precision;
use lbm::stability::{cavity, operator};

/// Total mass `Σ ρ` of the fluid nodes.
fn mass(fluid: &Fluid) -> f64 {
    let n = fluid.geo.nx * fluid.geo.ny;
    let (mut rho, mut ux, mut uy) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    fluid.fields(&mut rho, &mut ux, &mut uy);
    rho.iter().sum()
}

/// Force-driven channel of 32 nodes between walls (periodic along x), MRT at τ = 0.8,
/// `u_max = 0.02`: the relative L2 error of its profile against Poiseuille's parabola after
/// `settle` steps, and the relative mass drift after `mass_steps` steps.
fn channel(precision: Precision, settle: usize, mass_steps: usize) -> (f64, f64) {
    let (n, tau, u_max) = (32usize, 0.8, 0.02);
    let nu = (tau - 0.5) / 3.0;
    let g = 8.0 * nu * u_max / (n * n) as f64;
    let geo = Geometry::open(3, n, Edge::Periodic, Edge::Wall);
    let mut fluid = Fluid::with_precision(geo, operator(true, tau), [g, 0.0], [0.0; 2], precision);
    let m0 = mass(&fluid);
    for _ in 0..settle {
        fluid.step();
    }
    let (mut num, mut den) = (0.0, 0.0);
    for j in 0..n {
        let e = (j as f64 + 0.5) / n as f64;
        let exact = u_max * 4.0 * e * (1.0 - e);
        num += (fluid.node(1, j).ux - exact).powi(2);
        den += exact * exact;
    }
    for _ in settle..mass_steps {
        fluid.step();
    }
    ((num / den).sqrt(), (mass(&fluid) - m0).abs() / m0)
}

/// Lid-driven cavity, 129², Re 100 (lid 0.1, MRT), after `steps` steps: the vertical
/// centreline's `u / U` and the relative mass drift.
fn cavity_re100(precision: Precision, steps: usize) -> (Vec<f64>, f64) {
    let (n, u_lid) = (129usize, 0.1);
    let nu = u_lid * (n - 1) as f64 / 100.0;
    let mut fluid = cavity(n, n, operator(true, 3.0 * nu + 0.5), u_lid, precision);
    let m0 = mass(&fluid);
    for _ in 0..steps {
        fluid.step();
    }
    let profile = (0..n).map(|y| fluid.node(n / 2, y).ux / u_lid).collect();
    (profile, (mass(&fluid) - m0).abs() / m0)
}

fn main() {
    let mass_steps: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("MASS_STEPS is a step count"))
        .unwrap_or(1_000_000);
    let settle = 200_000.min(mass_steps);
    let cavity_steps = 60_000;
    println!("| case | f64 | f32 |\n|---|---|---|");
    let (e64, m64) = channel(Precision::F64, settle, mass_steps);
    let (e32, m32) = channel(Precision::F32, settle, mass_steps);
    println!(
        "| channel N = 32, Poiseuille L2 error after {settle} steps | {e64:.2e} | {e32:.2e} |"
    );
    println!("| channel, relative mass drift after {mass_steps} steps | {m64:.2e} | {m32:.2e} |");
    let (p64, c64) = cavity_re100(Precision::F64, cavity_steps);
    let (p32, c32) = cavity_re100(Precision::F32, cavity_steps);
    let diff = p64
        .iter()
        .zip(&p32)
        .map(|(a, b)| (a - b).abs())
        .fold(
            0.0,
            |m: f64, d| if d.is_nan() { f64::NAN } else { m.max(d) },
        );
    println!("| cavity 129², Re 100, max |u₃₂ − u₆₄| / U on the centreline after {cavity_steps} steps | 0 | {diff:.2e} |");
    println!("| cavity, relative mass drift after {cavity_steps} steps | {c64:.2e} | {c32:.2e} |");
}
