//! Linear spring–dashpot normal force, paper Eq. (18), with the damping coefficient from the
//! coefficient of restitution, paper Eq. (21) (Ngoma et al., Phys. Rev. E 97, 052902, 2018,
//! Sec. II B; the relation of Eq. 21 is from Tsuji et al. / Schäfer et al., the paper's
//! Ref. [81]).
//!
//! For an overlap `δ ≥ 0` and a normal relative velocity `v_n = (v_i − v_j)·n_ij`
//! (`n_ij` pointing from `j` to `i`, so `v_n < 0` while the disks approach), the repulsive
//! force on `i` along `n_ij` is
//!
//! ```text
//! F_n = k_n δ − γ_n v_n                                   (Eq. 18, sign convention: F_n > 0 repels)
//! γ_n = −2 ln e √(k_n m_eff) / √((ln e)² + π²)            (Eq. 21), m_eff = m_i m_j / (m_i + m_j)
//! ```
//!
//! For a disk–wall contact `m_eff = m_i` (the wall has infinite mass).
//!
//! Assumptions and the resulting restitution: the pair is a damped linear oscillator
//! `m_eff δ̈ + γ_n δ̇ + k_n δ = 0` with `ω₀ = √(k_n/m_eff)`, `β = γ_n/(2 m_eff) = ζ ω₀`,
//! `ζ = −ln e / √((ln e)² + π²)`, `ω = ω₀ √(1 − ζ²)`. Unclipped (the default), the contact
//! lasts until `δ = 0`, i.e. `t_c = π/ω`, and the restitution is exactly `e`. Clipped
//! (`clip_attractive_normal_force`), the force vanishes earlier, when `k_n δ = γ_n δ̇`,
//! at `ω t_c = π − atan2(2βω, ω₀² − 2β²)`; the disks then separate freely with the
//! restitution `e_clip = e^{−β t_c} (cos ω t_c − (β/ω) sin ω t_c)·(−1) > e`
//! (see [`LinearSpringDashpot::clipped_restitution`]).

/// The normal contact law: stiffness, damping ratio from the restitution, clipping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearSpringDashpot {
    /// Normal stiffness `k_n` (N/m per unit depth).
    pub k_n: f64,
    /// Coefficient of restitution `e` the damping is derived from (Eq. 21).
    pub restitution: f64,
    /// `2 ζ √k_n`, so that `γ_n = damping_factor · √m_eff`.
    damping_factor: f64,
    /// Clip the force at zero (no attraction).
    pub clip: bool,
}

impl LinearSpringDashpot {
    /// The law for a stiffness `k_n > 0` and a restitution `e ∈ (0, 1]`.
    pub fn new(k_n: f64, restitution: f64, clip: bool) -> Self {
        let zeta = Self::damping_ratio(restitution);
        LinearSpringDashpot {
            k_n,
            restitution,
            damping_factor: 2.0 * zeta * k_n.sqrt(),
            clip,
        }
    }

    /// Damping ratio `ζ = −ln e / √((ln e)² + π²)` implied by Eq. (21).
    pub fn damping_ratio(e: f64) -> f64 {
        let l = e.ln();
        -l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
    }

    /// `γ_n` of Eq. (21) for a pair of effective mass `m_eff`.
    #[inline]
    pub fn damping(&self, m_eff: f64) -> f64 {
        self.damping_factor * m_eff.sqrt()
    }

    /// `γ_n / √m_eff`, for callers that cache `√m_eff`.
    #[inline]
    pub fn damping_factor(&self) -> f64 {
        self.damping_factor
    }

    /// The repulsive normal force of Eq. (18) for an overlap `delta ≥ 0`, a normal relative
    /// velocity `v_n` (negative while approaching) and the pair's damping `gamma_n`.
    #[inline]
    pub fn force(&self, delta: f64, v_n: f64, gamma_n: f64) -> f64 {
        let f = self.k_n * delta - gamma_n * v_n;
        if self.clip {
            f.max(0.0)
        } else {
            f
        }
    }

    /// Undamped angular frequency `ω₀ = √(k_n / m_eff)`.
    pub fn omega0(&self, m_eff: f64) -> f64 {
        (self.k_n / m_eff).sqrt()
    }

    /// Contact duration of a free binary collision, `π/ω` unclipped, the time at which the
    /// force vanishes when clipped (see the module documentation).
    pub fn contact_duration(&self, m_eff: f64) -> f64 {
        let w0 = self.omega0(m_eff);
        let zeta = Self::damping_ratio(self.restitution);
        let beta = zeta * w0;
        let w = w0 * (1.0 - zeta * zeta).sqrt();
        if self.clip {
            (std::f64::consts::PI - (2.0 * beta * w).atan2(w0 * w0 - 2.0 * beta * beta)) / w
        } else {
            std::f64::consts::PI / w
        }
    }

    /// The restitution a free binary collision actually has: `e` unclipped, the clipped
    /// value of the module documentation otherwise.
    pub fn effective_restitution(&self) -> f64 {
        if self.clip {
            Self::clipped_restitution(self.restitution)
        } else {
            self.restitution
        }
    }

    /// Restitution of the clipped law for the nominal `e` (independent of `k_n`, `m_eff`).
    pub fn clipped_restitution(e: f64) -> f64 {
        let zeta = Self::damping_ratio(e);
        // Work with ω₀ = 1.
        let beta = zeta;
        let w = (1.0 - zeta * zeta).sqrt();
        let phase = std::f64::consts::PI - (2.0 * beta * w).atan2(1.0 - 2.0 * beta * beta);
        let t = phase / w;
        -(-beta * t).exp() * (phase.cos() - beta / w * phase.sin())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_force_at_zero_overlap_and_velocity() {
        let law = LinearSpringDashpot::new(1e5, 0.2, false);
        assert_eq!(law.force(0.0, 0.0, law.damping(1e-3)), 0.0);
    }

    #[test]
    fn damping_vanishes_for_elastic_contacts() {
        let law = LinearSpringDashpot::new(1e5, 1.0, false);
        assert_eq!(law.damping(1.0), 0.0);
    }

    #[test]
    fn eq21_closed_form() {
        // γ_n = −2 ln e √(k m) / √(ln²e + π²) written out directly.
        let (k, e, m) = (2.0e5_f64, 0.5_f64, 3.0e-3_f64);
        let direct =
            -2.0 * e.ln() * (k * m).sqrt() / (e.ln().powi(2) + std::f64::consts::PI.powi(2)).sqrt();
        let law = LinearSpringDashpot::new(k, e, false);
        assert!((law.damping(m) - direct).abs() <= 1e-12 * direct);
    }

    #[test]
    fn clipping_raises_restitution() {
        for e in [0.2, 0.5, 0.9] {
            let c = LinearSpringDashpot::clipped_restitution(e);
            assert!(c > e && c < 1.0, "e = {e}: clipped {c}");
        }
    }
}
