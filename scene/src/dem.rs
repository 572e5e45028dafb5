//! The `[dem]` table: particles, contact law, container walls, initial packing, guards.
//!
//! All values are SI and, the model being two-dimensional, **per unit depth**: a disk of
//! radius `R` and density `ρ_s` has the mass `m = ρ_s π R²` (kg/m), forces are N/m, and the
//! normal stiffness `k_n` is N/m per metre of depth (N/m²). The paper (Ngoma et al. 2018,
//! Sec. III A) quotes `k_n = 10⁵ N m⁻¹` and `K_t = k_n N_sub Δt`; these fit its time step
//! (λ ≈ 0.1) only for a disk of thickness `d`, so the Table I scenes use them divided by
//! `d = 2 mm`: `k_n = 5·10⁷ N/m²`, `K_t = 1600 N·s/m²` (docs/dem.md, "Units").
//!
//! ```toml
//! [dem]
//! backend = "cell_list"            # or "rapier"
//! density_kg_m3 = 2500.0           # ρ_s
//! fluid_density_kg_m3 = 1000.0     # ρ_f of the buoyant weight m (1 − ρ_f/ρ_s) g; 0 = dry
//! gravity_m_s2 = [0.0, -9.81]
//! time_step_factor = 0.1           # λ of Δt_D = λ Δt_cr (paper Eq. 20)
//! # time_step_s = 1.0e-4           # optional: the DEM step, checked against λ Δt_cr
//! substeps = 2                     # N_sub DEM steps per coupling step (paper Eq. 25)
//! packing_file = "S10.txt"         # or a [dem.deposit] table (exactly one of the two)
//!
//! [dem.contact]
//! normal_stiffness_n_m2 = 1.0e5    # k_n (paper Eq. 18)
//! restitution = 0.2                # e, gives γ_n (paper Eq. 21)
//! friction = 0.3                   # μ (paper Eq. 19), particle–particle and particle–wall
//! tangential_regularization_n_s_m2 = 3.2   # K_t (Eq. 19); omitted: k_n N_sub Δt
//!
//! [dem.container]
//! width_m = 0.2216                 # walls at x = 0 and x = width; floor at y = 0
//! height_m = 0.25                  # height of the side walls
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::error::{finite, positive};
use super::{Scene, SceneError};

/// Which contact detector finds the touching pairs. Detection only: the contact law,
/// the integrator and the order in which forces are summed are the same for both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DemBackend {
    /// Native cell list (uniform grid of cells at least one interaction range wide).
    #[default]
    CellList,
    /// rapier2d-f64's broad phase and narrow phase, amortized with a skin.
    Rapier,
}

impl DemBackend {
    /// The name as written in scenes and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            DemBackend::CellList => "cell_list",
            DemBackend::Rapier => "rapier",
        }
    }

    /// Parses a name as written in scenes; `-` may stand for `_`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name.replace('-', "_").as_str() {
            "cell_list" => Some(DemBackend::CellList),
            "rapier" => Some(DemBackend::Rapier),
            _ => None,
        }
    }
}

/// `[dem]`: the particle half of a scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemSection {
    /// Contact detector, default `cell_list`.
    #[serde(default)]
    pub backend: DemBackend,
    /// Solid density `ρ_s` of every disk.
    pub density_kg_m3: f64,
    /// Fluid density `ρ_f` of the buoyant weight `m (1 − ρ_f/ρ_s) g`. Absent: the `[fluid]`
    /// density in a coupled scene, 0 (dry grains) in a DEM-only scene.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fluid_density_kg_m3: Option<f64>,
    /// Gravitational acceleration `g`.
    #[serde(default = "default_gravity")]
    #[serde(deserialize_with = "crate::pair::exact")]
    pub gravity_m_s2: [f64; 2],
    /// The DEM time step `Δt_D`. Absent: `λ Δt_cr`. Present: refused if above `λ Δt_cr`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step_s: Option<f64>,
    /// The time step factor `λ` of `Δt_D = λ Δt_cr`, `Δt_cr = 2π √(m_min / k_n)` (Eq. 20).
    #[serde(default = "default_lambda")]
    pub time_step_factor: f64,
    /// `N_sub`, DEM steps per coupling step (paper Eq. 25). In a DEM-only scene it only
    /// enters the derived `K_t`; `run.steps` then counts DEM steps.
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// The contact law.
    pub contact: ContactSection,
    /// The walls: left (x = 0), right (x = width), bottom (y = 0).
    pub container: ContainerSection,
    /// A packing file (`id x y radius`, SI, as written by `dem-adapter deposit`).
    /// Exactly one of `packing_file` and `[dem.deposit]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub packing_file: Option<PathBuf>,
    /// Generate the packing by deposition under gravity from a regular grid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deposit: Option<DepositSection>,
    /// Verlet skin of the candidate pair lists; pairs closer than this are kept as
    /// candidates, and the lists are rebuilt when a disk has moved more than half of it.
    /// Affects speed only, never the result. Absent: 0.2 × the smallest radius.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub neighbor_skin_m: Option<f64>,
    /// Blow-up detection.
    #[serde(default)]
    pub guards: DemGuards,
}

/// `[dem.contact]`: linear spring–dashpot normal force and viscous-regularized Coulomb
/// tangential force (paper Eqs. 18, 19, 21).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSection {
    /// Normal stiffness `k_n` per unit depth (N/m²).
    pub normal_stiffness_n_m2: f64,
    /// Coefficient of restitution `e ∈ (0, 1]`; the damping `γ_n` follows from Eq. (21)
    /// with the pair's effective mass.
    pub restitution: f64,
    /// Friction coefficient `μ` between particles.
    pub friction: f64,
    /// Friction coefficient between a particle and a wall. Absent: `friction`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_friction: Option<f64>,
    /// Coefficient of regularization `K_t` per unit depth (N·s/m²). Absent:
    /// `K_t = k_n N_sub Δt` with the coupling step `Δt = N_sub Δt_D` (paper Sec. III A).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangential_regularization_n_s_m2: Option<f64>,
    /// Clip the normal force at zero (no attraction at the end of a damped contact). Off by
    /// default: Eq. (18) as written, for which Eq. (21) gives the restitution exactly.
    #[serde(default)]
    pub clip_attractive_normal_force: bool,
}

impl ContactSection {
    /// The particle–wall friction coefficient.
    pub fn wall_friction(&self) -> f64 {
        self.wall_friction.unwrap_or(self.friction)
    }
}

/// `[dem.container]`: the box the grains live in. The bottom wall is continuous for the
/// grains (an injection aperture exists for the fluid only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContainerSection {
    /// Distance between the side walls (x = 0 and x = width); in a coupled scene at most
    /// the lattice's width `fluid.nodes_x × fluid.spacing_m`, so that no grain leaves the
    /// fluid.
    pub width_m: f64,
    /// Height of the side walls.
    pub height_m: f64,
}

/// `[dem.deposit]`: particles at the nodes of a regular grid, released under gravity
/// until at rest (paper Sec. III A).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepositSection {
    /// Number of disks.
    pub count: usize,
    /// Mean diameter `d`.
    pub mean_diameter_m: f64,
    /// Diameters are uniform in `[(1 − s) d, (1 + s) d]`; default `s = 0.2`.
    #[serde(default = "default_spread")]
    pub diameter_spread: f64,
    /// Seed of the diameters and of the jitter: the same seed gives the same packing.
    pub seed: u64,
    /// Grid pitch as a multiple of the largest diameter; default 1.1.
    #[serde(default = "default_pitch")]
    pub grid_pitch_factor: f64,
    /// Random horizontal offset of each grid node, as a fraction of the free gap
    /// `pitch − d_i` (breaks the columns' symmetry); default 0.5.
    #[serde(default = "default_jitter")]
    pub jitter_fraction: f64,
    /// At rest when the kinetic energy per particle is below this fraction of
    /// `m̄ |g_eff| d` at three consecutive checks; default 1e-7.
    #[serde(default = "default_rest")]
    pub rest_kinetic_energy_ratio: f64,
    /// Steps between two rest checks; default 200.
    #[serde(default = "default_rest_every")]
    pub check_every_steps: u64,
    /// Displacement rest criterion, replacing the kinetic-energy one when set: at rest
    /// when the disk centres have moved, on average, by less than this fraction of `d`
    /// over the last `rest_window_s`. Meant for the paper's stiff friction (`K_t Δt_D` above the pair's
    /// tangential mass): even with its viscous branch integrated implicitly per contact, the
    /// contacts that share a disk still overshoot together, and the kinetic energy keeps a
    /// floor that grows with the bed depth (docs/dem.md, "Units").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rest_max_displacement_fraction: Option<f64>,
    /// Window of the displacement criterion (s); default 0.05.
    #[serde(default = "default_rest_window")]
    pub rest_window_s: f64,
    /// The deposition fails if not at rest after this simulated time; default 20 s.
    #[serde(default = "default_max_duration")]
    pub max_duration_s: f64,
}

/// `[dem.guards]`: when the integration is declared blown up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemGuards {
    /// Largest overlap tolerated, as a fraction of the smaller radius of the pair.
    #[serde(default = "default_max_overlap")]
    pub max_overlap_fraction: f64,
}

impl Default for DemGuards {
    fn default() -> Self {
        DemGuards {
            max_overlap_fraction: default_max_overlap(),
        }
    }
}

fn default_gravity() -> [f64; 2] {
    [0.0, -9.81]
}
fn default_lambda() -> f64 {
    0.1
}
fn default_substeps() -> u32 {
    1
}
fn default_spread() -> f64 {
    0.2
}
fn default_pitch() -> f64 {
    1.1
}
fn default_jitter() -> f64 {
    0.5
}
fn default_rest() -> f64 {
    1e-7
}
fn default_rest_every() -> u64 {
    200
}
fn default_rest_window() -> f64 {
    0.05
}
fn default_max_duration() -> f64 {
    20.0
}
fn default_max_overlap() -> f64 {
    0.2
}

/// The largest container side, m: a granular bed of a kilometre is far beyond what a 2D
/// DEM of grains runs, so a larger value is a units error (and the engines' grids over the
/// container, e.g. the bed's columns one grain wide, grow with it).
pub const MAX_CONTAINER_M: f64 = 1000.0;

fn in_range(
    key: &str,
    v: f64,
    lo: f64,
    hi: f64,
    lo_open: bool,
    what: &str,
) -> Result<(), SceneError> {
    let ok_lo = if lo_open { v > lo } else { v >= lo };
    if v.is_finite() && ok_lo && v <= hi {
        Ok(())
    } else {
        Err(SceneError::invalid(
            key,
            v,
            format!("must lie in {}{lo}, {hi}]", if lo_open { "(" } else { "[" }),
            format!("set `{key}` {what}"),
        ))
    }
}

impl DemSection {
    /// Checks the section; relative file names are resolved against `base_dir`.
    ///
    /// The time-step check of Eq. (20) needs the smallest particle mass, known only once a
    /// packing is loaded: the `dem` crate makes it when it builds the model.
    pub fn validate(&self, base_dir: &Path) -> Result<(), SceneError> {
        positive("dem.density_kg_m3", self.density_kg_m3)?;
        if let Some(rf) = self.fluid_density_kg_m3 {
            if !(rf.is_finite() && rf >= 0.0 && rf < self.density_kg_m3) {
                return Err(SceneError::invalid(
                    "dem.fluid_density_kg_m3",
                    rf,
                    format!(
                        "must be at least 0 and below the solid density {} (grains must sink)",
                        self.density_kg_m3
                    ),
                    "set `dem.fluid_density_kg_m3` to the fluid's density, or 0 for dry grains",
                ));
            }
        }
        finite("dem.gravity_m_s2[0]", self.gravity_m_s2[0])?;
        finite("dem.gravity_m_s2[1]", self.gravity_m_s2[1])?;
        if let Some(dt) = self.time_step_s {
            positive("dem.time_step_s", dt)?;
        }
        in_range(
            "dem.time_step_factor",
            self.time_step_factor,
            0.0,
            1.0,
            true,
            "to about 0.1 (paper Sec. II B; see docs/stability.md)",
        )?;
        if self.substeps == 0 {
            return Err(SceneError::invalid(
                "dem.substeps",
                0,
                "must be at least 1",
                "set `dem.substeps` to the number of DEM steps per coupling step, e.g. 2",
            ));
        }
        let c = &self.contact;
        positive("dem.contact.normal_stiffness_n_m2", c.normal_stiffness_n_m2)?;
        in_range(
            "dem.contact.restitution",
            c.restitution,
            0.0,
            1.0,
            true,
            "between 0 (excluded) and 1, e.g. 0.2",
        )?;
        in_range(
            "dem.contact.friction",
            c.friction,
            0.0,
            f64::MAX,
            false,
            "to a non-negative value, e.g. 0.3",
        )?;
        if let Some(mu) = c.wall_friction {
            in_range(
                "dem.contact.wall_friction",
                mu,
                0.0,
                f64::MAX,
                false,
                "to a non-negative value, or remove it to use `friction`",
            )?;
        }
        if let Some(kt) = c.tangential_regularization_n_s_m2 {
            positive("dem.contact.tangential_regularization_n_s_m2", kt)?;
        }
        for (key, v) in [
            ("dem.container.width_m", self.container.width_m),
            ("dem.container.height_m", self.container.height_m),
        ] {
            in_range(
                key,
                v,
                0.0,
                MAX_CONTAINER_M,
                true,
                "to the container's size in metres, e.g. 0.2216",
            )?;
        }
        if let Some(skin) = self.neighbor_skin_m {
            positive("dem.neighbor_skin_m", skin)?;
        }
        in_range(
            "dem.guards.max_overlap_fraction",
            self.guards.max_overlap_fraction,
            0.0,
            1.0,
            true,
            "to a fraction of the radius, e.g. 0.2",
        )?;
        match (&self.packing_file, &self.deposit) {
            (Some(file), None) => {
                let path = Scene::resolve(base_dir, file);
                if !path.is_file() {
                    return Err(SceneError::invalid(
                        "dem.packing_file",
                        path.display(),
                        "must name an existing packing file (relative to the scene file)",
                        "generate it with `dem-adapter deposit SCENE --out FILE` (see docs/dem.md)",
                    ));
                }
                Ok(())
            }
            (None, Some(d)) => d.validate(),
            (Some(_), Some(_)) => Err(SceneError::invalid(
                "dem",
                "both packing_file and [dem.deposit]",
                "give exactly one of `packing_file` and `[dem.deposit]`",
                "remove one of them",
            )),
            (None, None) => Err(SceneError::invalid(
                "dem",
                "neither packing_file nor [dem.deposit]",
                "give exactly one of `packing_file` and `[dem.deposit]`",
                "add `packing_file = \"../packings/S10.txt\"` or a [dem.deposit] table",
            )),
        }
    }

    /// The buoyancy density to use: `fluid_density_kg_m3`, else the fluid's, else 0.
    pub fn buoyancy_density(&self, fluid_density: Option<f64>) -> f64 {
        self.fluid_density_kg_m3.or(fluid_density).unwrap_or(0.0)
    }
}

impl DepositSection {
    fn validate(&self) -> Result<(), SceneError> {
        if self.count == 0 {
            return Err(SceneError::invalid(
                "dem.deposit.count",
                0,
                "must be at least 1",
                "set `dem.deposit.count` to the number of disks",
            ));
        }
        positive("dem.deposit.mean_diameter_m", self.mean_diameter_m)?;
        in_range(
            "dem.deposit.diameter_spread",
            self.diameter_spread,
            0.0,
            0.9,
            false,
            "between 0 and 0.9 (paper: 0.2)",
        )?;
        in_range(
            "dem.deposit.grid_pitch_factor",
            self.grid_pitch_factor,
            1.0,
            10.0,
            true,
            "above 1 so that no two disks overlap at release, e.g. 1.1",
        )?;
        in_range(
            "dem.deposit.jitter_fraction",
            self.jitter_fraction,
            0.0,
            1.0,
            false,
            "between 0 and 1",
        )?;
        positive(
            "dem.deposit.rest_kinetic_energy_ratio",
            self.rest_kinetic_energy_ratio,
        )?;
        if self.check_every_steps == 0 {
            return Err(SceneError::invalid(
                "dem.deposit.check_every_steps",
                0,
                "must be at least 1",
                "set `dem.deposit.check_every_steps` to e.g. 200",
            ));
        }
        if let Some(f) = self.rest_max_displacement_fraction {
            positive("dem.deposit.rest_max_displacement_fraction", f)?;
        }
        positive("dem.deposit.rest_window_s", self.rest_window_s)?;
        positive("dem.deposit.max_duration_s", self.max_duration_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section() -> DemSection {
        toml::from_str(
            r#"
            density_kg_m3 = 2500.0
            [contact]
            normal_stiffness_n_m2 = 1.0e5
            restitution = 0.2
            friction = 0.3
            [container]
            width_m = 0.2216
            height_m = 0.25
            [deposit]
            count = 504
            mean_diameter_m = 0.002
            seed = 1
            "#,
        )
        .expect("valid section")
    }

    #[test]
    fn defaults_and_valid_section() {
        let s = section();
        assert_eq!(s.backend, DemBackend::CellList);
        assert_eq!(s.time_step_factor, 0.1);
        assert_eq!(s.deposit.as_ref().map(|d| d.diameter_spread), Some(0.2));
        assert!(s.validate(Path::new(".")).is_ok());
    }

    #[test]
    fn refuses_bad_restitution_naming_the_key() {
        let mut s = section();
        s.contact.restitution = 0.0;
        match s.validate(Path::new(".")) {
            Err(SceneError::Invalid { key, .. }) => assert_eq!(key, "dem.contact.restitution"),
            other => panic!("expected an Invalid error, got {other:?}"),
        }
    }

    /// Regression (issue 11): a container of 1e100 m passed `check`, then the cell list
    /// panicked (index out of bounds) and one of 1e7 m aborted on a 40 GB allocation (the
    /// bed's columns one grain wide).
    #[test]
    fn refuses_a_container_beyond_a_kilometre() {
        for (width, height) in [
            (1e100, 0.25),
            (1e7, 0.25),
            (0.2216, 1e4),
            (0.2216, f64::NAN),
        ] {
            let mut s = section();
            s.container.width_m = width;
            s.container.height_m = height;
            match s.validate(Path::new(".")) {
                Err(SceneError::Invalid { key, .. }) => {
                    assert!(key.starts_with("dem.container."), "{key}")
                }
                other => panic!("{width} × {height}: expected an Invalid error, got {other:?}"),
            }
        }
        let mut s = section();
        s.container.width_m = MAX_CONTAINER_M;
        assert!(s.validate(Path::new(".")).is_ok());
    }

    #[test]
    fn refuses_both_or_no_initial_packing() {
        let mut s = section();
        s.packing_file = Some(PathBuf::from("x.txt"));
        assert!(matches!(
            s.validate(Path::new(".")),
            Err(SceneError::Invalid { key, .. }) if key == "dem"
        ));
        s.deposit = None;
        assert!(matches!(
            s.validate(Path::new(".")),
            Err(SceneError::Invalid { key, .. }) if key == "dem.packing_file"
        ));
    }

    #[test]
    fn backend_names_round_trip() {
        for b in [DemBackend::CellList, DemBackend::Rapier] {
            assert_eq!(DemBackend::from_name(b.name()), Some(b));
        }
        assert_eq!(
            DemBackend::from_name("cell-list"),
            Some(DemBackend::CellList)
        );
        assert_eq!(DemBackend::from_name("bvh"), None);
    }
}
