//! Divergence is detected within the guard interval and stops the run with an error that
//! names the step, the node, the value and the scene key; the outputs so far are kept and
//! no file is left under a temporary name.

mod common;

use common::{scene_from, scratch};
use lbm::run::{run_fluid, RunError, RunOptions};

/// BGK at τ = 0.5001 with a lid at Ma 0.3 (Re ≈ 1.4e5 on 40²) blows up within a few hundred
/// steps; the guard scans every 10 steps.
const UNSTABLE: &str = r#"
[run]
steps = 20000
[fluid]
nodes_x = 40
nodes_y = 40
spacing_m = 0.025
lattice_speed_m_s = 10.0
density_kg_m3 = 1000.0
viscosity_m2_s = 8.333333e-6
collision = "bgk"
guards = { max_mach = 0.7, check_every_steps = 10 }
[fluid.boundaries]
left = { kind = "wall" }
right = { kind = "wall" }
bottom = { kind = "wall" }
top = { kind = "moving_wall", velocity_m_s = [1.7, 0.0] }
[output]
series_every_steps = 10
"#;

#[test]
fn blow_up_is_reported_with_step_node_value_and_key() {
    let scene = scene_from(UNSTABLE);
    let out = scratch("diverge");
    let err = run_fluid(
        &scene,
        &RunOptions {
            out: out.clone(),
            progress: false,
        },
    )
    .expect_err("must diverge");
    let RunError::Diverged(d) = &err else {
        panic!("unexpected error {err}")
    };
    assert_eq!(d.step % 10, 0, "found between guard checks");
    assert!(d.step < 20000);
    let msg = err.to_string();
    let needles = [
        format!("step {}", d.step),
        format!("node ({}, {})", d.x, d.y),
        "fluid.lattice_speed_m_s".to_string(),
        "fluid.guards.max_mach".to_string(),
    ];
    for n in &needles {
        assert!(msg.contains(n), "message lacks {n:?}: {msg}");
    }
    let series = std::fs::read_to_string(out.join("series.csv")).expect("series kept");
    let rows = series.lines().count() - 1;
    assert_eq!(
        rows as u64,
        d.step / 10 - 1,
        "one row per good check before the failure"
    );
    let summary = std::fs::read_to_string(out.join("summary.json")).expect("summary");
    assert!(summary.contains("\"status\": \"diverged\"") && summary.contains("the fluid diverged"));
    let partial = std::fs::read_dir(&out).expect("dir").any(|e| {
        e.map(|e| e.file_name().to_string_lossy().ends_with(".partial"))
            .unwrap_or(false)
    });
    assert!(!partial, "a temporary file was left behind");
    assert!(
        msg.contains("fluid.collision = \"mrt\""),
        "a BGK scene is advised MRT: {msg}"
    );
    let fields = out.join(lbm::run::DIVERGED_FIELDS);
    lbm::output::zlib::VtkFile::read(&fields).expect("the fields at the divergence are kept");
    assert!(
        !out.join("fluid_final.vti").exists(),
        "no final fields of a diverged run"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// The same blow-up with MRT at τ = 0.5001 (diverged at every Mach number of the stability
/// study at τ ≤ 0.5005): the advice does not suggest the MRT the scene already uses.
#[test]
fn mrt_blow_up_is_not_advised_mrt() {
    let scene = scene_from(&UNSTABLE.replace("collision = \"bgk\"", "collision = \"mrt\""));
    let out = scratch("diverge-mrt");
    let err = run_fluid(
        &scene,
        &RunOptions {
            out: out.clone(),
            progress: false,
        },
    )
    .expect_err("must diverge");
    let msg = err.to_string();
    assert!(matches!(err, RunError::Diverged(_)), "{msg}");
    assert!(!msg.contains("use `fluid.collision"), "{msg}");
    assert!(msg.contains("a finer lattice"), "{msg}");
    let _ = std::fs::remove_dir_all(&out);
}
