//! Viscous-regularized Coulomb tangential force, paper Eq. (19) (Ngoma et al. 2018,
//! Sec. II B, after Cundall & Strack and the paper's Refs. [76–83]), with its viscous
//! branch integrated by a backward-Euler step:
//!
//! ```text
//! F_t = −min(K_t |v_t|, μ F_n) sgn(v_t)                            (Eq. 19)
//! F_t = −min(K_t |v_t| / (1 + K_t Δt / m_t), μ F_n) sgn(v_t)        (as integrated here)
//! 1/m_t = 1/m_i + 1/m_j + a_i²/I_i + a_j²/I_j                      (a disk–wall contact: 1/m_i + a_i²/I_i)
//! ```
//!
//! `v_t` is the tangential relative velocity at the contact point, `K_t` the coefficient of
//! regularization (N·s/m per unit depth), `μ` the friction coefficient, `Δt` the time step,
//! `m_t` the contact's effective tangential mass (`a_i`, `a_j` the lever arms of the contact
//! point, `I` the moments of inertia; a fixed body or a wall adds nothing). The law is
//! stateless (no tangential spring, so no contact history): below the Coulomb bound it is a
//! viscous drag, which lets a loaded contact creep at `v_t = F_t/K_t`. A negative
//! (attractive, unclipped) normal force gives a zero Coulomb bound.
//!
//! Why the step is implicit: the contact's own force `F_t` (on `i` along `t`, on `j`
//! opposite, torques `−a_i F_t`, `−a_j F_t`) changes `v_t` over one step by
//! `Δv_t = Δt F_t / m_t` (from `Δ[(v_i − v_j)·t] = Δt F_t (1/m_i + 1/m_j)` and
//! `Δ(−a_i ω_i) = Δt a_i² F_t / I_i`). The explicit drag `F_t = −K_t v_t` then gives
//! `v_t ← (1 − K_t Δt/m_t) v_t`, which reverses the sign of `v_t` when `K_t Δt/m_t > 1`
//! and grows when it exceeds 2: with the paper's `K_t` (docs/dem.md, "Units") the contact
//! overshoots and the friction chatters between `±μ F_n`. A backward-Euler step of the
//! drag, `F_t = −K_t (v_t + Δt F_t/m_t)`, solved for `F_t`, gives the second line above
//! and `v_t ← v_t / (1 + K_t Δt/m_t)`: the same sign, a monotone decay, for every
//! `K_t Δt/m_t` (the A-stability of implicit Euler, Hairer & Wanner, *Solving Ordinary
//! Differential Equations II*, Sec. IV.3). It reduces to Eq. (19) as `Δt → 0` (or
//! `K_t Δt/m_t → 0`); the Coulomb bound is unchanged, and on it
//! `|Δv_t| = Δt μ F_n / m_t < K_t Δt |v_t| / (m_t (1 + K_t Δt/m_t)) < |v_t|`, so no step
//! reverses `v_t` either. Assumption: the step is implicit in the contact's own force only;
//! the other forces on the two bodies (their other contacts, the normal force, weight and
//! external forces) stay explicit, as in the rest of the velocity-Verlet step. In velocity
//! Verlet (`crate::model`) `v_t` is the half-step velocity the forces are evaluated with,
//! and `F_t` acts over a full `Δt` (the second half kick and the next first one) before
//! the next evaluation.

/// The tangential contact law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegularizedCoulomb {
    /// Coefficient of regularization `K_t`.
    pub k_t: f64,
    /// Friction coefficient `μ`.
    pub mu: f64,
}

impl RegularizedCoulomb {
    /// Tangential force (along the tangent `t`) on the body whose relative tangential
    /// velocity is `v_t`, for the normal force `f_n` and the contact's tangential mobility
    /// over one step `dt_over_m_t = Δt / m_t` (0 gives Eq. 19 as written).
    #[inline]
    pub fn force(&self, v_t: f64, f_n: f64, dt_over_m_t: f64) -> f64 {
        let bound = self.mu * f_n.max(0.0);
        let viscous = self.k_t * v_t.abs() / (1.0 + self.k_t * dt_over_m_t);
        -viscous.min(bound).copysign(v_t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn opposes_sliding_and_is_bounded() {
        let law = RegularizedCoulomb { k_t: 3.2, mu: 0.3 };
        assert_eq!(law.force(0.0, 1.0, 0.0), 0.0);
        // Viscous regime.
        assert!((law.force(0.01, 1.0, 0.0) + 0.032).abs() < 1e-15);
        // Coulomb regime, both signs.
        assert_eq!(law.force(10.0, 1.0, 0.0), -0.3);
        assert_eq!(law.force(-10.0, 1.0, 0.0), 0.3);
        // No normal force, no friction.
        assert_eq!(law.force(1.0, -2.0, 0.0), 0.0);
        assert_eq!(law.force(1.0, -2.0, 1e3), 0.0);
    }

    #[test]
    fn implicit_branch_is_the_backward_euler_drag() {
        let law = RegularizedCoulomb {
            k_t: 1600.0,
            mu: 0.3,
        };
        let (v, mob) = (1e-6, 6.3e-6 / 1.3e-3);
        let f = law.force(v, 1.0, mob);
        // F_t = −K_t v_t' with v_t' = v_t + Δt F_t / m_t.
        assert!((f + law.k_t * (v + mob * f)).abs() <= 1e-15 * law.k_t * v);
    }

    #[test]
    fn reduces_to_eq19_as_the_step_vanishes() {
        let law = RegularizedCoulomb {
            k_t: 1600.0,
            mu: 0.3,
        };
        let (v, f_n) = (1e-5, 1.0);
        let eq19 = law.force(v, f_n, 0.0);
        assert_eq!(eq19, -law.k_t * v);
        for mob in [1e-6, 1e-8, 1e-10] {
            let f = law.force(v, f_n, mob);
            assert!(
                (f / eq19 - 1.0).abs() <= 2.0 * law.k_t * mob,
                "mobility {mob}: {f} vs {eq19}"
            );
        }
    }

    proptest! {
        /// The implicit branch never reverses the tangential velocity within one step, for
        /// any `K_t Δt / m_t` (here 1e-6 to 1e12): the contact's own force changes `v_t` by
        /// `Δt F_t / m_t`, and the result has the sign of `v_t` and is not larger.
        #[test]
        fn step_never_reverses_the_tangential_velocity(
            v in -10.0..10.0f64,
            log_c in -6.0..12.0f64,
            k_t in 1e-2..1e4f64,
            f_n in -1.0..1e3f64,
            mu in 0.0..1.0f64,
        ) {
            let law = RegularizedCoulomb { k_t, mu };
            let mob = 10f64.powf(log_c) / k_t;
            let f = law.force(v, f_n, mob);
            let v_next = v + mob * f;
            prop_assert!(v_next * v >= 0.0, "v {v} -> {v_next} (K_t dt/m_t = {})", k_t * mob);
            prop_assert!(v_next.abs() <= v.abs());
        }

        /// The Coulomb cap still holds: `|F_t| ≤ μ max(F_n, 0)`, and `F_t` opposes `v_t`.
        #[test]
        fn coulomb_cap_holds(
            v in -10.0..10.0f64,
            log_c in -6.0..12.0f64,
            k_t in 1e-2..1e4f64,
            f_n in -1.0..1e3f64,
            mu in 0.0..1.0f64,
        ) {
            let law = RegularizedCoulomb { k_t, mu };
            let f = law.force(v, f_n, 10f64.powf(log_c) / k_t);
            prop_assert!(f.abs() <= mu * f_n.max(0.0));
            prop_assert!(f * v <= 0.0);
        }
    }
}
