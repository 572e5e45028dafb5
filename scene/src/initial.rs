//! `[fluid.initial]`: analytic initial flows whose exact decay measures the viscosity;
//! `[fluid.initial_field]`: the initial density and velocity of every node from a file.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::error::finite;
use super::fluid::{Condition, FluidSection, Side};
use super::SceneError;
use crate::units::LatticeUnits;

/// `[fluid.initial]`: an analytic initial flow on a lattice periodic on all sides, one
/// period across the domain (`k_x = 2π/L_x`, `k_y = 2π/L_y`, node centres at
/// `(i + ½) h`), whose exact decay under the Navier–Stokes equations measures the
/// viscosity the lattice realises (docs/validation.md, "Viscosity from decaying flows").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum InitialFlow {
    /// The Taylor–Green vortex (Taylor & Green 1937, Proc. R. Soc. A 158, 499):
    /// `u_x = −U √(k_y/k_x) cos(k_x x) sin(k_y y)`, `u_y = U √(k_x/k_y) sin(k_x x) cos(k_y y)`,
    /// `p = −ρ U²/4 [(k_y/k_x) cos(2 k_x x) + (k_x/k_y) cos(2 k_y y)]`; the velocity decays as
    /// `exp(−ν (k_x² + k_y²) t)`.
    TaylorGreen {
        /// Amplitude `U`.
        amplitude_m_s: f64,
    },
    /// A shear wave: `u_x = U sin(k_y y)`, `u_y = 0`, uniform pressure; decays as
    /// `exp(−ν k_y² t)`.
    ShearWave {
        /// Amplitude `U`.
        amplitude_m_s: f64,
    },
}

impl InitialFlow {
    /// Velocity `(u_x, u_y)` and pressure deviation `p − p_0` at `(x, y)` of a domain of
    /// size `l` (SI units, fluid density `rho`).
    pub fn at(&self, x: f64, y: f64, l: [f64; 2], rho: f64) -> ([f64; 2], f64) {
        let tau = std::f64::consts::TAU;
        let (kx, ky) = (tau / l[0], tau / l[1]);
        match *self {
            InitialFlow::TaylorGreen { amplitude_m_s: u } => {
                let (ax, ay) = ((ky / kx).sqrt(), (kx / ky).sqrt());
                let vel = [
                    -u * ax * (kx * x).cos() * (ky * y).sin(),
                    u * ay * (kx * x).sin() * (ky * y).cos(),
                ];
                let p = -rho * u * u / 4.0
                    * ((ky / kx) * (2.0 * kx * x).cos() + (kx / ky) * (2.0 * ky * y).cos());
                (vel, p)
            }
            InitialFlow::ShearWave { amplitude_m_s: u } => ([u * (ky * y).sin(), 0.0], 0.0),
        }
    }

    /// The velocity's exponential decay rate `ν k²` for viscosity `nu` (1/s).
    pub fn decay_rate(&self, nu: f64, l: [f64; 2]) -> f64 {
        let tau = std::f64::consts::TAU;
        let (kx, ky) = (tau / l[0], tau / l[1]);
        match self {
            InitialFlow::TaylorGreen { .. } => nu * (kx * kx + ky * ky),
            InitialFlow::ShearWave { .. } => nu * ky * ky,
        }
    }

    /// The peak speed of the initial field.
    pub fn peak_speed(&self, l: [f64; 2]) -> f64 {
        match *self {
            InitialFlow::TaylorGreen { amplitude_m_s: u } => {
                u.abs() * (l[0] / l[1]).max(l[1] / l[0]).sqrt()
            }
            InitialFlow::ShearWave { amplitude_m_s: u } => u.abs(),
        }
    }

    fn amplitude(&self) -> f64 {
        match *self {
            InitialFlow::TaylorGreen { amplitude_m_s }
            | InitialFlow::ShearWave { amplitude_m_s } => amplitude_m_s,
        }
    }

    /// Refuses the flow where it is no exact solution: a lattice not periodic on all
    /// sides, obstacles, inlets or patches, a uniform initial velocity beside it, or a peak
    /// speed beyond the Mach limit.
    pub(crate) fn validate(
        &self,
        fluid: &FluidSection,
        units: &LatticeUnits,
    ) -> Result<(), SceneError> {
        let key = "fluid.initial.amplitude_m_s";
        finite(key, self.amplitude())?;
        let b = &fluid.boundaries;
        if Side::ALL
            .iter()
            .any(|&s| !matches!(b.side(s), Condition::Periodic))
            || !b.patch.is_empty()
            || !fluid.obstacle.is_empty()
            || !fluid.inlet.is_empty()
        {
            return Err(SceneError::invalid(
                "fluid.initial",
                "present",
                "an analytic initial flow is one period of a lattice periodic on all sides, \
                 with no obstacle, inlet or patch",
                "make all four `fluid.boundaries` periodic and remove obstacles, inlets and \
                 patches, or remove `[fluid.initial]`",
            ));
        }
        if fluid.initial_velocity_m_s != [0.0, 0.0] {
            return Err(SceneError::invalid(
                "fluid.initial_velocity_m_s",
                format!("{:?}", fluid.initial_velocity_m_s),
                "cannot be combined with `[fluid.initial]`",
                "remove one of them",
            ));
        }
        let peak = self.peak_speed(fluid.size_m());
        fluid.validate_velocity(key, [peak, 0.0], units)
    }
}

/// `[fluid.initial_field]`: every node starts at the equilibrium of the density and velocity
/// a file gives it, on the scene's own lattice. The file is
/// - a `.vti` written by this program (`fluid_final.vti`, a frame `fluid_<step>.vti`): its
///   `density` (kg/m³) and `velocity` (m/s) arrays, its extent `nodes_x × nodes_y` and its
///   spacing `spacing_m`; so a run can continue from where another one's fields ended;
/// - or a `.csv` with the header `i,j,ux,uy,rho` and one row per node: column and row
///   index (0-based, node `(i, j)` at `((i + ½) h, (j + ½) h)`), velocity (m/s) and
///   density (kg/m³), every node exactly once.
///
/// The density carries the pressure (`p − p_0 = (ρ − ρ_f) c²/3`, paper Eq. 9); solid
/// nodes of the scene's obstacles keep no fluid and ignore their rows. The file's content
/// is checked when it is read (`lbm-service check` reads it too).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialField {
    /// The file, relative to the scene file's directory or absolute.
    pub path: PathBuf,
}

/// The formats of an [`InitialField`] file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldFormat {
    /// VTK image data as this program writes it.
    Vti,
    /// `i,j,ux,uy,rho` rows.
    Csv,
}

impl InitialField {
    /// The file's format, from its extension.
    pub fn format(&self) -> Option<FieldFormat> {
        match self.path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("vti") => Some(FieldFormat::Vti),
            Some(e) if e.eq_ignore_ascii_case("csv") => Some(FieldFormat::Csv),
            _ => None,
        }
    }

    /// Refuses an unknown format, a file that does not exist (resolved against
    /// `base_dir`), and the combination with another initial state.
    pub(crate) fn validate(&self, fluid: &FluidSection, base_dir: &Path) -> Result<(), SceneError> {
        let key = "fluid.initial_field.path";
        if self.format().is_none() {
            return Err(SceneError::invalid(
                key,
                self.path.display(),
                "must end in `.vti` (a field this program wrote) or `.csv` (rows `i,j,ux,uy,rho`)",
                "name a `fluid_*.vti` of an earlier run, or a CSV on the scene's lattice",
            ));
        }
        let path = crate::Scene::resolve(base_dir, &self.path);
        if !path.is_file() {
            return Err(SceneError::invalid(
                key,
                path.display(),
                "must name an existing file (relative to the scene file)",
                "give the path of the field file",
            ));
        }
        if fluid.initial.is_some() || fluid.initial_velocity_m_s != [0.0, 0.0] {
            return Err(SceneError::invalid(
                "fluid.initial_field",
                "present",
                "cannot be combined with `[fluid.initial]` or `fluid.initial_velocity_m_s`",
                "keep one initial state",
            ));
        }
        Ok(())
    }
}
