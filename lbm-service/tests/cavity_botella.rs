//! Lid-driven cavity at Re 1000 against the spectral solution of Botella & Peyret (1998),
//! Computers & Fluids 27:421, doi:10.1016/S0045-7930(98)00002-4: the extrema of the
//! centreline velocities and the stream-function minimum, from
//! `reference/botella_peyret1998_cavity_re1000.csv`.
//!
//! The scene is `scenarios/cavity/re1000.toml` as `scripts/cavity_convergence.py` (which
//! runs the grid and lid-speed study of docs/validation.md) resizes it: N × N nodes, N odd, so that both centrelines pass
//! through node centres, and probes at those centres; an extremum is that of the quartic
//! through the five nodes around the extreme node. Bounds: the measured error plus about
//! half (docs/validation.md), far below what the first-order corner error gave
//! (6.2 % on 65², 3.4 % on 129²).

mod common;

use common::{scenario, scratch, Table};
use lbm::run::{run_fluid, RunOptions, Status};
use scene::Scene;

/// `scenarios/cavity/re1000.toml` on `n × n` nodes at lattice lid speed `u_lat`, its
/// probes at the node centres of the two centrelines.
fn cavity_scene(n: usize, u_lat: f64) -> Scene {
    let mut scene = scenario("cavity/re1000.toml");
    let h = 1.0 / n as f64;
    let fluid = scene.fluid.as_mut().expect("fluid");
    (fluid.nodes_x, fluid.nodes_y, fluid.spacing_m) = (n, n, h);
    fluid.lattice_speed_m_s = 1.0 / u_lat;
    scene.run.steps = Some(20_000_000);
    scene.title = format!("lid-driven cavity, Re 1000, {n}x{n}, lattice lid speed {u_lat}");
    let (a, b) = (0.5 * h, 1.0 - 0.5 * h);
    for p in &mut scene.probe {
        (p.from_m, p.to_m) = match p.name.as_str() {
            "u_vertical" => ([0.5, a], [0.5, b]),
            _ => ([a, 0.5], [b, 0.5]),
        };
        p.points = n;
    }
    scene
}

/// The extreme value (`sign` +1 maximum, −1 minimum) of the quartic through the five
/// samples around the extreme sample of `(s, v)`, found on a fine subdivision of the
/// middle two intervals.
fn extremum(s: &[f64], v: &[f64], sign: f64) -> f64 {
    let k = (0..v.len())
        .max_by(|&a, &b| (sign * v[a]).total_cmp(&(sign * v[b])))
        .expect("samples")
        .clamp(2, v.len() - 3);
    let (xs, ys) = (&s[k - 2..k + 3], &v[k - 2..k + 3]);
    let quartic = |x: f64| {
        (0..5)
            .map(|i| {
                (0..5)
                    .filter(|&j| j != i)
                    .fold(ys[i], |t, j| t * (x - xs[j]) / (xs[i] - xs[j]))
            })
            .sum::<f64>()
    };
    (0..=4000)
        .map(|m| quartic(xs[1] + (xs[3] - xs[1]) * m as f64 / 4000.0))
        .fold(f64::NAN, |best, y| {
            if best.is_nan() || sign * y > sign * best {
                y
            } else {
                best
            }
        })
}

/// Runs the `n`² cavity and returns the relative errors of u_min, v_max, v_min, ψ_min.
fn relative_errors(n: usize, u_lat: f64) -> [f64; 4] {
    let out = scratch(&format!("botella{n}"));
    let summary = run_fluid(
        &cavity_scene(n, u_lat),
        &RunOptions {
            out: out.clone(),
            progress: false,
        },
    )
    .expect("run");
    assert_eq!(summary.status, Status::Converged, "{n}² did not converge");
    let (u_lid, l) = (
        summary.lid_speed_si.expect("cavity"),
        summary.length_si.expect("cavity"),
    );
    let line = |name: &str, coord: &str, comp: &str| {
        let t = Table::read(&out.join("probes").join(format!("{name}.csv")));
        let s: Vec<f64> = t.num(coord).iter().map(|c| c / l).collect();
        let v: Vec<f64> = t.num(comp).iter().map(|c| c / u_lid).collect();
        (s, v)
    };
    let (y, u) = line("u_vertical", "y", "ux");
    let (x, v) = line("v_horizontal", "x", "uy");
    let ours = [
        extremum(&y, &u, -1.0),
        extremum(&x, &v, 1.0),
        extremum(&x, &v, -1.0),
        summary.vortex_psi_m2_s.expect("vortex") / (u_lid * l),
    ];
    let r = Table::reference("botella_peyret1998_cavity_re1000.csv");
    let names = r.text("quantity").to_vec();
    let values = r.num("value");
    let reference = |q: &str| values[names.iter().position(|n| n == q).expect(q)];
    let errors = ["u_min", "v_max", "v_min", "psi_min"].map(|q| q.to_string());
    let mut e = [0.0; 4];
    for (k, q) in errors.iter().enumerate() {
        e[k] = ours[k] / reference(q) - 1.0;
    }
    println!(
        "RESULT {n}², lattice lid speed {u_lat}: u_min {:+.3} %, v_max {:+.3} %, v_min {:+.3} %, ψ_min {:+.3} % against Botella & Peyret; {} steps, {:.0} s",
        100.0 * e[0], 100.0 * e[1], 100.0 * e[2], 100.0 * e[3], summary.steps, summary.wall_time_s
    );
    let _ = std::fs::remove_dir_all(&out);
    e
}

fn assert_below(e: [f64; 4], bound: f64) {
    for (q, v) in ["u_min", "v_max", "v_min", "ψ_min"].iter().zip(e) {
        assert!(
            v.abs() < bound,
            "{q} off by {:.3} % (bound {:.2} %)",
            100.0 * v,
            100.0 * bound
        );
    }
}

/// Regression: the diagonal link of each top corner node, which meets the boundary at the
/// corner point, took the lid's velocity; the extrema then converged at first order and lay
/// 6.2 % low on this grid (`boundary::bounce_back::corner`). Measured now: +0.46, +0.52,
/// −0.13, +0.55 %.
#[test]
fn cavity_corner_links_keep_the_re1000_extrema_within_1_percent_on_65() {
    assert_below(relative_errors(65, 0.1), 0.01);
}

/// 129², about a minute: measured +0.017, +0.038, −0.123, +0.070 % (3.4 % before the fix).
#[test]
#[ignore = "about a minute; see docs/validation.md"]
fn cavity_re1000_extrema_within_0_2_percent_on_129() {
    assert_below(relative_errors(129, 0.1), 0.002);
}
