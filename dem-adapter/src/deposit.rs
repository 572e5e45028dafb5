//! Deposition of a packing (paper Sec. III A): the disks are placed at the nodes of a
//! regular grid in the box and released under gravity until at rest.
//!
//! - Diameters uniform in `[(1 − s) d, (1 + s) d]` (paper: `s = 0.2`, `d = 2 mm`), drawn
//!   from a seeded SplitMix64 stream in id order, each followed by the particle's jitter.
//! - Grid: pitch `p = f · d_max` (`grid_pitch_factor`, default 1.1); `⌊L/p⌋` columns
//!   spread evenly over the width `L`, rows from the floor up (first centre at `p/2`),
//!   ids row by row, left to right. Each disk is shifted horizontally by
//!   `jitter_fraction · (U − ½) · (column width − d_i)` so that the columns do not stack
//!   as perfect towers.
//! - Rest criterion: after the free-fall time of the highest disk to the floor,
//!   `√(2 y_max/|g_eff|)`, the kinetic energy per particle (translation and rotation) must
//!   be below `rest_kinetic_energy_ratio · m̄ |g_eff| d` at three consecutive checks
//!   `check_every_steps` apart (a mean velocity of about `√(2·ratio·g d)`).
//!   With `rest_max_displacement_fraction = f` (the Table I scenes) the criterion is
//!   instead: over a window of `rest_window_s` that starts after the free-fall time, the
//!   disk centres have moved by less than `f · d` on average (a mean, not a maximum: the
//!   law has no rolling resistance, so a lone disk may keep rolling on the free surface). With the paper's contact parameters
//!   (docs/dem.md, "Units") `K_t Δt_D` exceeds the tangential mass of a contact; the
//!   viscous branch of Eq. (19) is a backward-Euler step per contact
//!   (`contact::regularized_coulomb`), but the contacts that share a disk still overshoot
//!   together, so part of the friction still chatters at the Coulomb bound `±μ F_n` and
//!   the kinetic energy keeps a floor that grows with the normal forces (the bed depth):
//!   no kinetic-energy threshold fits every sample.

use scene::dem::DepositSection;

use crate::model::{BlowUp, Dem, Disk};
use crate::packing::{measure, BedMeasure};
use crate::rng::SplitMix64;
use crate::setup::SetupError;

/// The initial grid of a deposition.
pub fn grid(d: &DepositSection, width: f64, height: f64) -> Result<Vec<Disk>, SetupError> {
    let d_max = (1.0 + d.diameter_spread) * d.mean_diameter_m;
    let pitch = d.grid_pitch_factor * d_max;
    let ncol = (width / pitch).floor() as usize;
    if ncol == 0 {
        return Err(SetupError::Grid(format!(
            "scene key `dem.container.width_m` = {width} m holds no grid column of pitch \
             {pitch:e} m; fix: widen the container or lower `dem.deposit.grid_pitch_factor`"
        )));
    }
    let rows = d.count.div_ceil(ncol);
    let top = 0.5 * pitch + (rows - 1) as f64 * pitch + 0.5 * d_max;
    if top > height {
        return Err(SetupError::Grid(format!(
            "the deposition grid ({rows} rows of {ncol}, pitch {pitch:e} m) reaches {top:.4} m, \
             above the side walls: scene key `dem.container.height_m` = {height} m; fix: set \
             it to at least {top:.4}"
        )));
    }
    let colw = width / ncol as f64;
    let mut rng = SplitMix64::new(d.seed);
    let mut out = Vec::with_capacity(d.count);
    for k in 0..d.count {
        let (row, col) = (k / ncol, k % ncol);
        let dia = d.mean_diameter_m * (1.0 + d.diameter_spread * (2.0 * rng.uniform() - 1.0));
        let shift = d.jitter_fraction * (rng.uniform() - 0.5) * (colw - dia);
        out.push(Disk::at_rest(
            [
                (col as f64 + 0.5) * colw + shift,
                0.5 * pitch + row as f64 * pitch,
            ],
            0.5 * dia,
        ));
    }
    Ok(out)
}

/// How a deposition ended.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DepositReport {
    /// Steps run.
    pub steps: u64,
    /// Simulated time (s).
    pub time_s: f64,
    /// Final kinetic energy per particle over `m̄ |g_eff| d`.
    pub kinetic_energy_ratio: f64,
    /// Measured bed height (m).
    pub bed_height_m: f64,
    /// Measured solid fraction.
    pub solid_fraction: f64,
    /// Mean displacement of the disks over the last rest window, over `d` (displacement
    /// criterion only).
    pub max_displacement_fraction: Option<f64>,
}

/// Why a deposition failed.
#[derive(Debug, thiserror::Error)]
pub enum DepositError {
    /// The integration blew up.
    #[error(transparent)]
    BlowUp(#[from] BlowUp),
    /// Still moving at the time limit.
    #[error(
        "the packing is not at rest after {time_s} s (`dem.deposit.max_duration_s`): {ratio:e} \
         above `dem.deposit.{key}` = {threshold:e}; fix: raise `dem.deposit.max_duration_s` \
         or `dem.deposit.{key}`"
    )]
    NotAtRest {
        /// The criterion's scene key.
        key: &'static str,
        /// Time reached.
        time_s: f64,
        /// Last value of the criterion (kinetic-energy ratio or displacement over `d`).
        ratio: f64,
        /// Threshold.
        threshold: f64,
    },
}

/// Kinetic energy per particle over `m̄ |g_eff| d`.
pub fn kinetic_energy_ratio(dem: &Dem, mean_diameter: f64) -> f64 {
    let n = dem.len().max(1) as f64;
    let m_mean = dem.masses().iter().sum::<f64>() / n;
    let g = dem.effective_gravity();
    let g = (g[0] * g[0] + g[1] * g[1]).sqrt();
    dem.kinetic_energy() / n / (m_mean * g * mean_diameter)
}

/// Measures a model's bed (see [`crate::packing::measure`]).
pub fn measure_dem(dem: &Dem, width: f64, mean_diameter: f64) -> BedMeasure {
    let disks: Vec<[f64; 3]> = dem
        .positions()
        .iter()
        .zip(dem.radii())
        .map(|(p, &r)| [p[0], p[1], r])
        .collect();
    measure(&disks, width, mean_diameter)
}

/// Runs the model until at rest; `progress` is called at every check.
pub fn settle(
    dem: &mut Dem,
    d: &DepositSection,
    width: f64,
    mut progress: impl FnMut(&Dem, f64),
) -> Result<DepositReport, DepositError> {
    let g = dem.effective_gravity();
    let g = (g[0] * g[0] + g[1] * g[1]).sqrt();
    let y_max = dem.positions().iter().fold(0.0_f64, |a, p| a.max(p[1]));
    let t_fall = if g > 0.0 {
        (2.0 * y_max / g).sqrt()
    } else {
        0.0
    };
    let mut quiet = 0;
    let mut reference = dem.positions().to_vec();
    let mut t_ref = dem.time();
    let mut last_disp: Option<f64> = None;
    loop {
        dem.advance(d.check_every_steps)?;
        let ratio = kinetic_energy_ratio(dem, d.mean_diameter_m);
        progress(dem, ratio);
        let at_rest = match d.rest_max_displacement_fraction {
            None => {
                if dem.time() >= t_fall && ratio < d.rest_kinetic_energy_ratio {
                    quiet += 1;
                } else {
                    quiet = 0;
                }
                quiet >= 3
            }
            Some(f) => {
                if t_ref < t_fall {
                    reference.copy_from_slice(dem.positions());
                    t_ref = dem.time();
                    false
                } else if dem.time() - t_ref >= d.rest_window_s {
                    let sum: f64 = dem
                        .positions()
                        .iter()
                        .zip(&reference)
                        .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
                        .sum();
                    let disp = sum / dem.len().max(1) as f64 / d.mean_diameter_m;
                    last_disp = Some(disp);
                    reference.copy_from_slice(dem.positions());
                    t_ref = dem.time();
                    disp < f
                } else {
                    false
                }
            }
        };
        if at_rest {
            let m = measure_dem(dem, width, d.mean_diameter_m);
            return Ok(DepositReport {
                steps: dem.step_count(),
                time_s: dem.time(),
                kinetic_energy_ratio: ratio,
                bed_height_m: m.bed_height,
                solid_fraction: m.solid_fraction,
                max_displacement_fraction: last_disp,
            });
        }
        if dem.time() > d.max_duration_s {
            return Err(match d.rest_max_displacement_fraction {
                None => DepositError::NotAtRest {
                    key: "rest_kinetic_energy_ratio",
                    time_s: dem.time(),
                    ratio,
                    threshold: d.rest_kinetic_energy_ratio,
                },
                Some(f) => DepositError::NotAtRest {
                    key: "rest_max_displacement_fraction",
                    time_s: dem.time(),
                    ratio: last_disp.unwrap_or(f64::INFINITY),
                    threshold: f,
                },
            });
        }
    }
}
