//! From a scene's `[dem]` table to a ready model: the contact law, the time step checked
//! against paper Eq. (20), the walls, and the initial disks (a packing file or the
//! deposition grid).

use std::path::Path;

use scene::dem::{DemBackend, DemSection};
use scene::fluid::MAX_STEPS;
use scene::{Scene, SceneError};

use crate::contact::{ContactLaw, LinearSpringDashpot, RegularizedCoulomb};
use crate::deposit;
use crate::model::{BlowUp, DemParams, Disk};
use crate::packing::{Packing, PackingError};
use crate::walls;

/// Quantities derived from the scene, printed by `dem-adapter check` and kept in summaries.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Derived {
    /// Smallest particle mass per unit depth (kg/m).
    pub min_mass_kg_m: f64,
    /// `Δt_cr = 2π √(m_min / k_n)` (Eq. 20).
    pub critical_time_step_s: f64,
    /// `λ Δt_cr`, the largest admissible step.
    pub max_time_step_s: f64,
    /// The step used.
    pub time_step_s: f64,
    /// `Δt_D / Δt_cr`.
    pub time_step_factor_used: f64,
    /// `K_t` used.
    pub tangential_regularization_n_s_m2: f64,
    /// Damping `γ_n` of two disks of the smallest mass (Eq. 21).
    pub min_pair_damping_n_s_m2: f64,
    /// Verlet skin.
    pub neighbor_skin_m: f64,
    /// Effective gravity `(1 − ρ_f/ρ_s) g`.
    pub effective_gravity_m_s2: [f64; 2],
}

/// A model ready to build.
#[derive(Debug, Clone)]
pub struct Setup {
    /// Parameters of [`crate::Dem::new`].
    pub params: DemParams,
    /// Initial disks.
    pub disks: Vec<Disk>,
    /// Derived quantities.
    pub derived: Derived,
}

/// Why a scene cannot be turned into a model.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The scene itself is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The scene has no particles.
    #[error("the scene has no [dem] table: nothing for the DEM to do; add a [dem] table (see scenarios/packings/S1.toml)")]
    NoDem,
    /// The packing file could not be read.
    #[error(transparent)]
    Packing(#[from] PackingError),
    /// The time step violates `Δt_D ≤ λ Δt_cr` (paper Eq. 20).
    #[error(
        "scene key `dem.time_step_s` = {dt:e} s exceeds λ·Δt_cr = {limit:e} s \
         (paper Eq. 20: Δt_cr = 2π·√(m_min/k_n) = {dt_cr:e} s with the smallest particle mass \
         m_min = {m_min:e} kg/m and k_n = {k_n:e} N/m², λ = `dem.time_step_factor` = {lambda}); \
         the largest admissible step is {limit:e} s; fix: set `dem.time_step_s` to at most \
         {limit:e}, or remove it to use λ·Δt_cr"
    )]
    TimeStep {
        /// The step asked for.
        dt: f64,
        /// `λ Δt_cr`.
        limit: f64,
        /// `Δt_cr`.
        dt_cr: f64,
        /// Smallest mass.
        m_min: f64,
        /// Stiffness.
        k_n: f64,
        /// `λ`.
        lambda: f64,
    },
    /// A disk of the packing lies outside the container.
    #[error(
        "particle {particle} at ({x:e}, {y:e}) m lies outside the container \
         (0 < x < `dem.container.width_m` = {width}, y > 0); fix: use a packing made for \
         this container, or change `dem.container.width_m`"
    )]
    Outside {
        /// The particle.
        particle: usize,
        /// Its centre.
        x: f64,
        /// Its centre.
        y: f64,
        /// Container width.
        width: f64,
    },
    /// The deposition grid does not fit into the container.
    #[error("{0}")]
    Grid(String),
    /// The initial state already overlaps beyond the guard.
    #[error("initial state: {0}")]
    Initial(#[from] BlowUp),
    /// No disks.
    #[error("the packing has no particles; fix: `dem.packing_file` must list at least one disk")]
    Empty,
    /// The particles' model cannot fit in the machine's available memory.
    #[error(
        "the DEM's {count} particles need about {} of memory and this machine has {} \
         available: reduce `dem.deposit.count` (or the packing file's disks)",
        scene::memory::human(*.need),
        scene::memory::human(*.have)
    )]
    Memory {
        /// Particles in the scene.
        count: usize,
        /// Estimated bytes ([`estimate_bytes`]).
        need: f64,
        /// Available bytes.
        have: f64,
    },
    /// The run would take more steps than any run can.
    #[error(
        "the run needs {steps} DEM steps of Δt_D = {dt:e} s, more than {MAX_STEPS} (months of \
         computing); fix: check the units of `dem.contact.normal_stiffness_n_m2` (a stiffer \
         contact shortens Δt_cr = 2π√(m/k_n)) and of `run.duration_s`"
    )]
    TooManySteps {
        /// Steps the run would take.
        steps: u64,
        /// The DEM time step.
        dt: f64,
    },
}

/// `(Δt_D, Δt_cr, m_min)` for the smallest radius `r_min`: `Δt_cr = 2π √(m_min/k_n)`
/// (paper Eq. 20); `Δt_D` is `dem.time_step_s`, refused if above `λ Δt_cr`, or `λ Δt_cr`.
pub fn time_step(dem: &DemSection, r_min: f64) -> Result<(f64, f64, f64), SetupError> {
    let m_min = dem.density_kg_m3 * std::f64::consts::PI * r_min * r_min;
    let k_n = dem.contact.normal_stiffness_n_m2;
    let dt_cr = 2.0 * std::f64::consts::PI * (m_min / k_n).sqrt();
    let lambda = dem.time_step_factor;
    let limit = lambda * dt_cr;
    match dem.time_step_s {
        Some(dt) if dt > limit => Err(SetupError::TimeStep {
            dt,
            limit,
            dt_cr,
            m_min,
            k_n,
            lambda,
        }),
        Some(dt) => Ok((dt, dt_cr, m_min)),
        None => Ok((limit, dt_cr, m_min)),
    }
}

/// Parameters for disks of the given radii. `backend` overrides the scene's.
/// `fluid_density` is the `[fluid]` density of a coupled scene (for the buoyant weight).
pub fn params(
    dem: &DemSection,
    fluid_density: Option<f64>,
    radii: &[f64],
    backend: Option<DemBackend>,
) -> Result<(DemParams, Derived), SetupError> {
    let r_min = radii.iter().fold(f64::MAX, |a, &b| a.min(b));
    let (dt, dt_cr, m_min) = time_step(dem, r_min)?;
    let c = &dem.contact;
    let n_sub = dem.substeps as f64;
    let k_t = c
        .tangential_regularization_n_s_m2
        .unwrap_or(c.normal_stiffness_n_m2 * n_sub * (n_sub * dt));
    let normal = LinearSpringDashpot::new(
        c.normal_stiffness_n_m2,
        c.restitution,
        c.clip_attractive_normal_force,
    );
    let law = ContactLaw {
        normal,
        tangential: RegularizedCoulomb {
            k_t,
            mu: c.friction,
        },
        wall_tangential: RegularizedCoulomb {
            k_t,
            mu: c.wall_friction(),
        },
    };
    let skin = dem.neighbor_skin_m.unwrap_or(0.2 * r_min);
    let rho_f = dem.buoyancy_density(fluid_density);
    let factor = 1.0 - rho_f / dem.density_kg_m3;
    let p = DemParams {
        law,
        density: dem.density_kg_m3,
        buoyancy_density: rho_f,
        gravity: dem.gravity_m_s2,
        dt,
        skin,
        walls: walls::container(dem.container.width_m, dem.container.height_m),
        max_overlap_fraction: dem.guards.max_overlap_fraction,
        backend: match backend.unwrap_or(dem.backend) {
            DemBackend::CellList => crate::detect::Backend::CellList,
            DemBackend::Rapier => crate::detect::Backend::Rapier,
        },
    };
    let d = Derived {
        min_mass_kg_m: m_min,
        critical_time_step_s: dt_cr,
        max_time_step_s: dem.time_step_factor * dt_cr,
        time_step_s: dt,
        time_step_factor_used: dt / dt_cr,
        tangential_regularization_n_s_m2: k_t,
        min_pair_damping_n_s_m2: normal.damping(0.5 * m_min),
        neighbor_skin_m: skin,
        effective_gravity_m_s2: [dem.gravity_m_s2[0] * factor, dem.gravity_m_s2[1] * factor],
    };
    Ok((p, d))
}

/// The initial disks of a scene: its packing file, or the deposition grid.
pub fn initial_disks(dem: &DemSection, base_dir: &Path) -> Result<Vec<Disk>, SetupError> {
    let available = scene::memory::available_bytes();
    let disks = if let Some(file) = &dem.packing_file {
        let p = Packing::read(&Scene::resolve(base_dir, file))?;
        check_fits(p.disks.len(), available)?;
        p.disks
            .iter()
            .map(|d| Disk::at_rest([d[0], d[1]], d[2]))
            .collect()
    } else if let Some(dep) = &dem.deposit {
        // Before the grid is made: a count of 1e9 aborted on a 48 GB allocation.
        check_fits(dep.count, available)?;
        deposit::grid(dep, dem.container.width_m, dem.container.height_m)?
    } else {
        Vec::new()
    };
    if disks.is_empty() {
        return Err(SetupError::Empty);
    }
    let width = dem.container.width_m;
    if let Some((k, d)) = disks
        .iter()
        .enumerate()
        .find(|(_, d)| !(d.position[0] > 0.0 && d.position[0] < width && d.position[1] > 0.0))
    {
        return Err(SetupError::Outside {
            particle: k,
            x: d.position[0],
            y: d.position[1],
            width,
        });
    }
    Ok(disks)
}

/// Peak resident bytes per particle of a DEM run (the disks' state, forces, contacts, the
/// cell list), from the peak RSS of `dem-adapter run` on depositions of 1e5 and 4e5 disks
/// (about 300 B per disk; docs/dem.md, "Memory"), rounded up so that the estimate errs
/// high.
const BYTES_PER_PARTICLE: f64 = 400.0;
/// Resident bytes independent of the particles (program, buffers), rounded up.
const BASE_BYTES: f64 = 16e6;

/// Estimated peak resident bytes of the DEM side of a run of `count` particles.
pub fn estimate_bytes(count: usize) -> f64 {
    BASE_BYTES + BYTES_PER_PARTICLE * count as f64
}

/// Refuses `count` particles when their estimate exceeds `available` bytes (unknown:
/// nothing is refused).
pub fn check_fits(count: usize, available: Option<f64>) -> Result<(), SetupError> {
    let need = estimate_bytes(count);
    match available {
        Some(have) if need > have => Err(SetupError::Memory { count, need, have }),
        _ => Ok(()),
    }
}

/// Everything needed to build the model of a scene.
pub fn load(
    scene: &Scene,
    base_dir: &Path,
    backend: Option<DemBackend>,
) -> Result<Setup, SetupError> {
    let dem = scene.dem.as_ref().ok_or(SetupError::NoDem)?;
    let disks = initial_disks(dem, base_dir)?;
    let radii: Vec<f64> = disks.iter().map(|d| d.radius).collect();
    let fluid = scene.fluid.as_ref().map(|f| f.density_kg_m3);
    let (params, derived) = params(dem, fluid, &radii, backend)?;
    // A DEM-only run lasts `run` at the DEM's own step (a coupled one at the fluid's, which
    // the fluid's validation bounds).
    let steps = scene.run.total_steps(params.dt);
    if scene.fluid.is_none() && steps > MAX_STEPS {
        return Err(SetupError::TooManySteps {
            steps,
            dt: params.dt,
        });
    }
    Ok(Setup {
        params,
        disks,
        derived,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression (issue 11): `[dem.deposit] count = 1e9` made `dem-adapter check` abort on
    /// a 48 GB allocation (the deposition grid); it is refused first, with both figures.
    #[test]
    fn particles_beyond_the_available_memory_are_refused_with_both_figures() {
        let e = check_fits(1_000_000_000, Some(24e9)).expect_err("refused");
        let said = e.to_string();
        assert!(
            said.contains("1000000000 particles")
                && said.contains("400 GB")
                && said.contains("24.0 GB")
                && said.contains("dem.deposit.count"),
            "{said}"
        );
        assert!(check_fits(5000, Some(24e9)).is_ok());
        // Unknown availability refuses nothing.
        assert!(check_fits(1_000_000_000, None).is_ok());
    }

    /// The same through a scene: a 1e9-disk deposition in a container that holds its grid
    /// is refused by `load`, before any disk is made (on any machine with less than about
    /// 400 GB available).
    #[test]
    fn a_deposition_of_a_billion_disks_is_refused_before_its_grid_is_made() {
        let text = include_str!("../../scenarios/packings/S1.toml")
            .replace("count = 504", "count = 1000000000")
            .replace("width_m = 0.2216", "width_m = 1000.0")
            .replace("height_m = 0.25", "height_m = 10.0");
        let scene = Scene::from_toml_str(&text, Path::new("S1.toml")).expect("valid scene");
        if scene::memory::available_bytes().is_some_and(|a| a > estimate_bytes(1_000_000_000)) {
            return;
        }
        match load(&scene, Path::new("."), None) {
            Err(SetupError::Memory { count, .. }) => assert_eq!(count, 1_000_000_000),
            Err(e) => panic!("refused for another reason: {e}"),
            Ok(_) => panic!("a billion disks were set up"),
        }
    }
}
