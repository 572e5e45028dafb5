//! The fluid half of a scene: `[fluid]` with its lattice, boundaries and obstacles, and
//! `[[probe]]`. All values in SI units, the unit in the key's name.
//!
//! Geometry: the lattice has `nodes_x × nodes_y` fluid nodes of spacing `h`; node `(i, j)`
//! sits at `((i + ½) h, (j + ½) h)` measured from the domain's lower-left corner, so that a
//! half-way bounce-back wall lies on the domain edge and the domain is `nodes_x·h` wide.

use serde::{Deserialize, Serialize};

use super::error::{finite, positive};
pub use super::initial::{FieldFormat, InitialField, InitialFlow};
pub use super::obstacle::{ForceCoefficients, Obstacle, ObstacleBoundary};
use super::run::RunSection;
use super::SceneError;
use crate::units::LatticeUnits;

/// Largest lattice Mach number `|u|/c_s` a scene may prescribe anywhere. Beyond it the
/// compressibility error of the lattice Boltzmann method exceeds a few per cent
/// (error ∝ Ma²) and the stability study (docs/stability.md) shows BGK diverging.
pub const MAX_PRESCRIBED_MACH: f64 = 0.35;

/// Largest relaxation time accepted. The lattice-Boltzmann schemes here are used at
/// τ ≈ 0.5–2; far above, bounce-back walls slip by an error that grows as (τ − ½)²
/// (Ginzburg & d'Humières 2003) and a scene is almost certainly given a viscosity in the
/// wrong units.
pub const MAX_TAU: f64 = 10.0;

/// Most steps a run may take: 10¹⁰ steps of the smallest lattice would take months here;
/// more means a time step or duration given in the wrong units.
pub const MAX_STEPS: u64 = 10_000_000_000;

/// Most points a line probe may have per node of `nodes_x + nodes_y` (the most lattice
/// cells a line crosses): the probe interpolates bilinearly, so more points add no
/// information, while the run samples and writes every one (a typo of 10⁸ points ran for
/// minutes and wrote gigabytes).
pub const MAX_PROBE_POINTS_PER_NODE: usize = 16;

/// Collision operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Collision {
    /// Single relaxation time (Bhatnagar–Gross–Krook), paper Eq. (6).
    Bgk,
    /// Multiple relaxation times, Lallemand & Luo (2000), doi:10.1103/PhysRevE.61.6546.
    #[default]
    Mrt,
}

/// How the fluid stores its populations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Precision {
    /// `f64` values (the default).
    #[default]
    F64,
    /// `f32` deviations from the rest equilibrium: half the memory traffic of the fluid
    /// kernel; its error against f64 is tabulated in docs/benchmarks.md.
    F32,
}

impl Precision {
    fn is_f64(&self) -> bool {
        *self == Precision::F64
    }
}

/// MRT relaxation rates other than `s_ν = 1/τ`. Missing rates take the documented defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct MrtRates {
    /// Energy `e` (bulk viscosity). Default 1.64 (Lallemand & Luo 2000, Sec. IV).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub s_e: Option<f64>,
    /// Energy square `ε`. Default 1.54 (Lallemand & Luo 2000, Sec. IV).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub s_eps: Option<f64>,
    /// Energy flux `q_x, q_y`. Default `max(8(2 − s_ν)/(8 − s_ν), 0.8)`: the "magic"
    /// choice Λ = (1/s_ν − ½)(1/s_q − ½) = 3/16, which puts half-way bounce-back walls
    /// exactly half a cell out (Ginzburg, d'Humières & Kuzmin 2008), for τ ≥ 0.75; below,
    /// where the magic rate tends to 0 as τ → ½ and the energy flux barely relaxes, it is
    /// held at 0.8 (docs/stability.md: the Re 10000 cavity diverges with s_q = 0.04 and 0.3,
    /// runs with 0.6 and above).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub s_q: Option<f64>,
}

/// Smallest default `s_q`, see [`MrtRates::s_q`].
pub const MIN_DEFAULT_S_Q: f64 = 0.8;

/// Default `s_q` for a shear rate `s_nu`, see [`MrtRates::s_q`].
pub fn default_s_q(s_nu: f64) -> f64 {
    (8.0 * (2.0 - s_nu) / (8.0 - s_nu)).max(MIN_DEFAULT_S_Q)
}

/// Default `s_e`.
pub const DEFAULT_S_E: f64 = 1.64;
/// Default `s_ε`.
pub const DEFAULT_S_EPS: f64 = 1.54;

impl MrtRates {
    /// The rates `(s_e, s_ε, s_q)` for a shear rate `s_nu = 1/τ`.
    pub fn resolve(&self, s_nu: f64) -> (f64, f64, f64) {
        (
            self.s_e.unwrap_or(DEFAULT_S_E),
            self.s_eps.unwrap_or(DEFAULT_S_EPS),
            self.s_q.unwrap_or_else(|| default_s_q(s_nu)),
        )
    }

    fn validate(&self) -> Result<(), SceneError> {
        for (key, v) in [
            ("fluid.mrt.s_e", self.s_e),
            ("fluid.mrt.s_eps", self.s_eps),
            ("fluid.mrt.s_q", self.s_q),
        ] {
            if let Some(v) = v {
                if !(v > 0.0 && v < 2.0) {
                    return Err(SceneError::invalid(
                        key,
                        v,
                        "a relaxation rate must lie in (0, 2) for stability",
                        format!("set `{key}` between 0 and 2, or remove it for the default"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// `[fluid]`: lattice, material, collision, boundaries, obstacles, guards.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidSection {
    /// Fluid nodes along x.
    pub nodes_x: usize,
    /// Fluid nodes along y.
    pub nodes_y: usize,
    /// Lattice spacing `h`.
    pub spacing_m: f64,
    /// Lattice speed `c = h/Δt` (the paper's free parameter, 10 m/s in Sec. III A).
    pub lattice_speed_m_s: f64,
    /// Fluid density `ρ_f`.
    pub density_kg_m3: f64,
    /// Kinematic viscosity `ν_f`.
    pub viscosity_m2_s: f64,
    /// Collision operator, default `mrt`.
    #[serde(default)]
    pub collision: Collision,
    /// MRT rates other than `1/τ`.
    #[serde(default)]
    pub mrt: MrtRates,
    /// Storage of the populations, `"f64"` (default) or `"f32"`.
    #[serde(default, skip_serializing_if = "Precision::is_f64")]
    pub precision: Precision,
    /// Body force density (N/m³), e.g. a pressure gradient driving a periodic channel.
    #[serde(default)]
    #[serde(deserialize_with = "crate::pair::exact")]
    pub body_force_n_m3: [f64; 2],
    /// Initial uniform velocity of the fluid.
    #[serde(default)]
    #[serde(deserialize_with = "crate::pair::exact")]
    pub initial_velocity_m_s: [f64; 2],
    /// An analytic initial flow in place of the uniform one (`[fluid.initial]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial: Option<InitialFlow>,
    /// The initial density and velocity of every node from a file (`[fluid.initial_field]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_field: Option<InitialField>,
    /// Boundary condition on each side of the domain.
    pub boundaries: Boundaries,
    /// Static solid obstacles.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacle: Vec<Obstacle>,
    /// The rule of the obstacles' walls, `"staircase"` (default) or `"bouzidi"`.
    #[serde(default, skip_serializing_if = "ObstacleBoundary::is_staircase")]
    pub obstacle_boundary: ObstacleBoundary,
    /// The reference velocity and length of the obstacles' drag and lift coefficients.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_coefficients: Option<ForceCoefficients>,
    /// Rectangles of nodes held at a velocity (the aperture of a periodic domain).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inlet: Vec<super::inlet::Inlet>,
    /// Divergence guards.
    #[serde(default)]
    pub guards: Guards,
}

/// `[fluid.guards]`: when a run is declared diverged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Guards {
    /// Largest Mach number `|u|/c_s` tolerated anywhere during the run.
    #[serde(default = "default_guard_mach")]
    pub max_mach: f64,
    /// The fields are scanned every this many steps (and at every output).
    #[serde(default = "default_guard_every")]
    pub check_every_steps: u64,
}

fn default_guard_mach() -> f64 {
    0.7
}
fn default_guard_every() -> u64 {
    50
}

impl Default for Guards {
    fn default() -> Self {
        Guards {
            max_mach: default_guard_mach(),
            check_every_steps: default_guard_every(),
        }
    }
}

/// The four sides of the domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// x = 0.
    Left,
    /// x = width.
    Right,
    /// y = 0.
    Bottom,
    /// y = height.
    Top,
}

impl Side {
    /// All sides, in the order left, right, bottom, top.
    pub const ALL: [Side; 4] = [Side::Left, Side::Right, Side::Bottom, Side::Top];

    /// The side's name as written in scenes.
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
            Side::Bottom => "bottom",
            Side::Top => "top",
        }
    }
}

/// `[fluid.boundaries]`: one condition per side, and patches overriding a segment of a side.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Boundaries {
    /// Condition at x = 0.
    pub left: Condition,
    /// Condition at x = width.
    pub right: Condition,
    /// Condition at y = 0.
    pub bottom: Condition,
    /// Condition at y = height.
    pub top: Condition,
    /// Segments of a side with another condition (e.g. an injection aperture).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub patch: Vec<Patch>,
}

impl Boundaries {
    /// The condition of a side.
    pub fn side(&self, side: Side) -> &Condition {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
            Side::Bottom => &self.bottom,
            Side::Top => &self.top,
        }
    }
}

/// Velocity profile of a Zou–He velocity boundary across its segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    /// The given velocity everywhere on the segment.
    #[default]
    Uniform,
    /// `u(s) = 6 U s(1−s)` over the segment, s ∈ [0, 1]: the given velocity is the mean,
    /// 1.5 U the peak.
    Parabolic,
}

/// A boundary condition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Condition {
    /// Wraps to the opposite side, which must be periodic too.
    Periodic,
    /// Static wall, half-way bounce-back (the wall lies on the domain edge).
    Wall,
    /// Wall moving tangentially, half-way bounce-back with the wall-momentum term
    /// (Ladd 1994): the cavity lid.
    MovingWall {
        /// Wall velocity (only the tangential component is meaningful).
        #[serde(deserialize_with = "crate::pair::exact")]
        velocity_m_s: [f64; 2],
    },
    /// Zou–He (1997) velocity boundary on the boundary nodes.
    Velocity {
        /// Velocity (the mean velocity for a parabolic profile).
        #[serde(deserialize_with = "crate::pair::exact")]
        velocity_m_s: [f64; 2],
        /// Profile across the side or patch.
        #[serde(default)]
        profile: Profile,
    },
    /// Zou–He (1997) pressure boundary: density `ρ_f (1 + p / (ρ_f c_s²))` on the boundary
    /// nodes, velocity normal to the side.
    Pressure {
        /// Gauge pressure relative to the reference pressure of the fluid at rest.
        pressure_pa: f64,
    },
}

impl Condition {
    /// The name used in scenes.
    pub fn kind(&self) -> &'static str {
        match self {
            Condition::Periodic => "periodic",
            Condition::Wall => "wall",
            Condition::MovingWall { .. } => "moving_wall",
            Condition::Velocity { .. } => "velocity",
            Condition::Pressure { .. } => "pressure",
        }
    }

    /// The prescribed velocity, if any (peak for parabolic profiles).
    pub fn peak_velocity(&self) -> Option<[f64; 2]> {
        match *self {
            Condition::MovingWall { velocity_m_s } => Some(velocity_m_s),
            Condition::Velocity {
                velocity_m_s,
                profile,
            } => {
                let k = if profile == Profile::Parabolic {
                    1.5
                } else {
                    1.0
                };
                Some([k * velocity_m_s[0], k * velocity_m_s[1]])
            }
            _ => None,
        }
    }
}

/// A segment `[from_m, to_m]` of a side (coordinate along the side from the lower-left
/// corner) with its own condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Patch {
    /// The side.
    pub side: Side,
    /// Start of the segment along the side.
    pub from_m: f64,
    /// End of the segment along the side.
    pub to_m: f64,
    /// The condition on the segment (not `periodic`).
    pub condition: Condition,
}

/// Where a fluidization scene's aperture is and how its velocity is imposed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aperture {
    /// Start along x, m.
    pub from_m: f64,
    /// End along x, m.
    pub to_m: f64,
    /// Injection velocity, m/s.
    pub velocity_m_s: [f64; 2],
    /// The scene element that holds it.
    pub source: ApertureSource,
}

/// The scene element of an [`Aperture`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ApertureSource {
    /// `[[fluid.inlet]]` number k.
    Inlet(usize),
    /// A bottom `[[fluid.boundaries.patch]]` with a Zou–He velocity condition.
    BottomPatch,
}

/// `[[probe]]`: velocity and density sampled along a line at the end of the run, written
/// as `probes/<name>.csv` with header `x,y,ux,uy,rho` (SI; coordinates from the lower-left
/// corner of the domain). Bilinear interpolation between node centres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Probe {
    /// File name stem; letters, digits, `_` and `-`.
    pub name: String,
    /// First end point.
    #[serde(deserialize_with = "crate::pair::exact")]
    pub from_m: [f64; 2],
    /// Second end point.
    #[serde(deserialize_with = "crate::pair::exact")]
    pub to_m: [f64; 2],
    /// Number of equally spaced points including both ends (at least 2).
    pub points: usize,
}

impl FluidSection {
    /// The injection aperture of a fluidization scene: the last `[[fluid.inlet]]` (the
    /// periodic closure), else the last bottom patch with a velocity condition (the closure
    /// with an outlet; later patches override earlier ones).
    pub fn aperture(&self) -> Option<Aperture> {
        if let Some((k, inlet)) = self.inlet.iter().enumerate().next_back() {
            return Some(Aperture {
                from_m: inlet.min_m[0],
                to_m: inlet.max_m[0],
                velocity_m_s: inlet.velocity_m_s,
                source: ApertureSource::Inlet(k),
            });
        }
        self.boundaries
            .patch
            .iter()
            .rev()
            .find_map(|p| match p.condition {
                Condition::Velocity { velocity_m_s, .. } if p.side == Side::Bottom => {
                    Some(Aperture {
                        from_m: p.from_m,
                        to_m: p.to_m,
                        velocity_m_s,
                        source: ApertureSource::BottomPatch,
                    })
                }
                _ => None,
            })
    }

    /// Whether some node centre `((i + ½) h, (j + ½) h)` lies in `inlet` and in no obstacle.
    fn has_fluid_node_in(&self, inlet: &super::inlet::Inlet) -> bool {
        let h = self.spacing_m;
        let nodes = |lo: f64, hi: f64, n: usize| {
            let first = ((lo / h - 0.5).ceil().max(0.0)) as usize;
            let last = ((hi / h - 0.5).floor()).min(n as f64 - 1.0);
            (first..).take_while(move |&k| (k as f64) <= last)
        };
        nodes(inlet.min_m[0], inlet.max_m[0], self.nodes_x).any(|i| {
            nodes(inlet.min_m[1], inlet.max_m[1], self.nodes_y).any(|j| {
                let p = [(i as f64 + 0.5) * h, (j as f64 + 0.5) * h];
                !self.obstacle.iter().any(|o| o.contains(p))
            })
        })
    }

    /// The `[[fluid.obstacle]]` (its index) whose interior holds the centre of node
    /// `(x, y)`, `((x + ½) h, (y + ½) h)`: such a node is solid.
    pub fn obstacle_at(&self, x: usize, y: usize) -> Option<usize> {
        let h = self.spacing_m;
        let centre = [(x as f64 + 0.5) * h, (y as f64 + 0.5) * h];
        self.obstacle.iter().position(|o| o.contains(centre))
    }

    /// Width and height of the domain.
    pub fn size_m(&self) -> [f64; 2] {
        [
            self.nodes_x as f64 * self.spacing_m,
            self.nodes_y as f64 * self.spacing_m,
        ]
    }

    /// The lattice units of this scene (valid once the scene is validated).
    pub fn units(&self) -> LatticeUnits {
        LatticeUnits::new(
            self.spacing_m,
            self.lattice_speed_m_s,
            self.viscosity_m2_s,
            self.density_kg_m3,
        )
    }

    /// Checks the section together with the probes that sample it.
    pub fn validate(&self, run: &RunSection, probes: &[Probe]) -> Result<(), SceneError> {
        for (key, n) in [
            ("fluid.nodes_x", self.nodes_x),
            ("fluid.nodes_y", self.nodes_y),
        ] {
            if n < 3 {
                return Err(SceneError::invalid(
                    key,
                    n,
                    "the lattice needs at least 3 nodes along each axis",
                    format!("set `{key}` to 3 or more"),
                ));
            }
        }
        positive("fluid.spacing_m", self.spacing_m)?;
        positive("fluid.lattice_speed_m_s", self.lattice_speed_m_s)?;
        positive("fluid.density_kg_m3", self.density_kg_m3)?;
        positive("fluid.viscosity_m2_s", self.viscosity_m2_s)?;
        for k in 0..2 {
            finite("fluid.body_force_n_m3", self.body_force_n_m3[k])?;
            finite("fluid.initial_velocity_m_s", self.initial_velocity_m_s[k])?;
        }
        let units = self.units();
        if units.tau <= 0.5 {
            return Err(SceneError::invalid(
                "fluid.viscosity_m2_s",
                self.viscosity_m2_s,
                format!(
                    "gives τ = ½ + 3ν/(h c) = {:.6}; τ must exceed ½ (zero or negative lattice viscosity)",
                    units.tau
                ),
                "raise `fluid.viscosity_m2_s`, or lower `fluid.lattice_speed_m_s` or `fluid.spacing_m`",
            ));
        }
        if units.tau > MAX_TAU {
            return Err(SceneError::invalid(
                "fluid.viscosity_m2_s",
                self.viscosity_m2_s,
                format!(
                    "gives τ = ½ + 3ν/(h c) = {:.6e}, above {MAX_TAU}: the lattice viscosity is so \
                     large that the bounce-back walls slip (their error grows as (τ − ½)²) and one \
                     step spans many viscous times of a cell",
                    units.tau
                ),
                "check the viscosity's units (m²/s); or raise `fluid.lattice_speed_m_s` or \
                 `fluid.spacing_m`",
            ));
        }
        let steps = run.total_steps(units.dt);
        if steps > MAX_STEPS {
            return Err(SceneError::invalid(
                if run.steps.is_some() {
                    "run.steps"
                } else {
                    "run.duration_s"
                },
                steps,
                format!(
                    "is more than {MAX_STEPS} steps of Δt = h/c = {:.3e} s, months of computing",
                    units.dt
                ),
                "check the units of `run.duration_s`, `fluid.spacing_m` and \
                 `fluid.lattice_speed_m_s`, or split the run",
            ));
        }
        self.mrt.validate()?;
        positive("fluid.guards.max_mach", self.guards.max_mach)?;
        if self.guards.check_every_steps == 0 {
            return Err(SceneError::invalid(
                "fluid.guards.check_every_steps",
                0,
                "must be at least 1",
                "set `fluid.guards.check_every_steps` to e.g. 50",
            ));
        }
        self.validate_boundaries(&units)?;
        self.validate_velocity(
            "fluid.initial_velocity_m_s",
            self.initial_velocity_m_s,
            &units,
        )?;
        if let Some(flow) = &self.initial {
            flow.validate(self, &units)?;
        }
        if let Some(c) = &self.force_coefficients {
            positive("fluid.force_coefficients.velocity_m_s", c.velocity_m_s)?;
            positive("fluid.force_coefficients.length_m", c.length_m)?;
            if self.obstacle.is_empty() {
                return Err(SceneError::invalid(
                    "fluid.force_coefficients",
                    "present",
                    "the coefficients are those of the `[[fluid.obstacle]]`s, of which the \
                     scene has none",
                    "add an obstacle, or remove `[fluid.force_coefficients]`",
                ));
            }
        }
        self.validate_obstacles()?;
        for (k, inlet) in self.inlet.iter().enumerate() {
            let key = format!("fluid.inlet[{k}]");
            inlet.validate(&key)?;
            self.validate_velocity(&format!("{key}.velocity_m_s"), inlet.velocity_m_s, &units)?;
            if !self.has_fluid_node_in(inlet) {
                return Err(SceneError::invalid(
                    key,
                    format!("{:?} … {:?}", inlet.min_m, inlet.max_m),
                    "holds no fluid node centre (an obstacle covers it, or it lies outside \
                     the lattice or between node centres)",
                    "enlarge the rectangle to cover at least one node centre (k + ½) h, \
                     outside every obstacle",
                ));
            }
        }
        self.validate_probes(probes)
    }

    /// Refuses a velocity `v` (SI) of key `key` that is not finite or whose lattice Mach
    /// number exceeds the limit of prescribed speeds.
    pub fn validate_velocity(
        &self,
        key: &str,
        v: [f64; 2],
        units: &LatticeUnits,
    ) -> Result<(), SceneError> {
        for c in v {
            finite(key, c)?;
        }
        let mach = units.mach(v[0].hypot(v[1]));
        if mach > MAX_PRESCRIBED_MACH {
            let limit = MAX_PRESCRIBED_MACH / 3f64.sqrt() * units.c;
            return Err(SceneError::invalid(
                key,
                format!("[{}, {}]", v[0], v[1]),
                format!(
                    "gives a lattice Mach number |u|/c_s = {mach:.3} above the limit {MAX_PRESCRIBED_MACH} \
                     (|u| ≤ {limit:.4e} m/s at this lattice speed)"
                ),
                format!(
                    "lower the velocity, or raise `fluid.lattice_speed_m_s` above {:.4e}",
                    v[0].hypot(v[1]) * 3f64.sqrt() / MAX_PRESCRIBED_MACH
                ),
            ));
        }
        Ok(())
    }

    fn validate_boundaries(&self, units: &LatticeUnits) -> Result<(), SceneError> {
        let b = &self.boundaries;
        for (a, c) in [(Side::Left, Side::Right), (Side::Bottom, Side::Top)] {
            let pa = matches!(b.side(a), Condition::Periodic);
            let pc = matches!(b.side(c), Condition::Periodic);
            if pa != pc {
                let (p, q) = if pa { (a, c) } else { (c, a) };
                return Err(SceneError::invalid(
                    format!("fluid.boundaries.{}", p.name()),
                    "periodic",
                    format!(
                        "periodic pairs with the opposite side, which is `{}`",
                        b.side(q).kind()
                    ),
                    format!(
                        "make `fluid.boundaries.{}` periodic too, or change both",
                        q.name()
                    ),
                ));
            }
        }
        for side in Side::ALL {
            if let Condition::Pressure { pressure_pa } = b.side(side) {
                finite(
                    &format!("fluid.boundaries.{}.pressure_pa", side.name()),
                    *pressure_pa,
                )?;
            }
            if let Some(v) = b.side(side).peak_velocity() {
                self.validate_velocity(
                    &format!("fluid.boundaries.{}.velocity_m_s", side.name()),
                    v,
                    units,
                )?;
            }
        }
        let size = self.size_m();
        for (k, p) in b.patch.iter().enumerate() {
            let key = format!("fluid.boundaries.patch[{k}]");
            if matches!(b.side(p.side), Condition::Periodic)
                || matches!(p.condition, Condition::Periodic)
            {
                return Err(SceneError::invalid(
                    format!("{key}.side"),
                    p.side.name(),
                    "a patch cannot be periodic nor lie on a periodic side",
                    "give the patch a wall, velocity or pressure condition on a non-periodic side",
                ));
            }
            let len = match p.side {
                Side::Left | Side::Right => size[1],
                Side::Bottom | Side::Top => size[0],
            };
            finite(&format!("{key}.from_m"), p.from_m)?;
            finite(&format!("{key}.to_m"), p.to_m)?;
            if !(p.from_m >= 0.0 && p.from_m < p.to_m && p.to_m <= len) {
                return Err(SceneError::invalid(
                    format!("{key}.from_m"),
                    format!("[{}, {}]", p.from_m, p.to_m),
                    format!(
                        "need 0 ≤ from_m < to_m ≤ {len} (the length of side `{}`)",
                        p.side.name()
                    ),
                    "put the segment inside its side",
                ));
            }
            if (p.to_m - p.from_m) < self.spacing_m {
                return Err(SceneError::invalid(
                    format!("{key}.to_m"),
                    p.to_m,
                    format!(
                        "the segment is shorter than one lattice spacing ({} m) and covers no node",
                        self.spacing_m
                    ),
                    "widen the segment or refine the lattice",
                ));
            }
            if let Some(v) = p.condition.peak_velocity() {
                self.validate_velocity(&format!("{key}.condition.velocity_m_s"), v, units)?;
            }
        }
        Ok(())
    }

    fn validate_obstacles(&self) -> Result<(), SceneError> {
        for (k, o) in self.obstacle.iter().enumerate() {
            let key = format!("fluid.obstacle[{k}]");
            match *o {
                Obstacle::Circle { center_m, radius_m } => {
                    finite(&format!("{key}.center_m"), center_m[0])?;
                    finite(&format!("{key}.center_m"), center_m[1])?;
                    positive(&format!("{key}.radius_m"), radius_m)?;
                }
                Obstacle::Rectangle { min_m, max_m } => {
                    for c in 0..2 {
                        finite(&format!("{key}.min_m"), min_m[c])?;
                        finite(&format!("{key}.max_m"), max_m[c])?;
                        if max_m[c] <= min_m[c] {
                            return Err(SceneError::invalid(
                                format!("{key}.max_m"),
                                format!("{:?}", max_m),
                                "each coordinate of max_m must exceed that of min_m",
                                "swap or correct the corners",
                            ));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn validate_probes(&self, probes: &[Probe]) -> Result<(), SceneError> {
        let size = self.size_m();
        let mut names = std::collections::HashSet::new();
        for (k, p) in probes.iter().enumerate() {
            let key = format!("probe[{k}]");
            if p.name.is_empty()
                || !p
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                return Err(SceneError::invalid(
                    format!("{key}.name"),
                    format!("{:?}", p.name),
                    "a probe name is a file name stem: letters, digits, `_`, `-`",
                    "rename the probe",
                ));
            }
            if !names.insert(p.name.as_str()) {
                return Err(SceneError::invalid(
                    format!("{key}.name"),
                    &p.name,
                    "probe names must be unique",
                    "rename one of the probes",
                ));
            }
            if p.points < 2 {
                return Err(SceneError::invalid(
                    format!("{key}.points"),
                    p.points,
                    "a line probe needs at least 2 points",
                    "set `points` to 2 or more",
                ));
            }
            let most =
                MAX_PROBE_POINTS_PER_NODE.saturating_mul(self.nodes_x.saturating_add(self.nodes_y));
            if p.points > most {
                return Err(SceneError::invalid(
                    format!("{key}.points"),
                    p.points,
                    format!(
                        "a line probe may have at most {MAX_PROBE_POINTS_PER_NODE} points per \
                         node of `fluid.nodes_x` + `fluid.nodes_y`, {most} here: more only \
                         interpolate between the same nodes"
                    ),
                    format!("set `{key}.points` to at most {most}"),
                ));
            }
            for (end, q) in [("from_m", p.from_m), ("to_m", p.to_m)] {
                let inside = (0..2).all(|c| q[c].is_finite() && q[c] >= 0.0 && q[c] <= size[c]);
                if !inside {
                    return Err(SceneError::invalid(
                        format!("{key}.{end}"),
                        format!("[{}, {}]", q[0], q[1]),
                        format!(
                            "must lie in the domain [0, {}] × [0, {}] m",
                            size[0], size[1]
                        ),
                        "move the probe end inside the domain",
                    ));
                }
            }
        }
        Ok(())
    }
}
