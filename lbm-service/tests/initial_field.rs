//! `[fluid.initial_field]`: a run started from a field file (`lbm::initial_field`).
//!
//! A CSV holding the shear wave of `[fluid.initial]` starts the same run bit for bit; a
//! run continued from its own `fluid_*.vti` starts from the state it wrote and decays on at
//! the viscous rate; files that do not fit the scene are refused with what is wrong.

mod common;

use std::fmt::Write as _;
use std::path::Path;

use common::{scene_from, scratch};
use lbm::initial_field::read;
use lbm::kernel::fluid::Fluid;
use scene::fluid::FluidSection;

/// A `n × n` periodic lattice in lattice units (h = c = ρ_f = 1) at τ = 0.8, holding
/// `initial` (a `[fluid]` key line, or nothing).
fn scene(n: usize, initial: &str) -> scene::Scene {
    scene_from(&format!(
        r#"
[run]
steps = 1
[fluid]
nodes_x = {n}
nodes_y = {n}
spacing_m = 1.0
lattice_speed_m_s = 1.0
density_kg_m3 = 1.0
viscosity_m2_s = 0.1
{initial}
[fluid.boundaries]
left = {{ kind = "periodic" }}
right = {{ kind = "periodic" }}
bottom = {{ kind = "periodic" }}
top = {{ kind = "periodic" }}
"#
    ))
}

fn fluid_of(scene: &scene::Scene) -> &FluidSection {
    scene.fluid.as_ref().expect("a [fluid] table")
}

/// `fluid` started from the field file of its scene.
fn started_from_file(section: &FluidSection) -> Fluid {
    let field = section.initial_field.as_ref().expect("an initial field");
    let states = read(field, section, Path::new(".")).unwrap_or_else(|e| panic!("{e}"));
    let mut fluid = Fluid::from_scene(section);
    fluid.set_initial_states(&states);
    fluid
}

/// Kinetic energy `Σ ρ |u|² / 2`, lattice units.
fn energy(fluid: &Fluid) -> f64 {
    let (nx, ny) = (fluid.geo.nx, fluid.geo.ny);
    (0..ny)
        .flat_map(|y| (0..nx).map(move |x| (x, y)))
        .map(|(x, y)| {
            let s = fluid.node(x, y);
            0.5 * s.rho * (s.ux * s.ux + s.uy * s.uy)
        })
        .sum()
}

#[test]
fn a_csv_of_the_shear_wave_starts_the_run_the_analytic_flow_starts() {
    let n = 24;
    let amplitude = 0.01;
    let analytic = scene(
        n,
        &format!("initial = {{ kind = \"shear_wave\", amplitude_m_s = {amplitude:e} }}"),
    );
    let section = fluid_of(&analytic);
    let flow = section.initial.expect("an initial flow");
    let dir = scratch("initial-field-csv");
    let csv = dir.join("wave.csv");
    let mut text = String::from("i,j,ux,uy,rho\n");
    // Rows in a scrambled order: the file's order does not matter.
    for j in (0..n).rev() {
        for i in 0..n {
            let (u, p) = flow.at(i as f64 + 0.5, j as f64 + 0.5, section.size_m(), 1.0);
            assert_eq!(p, 0.0, "the shear wave has a uniform pressure");
            writeln!(text, "{i},{j},{:e},{:e},1", u[0], u[1]).unwrap();
        }
    }
    std::fs::write(&csv, text).unwrap();
    let from_file = scene(
        n,
        &format!("initial_field = {{ path = {:?} }}", csv.display()),
    );
    let mut a = Fluid::from_scene(section);
    let mut b = started_from_file(fluid_of(&from_file));
    assert_eq!(a.stored_values(), b.stored_values(), "the same start");
    for _ in 0..40 {
        a.step();
        b.step();
    }
    assert_eq!(
        a.stored_values(),
        b.stored_values(),
        "the same run after 40 steps"
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_run_continued_from_its_own_vti_starts_from_its_state_and_decays_on() {
    let (n, steps) = (32, 200);
    let wave = scene(
        n,
        "initial = { kind = \"shear_wave\", amplitude_m_s = 1e-3 }",
    );
    let section = fluid_of(&wave);
    let mut a = Fluid::from_scene(section);
    for _ in 0..steps {
        a.step();
    }
    let dir = scratch("initial-field-vti");
    let vti = dir.join("fluid_200.vti");
    lbm::run::write_fields(&a, &section.units(), None, &vti).unwrap();
    let continued = scene(
        n,
        &format!("initial_field = {{ path = {:?} }}", vti.display()),
    );
    let mut b = started_from_file(fluid_of(&continued));
    // With h = c = ρ_f = 1 the SI round trip is exact; the equilibrium's moments give back
    // the density and velocity to the round-off of summing nine populations.
    for y in 0..n {
        for x in 0..n {
            let (sa, sb) = (a.node(x, y), b.node(x, y));
            assert!((sa.rho - sb.rho).abs() < 1e-15, "ρ at ({x}, {y})");
            assert!(
                (sa.ux - sb.ux).abs() < 1e-16 && (sa.uy - sb.uy).abs() < 1e-16,
                "u at ({x}, {y})"
            );
        }
    }
    for _ in 0..steps {
        a.step();
        b.step();
    }
    // The restart drops the non-equilibrium part of the populations (the viscous stress),
    // which the next steps rebuild, as they did after the first start: the continued run
    // lags the uninterrupted one by a fraction of a step (measured 4.1e-3 here), bounded
    // by the energy's decay over one step, 2 ν k².
    let (ea, eb) = (energy(&a), energy(&b));
    let rel = (eb - ea).abs() / ea;
    let k = std::f64::consts::TAU / n as f64;
    let one_step = 2.0 * 0.1 * k * k;
    println!(
        "energy after 2 × {steps} steps: uninterrupted {ea:e}, continued {eb:e}, \
         relative difference {rel:e} (one step's decay {one_step:e})"
    );
    assert!(rel < one_step, "relative difference {rel:e}");
    let _ = std::fs::remove_dir_all(dir);
}

/// The error of reading `file` (written with `text`) for an `n × n` scene.
fn refusal(n: usize, name: &str, text: &[u8]) -> String {
    let dir = scratch("initial-field-bad");
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let s = scene(
        n,
        &format!("initial_field = {{ path = {:?} }}", path.display()),
    );
    let section = fluid_of(&s);
    let field = section.initial_field.as_ref().expect("an initial field");
    let e = read(field, section, Path::new("."))
        .err()
        .unwrap_or_else(|| panic!("{name} must be refused"));
    let _ = std::fs::remove_dir_all(dir);
    e.to_string()
}

/// Rows `i,j,0,0,1` for every node of a `n × n` lattice but those `skip` says.
fn rows(n: usize, skip: impl Fn(usize, usize) -> bool) -> String {
    let mut t = String::from("i,j,ux,uy,rho\n");
    for j in 0..n {
        for i in (0..n).filter(|&i| !skip(i, j)) {
            writeln!(t, "{i},{j},0,0,1").unwrap();
        }
    }
    t
}

#[test]
fn field_files_that_do_not_fit_the_scene_are_refused_with_what_is_wrong() {
    let n = 4;
    let cases: Vec<(&str, String, &str)> = vec![
        ("a.csv", "x,y,ux,uy,rho\n".into(), "header `i,j,ux,uy,rho`"),
        (
            "b.csv",
            rows(n, |i, j| (i, j) == (2, 3)),
            "node (2, 3) has no row",
        ),
        (
            "c.csv",
            rows(n, |_, _| false) + "1,1,0,0,1\n",
            "node (1, 1) appears twice",
        ),
        (
            "d.csv",
            rows(n, |i, j| (i, j) == (0, 0)) + "4,0,0,0,1\n",
            "not on the 4 × 4 lattice",
        ),
        (
            "e.csv",
            rows(n, |i, j| (i, j) == (0, 0)) + "0,0,0,0,nan\n",
            "node (0, 0) has density NaN",
        ),
        (
            "f.csv",
            rows(n, |i, j| (i, j) == (0, 0)) + "0,0,0.9,0,1\n",
            "Mach number",
        ),
        (
            "g.csv",
            rows(n, |i, j| (i, j) == (0, 0)) + "0,0,fast,0,1\n",
            "\"fast\" is not a number",
        ),
        (
            "h.vti",
            b"<VTKFile".iter().map(|&b| b as char).collect(),
            "AppendedData",
        ),
    ];
    for (name, text, expect) in cases {
        let e = refusal(n, name, text.as_bytes());
        assert!(
            e.contains("fluid.initial_field") && e.contains(expect),
            "{name}: {e}"
        );
    }
    // A field of a run on another lattice: refused by its extent.
    let other = scene(
        6,
        "initial = { kind = \"shear_wave\", amplitude_m_s = 1e-3 }",
    );
    let dir = scratch("initial-field-extent");
    let vti = dir.join("other.vti");
    let fluid = Fluid::from_scene(fluid_of(&other));
    lbm::run::write_fields(&fluid, &fluid_of(&other).units(), None, &vti).unwrap();
    let bytes = std::fs::read(&vti).unwrap();
    let e = refusal(n, "other.vti", &bytes);
    assert!(e.contains("extent") && e.contains("4 × 4"), "{e}");
    let _ = std::fs::remove_dir_all(dir);
}
