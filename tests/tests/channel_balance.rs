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
