//! The integrator state of a [`Dem`] between two steps, for checkpoints: what velocity
//! Verlet carries from one step to the next (positions, velocities, angular velocities,
//! the contact forces and torques of the last evaluation that the next half kick uses,
//! the external forces, the step counter) and the positions at the last rebuild of the
//! contact candidates, so that a restored model rebuilds its candidates at the same steps
//! as the run it continues. Restored, the model steps on bit for bit as the original.

use serde::{Deserialize, Serialize};

use super::Dem;

/// A [`Dem`]'s state after some steps ([`Dem::snapshot`], [`Dem::restore`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemState {
    /// Steps done.
    pub step: u64,
    /// Candidate lists built so far (statistics).
    pub rebuilds: u64,
    /// Centres.
    pub positions: Vec<[f64; 2]>,
    /// Velocities.
    pub velocities: Vec<[f64; 2]>,
    /// Angular velocities.
    pub omegas: Vec<f64>,
    /// Radii (checked against the scene's on restore).
    pub radii: Vec<f64>,
    /// Contact forces of the last evaluation.
    pub forces: Vec<[f64; 2]>,
    /// Contact torques of the last evaluation.
    pub torques: Vec<f64>,
    /// External forces and torques held.
    pub external: Vec<[f64; 3]>,
    /// Centres at the last rebuild of the candidate lists.
    pub rebuilt_at: Vec<[f64; 2]>,
}

/// Why a state does not fit the model it is restored into.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RestoreError {
    /// Another number of particles.
    #[error("the checkpoint holds {found} particles, the scene's packing {expected}: it belongs to another scene")]
    Count {
        /// The model's particles.
        expected: usize,
        /// The state's.
        found: usize,
    },
    /// A particle of another radius.
    #[error("particle {particle} has radius {found:e} m in the checkpoint and {expected:e} m in the scene's packing: the packing changed since the checkpoint")]
    Radius {
        /// The particle.
        particle: usize,
        /// The scene's radius.
        expected: f64,
        /// The checkpoint's.
        found: f64,
    },
    /// The arrays of the state have different lengths.
    #[error("the checkpoint's {what} has {len} entries for {count} particles: it is damaged")]
    Inconsistent {
        /// Which array.
        what: &'static str,
        /// Its length.
        len: usize,
        /// Particles.
        count: usize,
    },
}

impl Dem {
    /// The state after [`Dem::step_count`] steps.
    pub fn snapshot(&self) -> DemState {
        DemState {
            step: self.step,
            rebuilds: self.stats.rebuilds,
            positions: self.pos.clone(),
            velocities: self.vel.clone(),
            omegas: self.omega.clone(),
            radii: self.radius.clone(),
            forces: self.force.clone(),
            torques: self.torque.clone(),
            external: self.ext.clone(),
            rebuilt_at: self.ref_pos.clone(),
        }
    }

    /// Continues from `state`, taken of a model of the same scene (same particles, radii,
    /// parameters and fixed particles): rebuilds the candidate lists at the positions of
    /// the state's last rebuild, then takes over its kinematics and forces.
    pub fn restore(&mut self, state: &DemState) -> Result<(), RestoreError> {
        let n = self.len();
        if state.positions.len() != n {
            return Err(RestoreError::Count {
                expected: n,
                found: state.positions.len(),
            });
        }
        let lens = [
            ("velocities", state.velocities.len()),
            ("angular velocities", state.omegas.len()),
            ("radii", state.radii.len()),
            ("contact forces", state.forces.len()),
            ("contact torques", state.torques.len()),
            ("external forces", state.external.len()),
            ("rebuild positions", state.rebuilt_at.len()),
        ];
        if let Some(&(what, len)) = lens.iter().find(|(_, len)| *len != n) {
            return Err(RestoreError::Inconsistent {
                what,
                len,
                count: n,
            });
        }
        if let Some(k) = (0..n).find(|&k| state.radii[k].to_bits() != self.radius[k].to_bits()) {
            return Err(RestoreError::Radius {
                particle: k,
                expected: self.radius[k],
                found: state.radii[k],
            });
        }
        self.pos.clone_from(&state.rebuilt_at);
        self.rebuild();
        self.pos.clone_from(&state.positions);
        self.vel.clone_from(&state.velocities);
        self.omega.clone_from(&state.omegas);
        self.force.clone_from(&state.forces);
        self.torque.clone_from(&state.torques);
        self.ext.clone_from(&state.external);
        self.step = state.step;
        self.time = state.step as f64 * self.params.dt;
        self.stats.rebuilds = state.rebuilds;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{ContactLaw, LinearSpringDashpot, RegularizedCoulomb};
    use crate::model::DemParams;
    use crate::Disk;

    fn model() -> Dem {
        let disks: Vec<Disk> = (0..12)
            .map(|k| {
                let (i, j) = ((k % 4) as f64, (k / 4) as f64);
                Disk::at_rest([0.002 + 0.0021 * i, 0.0011 + 0.0021 * j], 0.001)
            })
            .collect();
        let params = DemParams {
            law: ContactLaw {
                normal: LinearSpringDashpot::new(1e5, 0.2, false),
                tangential: RegularizedCoulomb {
                    k_t: 1600.0,
                    mu: 0.3,
                },
                wall_tangential: RegularizedCoulomb {
                    k_t: 1600.0,
                    mu: 0.3,
                },
            },
            density: 2500.0,
            buoyancy_density: 1000.0,
            gravity: [0.0, -9.81],
            dt: 2e-6,
            skin: 2e-4,
            walls: crate::walls::container(0.01, 0.02),
            max_overlap_fraction: 0.5,
            backend: crate::detect::Backend::CellList,
        };
        Dem::new(&disks, params).expect("model")
    }

    /// A model restored from a snapshot steps on bit for bit as the original, candidate
    /// rebuilds included.
    #[test]
    fn restored_model_continues_bit_for_bit() {
        let mut a = model();
        a.set_external(&vec![[1e-4, 2e-4, 1e-9]; 12]).expect("ext");
        a.advance(3000).expect("advance");
        let snap = a.snapshot();
        let mut b = model();
        b.restore(&snap).expect("restore");
        a.advance(4000).expect("a");
        b.advance(4000).expect("b");
        assert_eq!(a.snapshot(), b.snapshot());
        assert!(a.stats().rebuilds > snap.rebuilds, "no rebuild tested");
    }

    #[test]
    fn another_packing_is_refused() {
        let mut snap = model().snapshot();
        snap.radii[3] = 0.0011;
        assert!(matches!(
            model().restore(&snap),
            Err(RestoreError::Radius { particle: 3, .. })
        ));
        snap.positions.pop();
        assert!(matches!(
            model().restore(&snap),
            Err(RestoreError::Count {
                expected: 12,
                found: 11
            })
        ));
    }
}
