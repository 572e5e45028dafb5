//! The contact law, shared by every contact detector: a detector only says which pairs
//! touch; the geometry (overlap, normal, contact point) and the forces are computed here, so
//! that swapping the detector changes nothing else.
//!
//! Geometry (paper Eq. 17): for disks `i`, `j` of radii `R_i`, `R_j` at `r_i`, `r_j`, the
//! unit normal is `n_ij = (r_i − r_j)/|r_i − r_j|` and the overlap
//! `δ = R_i + R_j − |r_i − r_j|`; a contact exists while `δ > 0`. The contact point lies
//! in the middle of the overlap, at the distance `a_i = R_i − δ/2` from the centre of `i`
//! and `a_j = R_j − δ/2` from that of `j` (the same point for both, so the pair's torques
//! conserve angular momentum). The tangent is `t = ẑ × n = (−n_y, n_x)`.
//!
//! The normal force is [`LinearSpringDashpot`] (Eqs. 18, 21), the tangential force
//! [`RegularizedCoulomb`] (Eq. 19, its viscous branch a backward-Euler step over `Δt` with
//! the contact's tangential mass `1/m_t = 1/m_i + 1/m_j + a_i²/I_i + a_j²/I_j`), with the
//! relative velocity of the contact points `v_t = (v_i − v_j)·t − a_i ω_i − a_j ω_j`. The
//! force on `i` is `F_n n + F_t t`, the force on `j` its opposite; the torques are
//! `T_i = −a_i F_t`, `T_j = −a_j F_t`. A disk–wall contact is the same law with a wall of
//! infinite mass at rest (no terms in `1/m_t`), `n` pointing from the wall to the disk.

pub mod linear_spring_dashpot;
pub mod regularized_coulomb;

pub use linear_spring_dashpot::LinearSpringDashpot;
pub use regularized_coulomb::RegularizedCoulomb;

/// The full contact law of one scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLaw {
    /// Normal force, Eqs. (18) and (21).
    pub normal: LinearSpringDashpot,
    /// Tangential force between two disks, Eq. (19).
    pub tangential: RegularizedCoulomb,
    /// Tangential force between a disk and a wall, Eq. (19) with the wall's friction.
    pub wall_tangential: RegularizedCoulomb,
}

/// The forces of one contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairForce {
    /// Force on `i` (the force on `j` is its opposite).
    pub force_on_i: [f64; 2],
    /// Torque on `i`.
    pub torque_i: f64,
    /// Torque on `j` (zero for a wall).
    pub torque_j: f64,
    /// Normal force `F_n` (positive: repulsive).
    pub normal: f64,
    /// Tangential force `F_t` along `t`.
    pub tangential: f64,
}

/// The kinematic state of one disk, as the contact law needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiskKinematics {
    /// Velocity.
    pub velocity: [f64; 2],
    /// Angular velocity (counter-clockwise positive).
    pub omega: f64,
    /// Radius.
    pub radius: f64,
    /// Inverse mass `1/m` (0 for a fixed disk).
    pub inv_mass: f64,
    /// Inverse moment of inertia `1/I` (0 for a fixed disk).
    pub inv_inertia: f64,
}

/// Overlap and normal of two disks (Eq. 17): `Some((n_ij, δ))` when `δ > 0`.
#[inline]
pub fn disk_disk_geometry(pi: [f64; 2], pj: [f64; 2], ri: f64, rj: f64) -> Option<([f64; 2], f64)> {
    let dx = pi[0] - pj[0];
    let dy = pi[1] - pj[1];
    let d2 = dx * dx + dy * dy;
    let rs = ri + rj;
    if d2 >= rs * rs || d2 == 0.0 {
        return None;
    }
    let d = d2.sqrt();
    let inv = 1.0 / d;
    Some(([dx * inv, dy * inv], rs - d))
}

/// Effective mass `m_i m_j / (m_i + m_j)` from inverse masses.
#[inline]
pub fn effective_mass(inv_mi: f64, inv_mj: f64) -> f64 {
    1.0 / (inv_mi + inv_mj)
}

impl ContactLaw {
    /// Forces of a disk–disk contact of normal `n` (from `j` to `i`), overlap `delta`,
    /// damping `gamma_n` (Eq. 21 with the pair's effective mass) and time step `dt`.
    #[inline]
    pub fn disk_disk(
        &self,
        n: [f64; 2],
        delta: f64,
        gamma_n: f64,
        dt: f64,
        i: DiskKinematics,
        j: DiskKinematics,
    ) -> PairForce {
        let dvx = i.velocity[0] - j.velocity[0];
        let dvy = i.velocity[1] - j.velocity[1];
        let a_i = i.radius - 0.5 * delta;
        let a_j = j.radius - 0.5 * delta;
        let v_n = dvx * n[0] + dvy * n[1];
        let v_t = -dvx * n[1] + dvy * n[0] - a_i * i.omega - a_j * j.omega;
        let f_n = self.normal.force(delta, v_n, gamma_n);
        let inv_m_t =
            i.inv_mass + j.inv_mass + a_i * a_i * i.inv_inertia + a_j * a_j * j.inv_inertia;
        let f_t = self.tangential.force(v_t, f_n, dt * inv_m_t);
        PairForce {
            force_on_i: [f_n * n[0] - f_t * n[1], f_n * n[1] + f_t * n[0]],
            torque_i: -a_i * f_t,
            torque_j: -a_j * f_t,
            normal: f_n,
            tangential: f_t,
        }
    }

    /// Forces of a disk–wall contact of normal `n` (from the wall to the disk), time step
    /// `dt`.
    #[inline]
    pub fn disk_wall(
        &self,
        n: [f64; 2],
        delta: f64,
        gamma_n: f64,
        dt: f64,
        i: DiskKinematics,
    ) -> PairForce {
        let a_i = i.radius - 0.5 * delta;
        let v_n = i.velocity[0] * n[0] + i.velocity[1] * n[1];
        let v_t = -i.velocity[0] * n[1] + i.velocity[1] * n[0] - a_i * i.omega;
        let f_n = self.normal.force(delta, v_n, gamma_n);
        let inv_m_t = i.inv_mass + a_i * a_i * i.inv_inertia;
        let f_t = self.wall_tangential.force(v_t, f_n, dt * inv_m_t);
        PairForce {
            force_on_i: [f_n * n[0] - f_t * n[1], f_n * n[1] + f_t * n[0]],
            torque_i: -a_i * f_t,
            torque_j: 0.0,
            normal: f_n,
            tangential: f_t,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn law() -> ContactLaw {
        ContactLaw {
            normal: LinearSpringDashpot::new(1e5, 0.2, false),
            tangential: RegularizedCoulomb { k_t: 3.2, mu: 0.3 },
            wall_tangential: RegularizedCoulomb { k_t: 3.2, mu: 0.3 },
        }
    }

    /// A disk of density 2500 kg/m³ (per unit depth).
    fn disk(velocity: [f64; 2], omega: f64, radius: f64) -> DiskKinematics {
        let m = 2500.0 * std::f64::consts::PI * radius * radius;
        DiskKinematics {
            velocity,
            omega,
            radius,
            inv_mass: 1.0 / m,
            inv_inertia: 2.0 / (m * radius * radius),
        }
    }

    /// The tangential velocity of a disk–disk contact (as in [`ContactLaw::disk_disk`]).
    fn v_t(n: [f64; 2], delta: f64, i: &DiskKinematics, j: &DiskKinematics) -> f64 {
        let dvx = i.velocity[0] - j.velocity[0];
        let dvy = i.velocity[1] - j.velocity[1];
        -dvx * n[1] + dvy * n[0]
            - (i.radius - 0.5 * delta) * i.omega
            - (j.radius - 0.5 * delta) * j.omega
    }

    /// One step of `dt` of the pair under its own contact force alone.
    fn kick(f: &PairForce, dt: f64, i: &mut DiskKinematics, j: &mut DiskKinematics) {
        for a in 0..2 {
            i.velocity[a] += dt * f.force_on_i[a] * i.inv_mass;
            j.velocity[a] -= dt * f.force_on_i[a] * j.inv_mass;
        }
        i.omega += dt * f.torque_i * i.inv_inertia;
        j.omega += dt * f.torque_j * j.inv_inertia;
    }

    proptest! {
        /// Action–reaction and angular momentum of one contact: the force on `j` is the
        /// opposite of the force on `i` (by construction), and the total moment about the
        /// origin of forces and torques vanishes: `r_i × F + T_i + r_j × (−F) + T_j = 0`.
        #[test]
        fn pair_forces_have_zero_net_moment(
            xi in -1e-3..1e-3f64, yi in -1e-3..1e-3f64, ang in 0.0..std::f64::consts::TAU,
            ri in 0.8e-3..1.2e-3f64, rj in 0.8e-3..1.2e-3f64, ov in 0.0..0.1f64,
            vix in -1.0..1.0f64, viy in -1.0..1.0f64, vjx in -1.0..1.0f64, vjy in -1.0..1.0f64,
            wi in -100.0..100.0f64, wj in -100.0..100.0f64, dt in 0.0..1e-4f64,
        ) {
            let d = (ri + rj) * (1.0 - ov);
            let pi = [xi, yi];
            let pj = [xi - d * ang.cos(), yi - d * ang.sin()];
            if let Some((n, delta)) = disk_disk_geometry(pi, pj, ri, rj) {
                let l = law();
                let f = l.disk_disk(n, delta, l.normal.damping(1e-3), dt,
                    disk([vix, viy], wi, ri), disk([vjx, vjy], wj, rj));
                let cross = |p: [f64; 2], f: [f64; 2]| p[0] * f[1] - p[1] * f[0];
                let m = cross(pi, f.force_on_i) + f.torque_i
                    + cross(pj, [-f.force_on_i[0], -f.force_on_i[1]]) + f.torque_j;
                let scale = (f.normal.abs() + f.tangential.abs()) * 2e-3 + 1e-30;
                prop_assert!(m.abs() <= 1e-12 * scale, "net moment {m} (scale {scale})");
            }
        }

        /// Zero force at zero overlap and zero relative velocity.
        #[test]
        fn zero_force_at_contact_onset(
            ri in 0.5e-3..1.5e-3f64, w in -10.0..10.0f64, dt in 0.0..1e-4f64,
        ) {
            let l = law();
            let k = disk([0.3, -0.2], w, ri);
            let f = l.disk_disk([1.0, 0.0], 0.0, l.normal.damping(1e-3), dt, k,
                disk([0.3, -0.2], -w * ri / ri, ri));
            prop_assert_eq!(f.normal, 0.0);
            prop_assert_eq!(f.tangential, 0.0);
            let f = l.disk_wall([0.0, 1.0], 0.0, l.normal.damping(1e-3), dt,
                disk([0.0, 0.0], 0.0, ri));
            prop_assert_eq!(f.normal, 0.0);
            prop_assert_eq!(f.tangential, 0.0);
        }

        /// With the paper's `K_t` (1600 N·s/m², `K_t Δt / m_t` from about 1e-3 to 1e3
        /// here), one step of a disk pair or of a disk on a wall under its own contact
        /// force never reverses the tangential velocity of the contact point: the
        /// contact's tangential mass is the one the law uses.
        #[test]
        fn own_force_never_reverses_the_contact_slip(
            ang in 0.0..std::f64::consts::TAU,
            ri in 0.8e-3..1.2e-3f64, rj in 0.8e-3..1.2e-3f64, ov in 0.0..0.01f64,
            vix in -1.0..1.0f64, viy in -1.0..1.0f64, vjx in -1.0..1.0f64, vjy in -1.0..1.0f64,
            wi in -100.0..100.0f64, wj in -100.0..100.0f64, log_dt in -9.0..-3.0f64,
            fixed_j in any::<bool>(),
        ) {
            let l = ContactLaw {
                normal: LinearSpringDashpot::new(5e7, 0.2, true),
                tangential: RegularizedCoulomb { k_t: 1600.0, mu: 0.3 },
                wall_tangential: RegularizedCoulomb { k_t: 1600.0, mu: 0.3 },
            };
            let dt = 10f64.powf(log_dt);
            let d = (ri + rj) * (1.0 - ov);
            let (pi, pj) = ([0.0, 0.0], [-d * ang.cos(), -d * ang.sin()]);
            let Some((n, delta)) = disk_disk_geometry(pi, pj, ri, rj) else {
                return Ok(());
            };
            let mut i = disk([vix, viy], wi, ri);
            let mut j = disk([vjx, vjy], wj, rj);
            if fixed_j {
                j = DiskKinematics { velocity: [0.0; 2], omega: 0.0, inv_mass: 0.0,
                    inv_inertia: 0.0, ..j };
            }
            let before = v_t(n, delta, &i, &j);
            let f = l.disk_disk(n, delta, l.normal.damping(1e-3), dt, i, j);
            kick(&f, dt, &mut i, &mut j);
            let after = v_t(n, delta, &i, &j);
            prop_assert!(after * before >= 0.0 && after.abs() <= before.abs() * (1.0 + 1e-12),
                "disk-disk: v_t {before} -> {after}");
            // Disk on a wall (the wall's terms vanish).
            let mut w = disk([vix, viy], wi, ri);
            let wall = DiskKinematics { velocity: [0.0; 2], omega: 0.0, inv_mass: 0.0,
                inv_inertia: 0.0, radius: 0.0 };
            let before = v_t(n, delta, &w, &wall);
            let f = l.disk_wall(n, delta, l.normal.damping(1e-3), dt, w);
            let mut dummy = wall;
            kick(&f, dt, &mut w, &mut dummy);
            let after = v_t(n, delta, &w, &wall);
            prop_assert!(after * before >= 0.0 && after.abs() <= before.abs() * (1.0 + 1e-12),
                "disk-wall: v_t {before} -> {after}");
        }
    }
}
