//! The viscosity the lattice realises, from the decay of the Taylor–Green vortex and of a
//! shear wave (`[fluid.initial]`) against their exact Navier–Stokes decay rates
//! (`InitialFlow::decay_rate`): `E(t) ∝ exp(−2 ν k² t)` for the kinetic energy, `k² =
//! k_x² + k_y²` (Taylor–Green) or `k_y²` (shear wave), one period across an `N × N`
//! periodic lattice.
//!
//! The scheme's error in the decay rate is of second order in `k h = 2π/N` (e.g. Krüger et
//! al., *The Lattice Boltzmann Method*, Springer 2017, Sec. 4.5.1); the tests measure it
//! at N = 16, 32 and 64 (and 128 in an ignored test) and check the observed order and the
//! error at N = 64.

mod common;

use std::time::Instant;

use common::scene_from;
use lbm::kernel::fluid::Fluid;

/// Scene of an `n × n` periodic lattice at relaxation time `tau` (lattice units: h = c =
/// 1) holding `flow` (`[fluid.initial]` keys) of amplitude [`AMPLITUDE`].
fn scene(n: usize, tau: f64, collision: &str, precision: &str, flow: &str) -> String {
    let nu = (tau - 0.5) / 3.0;
    format!(
        r#"
[run]
steps = 1
[fluid]
nodes_x = {n}
nodes_y = {n}
spacing_m = 1.0
lattice_speed_m_s = 1.0
density_kg_m3 = 1.0
viscosity_m2_s = {nu:e}
collision = "{collision}"
precision = "{precision}"
initial = {{ kind = "{flow}", amplitude_m_s = {AMPLITUDE:e} }}
[fluid.boundaries]
left = {{ kind = "periodic" }}
right = {{ kind = "periodic" }}
bottom = {{ kind = "periodic" }}
top = {{ kind = "periodic" }}
"#
    )
}

/// The flows' amplitude, lattice units: small enough (Ma = 0.0017) that the equilibrium's
/// O(Ma²) error in the viscous stress lies far below the spatial error of every grid
/// (docs/validation.md gives the floor a larger amplitude leaves).
const AMPLITUDE: f64 = 0.001;

/// Kinetic energy `Σ ρ |u|² / 2` of the lattice, lattice units.
fn energy(fluid: &Fluid) -> f64 {
    let mut e = 0.0;
    for y in 0..fluid.geo.ny {
        for x in 0..fluid.geo.nx {
            let s = fluid.node(x, y);
            e += 0.5 * s.rho * (s.ux * s.ux + s.uy * s.uy);
        }
    }
    e
}

/// One measurement: the viscosity from the energy's decay between a tenth and half of the
/// velocity's decay time `1/(ν k²)` (the start leaves the equilibrium initialisation's
/// short transient behind), its relative error, and the wall time.
struct Decay {
    nu_error: f64,
    seconds: f64,
}

fn measure(n: usize, tau: f64, collision: &str, precision: &str, flow: &str) -> Decay {
    let scene = scene_from(&scene(n, tau, collision, precision, flow));
    let section = scene.fluid.as_ref().expect("a [fluid] table");
    section
        .validate(&scene.run, &scene.probe)
        .unwrap_or_else(|e| panic!("{e}"));
    let initial = section.initial.expect("an initial flow");
    let nu = (tau - 0.5) / 3.0;
    let size = section.size_m();
    let rate = initial.decay_rate(nu, size);
    let (t1, t2) = ((0.1 / rate).round() as usize, (0.5 / rate).round() as usize);
    let start = Instant::now();
    let mut fluid = Fluid::from_scene(section);
    for _ in 0..t1 {
        fluid.step();
    }
    let e1 = energy(&fluid);
    for _ in t1..t2 {
        fluid.step();
    }
    let e2 = energy(&fluid);
    let measured = (e1 / e2).ln() / (2.0 * (t2 - t1) as f64) / (rate / nu);
    Decay {
        nu_error: (measured - nu) / nu,
        seconds: start.elapsed().as_secs_f64(),
    }
}

/// Observed order of convergence between successive errors of grids refined by 2.
fn orders(errors: &[f64]) -> Vec<f64> {
    errors
        .windows(2)
        .map(|w| (w[0].abs() / w[1].abs()).log2())
        .collect()
}

/// Both flows, BGK and MRT, at τ = 0.8 and 0.55, on the grids `ns`: prints the table rows
/// and checks second order in 1/N between the two finest grids (observed order 2 ± 0.3)
/// and an error below 0.5 % at N = 64.
fn decay_table(ns: &[usize]) {
    println!("| flow | collision | τ | N | ν error | order | wall time |");
    println!("|---|---|---|---|---|---|---|");
    for flow in ["taylor_green", "shear_wave"] {
        for collision in ["bgk", "mrt"] {
            for tau in [0.8, 0.55] {
                let runs: Vec<Decay> = ns
                    .iter()
                    .map(|&n| measure(n, tau, collision, "f64", flow))
                    .collect();
                let errors: Vec<f64> = runs.iter().map(|r| r.nu_error).collect();
                let order = orders(&errors);
                for (k, (n, r)) in ns.iter().zip(&runs).enumerate() {
                    let p = if k == 0 {
                        "–".to_string()
                    } else {
                        format!("{:.2}", order[k - 1])
                    };
                    println!(
                        "| {flow} | {collision} | {tau} | {n} | {:+.3e} | {p} | {:.2} s |",
                        r.nu_error, r.seconds
                    );
                }
                let last = order[order.len() - 1];
                assert!(
                    (1.7..=2.3).contains(&last),
                    "{flow} {collision} τ = {tau}: orders {order:?}, errors {errors:?}"
                );
                let at64 = ns.iter().position(|&n| n == 64).expect("N = 64 measured");
                assert!(
                    errors[at64].abs() < 5e-3,
                    "{flow} {collision} τ = {tau}: error at N = 64 {:e}",
                    errors[at64]
                );
            }
        }
    }
}

#[test]
fn decay_rates_converge_at_second_order_to_the_viscosity() {
    decay_table(&[16, 32, 64]);
}

/// The table of docs/validation.md, up to N = 128 (about a minute):
/// `cargo test --release -p lbm-service --test decay -- --ignored --nocapture`.
#[test]
#[ignore]
fn decay_table_to_n128() {
    decay_table(&[16, 32, 64, 128]);
}

/// f32 storage changes the measured viscosity by less than a tenth of the f64 scheme's own
/// error at N = 64.
#[test]
fn f32_storage_leaves_the_decay_rate_to_the_scheme() {
    for collision in ["bgk", "mrt"] {
        let e64 = measure(64, 0.8, collision, "f64", "taylor_green").nu_error;
        let e32 = measure(64, 0.8, collision, "f32", "taylor_green").nu_error;
        println!("taylor_green {collision} N = 64: f64 {e64:+.3e}, f32 {e32:+.3e}");
        assert!(
            (e32 - e64).abs() < 0.1 * e64.abs(),
            "{collision}: f64 {e64:e}, f32 {e32:e}"
        );
    }
}
