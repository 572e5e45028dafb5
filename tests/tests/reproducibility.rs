//! "Results are reproducible for a fixed thread count" (README, Speed): the same scene run
//! twice gives the same output files, byte for byte. Here for a fluid-only run
//! (`lbm-service run --threads 2`) and a DEM-only run (`dem-adapter run`); the coupled run
//! is `coupled_run_is_reproducible` in `coupling_processes.rs`. The files compared hold
//! every number with the digits that give its bits back (`{:e}`, VTK ASCII or binary), and
//! none holds a time or a path that differs between the runs (`summary.json`, which has the
//! wall time, is left out).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use chimney_tests::{binary, column, max_or_nan, run_within, write_packing, Scratch};

fn same_files(a: &Path, b: &Path, files: &[&str]) {
    for f in files {
        let x = std::fs::read(a.join(f)).unwrap_or_else(|e| panic!("{}: {e}", a.join(f).display()));
        let y = std::fs::read(b.join(f)).unwrap_or_else(|e| panic!("{}: {e}", b.join(f).display()));
        assert!(!x.is_empty(), "{f} is empty");
        assert!(x == y, "{f} differs between two runs of the same scene");
    }
}

/// Runs `cmd` (hang guard 600 s) and checks it succeeded.
fn ok(mut cmd: Command, what: &str) {
    let (status, text) = run_within(&mut cmd, Duration::from_secs(600));
    assert!(status.success(), "{what}: {text}");
}

/// A lid-driven cavity, 96², Re 400, MRT, 3000 steps (some seconds), with a probe: the run
/// is still in its transient, so every step changes the field.
#[test]
fn fluid_run_is_reproducible() {
    let dir = Scratch::new("repro-fluid");
    let scene = dir.join("cavity.toml");
    std::fs::write(
        &scene,
        r#"
[run]
steps = 3000
[fluid]
nodes_x = 96
nodes_y = 96
spacing_m = 1e-3
lattice_speed_m_s = 1.0
density_kg_m3 = 1000.0
viscosity_m2_s = 2.4e-5
[fluid.boundaries]
left = { kind = "wall" }
right = { kind = "wall" }
bottom = { kind = "wall" }
top = { kind = "moving_wall", velocity_m_s = [0.1, 0.0] }
[[probe]]
name = "centreline"
from_m = [0.048, 0.0]
to_m = [0.048, 0.096]
points = 49
[output]
series_every_steps = 10
png = false
"#,
    )
    .expect("scene");
    let run = |name: &str| -> PathBuf {
        let out = dir.join(name);
        let mut c = Command::new(binary("lbm-service"));
        c.arg("run")
            .arg(&scene)
            .arg("--out")
            .arg(&out)
            .args(["--threads", "2", "--quiet"]);
        ok(c, name);
        out
    };
    let (a, b) = (run("first"), run("second"));
    let v = column(&a.join("series.csv"), "max_velocity_m_s");
    assert!(
        max_or_nan(v.iter().copied()) > 0.05,
        "the lid did not set the fluid moving"
    );
    same_files(
        &a,
        &b,
        &["series.csv", "fluid_final.vti", "probes/centreline.csv"],
    );
}

/// 60 disks dropped from 20–35 mm into a box under gravity with the production contact law
/// (k_n = 5e7 N/m², e = 0.2, μ = 0.3, K_t = 1600 N s/m²) for 0.15 s: they reach the floor
/// after about 0.07 s and pile up, so the run is full of collisions.
#[test]
fn dem_run_is_reproducible() {
    let dir = Scratch::new("repro-dem");
    let mut disks = Vec::new();
    for row in 0..6 {
        for col in 0..10 {
            let r = 0.8e-3 + 0.4e-3 * (((row * 7 + col * 3) % 5) as f64 / 4.0);
            let x = 2.2e-3 + col as f64 * 3.9e-3 + 0.3e-3 * (row % 2) as f64;
            disks.push([x, 0.02 + row as f64 * 3.0e-3, r]);
        }
    }
    write_packing(&dir.join("drop.txt"), &disks);
    let scene = dir.join("drop.toml");
    std::fs::write(
        &scene,
        r#"
title = "sixty disks dropped into a box"
[run]
duration_s = 0.15
[output]
series_every_steps = 50
png = false
[dem]
density_kg_m3 = 2500.0
fluid_density_kg_m3 = 1000.0
gravity_m_s2 = [0.0, -9.81]
time_step_factor = 0.1
substeps = 2
packing_file = "drop.txt"
[dem.contact]
normal_stiffness_n_m2 = 5.0e7
restitution = 0.2
friction = 0.3
tangential_regularization_n_s_m2 = 1600.0
[dem.container]
width_m = 0.04
height_m = 0.1
"#,
    )
    .expect("scene");
    let run = |name: &str| -> PathBuf {
        let out = dir.join(name);
        let mut c = Command::new(binary("dem-adapter"));
        c.arg("run").arg(&scene).arg("--out").arg(&out);
        ok(c, name);
        out
    };
    let (a, b) = (run("first"), run("second"));
    let contacts = column(&a.join("series.csv"), "contacts");
    assert!(
        max_or_nan(contacts.iter().copied()) >= 60.0,
        "the disks did not pile up: {contacts:?}"
    );
    let finals: Vec<String> = std::fs::read_dir(&a)
        .expect("output")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with("particles_") && n.ends_with(".vtp"))
        .collect();
    assert_eq!(finals.len(), 1, "one final particle file: {finals:?}");
    let mut files = vec!["series.csv"];
    files.extend(finals.iter().map(String::as_str));
    same_files(&a, &b, &files);
}
