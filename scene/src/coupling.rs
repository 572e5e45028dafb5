//! `[coupling]`: how the fluid sees the particles (paper Sec. II C). Optional in a scene
//! with both `[fluid]` and `[dem]`; the defaults are the paper's.

use serde::{Deserialize, Serialize};

use super::SceneError;

/// How the solid fraction of a lattice cell is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SolidFraction {
    /// Exact area of the cell inside the disk of hydraulic radius (default).
    #[default]
    Exact,
    /// 1 if the cell centre lies inside the disk, else 0 (a staircase boundary).
    CellCentre,
}

/// How a covered cell's solid fraction ε weights its solid collision (the partially
/// saturated method's `B`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SolidWeight {
    /// `B = ε (τ − ½) / ((1 − ε) + (τ − ½))` of Noble & Torczynski (1998) (default).
    #[default]
    NobleTorczynski,
    /// `B = ε`, independent of τ: at τ near ½ the Noble–Torczynski weight of a partly
    /// covered cell tends to 0, which shrinks the grain the fluid sees; B = ε keeps such
    /// cells as solid as their fraction (docs/fluidization.md, "A frozen bed", compares both).
    Fraction,
}

/// `[coupling] method`: how the fluid sees the moving grains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Partially saturated cells (Noble & Torczynski 1998): each cell collides with a
    /// solid term weighted by the fraction of it the hydraulic disk covers (default).
    #[default]
    Psm,
    /// Interpolated bounce-back (Bouzidi, Firdaouss & Lallemand 2001, the paper's Eqs.
    /// 22–24): nodes inside a hydraulic disk are solid, links into it reflect at the exact
    /// circle with the grain's wall velocity, and the force is the momentum exchanged.
    Bouzidi,
}

impl Method {
    /// Whether this is the default, [`Method::Psm`].
    pub fn is_psm(&self) -> bool {
        *self == Method::Psm
    }
}

/// The `[coupling]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingSection {
    /// The fluid–particle coupling, `"psm"` (default) or `"bouzidi"` (docs/coupling.md says
    /// which to choose when).
    #[serde(default, skip_serializing_if = "Method::is_psm")]
    pub method: Method,
    /// `k` of the hydraulic radius `R_h = k R` (paper Sec. II C: 0.8, so that the fluid
    /// can pass between touching grains in 2D).
    #[serde(default = "default_k")]
    pub hydraulic_radius_factor: f64,
    /// Solid-fraction method.
    #[serde(default)]
    pub solid_fraction: SolidFraction,
    /// Solid weight of a covered cell.
    #[serde(default)]
    pub solid_weight: SolidWeight,
    /// Ids of particles held in place by the DEM (their force is still measured).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fixed_particles: Vec<usize>,
    /// How long either side waits for the other's next step message before it declares the
    /// peer hung (a dead peer is detected within 0.2 s regardless). Default 1.5 s; raise it
    /// for lattices whose step takes longer than about a second on a loaded machine.
    #[serde(default = "default_timeout")]
    pub peer_timeout_s: f64,
    /// How far (in lattice spacings h) a disk may move before the solid fractions of the
    /// cells it covers are recomputed; 0 recomputes on any motion. `method = "psm"` only:
    /// the interpolated coupling follows every motion (its wall distances are exact). An exact fraction changes
    /// by about `√2 δ` (R ≫ h) when its disk moves by δ, which bounds the error of a kept
    /// footprint to first order. Default 1e-2: the drag of a disk of R = 6 h moving at
    /// 2e-4 c then differs from δ = 0 by 1.9e-4 of itself at worst and 2e-6 on average
    /// (tested < 5e-4; docs/validation.md).
    #[serde(default = "default_remap_tolerance")]
    pub remap_tolerance_cells: f64,
}

fn default_timeout() -> f64 {
    1.5
}

fn default_remap_tolerance() -> f64 {
    1e-2
}

fn default_k() -> f64 {
    0.8
}

impl Default for CouplingSection {
    fn default() -> Self {
        CouplingSection {
            method: Method::Psm,
            hydraulic_radius_factor: default_k(),
            solid_fraction: SolidFraction::Exact,
            solid_weight: SolidWeight::NobleTorczynski,
            fixed_particles: Vec::new(),
            peer_timeout_s: default_timeout(),
            remap_tolerance_cells: default_remap_tolerance(),
        }
    }
}

impl CouplingSection {
    /// Checks the section.
    pub fn validate(&self) -> Result<(), SceneError> {
        let k = self.hydraulic_radius_factor;
        if !(k > 0.0 && k <= 1.0) {
            return Err(SceneError::invalid(
                "coupling.hydraulic_radius_factor",
                k,
                "must lie in (0, 1]: the hydraulic disk cannot exceed the grain",
                "set `coupling.hydraulic_radius_factor` to e.g. 0.8 (the paper's value) or 1",
            ));
        }
        if !(self.peer_timeout_s.is_finite() && (0.1..=86_400.0).contains(&self.peer_timeout_s)) {
            return Err(SceneError::invalid(
                "coupling.peer_timeout_s",
                self.peer_timeout_s,
                "must lie in [0.1 s, 1 day]: a peer silent for longer is lost",
                "set `coupling.peer_timeout_s` to a few times the longest step, e.g. 1.5",
            ));
        }
        let tol = self.remap_tolerance_cells;
        if !(tol.is_finite() && (0.0..=0.1).contains(&tol)) {
            return Err(SceneError::invalid(
                "coupling.remap_tolerance_cells",
                tol,
                "must lie in [0, 0.1] lattice spacings: a larger tolerance lets the solid \
                 fractions lag the disks by more than a tenth of a cell",
                "set `coupling.remap_tolerance_cells` to 1e-2 (default) or 0 to recompute on any motion",
            ));
        }
        Ok(())
    }

    /// The step timeout as a duration.
    pub fn peer_timeout(&self) -> std::time::Duration {
        std::time::Duration::from_secs_f64(self.peer_timeout_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_tolerance(tol: f64) -> Result<(), SceneError> {
        CouplingSection {
            remap_tolerance_cells: tol,
            ..CouplingSection::default()
        }
        .validate()
    }

    #[test]
    fn peer_timeout_beyond_a_day_is_refused_before_it_overflows_a_duration() {
        for bad in [0.05, 1e6, 1.8e19, f64::INFINITY, f64::NAN] {
            let c = CouplingSection {
                peer_timeout_s: bad,
                ..CouplingSection::default()
            };
            let msg = c.validate().expect_err("refused").to_string();
            assert!(msg.contains("coupling.peer_timeout_s"), "{bad}: {msg}");
        }
    }

    #[test]
    fn remap_tolerance_outside_zero_to_a_tenth_is_refused_by_name() {
        assert!(with_tolerance(0.0).is_ok());
        assert!(with_tolerance(1e-2).is_ok());
        for bad in [-1e-3, 0.5, f64::NAN, f64::INFINITY] {
            let msg = with_tolerance(bad).expect_err("refused").to_string();
            assert!(msg.contains("coupling.remap_tolerance_cells"), "{msg}");
        }
    }
}
