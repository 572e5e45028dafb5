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

use protocol::scene::dem::DepositSection;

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
}

/// Why a deposition failed.
#[derive(Debug, thiserror::Error)]
pub enum DepositError {
    /// The integration blew up.
    #[error(transparent)]
    BlowUp(#[from] BlowUp),
    /// Still moving at the time limit.
    #[error(
        "the packing is not at rest after {time_s} s (`dem.deposit.max_duration_s`): kinetic \
         energy ratio {ratio:e} above `dem.deposit.rest_kinetic_energy_ratio` = {threshold:e}; \
         fix: raise `dem.deposit.max_duration_s` or the ratio"
    )]
    NotAtRest {
        /// Time reached.
        time_s: f64,
        /// Last ratio.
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
    loop {
        dem.advance(d.check_every_steps)?;
        let ratio = kinetic_energy_ratio(dem, d.mean_diameter_m);
        progress(dem, ratio);
        if dem.time() >= t_fall && ratio < d.rest_kinetic_energy_ratio {
            quiet += 1;
        } else {
            quiet = 0;
        }
        if quiet >= 3 {
            let m = measure_dem(dem, width, d.mean_diameter_m);
            return Ok(DepositReport {
                steps: dem.step_count(),
                time_s: dem.time(),
                kinetic_energy_ratio: ratio,
                bed_height_m: m.bed_height,
                solid_fraction: m.solid_fraction,
            });
        }
        if dem.time() > d.max_duration_s {
            return Err(DepositError::NotAtRest {
                time_s: dem.time(),
                ratio,
                threshold: d.rest_kinetic_energy_ratio,
            });
        }
    }
}
