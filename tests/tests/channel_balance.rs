//! Momentum balance of a fixed disk in a force-driven periodic channel between the two real
//! processes (issue 4): `lbm-service run` spawns `dem-adapter serve`, which holds the disk
//! (`coupling.fixed_particles`); at steady state the momentum the body force puts into the
//! fluid equals the drag on the disk plus the wall shear within 0.5 %. The in-process
//! version is `lbm-service/tests/psm_balance.rs`.

use std::process::Command;
use std::time::Duration;

use chimney_tests::{binary, column, unique, workspace, Scratch};

/// `scenarios/channel/fixed_disk_2proc.toml` (80 × 41 nodes, R = 6 h, 20 000 steps). The
/// service writes, per `series.csv` row and in N/m, the body-force input
/// `Σ (1 − ΣB) g` (`body_force_*`), the summed hydrodynamic force on the particles
/// (`hydro_force_*`, what the DEM received) and the force on the bounce-back walls
/// (`wall_force_*`), all three computed independently of each other. The test fails if
/// the run is not at steady state (the fluid still takes up momentum), if the input
/// ignores the covered cells' weight (3 % here), if the wall or disk force misses or
/// double-counts populations or has the wrong sign, or if the disk carries too little of
/// the load for the balance to say anything about it. The first row (step 500, fluid still
/// accelerating) must be out of balance, so the columns cannot agree by construction.
#[test]
fn fixed_disk_in_channel_balances_body_force_across_processes() {
    let dir = Scratch::new("channel-balance");
    let scene = workspace().join("scenarios/channel/fixed_disk_2proc.toml");
    let out = dir.join("out");
    let id = unique("balance");
    let mut cmd = Command::new(binary("lbm-service"));
    cmd.arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .args(["--quiet", "--run-id", &id]);
    let (status, text) = chimney_tests::run_within(&mut cmd, Duration::from_secs(300));
    assert!(status.success(), "{text}");

    let series = out.join("series.csv");
    let col = |name: &str| column(&series, name);
    let steps = col("step");
    let (input, drag, wall) = (
        col("body_force_x_n_m"),
        col("hydro_force_x_n_m"),
        col("wall_force_x_n_m"),
    );
    let (input_y, drag_y, wall_y) = (
        col("body_force_y_n_m"),
        col("hydro_force_y_n_m"),
        col("wall_force_y_n_m"),
    );
    let last = steps.len() - 1;
    assert_eq!(steps[last], 20_000.0, "the run ended early: {text}");
    let imbalance = |k: usize| (input[k] - drag[k] - wall[k]) / input[k];
    for k in [0, last / 4, last / 2, last] {
        println!(
            "step {:>6}: body force {:.6e} N/m, drag {:.6e} N/m, wall {:.6e} N/m, imbalance {:+.2e}",
            steps[k],
            input[k],
            drag[k],
            wall[k],
            imbalance(k)
        );
    }
    let (g, d, w, e) = (input[last], drag[last], wall[last], imbalance(last));
    let ey = (input_y[last] - drag_y[last] - wall_y[last]) / g;
    println!(
        "steady state: body force {g:.6e} N/m, drag {d:.6e} N/m ({:.1} %), wall {w:.6e} N/m, \
         imbalance {e:.2e} (x), {ey:.2e} (y, relative to the x input)",
        100.0 * d / g
    );
    assert!(g > 0.0, "no body-force input: {g}");
    assert!(
        imbalance(0).abs() > 0.1,
        "balanced while the fluid still accelerates: the columns are not independent ({:.2e})",
        imbalance(0)
    );
    assert!(d > 0.1 * g, "the disk must carry a real share of the load");
    assert!(e.abs() < 5e-3, "imbalance {e}");
    assert!(ey.abs() < 5e-3, "imbalance across the channel {ey}");
}

/// The same channel with a fixed obstacle upstream of the disk and `[run] steady`: the
/// coupled run stops once fluid and disk are at rest to the tolerance (status `converged`,
/// before its 40 000 steps), `series.csv` and `summary.json` carry the obstacle's load, and
/// at the end the body force equals the disk's drag plus the wall force, of which the
/// obstacle takes its share by momentum exchange (its drag along the flow, below the walls'
/// total, which includes it).
#[test]
fn a_coupled_run_stops_when_steady_and_reports_its_obstacles() {
    let dir = Scratch::new("channel-steady");
    let base = workspace().join("scenarios/channel");
    let text = std::fs::read_to_string(base.join("fixed_disk_2proc.toml"))
        .unwrap()
        .replace("steps = 20000", "steps = 40000\nsteady = { tolerance = 1e-6, check_every_steps = 500 }")
        .replace(
            "packing_file = \"fixed_disk.txt\"",
            &format!("packing_file = {:?}", base.join("fixed_disk.txt").display().to_string()),
        )
        .replace(
            "[fluid.boundaries]",
            "[[fluid.obstacle]]\nshape = \"circle\"\ncenter_m = [0.015, 0.02]\nradius_m = 0.004\n\n[fluid.boundaries]",
        );
    let scene = dir.join("steady.toml");
    std::fs::write(&scene, text).unwrap();
    let out = dir.join("out");
    let id = unique("steady");
    let mut cmd = Command::new(binary("lbm-service"));
    cmd.arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .args(["--quiet", "--run-id", &id]);
    let (status, text) = chimney_tests::run_within(&mut cmd, Duration::from_secs(300));
    assert!(status.success(), "{text}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let steps = summary["steps"].as_u64().unwrap();
    let residual = summary["final_residual"].as_f64().unwrap();
    println!(
        "steady after {steps} steps, residual {residual:e}: {}",
        summary["obstacles"]
    );
    assert_eq!(summary["status"], "converged", "{summary}");
    assert!(steps < 40_000 && steps.is_multiple_of(500), "{steps}");
    assert!(residual < 1e-6, "{residual}");
    let series = out.join("series.csv");
    let col = |name: &str| column(&series, name);
    let (input, drag, wall, obstacle) = (
        col("body_force_x_n_m"),
        col("hydro_force_x_n_m"),
        col("wall_force_x_n_m"),
        col("obstacle0_fx_n_m"),
    );
    let last = input.len() - 1;
    assert_eq!(
        col("step")[last],
        steps as f64,
        "the last row is the last step"
    );
    let e = (input[last] - drag[last] - wall[last]) / input[last];
    println!(
        "body force {:.6e}, disk {:.6e}, walls {:.6e} of which the obstacle {:.6e} N/m, imbalance {e:.2e}",
        input[last], drag[last], wall[last], obstacle[last]
    );
    assert!(e.abs() < 5e-3, "imbalance {e}");
    assert!(
        obstacle[last] > 0.05 * input[last] && obstacle[last] < wall[last],
        "{}",
        obstacle[last]
    );
    let reported = summary["obstacles"][0]["fx_n_m"].as_f64().unwrap();
    assert!(
        (reported - obstacle[last]).abs() <= 1e-8 * reported.abs(),
        "{reported}"
    );
}

/// `[coupling] method = "bouzidi"` (issue 14): the disk of `fixed_disk_2proc.toml`, held
/// by the DEM adapter, takes the same drag as the same circle as a static
/// `[[fluid.obstacle]]` with `obstacle_boundary = "bouzidi"` in a fluid-only run. A grain
/// at rest is the static case of the interpolated coupling (same solid nodes, same exact
/// wall distances, a wall term that is zero), so the two agree to round-off: the wall
/// distances are computed in lattice units from the DEM's metres in one run and in
/// metres in the other, and the coupled force is that of step 20 000 while the
/// obstacle's is taken after it, 3e-16 apart at this steady state. Measured: 7e-13
/// relative. The coupled run's balance (body force = drag + wall force) closes to 1e-9.
/// A few seconds per run.
#[test]
fn a_fixed_grain_with_interpolated_walls_takes_the_static_obstacles_drag() {
    let dir = Scratch::new("channel-bouzidi");
    let base = workspace().join("scenarios/channel");
    let original = std::fs::read_to_string(base.join("fixed_disk_2proc.toml")).unwrap();
    let coupled = original
        .replace(
            "hydraulic_radius_factor = 1.0",
            "hydraulic_radius_factor = 1.0\nmethod = \"bouzidi\"",
        )
        .replace(
            "packing_file = \"fixed_disk.txt\"",
            &format!(
                "packing_file = {:?}",
                base.join("fixed_disk.txt").display().to_string()
            ),
        );
    // The same disk (centre 0.04, 0.0205 m, radius 6 mm, R_h = R) as a static obstacle.
    let (dem, output) = (
        original.find("[dem]").unwrap(),
        original.find("[output]").unwrap(),
    );
    let fluid_only = format!("{}{}", &original[..dem], &original[output..]).replace(
        "[fluid.boundaries]",
        "obstacle_boundary = \"bouzidi\"\n\n[[fluid.obstacle]]\nshape = \"circle\"\n\
         center_m = [0.04, 0.0205]\nradius_m = 0.006\n\n[fluid.boundaries]",
    );
    let run = |name: &str, text: &str| {
        let scene = dir.join(&format!("{name}.toml"));
        std::fs::write(&scene, text).unwrap();
        let out = dir.join(name);
        let id = unique(name);
        let mut cmd = Command::new(binary("lbm-service"));
        cmd.arg("run")
            .arg(&scene)
            .arg("--out")
            .arg(&out)
            .args(["--quiet", "--run-id", &id]);
        let (status, text) = chimney_tests::run_within(&mut cmd, Duration::from_secs(300));
        assert!(status.success(), "{text}");
        out
    };
    let grain = run("grain", &coupled);
    let obstacle = run("obstacle", &fluid_only);
    let drag = column(&grain.join("particles_final.csv"), "fx_n_m")[0];
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(obstacle.join("summary.json")).unwrap())
            .unwrap();
    let static_drag = summary["obstacles"][0]["fx_n_m"].as_f64().unwrap();
    let series = grain.join("series.csv");
    let last = |name: &str| *column(&series, name).last().unwrap();
    let (g, w) = (last("body_force_x_n_m"), last("wall_force_x_n_m"));
    let imbalance = (g - drag - w) / g;
    println!(
        "grain {drag:.16e} N/m, static obstacle {static_drag:.16e} N/m (relative difference \
         {:.2e}); body force {g:.6e}, wall {w:.6e}, imbalance {imbalance:.2e}",
        (drag - static_drag) / static_drag
    );
    assert!(
        drag > 0.3 * g,
        "the disk carries a real share: {drag} of {g}"
    );
    assert!(
        (drag - static_drag).abs() <= 1e-10 * static_drag,
        "{drag} against {static_drag}"
    );
    // Measured 1.3e-11: at steady state the interpolated links create no mass, so the
    // exchange is the whole momentum the fluid loses.
    assert!(imbalance.abs() < 1e-9, "imbalance {imbalance}");
}
