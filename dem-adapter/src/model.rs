//! The particle model: disks with mass and moment of inertia per unit depth, the container
//! walls, the contact law, a contact detector, and velocity-Verlet integration.
//!
//! Equations of motion (paper Eqs. 12–15), per unit depth:
//!
//! ```text
//! m_i dv_i/dt = F_i^c + F_i^ext + m_i (1 − ρ_f/ρ_s) g        m_i = ρ_s π R_i²
//! I_i dω_i/dt = T_i^c + T_i^ext                              I_i = m_i R_i² / 2
//! ```
//!
//! `F^ext`, `T^ext` (the hydrodynamic force and torque of the coupling) are set with
//! [`Dem::set_external`] and held constant over the steps of [`Dem::advance`].
//!
//! Velocity Verlet, one step of `Δt` (as in LAMMPS' `fix nve/sphere`):
//!
//! ```text
//! v ← v + Δt/2 · a(x_n, v_{n−½})        (half kick with the forces of the previous step)
//! x ← x + Δt v                          (drift)
//! forces at x_{n+1} with the half-step velocities (contact damping and friction)
//! v ← v + Δt/2 · a(x_{n+1}, v_{n+½})    (second half kick)
//! ```
//!
//! Contacts: candidates come from the detector (see [`crate::detect`]) with a Verlet skin;
//! they are rebuilt when a disk has moved more than half the skin since the last build.
//! Forces are summed in the canonical candidate order, so the result is independent of the
//! detector. Particle ids are array indices and never change.

use crate::contact::{effective_mass, ContactLaw, DiskKinematics, PairForce};
use crate::detect::{detector, Candidates, ContactDetector};
use crate::walls::Wall;

#[path = "model_snapshot.rs"]
mod snapshot;
pub use snapshot::{DemState, RestoreError};

/// A disk as given to [`Dem::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disk {
    /// Centre.
    pub position: [f64; 2],
    /// Radius.
    pub radius: f64,
    /// Velocity.
    pub velocity: [f64; 2],
    /// Angular velocity.
    pub omega: f64,
}

impl Disk {
    /// A disk at rest.
    pub fn at_rest(position: [f64; 2], radius: f64) -> Self {
        Disk {
            position,
            radius,
            velocity: [0.0; 2],
            omega: 0.0,
        }
    }
}

/// Everything the model needs besides the disks (resolved from a scene by
/// [`crate::setup`], or built directly in tests).
#[derive(Debug, Clone, PartialEq)]
pub struct DemParams {
    /// The contact law.
    pub law: ContactLaw,
    /// Solid density `ρ_s`.
    pub density: f64,
    /// Fluid density `ρ_f` of the buoyant weight.
    pub buoyancy_density: f64,
    /// Gravity `g`.
    pub gravity: [f64; 2],
    /// Time step `Δt_D`.
    pub dt: f64,
    /// Verlet skin.
    pub skin: f64,
    /// Walls.
    pub walls: Vec<Wall>,
    /// Blow-up threshold: overlap over the smaller radius of the pair.
    pub max_overlap_fraction: f64,
    /// Contact detector.
    pub backend: crate::detect::Backend,
}

/// What went wrong when the integration blew up.
#[derive(Debug, Clone, PartialEq)]
pub enum BlowUpKind {
    /// An overlap above the guard.
    Overlap {
        /// The other disk, or the wall's name.
        with: String,
        /// Overlap over the smaller radius.
        fraction: f64,
        /// The guard.
        limit: f64,
    },
    /// A position or velocity that is not a number.
    NotFinite,
}

/// The integration blew up: the run stops here.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.describe())]
pub struct BlowUp {
    /// The particle.
    pub particle: usize,
    /// The step at which it was detected.
    pub step: u64,
    /// What happened.
    pub kind: BlowUpKind,
}

impl BlowUp {
    fn describe(&self) -> String {
        let fix =
            "fix: lower `dem.time_step_s` or `dem.time_step_factor` (see docs/stability.md), \
                   or raise `dem.contact.normal_stiffness_n_m2`";
        match &self.kind {
            BlowUpKind::Overlap {
                with,
                fraction,
                limit,
            } => format!(
                "DEM blew up at step {}: particle {} overlaps {with} by {fraction:.3} of its radius, \
                 above `dem.guards.max_overlap_fraction` = {limit}; {fix}",
                self.step, self.particle
            ),
            BlowUpKind::NotFinite => format!(
                "DEM blew up at step {}: particle {} has a position or velocity that is not a \
                 number; {fix}",
                self.step, self.particle
            ),
        }
    }
}

/// The external force and torque array has the wrong length or holds a non-finite value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExternalError {
    /// One `[fx, fy, torque]` per particle is needed.
    #[error("external forces for {got} particles, the model has {expected}")]
    Length {
        /// Particles in the model.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// Not a number or infinite.
    #[error("external force of particle {particle} is not finite: {value:?}")]
    NotFinite {
        /// The particle.
        particle: usize,
        /// The value.
        value: [f64; 3],
    },
}

/// One contact, for output and tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactRecord {
    /// The disk.
    pub i: usize,
    /// The other disk, or the wall index when `wall`.
    pub j: usize,
    /// Whether `j` is a wall.
    pub wall: bool,
    /// Normal towards `i`.
    pub normal: [f64; 2],
    /// Overlap.
    pub overlap: f64,
    /// Forces.
    pub force: PairForce,
}

#[derive(Debug, Clone, Copy)]
struct PairCand {
    i: u32,
    j: u32,
    gamma: f64,
}

/// Statistics of the last force evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepStats {
    /// Number of touching pairs (disk–disk and disk–wall).
    pub contacts: usize,
    /// Of which disk–wall.
    pub wall_contacts: usize,
    /// Largest overlap (m).
    pub max_overlap: f64,
    /// Largest overlap over the smaller radius of its pair.
    pub max_overlap_fraction: f64,
    /// Candidate lists built so far.
    pub rebuilds: u64,
}

/// The DEM of one run.
pub struct Dem {
    params: DemParams,
    detector: Box<dyn ContactDetector>,
    pos: Vec<[f64; 2]>,
    vel: Vec<[f64; 2]>,
    omega: Vec<f64>,
    radius: Vec<f64>,
    mass: Vec<f64>,
    inv_mass: Vec<f64>,
    inv_inertia: Vec<f64>,
    force: Vec<[f64; 2]>,
    torque: Vec<f64>,
    ext: Vec<[f64; 3]>,
    g_eff: [f64; 2],
    cands: Candidates,
    pairs: Vec<PairCand>,
    wall_pairs: Vec<PairCand>,
    ref_pos: Vec<[f64; 2]>,
    step: u64,
    time: f64,
    stats: StepStats,
}

impl std::fmt::Debug for Dem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Dem")
            .field("particles", &self.pos.len())
            .field("backend", &self.detector.name())
            .field("step", &self.step)
            .finish()
    }
}

impl Dem {
    /// Builds the model and evaluates the forces of the initial state.
    ///
    /// Fails if the initial state already violates the guards (overlapping disks).
    pub fn new(disks: &[Disk], params: DemParams) -> Result<Self, BlowUp> {
        let det = detector(params.backend);
        Self::with_detector(disks, params, det)
    }

    /// As [`Dem::new`] with a given detector instance.
    pub fn with_detector(
        disks: &[Disk],
        params: DemParams,
        detector: Box<dyn ContactDetector>,
    ) -> Result<Self, BlowUp> {
        let n = disks.len();
        let mass: Vec<f64> = disks
            .iter()
            .map(|d| params.density * std::f64::consts::PI * d.radius * d.radius)
            .collect();
        let factor = 1.0 - params.buoyancy_density / params.density;
        let mut dem = Dem {
            g_eff: [params.gravity[0] * factor, params.gravity[1] * factor],
            detector,
            pos: disks.iter().map(|d| d.position).collect(),
            vel: disks.iter().map(|d| d.velocity).collect(),
            omega: disks.iter().map(|d| d.omega).collect(),
            radius: disks.iter().map(|d| d.radius).collect(),
            inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
            inv_inertia: disks
                .iter()
                .zip(&mass)
                .map(|(d, m)| 2.0 / (m * d.radius * d.radius))
                .collect(),
            mass,
            force: vec![[0.0; 2]; n],
            torque: vec![0.0; n],
            ext: vec![[0.0; 3]; n],
            cands: Candidates::default(),
            pairs: Vec::new(),
            wall_pairs: Vec::new(),
            ref_pos: Vec::new(),
            step: 0,
            time: 0.0,
            stats: StepStats::default(),
            params,
        };
        dem.rebuild();
        dem.compute_forces()?;
        Ok(dem)
    }

    /// Number of disks.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are no disks.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// The parameters.
    pub fn params(&self) -> &DemParams {
        &self.params
    }

    /// The detector's name.
    pub fn backend_name(&self) -> &'static str {
        self.detector.name()
    }

    /// Steps done.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Simulated time.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Time step.
    pub fn dt(&self) -> f64 {
        self.params.dt
    }

    /// Centres.
    pub fn positions(&self) -> &[[f64; 2]] {
        &self.pos
    }

    /// Velocities.
    pub fn velocities(&self) -> &[[f64; 2]] {
        &self.vel
    }

    /// Angular velocities.
    pub fn omegas(&self) -> &[f64] {
        &self.omega
    }

    /// Radii.
    pub fn radii(&self) -> &[f64] {
        &self.radius
    }

    /// Masses per unit depth.
    pub fn masses(&self) -> &[f64] {
        &self.mass
    }

    /// Contact forces of the last evaluation (per particle, summed).
    pub fn contact_forces(&self) -> &[[f64; 2]] {
        &self.force
    }

    /// Contact torques of the last evaluation.
    pub fn contact_torques(&self) -> &[f64] {
        &self.torque
    }

    /// External forces and torques currently applied.
    pub fn external(&self) -> &[[f64; 3]] {
        &self.ext
    }

    /// Statistics of the last force evaluation.
    pub fn stats(&self) -> StepStats {
        self.stats
    }

    /// Effective gravity `(1 − ρ_f/ρ_s) g`.
    pub fn effective_gravity(&self) -> [f64; 2] {
        self.g_eff
    }

    /// Sets the external force and torque `[fx, fy, torque]` of every particle (the
    /// hydrodynamic action of the coupling), held constant until the next call.
    pub fn set_external(&mut self, ext: &[[f64; 3]]) -> Result<(), ExternalError> {
        if ext.len() != self.len() {
            return Err(ExternalError::Length {
                expected: self.len(),
                got: ext.len(),
            });
        }
        if let Some((k, v)) = ext
            .iter()
            .enumerate()
            .find(|(_, v)| !v.iter().all(|x| x.is_finite()))
        {
            return Err(ExternalError::NotFinite {
                particle: k,
                value: *v,
            });
        }
        self.ext.copy_from_slice(ext);
        Ok(())
    }

    /// Runs `steps` velocity-Verlet steps with the external forces held constant.
    pub fn advance(&mut self, steps: u64) -> Result<(), BlowUp> {
        for _ in 0..steps {
            self.step_once()?;
        }
        Ok(())
    }

    fn kick(&mut self) {
        let h = 0.5 * self.params.dt;
        let g = self.g_eff;
        for k in 0..self.pos.len() {
            let im = self.inv_mass[k];
            if im == 0.0 {
                continue; // fixed: infinite mass, see `Dem::fix`
            }
            let e = self.ext[k];
            let f = self.force[k];
            self.vel[k][0] += h * ((f[0] + e[0]) * im + g[0]);
            self.vel[k][1] += h * ((f[1] + e[1]) * im + g[1]);
            self.omega[k] += h * (self.torque[k] + e[2]) * self.inv_inertia[k];
        }
    }

    fn step_once(&mut self) -> Result<(), BlowUp> {
        let dt = self.params.dt;
        self.kick();
        let mut max_d2 = 0.0_f64;
        let mut finite = true;
        for k in 0..self.pos.len() {
            let v = self.vel[k];
            let p = &mut self.pos[k];
            p[0] += dt * v[0];
            p[1] += dt * v[1];
            let dx = p[0] - self.ref_pos[k][0];
            let dy = p[1] - self.ref_pos[k][1];
            let d2 = dx * dx + dy * dy;
            // NaN-propagating: a NaN makes `finite` false.
            finite &= d2.is_finite();
            max_d2 = max_d2.max(d2);
        }
        self.step += 1;
        self.time = self.step as f64 * dt;
        if !finite {
            return Err(self.not_finite());
        }
        let half = 0.5 * self.params.skin;
        if max_d2 > half * half {
            self.rebuild();
        }
        self.compute_forces()?;
        self.kick();
        Ok(())
    }

    fn not_finite(&self) -> BlowUp {
        let particle = (0..self.len())
            .find(|&k| {
                !(self.pos[k][0].is_finite()
                    && self.pos[k][1].is_finite()
                    && self.vel[k][0].is_finite()
                    && self.vel[k][1].is_finite()
                    && self.omega[k].is_finite())
            })
            .unwrap_or(0);
        BlowUp {
            particle,
            step: self.step,
            kind: BlowUpKind::NotFinite,
        }
    }

    /// Rebuilds the candidate lists now (done automatically when needed).
    pub fn rebuild(&mut self) {
        self.detector.candidates(
            &self.pos,
            &self.radius,
            &self.params.walls,
            self.params.skin,
            &mut self.cands,
        );
        self.cands.canonicalize();
        let df = self.params.law.normal.damping_factor();
        let im = &self.inv_mass;
        self.pairs.clear();
        self.pairs
            .extend(self.cands.pairs.iter().map(|&[i, j]| PairCand {
                i,
                j,
                gamma: df * effective_mass(im[i as usize], im[j as usize]).sqrt(),
            }));
        self.wall_pairs.clear();
        self.wall_pairs
            .extend(self.cands.walls.iter().map(|&[i, w]| PairCand {
                i,
                j: w,
                gamma: df * self.mass[i as usize].sqrt(),
            }));
        self.ref_pos.clone_from(&self.pos);
        self.stats.rebuilds += 1;
    }

    #[inline]
    fn kin(&self, k: usize) -> DiskKinematics {
        DiskKinematics {
            velocity: self.vel[k],
            omega: self.omega[k],
            radius: self.radius[k],
            inv_mass: self.inv_mass[k],
            inv_inertia: self.inv_inertia[k],
        }
    }

    fn compute_forces(&mut self) -> Result<(), BlowUp> {
        for f in self.force.iter_mut() {
            *f = [0.0; 2];
        }
        for t in self.torque.iter_mut() {
            *t = 0.0;
        }
        let law = self.params.law;
        let dt = self.params.dt;
        let limit = self.params.max_overlap_fraction;
        let mut contacts = 0usize;
        let mut wall_contacts = 0usize;
        let mut max_overlap = 0.0_f64;
        let mut max_frac = 0.0_f64;
        let mut first_bad: Option<(usize, String, f64)> = None;
        for c in &self.pairs {
            let (i, j) = (c.i as usize, c.j as usize);
            let pi = self.pos[i];
            let pj = self.pos[j];
            let (ri, rj) = (self.radius[i], self.radius[j]);
            let dx = pi[0] - pj[0];
            let dy = pi[1] - pj[1];
            let d2 = dx * dx + dy * dy;
            let rs = ri + rj;
            if d2 >= rs * rs || d2 == 0.0 {
                continue;
            }
            let d = d2.sqrt();
            let inv = 1.0 / d;
            let n = [dx * inv, dy * inv];
            let delta = rs - d;
            let f = law.disk_disk(n, delta, c.gamma, dt, self.kin(i), self.kin(j));
            self.force[i][0] += f.force_on_i[0];
            self.force[i][1] += f.force_on_i[1];
            self.force[j][0] -= f.force_on_i[0];
            self.force[j][1] -= f.force_on_i[1];
            self.torque[i] += f.torque_i;
            self.torque[j] += f.torque_j;
            contacts += 1;
            max_overlap = max_overlap.max(delta);
            let frac = delta / ri.min(rj);
            max_frac = max_frac.max(frac);
            if frac > limit && first_bad.is_none() {
                let (p, q) = if ri <= rj { (i, j) } else { (j, i) };
                first_bad = Some((p, format!("particle {q}"), frac));
            }
        }
        for c in &self.wall_pairs {
            let i = c.i as usize;
            let wall = &self.params.walls[c.j as usize];
            let Some((n, delta)) = wall.geometry(self.pos[i], self.radius[i]) else {
                continue;
            };
            let f = law.disk_wall(n, delta, c.gamma, dt, self.kin(i));
            self.force[i][0] += f.force_on_i[0];
            self.force[i][1] += f.force_on_i[1];
            self.torque[i] += f.torque_i;
            contacts += 1;
            wall_contacts += 1;
            max_overlap = max_overlap.max(delta);
            let frac = delta / self.radius[i];
            max_frac = max_frac.max(frac);
            if frac > limit && first_bad.is_none() {
                first_bad = Some((i, format!("the {} wall", wall.name), frac));
            }
        }
        self.stats.contacts = contacts;
        self.stats.wall_contacts = wall_contacts;
        self.stats.max_overlap = max_overlap;
        self.stats.max_overlap_fraction = max_frac;
        if let Some((particle, with, fraction)) = first_bad {
            return Err(BlowUp {
                particle,
                step: self.step,
                kind: BlowUpKind::Overlap {
                    with,
                    fraction,
                    limit,
                },
            });
        }
        Ok(())
    }

    /// Every current contact with its forces, in canonical order (recomputed from the
    /// current state with the velocities the last evaluation used).
    pub fn contacts(&self) -> Vec<ContactRecord> {
        let law = self.params.law;
        let dt = self.params.dt;
        let mut out = Vec::new();
        for c in &self.pairs {
            let (i, j) = (c.i as usize, c.j as usize);
            if let Some((n, delta)) = crate::contact::disk_disk_geometry(
                self.pos[i],
                self.pos[j],
                self.radius[i],
                self.radius[j],
            ) {
                out.push(ContactRecord {
                    i,
                    j,
                    wall: false,
                    normal: n,
                    overlap: delta,
                    force: law.disk_disk(n, delta, c.gamma, dt, self.kin(i), self.kin(j)),
                });
            }
        }
        for c in &self.wall_pairs {
            let i = c.i as usize;
            if let Some((n, delta)) =
                self.params.walls[c.j as usize].geometry(self.pos[i], self.radius[i])
            {
                out.push(ContactRecord {
                    i,
                    j: c.j as usize,
                    wall: true,
                    normal: n,
                    overlap: delta,
                    force: law.disk_wall(n, delta, c.gamma, dt, self.kin(i)),
                });
            }
        }
        out
    }

    /// Holds particle `k` in place for the rest of the run (a fixed obstacle whose
    /// hydrodynamic force is still measured): zero velocity and spin, and infinite mass and
    /// inertia, so that neither contacts, gravity nor the external force move it. Its
    /// contact forces still act on its neighbours. Returns `false` (and changes nothing)
    /// if there is no particle `k`.
    pub fn fix(&mut self, k: usize) -> bool {
        if k >= self.len() {
            return false;
        }
        self.inv_mass[k] = 0.0;
        self.inv_inertia[k] = 0.0;
        self.vel[k] = [0.0; 2];
        self.omega[k] = 0.0;
        true
    }

    /// Whether particle `k` is fixed.
    pub fn is_fixed(&self, k: usize) -> bool {
        self.inv_mass[k] == 0.0
    }

    /// Moment of inertia of particle `k` (0 for a fixed one, whose spin is 0).
    fn inertia(&self, k: usize) -> f64 {
        if self.inv_inertia[k] == 0.0 {
            0.0
        } else {
            1.0 / self.inv_inertia[k]
        }
    }

    /// Total kinetic energy `Σ ½ m v² + ½ I ω²` (J/m).
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.len())
            .map(|k| {
                let v = self.vel[k];
                0.5 * self.mass[k] * (v[0] * v[0] + v[1] * v[1])
                    + 0.5 * self.omega[k] * self.omega[k] * self.inertia(k)
            })
            .sum()
    }

    /// Total linear momentum.
    pub fn momentum(&self) -> [f64; 2] {
        let mut p = [0.0; 2];
        for k in 0..self.len() {
            p[0] += self.mass[k] * self.vel[k][0];
            p[1] += self.mass[k] * self.vel[k][1];
        }
        p
    }

    /// Total angular momentum about the origin, `Σ m r × v + I ω`.
    pub fn angular_momentum(&self) -> f64 {
        (0..self.len())
            .map(|k| {
                let (r, v) = (self.pos[k], self.vel[k]);
                self.mass[k] * (r[0] * v[1] - r[1] * v[0]) + self.omega[k] * self.inertia(k)
            })
            .sum()
    }
}
