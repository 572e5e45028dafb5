//! The loads on static obstacles by momentum exchange (`Fluid::obstacle_loads`) against the
//! momentum balance they must close: on a lattice periodic on all sides, the obstacles are
//! the only solid the fluid can push, so at steady state the body force put into the fluid,
//! `g N_fluid` per step, is what the obstacles take (and, at every step, what the wall
//! force of `momentum_balance`, which sums the same links in another order, counts).

mod common;

use common::scene_from;
use lbm::kernel::coverage::SolidFraction;
use lbm::kernel::fluid::Fluid;
use lbm::kernel::psm::{Disk, ParticleMap};

const SCENE: &str = r#"
[run]
steps = 1
[fluid]
nodes_x = 60
nodes_y = 41
spacing_m = 1.0
lattice_speed_m_s = 1.0
density_kg_m3 = 1.0
viscosity_m2_s = 0.1
body_force_n_m3 = [1e-6, 0.0]
[fluid.boundaries]
left = { kind = "periodic" }
right = { kind = "periodic" }
bottom = { kind = "periodic" }
top = { kind = "periodic" }
[[fluid.obstacle]]
shape = "circle"
center_m = [15.0, 20.5]
radius_m = 6.0
[[fluid.obstacle]]
shape = "rectangle"
min_m = [40.0, 5.0]
max_m = [46.0, 12.0]
"#;

/// [`SCENE`] with `obstacle_boundary = boundary`, stepped to steady state: the obstacles'
/// force against the wall force every 1000 steps, then against the body force. Returns
/// the relative change of the fluid's mass over the run.
fn obstacles_take_the_body_force(boundary: &str) -> f64 {
    let text = SCENE.replace(
        "viscosity_m2_s = 0.1",
        &format!("viscosity_m2_s = 0.1\nobstacle_boundary = \"{boundary}\""),
    );
    let scene = scene_from(&text);
    let section = scene.fluid.as_ref().expect("[fluid]");
    let mut fluid = Fluid::from_scene(section);
    let n_fluid = fluid.geo.solid.iter().filter(|&&s| !s).count() as f64;
    let input = 1e-6 * n_fluid;
    let mass = |f: &Fluid| -> f64 {
        let (nx, ny) = (f.geo.nx, f.geo.ny);
        (0..nx * ny)
            .filter(|&k| !f.geo.solid[k])
            .map(|k| f.node(k % nx, k / nx).rho)
            .sum()
    };
    let m0 = mass(&fluid);
    let mut last = f64::NAN;
    for step in 1..=40_000 {
        fluid.step();
        if step % 1000 != 0 {
            continue;
        }
        let loads = fluid.obstacle_loads();
        assert_eq!(loads.len(), 2);
        let sum: Vec<f64> = (0..2).map(|c| loads[0][c] + loads[1][c]).collect();
        let wall = fluid.wall_force();
        for c in 0..2 {
            assert!(
                (sum[c] - wall[c]).abs() <= 1e-12 * input,
                "step {step}: obstacles {sum:?} against the wall force {wall:?}"
            );
        }
        if (sum[0] - last).abs() < 1e-9 * input {
            break;
        }
        last = sum[0];
    }
    let loads = fluid.obstacle_loads();
    let fx = loads[0][0] + loads[1][0];
    assert!(
        (fx - input).abs() < 1e-6 * input,
        "obstacles take {fx:e} of the body force's {input:e} per step"
    );
    // The circle sits on the lattice's horizontal mid-line (y = 20.5 is the centre of row
    // 20), but the rectangle below it breaks the symmetry: both take drag, and each takes
    // a share of it.
    assert!(loads[0][0] > 0.0 && loads[1][0] > 0.0, "{loads:?}");
    mass(&fluid) / m0 - 1.0
}

#[test]
fn obstacles_take_the_body_force_at_steady_state() {
    let drift = obstacles_take_the_body_force("staircase");
    assert!(drift.abs() < 1e-13, "mass drift {drift:e}");
}

/// The same balance with interpolated bounce-back: the momentum exchange counts what the
/// rule returns, so the balance closes as tightly, although the rule does not conserve
/// mass link by link (the drift over the run is printed, docs/validation.md records it).
#[test]
fn obstacles_take_the_body_force_with_bouzidi_walls() {
    let drift = obstacles_take_the_body_force("bouzidi");
    println!("bouzidi walls: relative mass change over the run {drift:.3e}");
}

/// The drag and lift coefficients and the torque come from the same loads, in SI units:
/// `c_D = 2 F_x / (ρ U² L)`.
#[test]
fn coefficients_follow_the_loads() {
    let text = SCENE.replace(
        "viscosity_m2_s = 0.1",
        "viscosity_m2_s = 0.1\nforce_coefficients = { velocity_m_s = 0.01, length_m = 12.0 }",
    );
    let scene = scene_from(&text);
    let section = scene.fluid.as_ref().expect("[fluid]");
    section
        .validate(&scene.run, &scene.probe)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut fluid = Fluid::from_scene(section);
    for _ in 0..500 {
        fluid.step();
    }
    let loads = lbm::obstacle_loads::loads(&fluid, section);
    let raw = fluid.obstacle_loads();
    let q = 0.5 * 1.0 * 0.01f64.powi(2) * 12.0;
    for (l, r) in loads.iter().zip(&raw) {
        // Lattice units are SI here (h = c = ρ = 1).
        assert!((l.fx_n_m - r[0]).abs() <= 1e-15 * r[0].abs().max(1e-30));
        assert_eq!(l.cd, Some(l.fx_n_m / q));
        assert_eq!(l.cl, Some(l.fy_n_m / q));
    }
}

/// Schäfer & Turek's benchmark 2D-1 (`scenarios/channel/cylinder_re20.toml`, D/h = 20)
/// with `obstacle_boundary = boundary`, refined `refine` times (nodes × refine, spacing /
/// refine, lattice speed kept, so τ and the steps grow with it) and its lattice speed
/// `lattice_speed_m_s` multiplied by `slow` (the lattice velocities, hence the Mach number,
/// divided by `slow`, τ − ½ too; the time step divided by `slow`), run for `seconds` of
/// flow (1000 × refine × slow steps a second). Returns `(c_D, c_L, Δp)` and the reference intervals `[lower,
/// upper]` of `reference/schafer_turek1996_cylinder_2d1.csv` in the same order. `s_q`, if
/// given, replaces the MRT energy-flux rate (`[fluid.mrt] s_q`).
///
/// `Δp = p(0.15, 0.2) − p(0.25, 0.2)`, the pressures at the cylinder's front and back: each
/// extrapolated linearly along x to the surface point from the two nearest fluid columns
/// (the solid nodes carry no pressure), averaged over the two rows either side of y = 0.2
/// (the point lies half-way between them), an error of second order in h.
fn cylinder(
    boundary: &str,
    refine: usize,
    slow: usize,
    s_q: Option<f64>,
    seconds: usize,
) -> ([f64; 3], [[f64; 2]; 3]) {
    let root = common::workspace();
    let mut scene = common::scenario("channel/cylinder_re20.toml");
    let section = scene.fluid.as_mut().expect("[fluid]");
    section.obstacle_boundary = match boundary {
        "staircase" => scene::fluid::ObstacleBoundary::Staircase,
        _ => scene::fluid::ObstacleBoundary::Bouzidi,
    };
    // The partially saturated coupling: the cylinder is a fixed disk of the particle map
    // (R_h = R, exact solid fractions, the default Noble–Torczynski weight), not an obstacle.
    let psm = boundary == "psm";
    let circle = if psm {
        section.obstacle.pop().map(|o| match o {
            scene::obstacle::Obstacle::Circle { center_m, radius_m } => (center_m, radius_m),
            other => panic!("the scene's obstacle is no circle: {other:?}"),
        })
    } else {
        None
    };
    section.nodes_x *= refine;
    section.nodes_y *= refine;
    section.spacing_m /= refine as f64;
    section.lattice_speed_m_s *= slow as f64;
    section.mrt.s_q = s_q.or(section.mrt.s_q);
    let section = &*section;
    let mut fluid = Fluid::from_scene(section);
    let units = section.units();
    let h = section.spacing_m;
    let disks: Vec<Disk> = circle
        .iter()
        .map(|&(c, r)| Disk {
            x: c[0] / h,
            y: c[1] / h,
            vx: 0.0,
            vy: 0.0,
            omega: 0.0,
            radius: r / h,
        })
        .collect();
    let map = ParticleMap::new(&fluid.geo, &disks, SolidFraction::Exact);
    let mut out = vec![[0.0; 3]; disks.len()];
    // c_D and c_L of the disk's force, or of the obstacle's.
    let coefficients = |fluid: &Fluid, out: &[[f64; 3]]| -> [f64; 2] {
        let load = match out.first() {
            Some(&f) => lbm::obstacle_loads::load(section, f),
            None => lbm::obstacle_loads::loads(fluid, section)[0],
        };
        [load.cd.expect("c_D"), load.cl.expect("c_L")]
    };
    let steps = 1000 * refine * slow * seconds;
    // c_D 5 s of flow before the end, and every 10 s: how steady the loads read at the
    // end are.
    let mut cd_before = f64::NAN;
    let mut history = Vec::new();
    for step in 1..=steps {
        if psm {
            fluid.step_with_particles(&map, &disks, &mut out);
        } else {
            fluid.step();
        }
        if step == steps - 5000 * refine * slow {
            cd_before = coefficients(&fluid, &out)[0];
        }
        if step % (10_000 * refine * slow) == 0 {
            history.push(format!("{:.4}", coefficients(&fluid, &out)[0]));
        }
    }
    let [cd, cl] = coefficients(&fluid, &out);
    // The pressure at (x, 0.2) on the surface, from the fluid columns on the side `dir`.
    let surface = |x: f64, dir: isize| -> f64 {
        let xl = x / h;
        let j0 = if dir < 0 {
            (xl - 0.5).floor() as isize
        } else {
            (xl - 0.5).ceil() as isize
        };
        let y = (0.2 / h - 0.5).floor() as usize;
        let p = |j: isize| -> f64 {
            (y..y + 2)
                .map(|r| {
                    let x = j as usize;
                    assert!(
                        !fluid.geo.solid[r * fluid.geo.nx + x],
                        "({x}, {r}) is solid"
                    );
                    units.density_to_pressure(fluid.node(x, r).rho)
                })
                .sum::<f64>()
                / 2.0
        };
        let (p0, p1) = (p(j0), p(j0 + dir));
        let gap = (xl - (j0 as f64 + 0.5)).abs();
        p0 + gap * (p0 - p1)
    };
    let dp = surface(0.15, -1) - surface(0.25, 1);
    let table = std::fs::read_to_string(root.join("reference/schafer_turek1996_cylinder_2d1.csv"))
        .expect("the reference table");
    let bounds = |name: &str| -> [f64; 2] {
        let line = table
            .lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("{name} in the reference table"));
        let v: Vec<f64> = line
            .split(',')
            .skip(1)
            .map(|t| t.parse().expect("a number"))
            .collect();
        [v[0], v[1]]
    };
    let reference = [bounds("c_d,"), bounds("c_l,"), bounds("delta_p_pa,")];
    let rel = |v: f64, [lo, hi]: [f64; 2]| {
        if v < lo {
            v / lo - 1.0
        } else if v > hi {
            v / hi - 1.0
        } else {
            0.0
        }
    };
    println!(
        "{boundary}, D/h = {}, lattice speed × {slow} (τ = {:.4}, s_q = {s_q:?}): c_D = {cd:.4} ({:+.2} %), \
         c_L = {cl:.5} ({:+.2} %), Δp = {dp:.4} Pa ({:+.2} %) against the intervals \
         {reference:?}; c_D changed by {:.1e} (relative) over the last 5 s of {seconds} s; \
         c_D every 10 s: {}",
        20 * refine,
        fluid.tau(),
        100.0 * rel(cd, reference[0]),
        100.0 * rel(cl, reference[1]),
        100.0 * rel(dp, reference[2]),
        cd / cd_before - 1.0,
        history.join(", "),
    );
    ([cd, cl, dp], reference)
}

/// Asserts that each of `(c_D, c_L, Δp)` lies within `bounds[k]` (relative) outside its
/// reference interval.
fn assert_within(([cd, cl, dp], [d, l, p]): ([f64; 3], [[f64; 2]; 3]), bounds: [f64; 3]) {
    for (name, v, [lo, hi], b) in [
        ("c_D", cd, d, bounds[0]),
        ("c_L", cl, l, bounds[1]),
        ("Δp", dp, p, bounds[2]),
    ] {
        assert!(
            v > (1.0 - b) * lo && v < (1.0 + b) * hi,
            "{name} = {v} outside [{lo}, {hi}] by more than {b}"
        );
    }
}

/// The staircase cylinder at D/h = 20: the drag within 5 % of the interval and the lift
/// within 15 %, the size of the error a staircase boundary leaves at 20 nodes per diameter
/// (its effective diameter is off by a fraction of a node, first order in h). About 3
/// minutes: `cargo test --release -p lbm-service --test obstacle_loads -- --ignored
/// --nocapture against_schafer_turek`.
#[test]
#[ignore]
fn cylinder_in_a_channel_at_re_20_against_schafer_turek() {
    let ([cd, cl, _], [d, l, _]) = cylinder("staircase", 1, 1, None, 60);
    assert!(cd > 0.95 * d[0] && cd < 1.05 * d[1], "c_D = {cd}");
    assert!(cl > 0.85 * l[0] && cl < 1.15 * l[1], "c_L = {cl}");
}

/// The same with interpolated bounce-back (`obstacle_boundary = "bouzidi"`), D/h = 20.
/// Measured (docs/validation.md): c_D +1.70 %, c_L −1.68 %, Δp +1.92 % outside the
/// intervals; bounds 2.5 %, 5 % and 3 %. About 5 minutes on the loaded host: `cargo test
/// --release -p lbm-service --test obstacle_loads -- --ignored --nocapture bouzidi_walls_at_20_nodes`.
#[test]
#[ignore]
fn cylinder_with_bouzidi_walls_at_20_nodes_per_diameter() {
    assert_within(cylinder("bouzidi", 1, 1, None, 60), [0.025, 0.05, 0.03]);
}

/// The same at D/h = 40 (8 times the work of D/h = 20). Measured (docs/validation.md):
/// c_D +1.16 %, c_L −0.15 %, Δp +1.12 % outside the intervals; bounds 1.75 %, 2 % and 2 %.
/// About 35 minutes on the loaded host: `cargo test --release -p lbm-service --test
/// obstacle_loads -- --ignored --nocapture bouzidi_walls_at_40`.
#[test]
#[ignore]
fn cylinder_with_bouzidi_walls_at_40_nodes_per_diameter() {
    assert_within(cylinder("bouzidi", 2, 1, None, 60), [0.0175, 0.02, 0.02]);
}

/// The same at D/h = 80 (τ = 0.98, a 1760 × 328 lattice, 64 times the work of D/h = 20
/// per second of flow), for 150 s of flow (600 000 steps): at this resolution the loads
/// still move by 0.3 % per 5 s at 60 s, where the D/h = 20 and 40 rows were read, and
/// settle by about 90 s. Measured (docs/validation.md, 2026-12-18): c_D +1.16 %, c_L
/// within its interval, Δp +1.27 % outside the intervals, c_D steady to 6e-7 over the last
/// 5 s (5.6493 at 60 s, 5.6550 from 90 s); bounds the measured errors plus about half (c_L
/// the D/h = 40 test's 2 %). About 26 minutes on two threads of a quiet host: `cargo test
/// --release -p lbm-service --test obstacle_loads -- --ignored --nocapture
/// bouzidi_walls_at_80`.
#[test]
#[ignore]
fn cylinder_with_bouzidi_walls_at_80_nodes_per_diameter() {
    assert_within(cylinder("bouzidi", 4, 1, None, 150), [0.017, 0.02, 0.019]);
}

/// The D/h = 20 Bouzidi cylinder run for 150 s of flow instead of 60: the loads still move
/// by 0.08 % between 60 and 100 s (a slow settling after the start), so the comparison at
/// half the lattice velocity is made on runs of 150 s. Measured (docs/validation.md): c_D
/// +1.79 %, c_L −1.22 %, Δp +2.01 % outside the intervals; the bounds of the 60 s test.
/// About 2 minutes on the loaded host: `cargo test --release -p lbm-service --test obstacle_loads --
/// --ignored --nocapture bouzidi_walls_at_20_for_150_s`.
#[test]
#[ignore]
fn cylinder_with_bouzidi_walls_at_20_for_150_s() {
    assert_within(cylinder("bouzidi", 1, 1, None, 150), [0.025, 0.05, 0.03]);
}

/// The same cylinder as a fixed disk of the partially saturated coupling (R_h = R, exact
/// solid fractions, Noble–Torczynski weight), D/h = 20, 150 s of flow: the psm row of the
/// Schäfer–Turek table in docs/validation.md, beside the interpolated walls'. Measured:
/// c_D +1.62 %, c_L −12.57 %, Δp +0.97 % outside the intervals; bounds the measured errors
/// plus about half. About 2 minutes: `cargo test --release -p lbm-service --test
/// obstacle_loads -- --ignored --nocapture partially_saturated_disk_at_20`.
#[test]
#[ignore]
fn cylinder_as_a_partially_saturated_disk_at_20_nodes_per_diameter() {
    assert_within(cylinder("psm", 1, 1, None, 150), [0.025, 0.19, 0.015]);
}

/// The partially saturated disk at D/h = 40 (τ = 0.74, 150 s of flow, 300 000 steps).
/// Measured: c_D +1.20 %, c_L −2.87 %, Δp +0.95 % outside the intervals; bounds the
/// measured errors plus about half. About 20 minutes on one thread of the loaded host:
/// `cargo test --release -p lbm-service --test obstacle_loads -- --ignored --nocapture
/// partially_saturated_disk_at_40`.
#[test]
#[ignore]
fn cylinder_as_a_partially_saturated_disk_at_40_nodes_per_diameter() {
    assert_within(cylinder("psm", 2, 1, None, 150), [0.018, 0.045, 0.015]);
}

/// The partially saturated disk at D/h = 80 (τ = 0.98, 600 000 steps of a 1760 × 328
/// lattice for 150 s of flow, as this coupling's D/h = 20 and 40 rows). Measured
/// (docs/validation.md, 2026-12-18): c_D +1.14 %, c_L within its interval, Δp +1.20 %
/// outside the intervals, c_D steady to 3e-7 over the last 5 s (5.6476 at 60 s, 5.6541
/// from 90 s); bounds the measured errors plus about half (c_L the D/h = 40 test's 2 %).
/// About 22 minutes on two threads of a quiet host: `cargo test --release -p lbm-service
/// --test obstacle_loads -- --ignored --nocapture partially_saturated_disk_at_80`.
#[test]
#[ignore]
fn cylinder_as_a_partially_saturated_disk_at_80_nodes_per_diameter() {
    assert_within(cylinder("psm", 4, 1, None, 150), [0.017, 0.02, 0.018]);
}

/// The partially saturated disk at D/h = 20 and half the lattice velocity (peak Ma 0.052,
/// τ = 0.56, 300 000 steps for 150 s), as the interpolated walls' row of that name.
/// Measured: c_D +0.95 %, c_L −13.14 %, Δp +0.41 % outside the intervals; bounds the
/// measured errors plus about half. About 5 minutes on one thread of the loaded host:
/// `cargo test --release -p lbm-service --test obstacle_loads -- --ignored --nocapture
/// partially_saturated_disk_at_half`.
#[test]
#[ignore]
fn cylinder_as_a_partially_saturated_disk_at_half_the_lattice_velocity() {
    assert_within(cylinder("psm", 1, 2, None, 150), [0.015, 0.2, 0.0075]);
}

/// D/h = 20 at half the lattice velocity (lattice speed 10 m/s: peak Ma 0.052, τ = 0.56,
/// 300 000 steps for 150 s of flow): with [`cylinder_with_bouzidi_walls_at_20_for_150_s`]
/// it separates the compressibility error (of order Ma², a quarter of it left here) from
/// what does not depend on the Mach number (docs/validation.md). Measured: c_D +0.94 %, c_L
/// within its interval, Δp +1.27 %; bounds 1.5 %, 5 %, 2 %. About 3 minutes on the loaded
/// host: `cargo test --release -p lbm-service --test obstacle_loads -- --ignored
/// --nocapture bouzidi_walls_at_half_the_lattice_velocity`.
#[test]
#[ignore]
fn cylinder_with_bouzidi_walls_at_half_the_lattice_velocity() {
    assert_within(cylinder("bouzidi", 1, 2, None, 150), [0.015, 0.05, 0.02]);
}

/// The same at half the lattice velocity with `s_q = 0.5`, which keeps Λ = (τ − ½)(1/s_q −
/// ½) at the D/h = 20 run's 0.09 (τ = 0.62 there with the default `s_q` = 0.8): a steady
/// solution of the lattice Boltzmann equation at fixed Λ, Re and grid differs through
/// the Mach number to leading order, so this run's change against the D/h = 20 run of 150
/// s is the compressibility error, where
/// [`cylinder_with_bouzidi_walls_at_half_the_lattice_velocity`] also moves Λ (to 0.045)
/// and with it the walls. Measured: c_D +0.84 %, c_L −0.86 %, Δp +0.50 %; bounds 1.25 %, 2
/// %, 1 %. About 3 minutes on the loaded host: `cargo test
/// --release -p lbm-service --test obstacle_loads -- --ignored --nocapture
/// bouzidi_walls_at_fixed_lambda_and_half_the_lattice_velocity`.
#[test]
#[ignore]
fn cylinder_with_bouzidi_walls_at_fixed_lambda_and_half_the_lattice_velocity() {
    assert_within(
        cylinder("bouzidi", 1, 2, Some(0.5), 150),
        [0.0125, 0.02, 0.01],
    );
}
