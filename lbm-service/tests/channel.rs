//! Plane channel flows against exact Navier–Stokes solutions (`reference/analytic_plane_*.csv`).
//!
//! Walls are half-way bounce-back, so with `N` fluid nodes across the walls lie at y = 0 and
//! y = H = N h and node j sits at (j + ½) h.

mod common;

use common::{lerp, max_or_nan, scene_from, Table};
use lbm::kernel::fluid::Fluid;

/// Scene text of a channel `N` nodes high, `nx` long, relaxation time `tau`, with the
/// collision keys (e.g. `collision = "bgk"`), other `[fluid]` extras and boundaries. Lattice speed 1 m/s, H = 1 m.
fn channel(
    n: usize,
    nx: usize,
    tau: f64,
    collision: &str,
    extra: &str,
    boundaries: &str,
) -> String {
    let h = 1.0 / n as f64;
    let nu = (tau - 0.5) * h / 3.0;
    format!(
        r#"
[run]
steps = 1
[fluid]
nodes_x = {nx}
nodes_y = {n}
spacing_m = {h:e}
lattice_speed_m_s = 1.0
density_kg_m3 = 1.0
viscosity_m2_s = {nu:e}
{collision}
{extra}
[fluid.boundaries]
{boundaries}
"#
    )
}

/// Steps `fluid` for at least two viscous times `H²/ν` (and two acoustic crossings), then
/// until the velocity at the centre changes by less than `tol` (relative) per 100 steps.
fn settle_to(fluid: &mut Fluid, x: usize, nu_lat: f64, tol: f64) {
    let (nx, ny) = (fluid.geo.nx as f64, fluid.geo.ny as f64);
    let warm = (2.0 * ny * ny / nu_lat).max(4.0 * nx) as u64;
    for _ in 0..warm {
        fluid.step();
    }
    let y = fluid.geo.ny / 2;
    let mut last = f64::NAN;
    for _ in 0..20_000 {
        for _ in 0..100 {
            fluid.step();
        }
        let u = fluid.node(x, y).ux;
        if (u - last).abs() < tol * u.abs().max(1e-30) {
            return;
        }
        last = u;
    }
    panic!("the channel did not settle");
}

/// [`settle_to`] a relative change of 1e-13 per 100 steps.
fn settle(fluid: &mut Fluid, x: usize, nu_lat: f64) {
    settle_to(fluid, x, nu_lat, 1e-13);
}

/// Relative L2 error of the column `x` against `u(y) = u_max · r(y/H)`, where `r` is the
/// reference profile `u/u_max` of `analytic_plane_poiseuille.csv`, interpolated between its
/// rows where needed (the 0.05-spaced table is exactly the parabola 4η(1 − η), so the
/// interpolation error is the only approximation: it is bounded by max|r''| Δη²/8 = 2.5e-3
/// and therefore the comparison uses the parabola the table tabulates, checked against the
/// table to 1e-6 first).
fn poiseuille_error(fluid: &Fluid, x: usize, u_max: f64) -> f64 {
    let t = Table::reference("analytic_plane_poiseuille.csv");
    let (eta, r) = (t.num("eta_y_over_H"), t.num("u_over_umax"));
    for (e, v) in eta.iter().zip(&r) {
        assert!(
            (4.0 * e * (1.0 - e) - v).abs() < 1e-6,
            "reference row η = {e} is not the parabola"
        );
    }
    let n = fluid.geo.ny;
    let (mut num, mut den) = (0.0, 0.0);
    for j in 0..n {
        let e = (j as f64 + 0.5) / n as f64;
        let exact = u_max * 4.0 * e * (1.0 - e);
        let u = fluid.node(x, j).ux;
        num += (u - exact).powi(2);
        den += exact * exact;
    }
    (num / den).sqrt()
}

/// Force-driven channel: body force G, `u_max = G H²/(8 ρ ν)` (lattice units).
fn force_driven(n: usize, tau: f64, collision: &str) -> f64 {
    force_driven_to(n, tau, collision, 1e-13)
}

/// [`force_driven`], settled to a relative change `tol` per 100 steps.
fn force_driven_to(n: usize, tau: f64, collision: &str, tol: f64) -> f64 {
    let u_max_lat = 0.02;
    let nu_lat = (tau - 0.5) / 3.0;
    let g_lat = 8.0 * nu_lat * u_max_lat / (n * n) as f64;
    // Lattice force density g_lat = G Δt²/(ρ h) with ρ = 1, c = 1, h = 1/n: G = g_lat · n.
    let extra = format!("body_force_n_m3 = [{:e}, 0.0]", g_lat * n as f64);
    let b = r#"left = { kind = "periodic" }
right = { kind = "periodic" }
bottom = { kind = "wall" }
top = { kind = "wall" }"#;
    let scene = scene_from(&channel(n, 3, tau, collision, &extra, b));
    let mut fluid = Fluid::from_scene(scene.fluid.as_ref().expect("fluid"));
    settle_to(&mut fluid, 1, nu_lat, tol);
    poiseuille_error(&fluid, 1, u_max_lat)
}

/// Pressure-driven channel: Zou–He pressure at both ends. Returns the relative L2 error
/// of the mid-channel profile against Poiseuille's solution for the pressure gradient
/// measured over the middle half of the channel, `G = −c_s² Δρ/Δx`, and the ratio of that
/// gradient to the imposed `Δp / ((nx − 1) h)`. The Zou–He closure carries no information
/// on the non-hydrodynamic moments, so under MRT it leaves a Knudsen layer at each end with
/// a small pressure jump (0.1–0.2 % of Δp at τ = 0.8–1) that disturbs the profile over
/// about one channel height: the channel is 6 H long and Poiseuille's law is applied to the
/// developed, local gradient.
fn pressure_driven(n: usize, tau: f64, collision: &str) -> (f64, f64) {
    let nx = 6 * n + 1;
    let u_max_lat = 0.01;
    let nu_lat = (tau - 0.5) / 3.0;
    // Lattice pressure gradient dp/dx = c_s² dρ/dx; Δρ over nx − 1 links.
    let g_lat = 8.0 * nu_lat * u_max_lat / (n * n) as f64;
    let drho = 3.0 * g_lat * (nx - 1) as f64;
    // p = c_s² ρ_f (ρ − 1) with ρ_f = 1, c = 1.
    let dp = drho / 3.0;
    let b = format!(
        r#"left = {{ kind = "pressure", pressure_pa = {:e} }}
right = {{ kind = "pressure", pressure_pa = {:e} }}
bottom = {{ kind = "wall" }}
top = {{ kind = "wall" }}"#,
        0.5 * dp,
        -0.5 * dp
    );
    let scene = scene_from(&channel(n, nx, tau, collision, "", &b));
    let mut fluid = Fluid::from_scene(scene.fluid.as_ref().expect("fluid"));
    settle(&mut fluid, nx / 2, nu_lat);
    let (a, z) = (nx / 4, 3 * nx / 4);
    let g_local = -(fluid.node(z, n / 2).rho - fluid.node(a, n / 2).rho) / (z - a) as f64 / 3.0;
    // Mass flux ρu is uniform along the channel and the mid-channel density is 1 to
    // O(Δρ²), so the velocity there is the incompressible profile.
    let u_max = g_local * (n * n) as f64 / (8.0 * nu_lat);
    (poiseuille_error(&fluid, nx / 2, u_max), g_local / g_lat)
}

const BGK: &str = r#"collision = "bgk""#;
const MRT_DEFAULT: &str = r#"collision = "mrt""#;

fn sci(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.3e}"))
        .collect::<Vec<_>>()
        .join(" / ")
}

fn order(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

/// MRT with the default s_q (Λ = 3/16) makes half-way bounce-back exact for the parabola:
/// no wall slip, so what is left is the scheme's weak compressibility at u_max = 0.02 c
/// and the steady-state tolerance. The figure docs/validation.md records: relative L2 2.4e-7.
/// Bound 5e-7, twice that, for another target's rounding and a settle that stops at
/// another multiple of 100 steps; the τ-dependent slip of BGK (4.5e-4 at N = 32, below)
/// fails it by three orders of magnitude.
#[test]
fn force_driven_poiseuille_mrt_is_exact_at_32_nodes() {
    let e = force_driven(32, 0.8, MRT_DEFAULT);
    println!("force-driven MRT N=32: relative L2 {e:.3e}");
    assert!(e < 5e-7, "relative L2 error {e}");
}

/// The same channel with the populations stored in f32 (`fluid.precision`): the error
/// is that of f32 storage and of the f32 arithmetic of the interior nodes (the scheme is
/// exact here in f64, above). Measured 6.5e-6 (1.5e-5 when every node computed in f64);
/// the bound leaves a factor of about 3 on the larger for the other rounding of a target
/// without fused multiply–add (`collision::fma`).
#[test]
fn force_driven_poiseuille_mrt_in_f32() {
    let mrt_f32 = "collision = \"mrt\"\nprecision = \"f32\"";
    let e = force_driven_to(32, 0.8, mrt_f32, 1e-7);
    println!("force-driven MRT N=32, f32: relative L2 {e:.3e}");
    assert!(e < 5e-5, "relative L2 error {e}");
}

/// The figure docs/validation.md records: relative L2 1.68e-4, developed/imposed gradient
/// 0.99864. Bounds: 2.5e-4 and 2e-3, the measured figures plus half, for another target's
/// rounding and a settle that stops at another step (the run is deterministic otherwise);
/// the error is that of the Zou–He ends' Knudsen layer reaching the mid-channel profile
/// (4.8e-3 in a 2 H long channel, docs/validation.md), so a change of the closure or of
/// the channel shows.
#[test]
fn pressure_driven_poiseuille_mrt_at_32_nodes() {
    let (e, ratio) = pressure_driven(32, 0.8, MRT_DEFAULT);
    println!(
        "pressure-driven MRT N=32: relative L2 {e:.3e}, developed/imposed gradient {ratio:.5}"
    );
    assert!(e < 2.5e-4, "relative L2 error {e}");
    assert!(
        (ratio - 1.0).abs() < 2e-3,
        "developed gradient {ratio} of the imposed one"
    );
}

/// BGK at fixed τ = 1 has the τ-dependent wall slip of half-way bounce-back, an error
/// ∝ 1/N² (He, Zou, Luo & Dembo 1997, J. Stat. Phys. 87:115): the observed order over
/// N = 16, 32, 64 must be 2 within 0.1.
#[test]
fn force_driven_poiseuille_bgk_converges_at_second_order() {
    let e: Vec<f64> = [16, 32, 64]
        .iter()
        .map(|&n| force_driven(n, 1.0, BGK))
        .collect();
    let p = order(&e);
    println!("force-driven BGK τ=1: errors {}, orders {p:.3?}", sci(&e));
    assert!(p.iter().all(|&q| (q - 2.0).abs() < 0.1), "orders {p:?}");
    // Measured 4.46e-4 at N = 32; bound: that plus half.
    assert!(e[1] < 7e-4, "error at N = 32: {}", e[1]);
}

/// Pressure-driven BGK at τ = 1 over N = 16, 32, 64: at least second order.
#[test]
fn pressure_driven_poiseuille_bgk_converges_at_second_order() {
    let e: Vec<f64> = [16, 32, 64]
        .iter()
        .map(|&n| pressure_driven(n, 1.0, BGK).0)
        .collect();
    let p = order(&e);
    println!(
        "pressure-driven BGK τ=1: errors {}, orders {p:.3?}",
        sci(&e)
    );
    // Two error terms (the τ-dependent wall slip ∝ 1/N² and the Zou–He end layers, whose
    // influence on the local gradient falls faster) make the observed order 2.3–3 here:
    // demand at least second order.
    assert!(p.iter().all(|&q| q > 1.9), "orders {p:?}");
    // Measured 8.52e-4 at N = 32; bound: that plus half.
    assert!(e[1] < 1.3e-3, "error at N = 32: {}", e[1]);
}

/// Couette start-up: the upper wall moves at U from t = 0. Profiles at t* = ν t / H²
/// = 0.01 … 0.5 and steady against the exact series in `analytic_plane_couette_startup.csv`.
/// The early profiles have a boundary layer √(ν t) ≈ 0.1 H = 6 nodes thick, whose
/// discretisation error dominates: docs/validation.md records a max deviation
/// of 7.6e-4 U at t* = 0.01, falling to 6.5e-8 U at steady state. Bound 1e-3 U, the
/// measured figure plus 30 % for another target's rounding (the run is deterministic
/// otherwise).
#[test]
fn couette_startup_matches_exact_series() {
    let n = 64;
    let tau = 0.8;
    let u_wall = 0.05;
    let b = format!(
        r#"left = {{ kind = "periodic" }}
right = {{ kind = "periodic" }}
bottom = {{ kind = "wall" }}
top = {{ kind = "moving_wall", velocity_m_s = [{u_wall}, 0.0] }}"#
    );
    let scene = scene_from(&channel(n, 3, tau, MRT_DEFAULT, "", &b));
    let mut fluid = Fluid::from_scene(scene.fluid.as_ref().expect("fluid"));
    let nu_lat = (tau - 0.5) / 3.0;
    let t = Table::reference("analytic_plane_couette_startup.csv");
    let eta = t.num("eta");
    let mut step = 0u64;
    let mut worst: f64 = 0.0;
    for (col, tstar) in [
        ("u_over_U_tstar_0.01", 0.01),
        ("u_over_U_tstar_0.02", 0.02),
        ("u_over_U_tstar_0.05", 0.05),
        ("u_over_U_tstar_0.1", 0.1),
        ("u_over_U_tstar_0.2", 0.2),
        ("u_over_U_tstar_0.5", 0.5),
        ("u_over_U_steady", 5.0),
    ] {
        let target = (tstar * (n * n) as f64 / nu_lat).round() as u64;
        while step < target {
            fluid.step();
            step += 1;
        }
        let ys: Vec<f64> = (0..n).map(|j| (j as f64 + 0.5) / n as f64).collect();
        let us: Vec<f64> = (0..n).map(|j| fluid.node(1, j).ux / u_wall).collect();
        let r = t.num(col);
        let dev = max_or_nan(
            eta.iter()
                .zip(&r)
                .filter(|(e, _)| **e > 0.0 && **e < 1.0)
                .map(|(e, v)| (lerp(&ys, &us, *e) - v).abs()),
        );
        println!("Couette t* = {tstar}: max deviation {dev:.2e} U");
        worst = max_or_nan([worst, dev]);
    }
    assert!(worst < 1e-3, "max deviation {worst} U");
}

/// A force-driven channel between two `[[fluid.obstacle]]` rectangles placed off the
/// lattice: `n` fluid rows, the walls `q` of a link beyond the first and last (at
/// y = 1.5 − q and n + ½ + q, lattice units, H = n + 1 − 2q), on a lattice periodic on
/// all sides (`n + 2` rows, the solid rows 0 and n + 1 adjacent across the wrap). Returns
/// the relative L2 error of the profile against `u = G (y − y₀)(y₁ − y) / (2 ρ ν)` and the
/// relative change of the fluid's mass over the run.
fn off_lattice_channel(n: usize, q: f64, boundary: &str) -> (f64, f64) {
    let (tau, u_max) = (0.8, 0.02);
    let nu = (tau - 0.5) / 3.0;
    let (y0, y1) = (1.5 - q, n as f64 + 0.5 + q);
    let g = 8.0 * nu * u_max / (y1 - y0).powi(2);
    let text = format!(
        r#"
[run]
steps = 1
[fluid]
nodes_x = 3
nodes_y = {ny}
spacing_m = 1.0
lattice_speed_m_s = 1.0
density_kg_m3 = 1.0
viscosity_m2_s = {nu:e}
body_force_n_m3 = [{g:e}, 0.0]
obstacle_boundary = "{boundary}"
[fluid.boundaries]
left = {{ kind = "periodic" }}
right = {{ kind = "periodic" }}
bottom = {{ kind = "periodic" }}
top = {{ kind = "periodic" }}
[[fluid.obstacle]]
shape = "rectangle"
min_m = [-1.0, -1.0]
max_m = [4.0, {y0:e}]
[[fluid.obstacle]]
shape = "rectangle"
min_m = [-1.0, {y1:e}]
max_m = [4.0, {top:e}]
"#,
        ny = n + 2,
        top = n as f64 + 3.0,
    );
    let scene = scene_from(&text);
    let mut fluid = Fluid::from_scene(scene.fluid.as_ref().expect("fluid"));
    let mass = |f: &Fluid| (1..=n).map(|j| f.node(1, j).rho).sum::<f64>();
    let m0 = mass(&fluid);
    settle_to(&mut fluid, 1, nu, 1e-12);
    let (mut num, mut den) = (0.0, 0.0);
    for j in 1..=n {
        let y = j as f64 + 0.5;
        let exact = g * (y - y0) * (y1 - y) / (2.0 * nu);
        num += (fluid.node(1, j).ux - exact).powi(2);
        den += exact * exact;
    }
    ((num / den).sqrt(), mass(&fluid) / m0 - 1.0)
}

/// Walls off the lattice (q = 0.3 of a link beyond the outer fluid rows, MRT, τ = 0.8):
/// the staircase puts them half-way, 0.2 of a link too far out, an error ∝ 1/N (first
/// order); interpolated bounce-back (`obstacle_boundary = "bouzidi"`) places them where
/// they are and leaves the second-order error of its linear interpolation. Over N = 8, 16,
/// 32 the observed orders must lie within 0.3 of 1 and of 2, the Bouzidi error at N = 32
/// below its measured figure (docs/validation.md) plus a half. About a second.
#[test]
fn off_lattice_walls_converge_at_second_order_with_bouzidi() {
    let ns = [8, 16, 32];
    let run = |boundary: &str| -> (Vec<f64>, Vec<f64>) {
        ns.iter()
            .map(|&n| off_lattice_channel(n, 0.3, boundary))
            .unzip()
    };
    let (stair, _) = run("staircase");
    let (bouzidi, drift) = run("bouzidi");
    let (ps, pb) = (order(&stair), order(&bouzidi));
    println!(
        "off-lattice channel, q = 0.3: staircase {} (orders {ps:.3?}), bouzidi {} (orders \
         {pb:.3?}), bouzidi mass drift {}",
        sci(&stair),
        sci(&bouzidi),
        sci(&drift)
    );
    assert!(
        ps.iter().all(|&p| (p - 1.0).abs() < 0.3),
        "staircase {ps:?}"
    );
    assert!(pb.iter().all(|&p| (p - 2.0).abs() < 0.3), "bouzidi {pb:?}");
    // Measured at N = 32: staircase 3.51e-2, bouzidi 1.55e-3.
    assert!(
        bouzidi[2] < 2.3e-3,
        "bouzidi error at N = 32: {}",
        bouzidi[2]
    );
    assert!(stair[2] > 0.02, "staircase error at N = 32: {}", stair[2]);
    // Mass: the interpolated links return what they took only in the steady state;
    // measured 9.0e-9 relative at N = 32.
    assert!(drift.iter().all(|d| d.abs() < 1e-5), "mass drift {drift:?}");
}
