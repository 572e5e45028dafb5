//! The paper's injection scenes (Ngoma et al. 2018, Sec. III A): samples S1–S10 of Table I
//! (the packings of `scenarios/packings/`; for set K's 4 mm grains, S10 at its H_0 with a
//! quarter of the grains, `S10_d4`), parameter sets A–K of Table II
//! (`scenarios/fluidization/parameter_sets.csv`, read once from there at build time), and
//! the configuration of Sec. III A: lattice 1385 × 801, h = 0.16 mm, c = 10 m/s,
//! N_sub = 2, k_n = 1e5 N/m over the disk thickness d, K_t = k_n N_sub Δt, μ = 0.3,
//! e = 0.2, R_h = 0.8 R, an aperture of `di_cells` lattice spacings centred in the bottom
//! wall with the injection velocity U, no-slip side walls, and either of two closures
//! ([`Closure`]).

/// Table II as published.
const PARAMETER_SETS: &str = include_str!("../../../scenarios/fluidization/parameter_sets.csv");

/// The packings: (sample, grain diameter d in m, packing file name, its text). S1–S10 of
/// Table I are of the 2 mm grains of sets A–J (`dem-adapter deposit
/// scenarios/packings/Sk.toml`). Set K's 4 mm grains do not fit S10's 5000 disks in this
/// domain (about 340 mm of bed under a 128 mm lattice), so its S10 is a packing of 4 mm
/// grains deposited to S10's H_0, 1245 disks (`S10_d4.toml`); the paper ran set K with S10
/// only (Sec. IV B).
const PACKINGS: [(&str, f64, &str, &str); 11] = [
    (
        "S1",
        2e-3,
        "S1.txt",
        include_str!("../../../scenarios/packings/S1.txt"),
    ),
    (
        "S2",
        2e-3,
        "S2.txt",
        include_str!("../../../scenarios/packings/S2.txt"),
    ),
    (
        "S3",
        2e-3,
        "S3.txt",
        include_str!("../../../scenarios/packings/S3.txt"),
    ),
    (
        "S4",
        2e-3,
        "S4.txt",
        include_str!("../../../scenarios/packings/S4.txt"),
    ),
    (
        "S5",
        2e-3,
        "S5.txt",
        include_str!("../../../scenarios/packings/S5.txt"),
    ),
    (
        "S6",
        2e-3,
        "S6.txt",
        include_str!("../../../scenarios/packings/S6.txt"),
    ),
    (
        "S7",
        2e-3,
        "S7.txt",
        include_str!("../../../scenarios/packings/S7.txt"),
    ),
    (
        "S8",
        2e-3,
        "S8.txt",
        include_str!("../../../scenarios/packings/S8.txt"),
    ),
    (
        "S9",
        2e-3,
        "S9.txt",
        include_str!("../../../scenarios/packings/S9.txt"),
    ),
    (
        "S10",
        2e-3,
        "S10.txt",
        include_str!("../../../scenarios/packings/S10.txt"),
    ),
    (
        "S10",
        4e-3,
        "S10_d4.txt",
        include_str!("../../../scenarios/packings/S10_d4.txt"),
    ),
];

/// Lattice of the paper's domain.
pub const NODES: [usize; 2] = [1385, 801];
/// Lattice spacing h, m.
pub const SPACING_M: f64 = 0.16e-3;
/// Lattice speed c, m/s.
pub const LATTICE_SPEED_M_S: f64 = 10.0;
/// Fluid density, kg/m³ (every set).
pub const FLUID_DENSITY: f64 = 1000.0;

/// One row of Table II.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParameterSet {
    /// Letter A–K.
    pub name: char,
    /// Kinematic viscosity ν_f, m²/s.
    pub viscosity_m2_s: f64,
    /// Grain density ρ_g, kg/m³.
    pub grain_density_kg_m3: f64,
    /// Gravity g, m/s².
    pub gravity_m_s2: f64,
    /// Mean diameter d, m.
    pub mean_diameter_m: f64,
}

/// Table II, parsed from its data file.
pub fn parameter_sets() -> Vec<ParameterSet> {
    PARAMETER_SETS
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("set,") && !l.trim().is_empty())
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |k: usize| f.get(k)?.trim().parse::<f64>().ok();
            Some(ParameterSet {
                name: f.first()?.trim().chars().next()?,
                viscosity_m2_s: num(1)?,
                grain_density_kg_m3: num(2)?,
                gravity_m_s2: num(3)?,
                mean_diameter_m: num(4)?,
            })
        })
        .collect()
}

/// How the domain is closed above and below (`"periodic"`, `"outlet"` in a batch spec).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Closure {
    /// The paper's: top and bottom periodic; the bottom wall is the lattice's top row of
    /// solid nodes (across the periodic seam it lies just below y = 0), its aperture a row
    /// of velocity nodes (`[[fluid.inlet]]`), the only passage: the fluid that leaves at
    /// the top re-enters through the aperture.
    Periodic,
    /// A Zou–He pressure outlet on top, the bottom a wall with a Zou–He velocity segment.
    Outlet,
}

impl Closure {
    /// The `[fluid.boundaries]` and aperture tables of a lattice `nx × ny` of spacing `h`
    /// with the aperture `[from, to]` (m) at velocity `u` (m/s).
    pub fn tables(self, nx: usize, ny: usize, h: f64, from: f64, to: f64, u: f64) -> String {
        let (width, height, wall) = (nx as f64 * h, ny as f64 * h, (ny - 1) as f64 * h);
        match self {
            Closure::Periodic => format!(
                r#"[fluid.boundaries]
left = {{ kind = "wall" }}
right = {{ kind = "wall" }}
bottom = {{ kind = "periodic" }}
top = {{ kind = "periodic" }}

# The bottom wall: the top row of nodes, which the periodic seam puts just below y = 0.
[[fluid.obstacle]]
shape = "rectangle"
min_m = [0.0, {wall:e}]
max_m = [{from:e}, {height:e}]

[[fluid.obstacle]]
shape = "rectangle"
min_m = [{to:e}, {wall:e}]
max_m = [{width:e}, {height:e}]

# The aperture in it, held at the injection velocity.
[[fluid.inlet]]
min_m = [{from:e}, {wall:e}]
max_m = [{to:e}, {height:e}]
velocity_m_s = [0.0, {u:e}]
"#
            ),
            Closure::Outlet => format!(
                r#"[fluid.boundaries]
left = {{ kind = "wall" }}
right = {{ kind = "wall" }}
bottom = {{ kind = "wall" }}
top = {{ kind = "pressure", pressure_pa = 0.0 }}

[[fluid.boundaries.patch]]
side = "bottom"
from_m = {from:e}
to_m = {to:e}
condition = {{ kind = "velocity", velocity_m_s = [0.0, {u:e}], profile = "uniform" }}
"#
            ),
        }
    }
}

/// What `lbm-service fluidize` asks for.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// Sample name, S1–S10.
    pub sample: String,
    /// Parameter set letter, A–K.
    pub params: String,
    /// Injection velocity U, m/s.
    pub velocity_m_s: f64,
    /// Simulated time after the switch-on, s.
    pub duration_s: f64,
    /// Aperture width in lattice spacings.
    pub di_cells: usize,
    /// `until` of the `[fluidization]` table.
    pub until: scene::fluidization::Until,
    /// How the domain is closed.
    pub closure: Closure,
}

/// A scene of the paper ready to be written: its TOML text and the packing file it loads
/// (`packing.txt` next to it).
#[derive(Debug, Clone)]
pub struct PaperScene {
    /// The scene file's text.
    pub toml: String,
    /// The packing file's text.
    pub packing: &'static str,
    /// The packing's file in `scenarios/packings/`, e.g. `S10.txt`.
    pub packing_name: &'static str,
}

/// Builds the scene of `req`, or says which argument is wrong and what is allowed.
pub fn scene(req: &Request) -> Result<PaperScene, String> {
    let sample = PACKINGS
        .iter()
        .find(|p| p.0.eq_ignore_ascii_case(&req.sample))
        .map(|p| p.0)
        .ok_or_else(|| {
            format!(
                "--sample {}: not a sample of Table I; choose S1 … S10",
                req.sample
            )
        })?;
    let sets = parameter_sets();
    let set = sets
        .iter()
        .find(|s| {
            req.params.len() == 1
                && s.name
                    .eq_ignore_ascii_case(&req.params.chars().next().unwrap_or(' '))
        })
        .ok_or_else(|| {
            format!(
                "--params {}: not a set of Table II; choose A … K",
                req.params
            )
        })?;
    let (_, _, packing_name, packing) = PACKINGS
        .iter()
        .find(|p| p.0 == sample && p.1 == set.mean_diameter_m)
        .copied()
        .ok_or_else(|| {
            let with: Vec<&str> = PACKINGS
                .iter()
                .filter(|p| p.1 == set.mean_diameter_m)
                .map(|p| p.0)
                .collect();
            format!(
                "--sample {sample} --params {}: set {} has grains of d = {} mm, and a packing \
                 of them exists for {} only (deposited to that sample's H_0 in this domain; \
                 docs/fluidization.md, \"Set K\"); choose --sample {}",
                req.params,
                set.name,
                set.mean_diameter_m * 1e3,
                with.join(", "),
                with.first().copied().unwrap_or("S10"),
            )
        })?;
    if !(req.velocity_m_s.is_finite() && req.velocity_m_s > 0.0) {
        return Err(format!(
            "--velocity {}: must be a positive injection velocity in m/s, e.g. 0.2",
            req.velocity_m_s
        ));
    }
    if !(req.duration_s.is_finite() && req.duration_s > 0.0) {
        return Err(format!(
            "--duration {}: must be a positive simulated time in s, e.g. 10",
            req.duration_s
        ));
    }
    let [nx, ny] = NODES;
    if req.di_cells == 0 || req.di_cells > nx {
        return Err(format!(
            "--di-cells {}: the aperture must be 1 … {nx} lattice spacings wide (paper: 50)",
            req.di_cells
        ));
    }
    let h = SPACING_M;
    let first = (nx - req.di_cells) / 2;
    let (from, to) = (first as f64 * h, (first + req.di_cells) as f64 * h);
    let dt = h / LATTICE_SPEED_M_S;
    let d = set.mean_diameter_m;
    // Paper Sec. III A: k_n = 1e5 N/m and K_t = k_n N_sub Δt for a disk of thickness d.
    let k_n = 1e5 / d;
    let k_t = k_n * 2.0 * dt;
    let toml = format!(
        r#"# Localized fluidization (Ngoma et al. 2018, Sec. III A): sample {sample}, parameter set {set}
# (Table II: nu = {nu:e} m2/s, rho_g = {rho_g} kg/m3, g = {g} m/s2, d = {d_mm} mm), U = {u} m/s
# through an aperture of {di} h = {di_mm:.2} mm; packing scenarios/packings/{packing_name}.
# Written by `lbm-service fluidize`; rerun with
#   lbm-service run scene.toml --out .
title = "Fluidization {sample} set {set} U = {u} m/s"

[run]
duration_s = {duration}

[fluid]
nodes_x = {nx}
nodes_y = {ny}
spacing_m = {h:e}
lattice_speed_m_s = {c}
density_kg_m3 = {rho_f}
viscosity_m2_s = {nu:e}

{closure}
[dem]
density_kg_m3 = {rho_g}
gravity_m_s2 = [0.0, {minus_g}]
substeps = 2
time_step_factor = 0.2
packing_file = "packing.txt"

[dem.contact]
normal_stiffness_n_m2 = {k_n:e}
restitution = 0.2
friction = 0.3
tangential_regularization_n_s_m2 = {k_t:e}

[dem.container]
width_m = {width:e}
height_m = {height:e}

[coupling]
hydraulic_radius_factor = 0.8
peer_timeout_s = 10.0

[fluidization]
mean_diameter_m = {d:e}
until = "{until}"

[output]
series_every_steps = 625
png = true
frame_every_steps = 6250
"#,
        set = set.name,
        nu = set.viscosity_m2_s,
        rho_g = set.grain_density_kg_m3,
        g = set.gravity_m_s2,
        minus_g = -set.gravity_m_s2,
        d_mm = d * 1e3,
        u = req.velocity_m_s,
        di = req.di_cells,
        di_mm = req.di_cells as f64 * h * 1e3,
        duration = req.duration_s,
        c = LATTICE_SPEED_M_S,
        rho_f = FLUID_DENSITY,
        width = nx as f64 * h,
        height = ny as f64 * h,
        until = req.until.name(),
        closure = req.closure.tables(nx, ny, h, from, to, req.velocity_m_s),
    );
    Ok(PaperScene {
        toml,
        packing,
        packing_name,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use scene::fluid::ApertureSource;
    use scene::fluidization::Until;
    use scene::Scene;

    fn request() -> Request {
        Request {
            sample: "S10".into(),
            params: "I".into(),
            velocity_m_s: 0.2,
            duration_s: 10.0,
            di_cells: 50,
            until: Until::Chimney,
            closure: Closure::Periodic,
        }
    }

    #[test]
    fn table_ii_has_eleven_sets_as_published() {
        let sets = parameter_sets();
        assert_eq!(sets.len(), 11);
        let a = sets[0];
        assert_eq!(
            (a.name, a.viscosity_m2_s, a.grain_density_kg_m3),
            ('A', 5e-5, 2500.0)
        );
        let i = sets.iter().find(|s| s.name == 'I').expect("set I");
        assert_eq!(i.viscosity_m2_s, 2e-6);
        assert_eq!(sets[10].mean_diameter_m, 4e-3);
    }

    #[test]
    fn both_closures_give_valid_scenes_with_the_paper_lattice_and_aperture() {
        let dir = std::env::temp_dir().join(format!("chimney-paper-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        for (closure, source) in [
            (Closure::Periodic, ApertureSource::Inlet(0)),
            (Closure::Outlet, ApertureSource::BottomPatch),
        ] {
            let s = scene(&Request {
                closure,
                ..request()
            })
            .expect("scene");
            std::fs::write(dir.join("packing.txt"), s.packing).expect("packing");
            let parsed = Scene::from_toml_str(&s.toml, &dir.join("scene.toml")).expect("valid");
            let fluid = parsed.fluid.expect("fluid");
            assert_eq!([fluid.nodes_x, fluid.nodes_y], NODES);
            let a = fluid.aperture().expect("aperture");
            assert_eq!(a.source, source);
            assert!(((a.to_m - a.from_m) / SPACING_M - 50.0).abs() < 1e-9);
            assert!(((a.from_m + a.to_m) / 2.0 - 1385.0 * SPACING_M / 2.0).abs() <= SPACING_M);
            assert_eq!(a.velocity_m_s, [0.0, 0.2]);
            assert!(s.packing.contains("count: 5000"));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn set_k_runs_s10_on_its_packing_of_4_mm_grains_at_the_same_height() {
        let dir = std::env::temp_dir().join(format!("chimney-paper-k-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let s = scene(&Request {
            sample: "s10".into(),
            params: "k".into(),
            ..request()
        })
        .expect("set K resolves for S10");
        assert_eq!(s.packing_name, "S10_d4.txt");
        std::fs::write(dir.join("packing.txt"), s.packing).expect("packing");
        let parsed = Scene::from_toml_str(&s.toml, &dir.join("scene.toml")).expect("valid");
        let dem = parsed.dem.expect("dem");
        assert_eq!(dem.contact.normal_stiffness_n_m2, 1e5 / 4e-3);
        let k_t = dem.contact.tangential_regularization_n_s_m2.expect("K_t");
        assert!(
            (k_t / 800.0 - 1.0).abs() < 1e-12,
            "K_t = k_n N_sub dt = {k_t}"
        );
        let fz = parsed.fluidization.expect("fluidization");
        assert_eq!(fz.mean_diameter_m, 4e-3);
        let header = |key: &str| -> f64 {
            s.packing
                .lines()
                .find_map(|l| l.strip_prefix(&format!("# {key}: ")))
                .and_then(|v| v.trim().parse().ok())
                .unwrap_or_else(|| panic!("{key}"))
        };
        assert_eq!(header("mean_diameter_m"), 4e-3);
        // S10's H_0 (Table I: 85.8 mm) within 1 %, with about a quarter of its grains.
        assert!((header("bed_height_m") / 85.8e-3 - 1.0).abs() < 0.01);
        assert_eq!(header("count"), 1245.0);
        // The 2 mm sets keep S10 itself.
        let a = scene(&Request {
            params: "A".into(),
            ..request()
        })
        .expect("set A");
        assert_eq!(a.packing_name, "S10.txt");
        assert!(a.packing.contains("count: 5000"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn bad_arguments_are_named_with_the_choices() {
        let cases = [
            (
                Request {
                    sample: "S11".into(),
                    ..request()
                },
                "S1 … S10",
            ),
            (
                Request {
                    params: "Z".into(),
                    ..request()
                },
                "A … K",
            ),
            (
                Request {
                    sample: "S6".into(),
                    params: "K".into(),
                    ..request()
                },
                "exists for S10 only",
            ),
            (
                Request {
                    velocity_m_s: -1.0,
                    ..request()
                },
                "--velocity",
            ),
            (
                Request {
                    di_cells: 0,
                    ..request()
                },
                "--di-cells",
            ),
        ];
        for (req, needle) in cases {
            let msg = scene(&req).expect_err("refused");
            assert!(msg.contains(needle), "{needle}: {msg}");
        }
    }
}
