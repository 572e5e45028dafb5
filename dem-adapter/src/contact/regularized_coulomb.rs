//! Viscous-regularized Coulomb tangential force, paper Eq. (19) (Ngoma et al. 2018,
//! Sec. II B, after Cundall & Strack and the paper's Refs. [76–83]):
//!
//! ```text
//! F_t = −min(K_t |v_t|, μ F_n) sgn(v_t)                    (Eq. 19)
//! ```
//!
//! `v_t` is the tangential relative velocity at the contact point, `K_t` the coefficient of
//! regularization (N·s/m per unit depth), `μ` the friction coefficient. The law is
//! stateless (no tangential spring, so no contact history): below the Coulomb bound it is a
//! viscous drag `−K_t v_t`, which lets a loaded contact creep at `v_t = F_t/K_t`.
//! A negative (attractive, unclipped) normal force gives a zero Coulomb bound.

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
    /// velocity is `v_t`, for the normal force `f_n`.
    #[inline]
    pub fn force(&self, v_t: f64, f_n: f64) -> f64 {
        let bound = self.mu * f_n.max(0.0);
        let viscous = self.k_t * v_t.abs();
        -viscous.min(bound).copysign(v_t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opposes_sliding_and_is_bounded() {
        let law = RegularizedCoulomb { k_t: 3.2, mu: 0.3 };
        assert_eq!(law.force(0.0, 1.0), 0.0);
        // Viscous regime.
        assert!((law.force(0.01, 1.0) + 0.032).abs() < 1e-15);
        // Coulomb regime, both signs.
        assert_eq!(law.force(10.0, 1.0), -0.3);
        assert_eq!(law.force(-10.0, 1.0), 0.3);
        // No normal force, no friction.
        assert_eq!(law.force(1.0, -2.0), 0.0);
    }
}
