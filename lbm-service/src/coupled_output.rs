//! What a coupled run writes of its grains besides the series: pictures of the fluid's
//! speed with the grains filled by theirs (paper Fig. 9), their animation, and the
//! particles' final records.

use std::path::{Path, PathBuf};

use protocol::messages::{HydroForce, ParticleState};
use scene::units::LatticeUnits;

use crate::fluidization::control::Injection;
use crate::kernel::fluid::Fluid;
use crate::output::atomic::{self, WriteError};
use crate::output::vtp::DiskRecord;
use crate::run::write_picture;

/// Delay between the frames of `animation.gif`.
const ANIMATION_DELAY_MS: u16 = 100;

/// The grains at their true radius, in mm, filled by their speed (paper Fig. 9), and the
/// colour bar of that speed.
fn grains(states: &[ParticleState]) -> (Vec<figures::Disk>, f64) {
    let speed = |s: &ParticleState| s.vx.hypot(s.vy) * 1e3;
    let max = states.iter().map(speed).fold(0.0, f64::max);
    let disks = states
        .iter()
        .map(|s| figures::Disk {
            x_mm: s.x * 1e3,
            y_mm: s.y * 1e3,
            r_mm: s.radius * 1e3,
            value: Some(speed(s)),
        })
        .collect();
    (disks, max)
}

/// Writes a picture of the fluid's speed with the grains filled by theirs.
pub fn write_state_picture(
    fluid: &Fluid,
    units: &LatticeUnits,
    states: &[ParticleState],
    title: &str,
    time_s: f64,
    path: &Path,
) -> Result<(), figures::FigureError> {
    let (disks, max) = grains(states);
    let bar = figures::ColourBar {
        label: "grain speed (mm/s)",
        min: 0.0,
        max,
    };
    write_picture(fluid, units, &disks, Some(bar), title, time_s, path)
}

/// The title and simulated time of a picture after `done` steps: counted from the
/// injection's switch-on in a fluidization run ([`Injection::picture_clock`]), from the
/// start otherwise.
pub fn picture_clock(
    injection: &Option<Injection>,
    title: &str,
    done: u64,
    dt: f64,
) -> (String, f64) {
    match injection {
        Some(inj) => inj.picture_clock(title, done),
        None => (title.to_string(), done as f64 * dt),
    }
}

/// The particles' records for `particles_*.vtp`: states and the forces on them.
pub fn records(states: &[ParticleState], forces: &[HydroForce]) -> Vec<DiskRecord> {
    states
        .iter()
        .zip(forces)
        .map(|(s, f)| DiskRecord {
            position: [s.x, s.y],
            radius: s.radius,
            velocity: [s.vx, s.vy],
            omega: s.omega,
            force: [f.fx, f.fy],
        })
        .collect()
}

/// Writes the final particle states and forces, every value in the shortest decimal form
/// that reads back to the same bits (for comparisons between runs).
pub fn write_particles_csv(
    path: &Path,
    states: &[ParticleState],
    forces: &[HydroForce],
) -> Result<(), WriteError> {
    atomic::write(path, |w| {
        use std::io::Write;
        writeln!(
            w,
            "id,x_m,y_m,vx_m_s,vy_m_s,omega_rad_s,radius_m,fx_n_m,fy_n_m,torque_n"
        )?;
        for (k, (s, f)) in states.iter().zip(forces).enumerate() {
            writeln!(
                w,
                "{k},{},{},{},{},{},{},{},{},{}",
                s.x, s.y, s.vx, s.vy, s.omega, s.radius, f.fx, f.fy, f.torque
            )?;
        }
        Ok(())
    })
}

/// Writes `animation.gif` from every frame of the run in `out/frames`, those written
/// before a resume included (names sort by step); nothing when there is no frame.
pub fn animate_frames(out: &Path) -> Result<(), figures::FigureError> {
    let mut frames: Vec<PathBuf> = std::fs::read_dir(out.join("frames"))
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    frames.retain(|p| p.extension().is_some_and(|e| e == "png"));
    frames.sort();
    if frames.is_empty() {
        return Ok(());
    }
    figures::animate(&frames, &out.join("animation.gif"), ANIMATION_DELAY_MS)
}
