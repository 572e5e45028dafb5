//! `[[fluid.inlet]]`: a rectangle of lattice nodes that inject upwards at a prescribed mean
//! velocity, the injection aperture of the paper's closed, periodic domain (Ngoma et al.
//! 2018, Sec. III A: top and bottom periodic, the bottom wall with its aperture the only
//! passage; the fluid that leaves at the top re-enters through the aperture). After every
//! step each fluid node whose centre lies inside is set to an equilibrium at its own
//! density that moves exactly `ρ U` into the row above in the next streaming (mass is kept
//! node by node; `lbm::kernel::boundary::inlet`), whatever the pressure drop across the bed.

use serde::{Deserialize, Serialize};

use super::error::finite;
use super::SceneError;

/// One inlet rectangle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Inlet {
    /// Lower-left corner, m.
    #[serde(deserialize_with = "crate::pair::exact")]
    pub min_m: [f64; 2],
    /// Upper-right corner, m.
    #[serde(deserialize_with = "crate::pair::exact")]
    pub max_m: [f64; 2],
    /// The injection velocity `[0, U]`, m/s (vertical: upwards, or 0).
    #[serde(deserialize_with = "crate::pair::exact")]
    pub velocity_m_s: [f64; 2],
}

impl Inlet {
    /// Whether the point `p` (m) lies inside (edges included).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        (0..2).all(|c| p[c] >= self.min_m[c] && p[c] <= self.max_m[c])
    }

    /// Checks the corners; `key` names the inlet (`fluid.inlet[k]`).
    pub fn validate(&self, key: &str) -> Result<(), SceneError> {
        for c in 0..2 {
            finite(&format!("{key}.min_m"), self.min_m[c])?;
            finite(&format!("{key}.max_m"), self.max_m[c])?;
            if self.max_m[c] <= self.min_m[c] {
                return Err(SceneError::invalid(
                    format!("{key}.max_m"),
                    format!("{:?}", self.max_m),
                    "each coordinate of max_m must exceed that of min_m",
                    "swap or correct the corners",
                ));
            }
        }
        let upwards = self.velocity_m_s[1].is_finite() && self.velocity_m_s[1] >= 0.0;
        if self.velocity_m_s[0] != 0.0 || !upwards {
            return Err(SceneError::invalid(
                format!("{key}.velocity_m_s"),
                format!("{:?}", self.velocity_m_s),
                "an inlet injects vertically upwards: [0, U] with U ≥ 0",
                "set the first component to 0 and U to the injection velocity",
            ));
        }
        Ok(())
    }
}
