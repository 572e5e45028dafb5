//! Invalid scenes are refused by `lbm-service check` with a message that names the key
//! and the fix, and a non-zero exit code; never a panic.

mod common;

use std::process::Command;

use common::scratch;

const VALID: &str = r#"
[run]
steps = 10
[fluid]
nodes_x = 16
nodes_y = 16
spacing_m = 0.01
lattice_speed_m_s = 10.0
density_kg_m3 = 1000.0
viscosity_m2_s = 1e-3
[fluid.boundaries]
left = { kind = "wall" }
right = { kind = "wall" }
bottom = { kind = "wall" }
top = { kind = "moving_wall", velocity_m_s = [1.0, 0.0] }
"#;

/// Runs `lbm-service check` on `text`; returns (success, stdout + stderr).
fn check(text: &str) -> (bool, String) {
    let dir = scratch("scene");
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).expect("write scene");
    let out = Command::new(env!("CARGO_BIN_EXE_lbm-service"))
        .arg("check")
        .arg(&path)
        .output()
        .expect("start lbm-service");
    let _ = std::fs::remove_dir_all(&dir);
    let all =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(!all.contains("panicked"), "panic: {all}");
    (out.status.success(), all)
}

fn refused(text: &str, needles: &[&str]) {
    let (ok, msg) = check(text);
    assert!(!ok, "scene was accepted:\n{msg}");
    for n in needles {
        assert!(msg.contains(n), "message lacks {n:?}:\n{msg}");
    }
}

#[test]
fn valid_scene_prints_derived_parameters() {
    let (ok, msg) = check(VALID);
    assert!(ok, "{msg}");
    // τ = ½ + 3ν/(h c) = 0.5 + 3e-3/(0.01·10) = 0.53; lid 1 m/s at c = 10 → 0.1, Ma 0.1732.
    for n in [
        "tau              0.530000",
        "lattice 0.100000",
        "Ma = |u|/c_s = 0.1732",
        "Re               160.0",
    ] {
        assert!(msg.contains(n), "output lacks {n:?}:\n{msg}");
    }
}

#[test]
fn tau_at_or_below_one_half_is_refused() {
    refused(
        &VALID.replace("viscosity_m2_s = 1e-3", "viscosity_m2_s = 0.0"),
        &["fluid.viscosity_m2_s", "fix"],
    );
    refused(
        &VALID.replace("viscosity_m2_s = 1e-3", "viscosity_m2_s = 1e-30"),
        &[
            "fluid.viscosity_m2_s",
            "τ must exceed ½",
            "raise `fluid.viscosity_m2_s`",
        ],
    );
}

#[test]
fn mach_above_limit_is_refused() {
    refused(
        &VALID.replace("velocity_m_s = [1.0, 0.0]", "velocity_m_s = [3.0, 0.0]"),
        &[
            "fluid.boundaries.top.velocity_m_s",
            "Mach",
            "raise `fluid.lattice_speed_m_s`",
        ],
    );
}

#[test]
fn negative_sizes_are_refused() {
    refused(
        &VALID.replace("spacing_m = 0.01", "spacing_m = -0.01"),
        &["fluid.spacing_m", "greater than zero"],
    );
    refused(
        &VALID.replace("nodes_x = 16", "nodes_x = -16"),
        &["nodes_x"],
    );
    refused(
        &VALID.replace("nodes_x = 16", "nodes_x = 2"),
        &["fluid.nodes_x", "at least 3"],
    );
}

#[test]
fn unknown_keys_are_refused() {
    refused(
        &VALID.replace("density_kg_m3", "densty_kg_m3"),
        &["unknown field", "densty_kg_m3"],
    );
    refused(
        &VALID.replace("kind = \"wall\" }", "kind = \"wal\" }"),
        &["wal"],
    );
    // The variants of `obstacle_boundary` are named, as the fix.
    refused(
        &VALID.replace(
            "viscosity_m2_s = 1e-3",
            "viscosity_m2_s = 1e-3\nobstacle_boundary = \"interpolated\"",
        ),
        &["obstacle_boundary", "interpolated", "staircase", "bouzidi"],
    );
    // The parser's list of the keys the table accepts is kept whole, to its last key.
    refused(
        &format!("{VALID}[output]\nseries_every_s = 1\n"),
        &[
            "unknown field",
            "series_every_s",
            "checkpoint_every_minutes",
        ],
    );
}

#[test]
fn missing_file_is_refused() {
    let out = Command::new(env!("CARGO_BIN_EXE_lbm-service"))
        .args(["check", "/nonexistent/scene.toml"])
        .output()
        .expect("start lbm-service");
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        msg.contains("cannot read scene file /nonexistent/scene.toml"),
        "{msg}"
    );
}

#[test]
fn unpaired_periodic_side_is_refused() {
    refused(
        &VALID.replace(
            "left = { kind = \"wall\" }",
            "left = { kind = \"periodic\" }",
        ),
        &[
            "fluid.boundaries.left",
            "make `fluid.boundaries.right` periodic",
        ],
    );
}

#[test]
fn probe_outside_domain_is_refused() {
    let text = format!(
        "{VALID}\n[[probe]]\nname = \"p\"\nfrom_m = [0.0, 0.0]\nto_m = [0.5, 0.1]\npoints = 3\n"
    );
    refused(&text, &["probe[0].to_m", "must lie in the domain"]);
}

/// Values that parse but mean nothing physical, each refused by name (before: τ = 3e303
/// "completed", NaN pressure accepted, a third gravity component dropped silently).
#[test]
fn meaningless_values_are_refused_by_name() {
    refused(
        &VALID.replace("viscosity_m2_s = 1e-3", "viscosity_m2_s = 1e300"),
        &["fluid.viscosity_m2_s", "above 10", "units"],
    );
    refused(
        &VALID.replace("steps = 10", "duration_s = 1e12"),
        &["run.duration_s", "more than 10000000000 steps"],
    );
    refused(
        &VALID.replace(
            "right = { kind = \"wall\" }",
            "right = { kind = \"pressure\", pressure_pa = nan }",
        ),
        &["fluid.boundaries.right.pressure_pa", "finite"],
    );
    refused(
        &VALID.replace(
            "velocity_m_s = [1.0, 0.0]",
            "velocity_m_s = [1.0, 0.0, 7.0]",
        ),
        &["expected two numbers", "found 3"],
    );
}

/// A 200 000-element array in the wrong place gives a message of readable length.
#[test]
fn long_values_are_quoted_shortened() {
    let long = vec!["1.0"; 200_000].join(", ");
    let (ok, msg) = check(&VALID.replace(
        "velocity_m_s = [1.0, 0.0]",
        &format!("velocity_m_s = [{long}]"),
    ));
    assert!(!ok, "accepted");
    // The parser's message has five lines, each kept to at most 1000 characters (its
    // list of the keys a table accepts fits); before, the array was quoted whole (2 MB).
    assert!(msg.len() < 8_000, "a message of {} bytes", msg.len());
    assert!(msg.contains("expected two numbers"), "{msg}");
}

#[test]
fn a_lattice_that_cannot_fit_in_memory_is_refused_with_the_figures() {
    // 1e10 nodes need about 1.7 TB, far beyond any machine this suite runs on.
    let huge = VALID
        .replace("nodes_x = 16", "nodes_x = 100000")
        .replace("nodes_y = 16", "nodes_y = 100000");
    refused(&huge, &["needs about 1.70 TB", "available", "nodes_x"]);
    let (ok, msg) = check(VALID);
    assert!(ok && msg.contains("memory           about"), "{msg}");
}

#[test]
fn a_cell_reynolds_number_beyond_the_stability_study_is_warned_of_not_refused() {
    // ν = 1e-5 m²/s at h = 1 cm, c = 10 m/s: τ = 0.5003, lid 0.1 lattice, u/ν = 1000.
    let (ok, msg) = check(&VALID.replace("viscosity_m2_s = 1e-3", "viscosity_m2_s = 1e-5"));
    assert!(ok, "{msg}");
    assert!(
        msg.contains("warning: ") && msg.contains("u/ν = 1000"),
        "{msg}"
    );
    let (ok, msg) = check(VALID);
    assert!(ok && !msg.contains("warning"), "{msg}");
}

/// A scene that prescribes no speed but drives or starts a flow is measured against the
/// same limit: a body force by the plane Poiseuille peak it drives between the walls across
/// it, an initial flow by its peak speed.
#[test]
fn a_cell_reynolds_number_of_a_driven_or_initial_flow_is_warned_of() {
    // Walls on all four sides, at rest; ν = 1e-5 m²/s at h = 1 cm, c = 10 m/s: τ = 0.5003,
    // lattice ν = 1e-4.
    let still = VALID
        .replace(
            "top = { kind = \"moving_wall\", velocity_m_s = [1.0, 0.0] }",
            "top = { kind = \"wall\" }",
        )
        .replace("viscosity_m2_s = 1e-3", "viscosity_m2_s = 1e-5");
    let (ok, msg) = check(&still);
    assert!(ok && !msg.contains("warning"), "{msg}");
    // 0.01 N/m³ is lattice g = f Δt² / (ρ h) = 1e-9; across 16 nodes the Poiseuille peak
    // is g W² / (8ν) = 3.2e-4, u/ν = 3.2: no warning. 1 N/m³: u/ν = 320, beyond 52.
    let driven = |f: &str| {
        still.replace(
            "viscosity_m2_s = 1e-5",
            &format!("viscosity_m2_s = 1e-5\nbody_force_n_m3 = [{f}, 0.0]"),
        )
    };
    let (ok, msg) = check(&driven("0.01"));
    assert!(
        ok && msg.contains("Poiseuille peak, lattice 0.000320"),
        "{msg}"
    );
    assert!(!msg.contains("warning"), "{msg}");
    let (ok, msg) = check(&driven("1.0"));
    assert!(ok, "{msg}");
    assert!(
        msg.contains("warning: the body force's plane Poiseuille speed")
            && msg.contains("u/ν = 320"),
        "{msg}"
    );
    // A uniform initial flow of 0.1 m/s: lattice 0.01, u/ν = 100.
    let moving = still.replace(
        "viscosity_m2_s = 1e-5",
        "viscosity_m2_s = 1e-5\ninitial_velocity_m_s = [0.1, 0.0]",
    );
    let (ok, msg) = check(&moving);
    assert!(ok, "{msg}");
    assert!(
        msg.contains("warning: the initial flow's peak speed") && msg.contains("u/ν = 100"),
        "{msg}"
    );
}

/// A coupled scene whose DEM container is wider than the lattice would let grains leave
/// the fluid: refused with the lattice's width.
#[test]
fn a_container_wider_than_the_lattice_is_refused() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios");
    let demo = std::fs::read_to_string(format!("{root}/fluidization/demo.toml"))
        .expect("the demo scene")
        .replace("\"../packings/", &format!("\"{root}/packings/"));
    let (ok, msg) = check(&demo);
    assert!(ok, "{msg}");
    for width in ["1.0", "100.0"] {
        refused(
            &demo.replace("width_m = 0.064", &format!("width_m = {width}")),
            &[
                "dem.container.width_m",
                "exceeds the fluid domain's width",
                "6.4e-2",
            ],
        );
    }
    // Beyond a kilometre the container's own range refuses it first (issue 11).
    for width in ["1e7", "1e100"] {
        refused(
            &demo.replace("width_m = 0.064", &format!("width_m = {width}")),
            &["dem.container.width_m", "must lie in (0, 1000]"],
        );
    }
}

/// An analytic initial flow needs a lattice periodic on all sides and no uniform initial
/// velocity beside it; its peak speed obeys the Mach limit.
#[test]
fn an_initial_flow_is_refused_where_it_is_no_exact_solution() {
    let periodic = VALID
        .replace(
            "left = { kind = \"wall\" }",
            "left = { kind = \"periodic\" }",
        )
        .replace(
            "right = { kind = \"wall\" }",
            "right = { kind = \"periodic\" }",
        )
        .replace(
            "bottom = { kind = \"wall\" }",
            "bottom = { kind = \"periodic\" }",
        )
        .replace(
            "top = { kind = \"moving_wall\", velocity_m_s = [1.0, 0.0] }",
            "top = { kind = \"periodic\" }",
        );
    let tg = |amplitude: &str| {
        periodic.replace(
            "viscosity_m2_s = 1e-3",
            &format!(
                "viscosity_m2_s = 1e-3\ninitial = {{ kind = \"taylor_green\", amplitude_m_s = {amplitude} }}"
            ),
        )
    };
    let (ok, msg) = check(&tg("0.1"));
    assert!(ok, "{msg}");
    refused(
        &VALID.replace(
            "viscosity_m2_s = 1e-3",
            "viscosity_m2_s = 1e-3\ninitial = { kind = \"shear_wave\", amplitude_m_s = 0.1 }",
        ),
        &["fluid.initial", "periodic on all sides"],
    );
    refused(
        &tg("0.1").replace(
            "viscosity_m2_s = 1e-3",
            "viscosity_m2_s = 1e-3\ninitial_velocity_m_s = [0.1, 0.0]",
        ),
        &["fluid.initial_velocity_m_s", "cannot be combined"],
    );
    refused(&tg("50.0"), &["fluid.initial.amplitude_m_s", "Mach"]);
    refused(&tg("nan"), &["fluid.initial.amplitude_m_s", "finite"]);
}

/// Regression (scene fuzz test): a probe of 129 000 000 points (a typo of 129) was accepted
/// and the run spent minutes sampling it and writing gigabytes of CSV after its last step.
/// Now at most 16 points per node of `nodes_x + nodes_y` (the most cells a line crosses).
#[test]
fn a_probe_with_more_points_than_the_lattice_resolves_is_refused() {
    let probe = |points: usize| {
        format!(
            "{VALID}\n[[probe]]\nname = \"p\"\nfrom_m = [0.0, 0.0]\nto_m = [0.16, 0.16]\n\
             points = {points}\n"
        )
    };
    refused(
        &probe(129_000_000),
        &[
            "probe[0].points",
            "at most 16 points per node",
            "set `probe[0].points` to at most 512",
        ],
    );
    let (ok, msg) = check(&probe(512));
    assert!(ok, "{msg}");
}

#[test]
fn an_initial_field_is_checked_by_name_format_and_content() {
    let with = |path: &str| {
        VALID.replace(
            "[fluid.boundaries]",
            &format!("initial_field = {{ path = {path:?} }}\n[fluid.boundaries]"),
        )
    };
    refused(&with("field.txt"), &["fluid.initial_field.path", "`.vti`"]);
    refused(
        &with("missing.csv"),
        &["fluid.initial_field.path", "existing file"],
    );
    let both = with("missing.csv").replace(
        "viscosity_m2_s = 1e-3",
        "viscosity_m2_s = 1e-3\ninitial_velocity_m_s = [0.1, 0.0]",
    );
    let dir = scratch("scene-field");
    let csv = dir.join("field.csv");
    let mut rows = String::from("i,j,ux,uy,rho\n");
    for j in 0..16 {
        for i in 0..16 {
            rows += &format!("{i},{j},0.01,0,1000\n");
        }
    }
    std::fs::write(&csv, &rows).unwrap();
    let (ok, msg) = check(&with(&csv.display().to_string()));
    assert!(
        ok && msg.contains("initial field") && msg.contains("256 nodes"),
        "{msg}"
    );
    refused(
        &both.replace("missing.csv", &csv.display().to_string()),
        &["fluid.initial_field", "cannot be combined"],
    );
    std::fs::write(&csv, rows.replace("15,15,0.01,0,1000\n", "")).unwrap();
    refused(
        &with(&csv.display().to_string()),
        &["fluid.initial_field", "node (15, 15) has no row"],
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// `[coupling] method`: a bad value is refused with the two methods named; `check`
/// reports the method, the interpolated coupling's in a fluidization scene too.
#[test]
fn the_coupling_method_is_checked_and_reported() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios");
    let demo = std::fs::read_to_string(format!("{root}/fluidization/demo.toml"))
        .expect("the demo scene")
        .replace("\"../packings/", &format!("\"{root}/packings/"));
    let (ok, msg) = check(&demo);
    assert!(ok && msg.contains("coupling         psm"), "{msg}");
    let with = |m: &str| demo.replace("[coupling]", &format!("[coupling]\nmethod = \"{m}\""));
    refused(&with("ibb"), &["method", "ibb", "psm", "bouzidi"]);
    let (ok, msg) = check(&with("bouzidi"));
    assert!(ok && msg.contains("coupling         bouzidi"), "{msg}");
}
