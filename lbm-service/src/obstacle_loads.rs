//! The loads on a scene's static obstacles (`[[fluid.obstacle]]`) in SI units, as
//! `series.csv` columns and in `summary.json`: force per unit depth by momentum exchange
//! (`momentum_balance::obstacle_forces`), torque about the obstacle's centre, and, where
//! the scene gives `[fluid.force_coefficients]`, the drag and lift coefficients
//! `c_D = 2 F_x / (ρ U² L)`, `c_L = 2 F_y / (ρ U² L)`.

use scene::fluid::FluidSection;
use serde::Serialize;

use crate::kernel::fluid::Fluid;

/// The load on one obstacle in the last step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ObstacleLoad {
    /// Force along x per unit depth (N/m).
    pub fx_n_m: f64,
    /// Force along y per unit depth (N/m).
    pub fy_n_m: f64,
    /// Torque about the obstacle's centre per unit depth (N·m/m), counter-clockwise.
    pub torque_n: f64,
    /// Drag coefficient, where the scene gives the reference velocity and length.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cd: Option<f64>,
    /// Lift coefficient, likewise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cl: Option<f64>,
}

/// The loads on `section`'s obstacles in `fluid`'s last step.
pub fn loads(fluid: &Fluid, section: &FluidSection) -> Vec<ObstacleLoad> {
    fluid
        .obstacle_loads()
        .iter()
        .map(|&f| load(section, f))
        .collect()
}

/// The load of a lattice force and torque `[fx, fy, t]` on a body in `section`'s fluid, in
/// SI units, with the drag and lift coefficients `c = 2 F / (ρ U² L)` of the scene's
/// reference velocity and length where it gives them.
pub fn load(section: &FluidSection, [fx, fy, t]: [f64; 3]) -> ObstacleLoad {
    let units = section.units();
    let dynamic = section
        .force_coefficients
        .map(|c| 0.5 * section.density_kg_m3 * c.velocity_m_s.powi(2) * c.length_m);
    let (fx, fy) = (units.force_to_si(fx), units.force_to_si(fy));
    ObstacleLoad {
        fx_n_m: fx,
        fy_n_m: fy,
        torque_n: units.torque_to_si(t),
        cd: dynamic.map(|q| fx / q),
        cl: dynamic.map(|q| fy / q),
    }
}

/// The `series.csv` header columns of `section`'s obstacles, each with a leading comma.
pub fn header(section: &FluidSection) -> String {
    let coefficients = section.force_coefficients.is_some();
    (0..section.obstacle.len())
        .map(|k| {
            let mut cols = format!(",obstacle{k}_fx_n_m,obstacle{k}_fy_n_m,obstacle{k}_torque_n");
            if coefficients {
                cols += &format!(",obstacle{k}_cd,obstacle{k}_cl");
            }
            cols
        })
        .collect()
}

/// The `series.csv` columns of `loads`, matching [`header`].
pub fn row(loads: &[ObstacleLoad]) -> String {
    loads
        .iter()
        .map(|l| {
            let mut cols = format!(",{:.9e},{:.9e},{:.9e}", l.fx_n_m, l.fy_n_m, l.torque_n);
            if let (Some(cd), Some(cl)) = (l.cd, l.cl) {
                cols += &format!(",{cd:.9e},{cl:.9e}");
            }
            cols
        })
        .collect()
}
