//! The loads on static obstacles by momentum exchange (`Fluid::obstacle_loads`) against the
//! momentum balance they must close: on a lattice periodic on all sides, the obstacles are
//! the only solid the fluid can push, so at steady state the body force put into the fluid,
//! `g N_fluid` per step, is what the obstacles take (and, at every step, what the wall
//! force of `momentum_balance`, which sums the same links in another order, counts).

mod common;

use common::scene_from;
use lbm::fluid::Fluid;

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

#[test]
fn obstacles_take_the_body_force_at_steady_state() {
    let scene = scene_from(SCENE);
    let section = scene.fluid.as_ref().expect("[fluid]");
    let mut fluid = Fluid::from_scene(section);
    let n_fluid = fluid.geo.solid.iter().filter(|&&s| !s).count() as f64;
    let input = 1e-6 * n_fluid;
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

/// Schäfer & Turek's benchmark 2D-1 (`scenarios/channel/cylinder_re20.toml`, D/h = 20,
/// staircase cylinder) against the reference intervals of
/// `reference/schafer_turek1996_cylinder_2d1.csv`: the drag within 5 % of the interval and
/// the lift within 15 %, the size of the error a staircase boundary leaves at 20 nodes
/// per diameter (its effective diameter is off by a fraction of a node, first order in h).
/// About 3 minutes: `cargo test --release -p lbm-service --test obstacle_loads -- --ignored`.
#[test]
#[ignore]
fn cylinder_in_a_channel_at_re_20_against_schafer_turek() {
    let root = common::workspace();
    let scene = scene::Scene::load(&root.join("scenarios/channel/cylinder_re20.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    let section = scene.fluid.as_ref().expect("[fluid]");
    let mut fluid = Fluid::from_scene(section);
    for _ in 0..60_000 {
        fluid.step();
    }
    let load = lbm::obstacle_loads::loads(&fluid, section)[0];
    let (cd, cl) = (load.cd.expect("c_D"), load.cl.expect("c_L"));
    let table = std::fs::read_to_string(root.join("reference/schafer_turek1996_cylinder_2d1.csv"))
        .expect("the reference table");
    let bounds = |name: &str| -> (f64, f64) {
        let line = table
            .lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("{name} in the reference table"));
        let v: Vec<f64> = line
            .split(',')
            .skip(1)
            .map(|t| t.parse().expect("a number"))
            .collect();
        (v[0], v[1])
    };
    let (d0, d1) = bounds("c_d,");
    let (l0, l1) = bounds("c_l,");
    println!("c_D = {cd:.4} (reference {d0}–{d1}), c_L = {cl:.5} (reference {l0}–{l1})");
    assert!(cd > 0.95 * d0 && cd < 1.05 * d1, "c_D = {cd}");
    assert!(cl > 0.85 * l0 && cl < 1.15 * l1, "c_L = {cl}");
}
