//! Conversion between SI and lattice units.
//!
//! The lattice has spacing `h` and lattice speed `c`, so `Δt = h / c`; lattice density 1
//! stands for the fluid density `ρ_f`. The relaxation time follows from paper Eq. (26):
//! `τ = ½ + 3 ν_f Δt / h²`. In 2D every quantity is per unit depth.

/// The scales of one lattice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatticeUnits {
    /// Lattice spacing `h` (m).
    pub h: f64,
    /// Lattice speed `c = h/Δt` (m/s).
    pub c: f64,
    /// Time step `Δt = h/c` (s).
    pub dt: f64,
    /// Fluid density represented by lattice density 1 (kg/m³).
    pub rho: f64,
    /// Lattice kinematic viscosity `ν Δt / h²`.
    pub nu: f64,
    /// Relaxation time, paper Eq. (26).
    pub tau: f64,
}

impl LatticeUnits {
    /// Units of a lattice of spacing `h` and speed `c` for a fluid of viscosity `nu` and
    /// density `rho`.
    pub fn new(h: f64, c: f64, nu: f64, rho: f64) -> Self {
        let dt = h / c;
        let nu_lat = nu * dt / (h * h);
        LatticeUnits {
            h,
            c,
            dt,
            rho,
            nu: nu_lat,
            tau: 0.5 + 3.0 * nu_lat,
        }
    }

    /// Velocity (m/s) to lattice velocity.
    pub fn velocity_to_lattice(&self, u: f64) -> f64 {
        u / self.c
    }

    /// Lattice velocity to m/s.
    pub fn velocity_to_si(&self, u: f64) -> f64 {
        u * self.c
    }

    /// Lattice Mach number `|u| / c_s` (c_s = c/√3) of a speed in m/s.
    pub fn mach(&self, speed: f64) -> f64 {
        speed / self.c * 3f64.sqrt()
    }

    /// Body force density (N/m³) to lattice force density: `f Δt² / (ρ_f h)`.
    pub fn force_density_to_lattice(&self, f: f64) -> f64 {
        f * self.dt * self.dt / (self.rho * self.h)
    }

    /// Force per unit depth (N/m) in lattice units: `F Δt² / (ρ_f h³)`.
    pub fn force_to_lattice(&self, f: f64) -> f64 {
        f * self.dt * self.dt / (self.rho * self.h.powi(3))
    }

    /// Lattice force to force per unit depth (N/m).
    pub fn force_to_si(&self, f: f64) -> f64 {
        f * self.rho * self.h.powi(3) / (self.dt * self.dt)
    }

    /// Lattice torque to torque per unit depth (N·m/m).
    pub fn torque_to_si(&self, t: f64) -> f64 {
        t * self.rho * self.h.powi(4) / (self.dt * self.dt)
    }

    /// Gauge pressure (Pa) to lattice density: `1 + p / (ρ_f c_s²)`, `c_s² = c²/3`.
    pub fn pressure_to_density(&self, p: f64) -> f64 {
        1.0 + 3.0 * p / (self.rho * self.c * self.c)
    }

    /// Lattice density to gauge pressure (Pa).
    pub fn density_to_pressure(&self, rho_lat: f64) -> f64 {
        (rho_lat - 1.0) * self.rho * self.c * self.c / 3.0
    }

    /// Reynolds number `U L / ν` for a speed (m/s) and a length (m).
    pub fn reynolds(&self, speed: f64, length: f64) -> f64 {
        speed * length / (self.nu * self.h * self.h / self.dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_parameters_give_paper_time_step() {
        // Paper Sec. III A: h = 0.16 mm, c = 10 m/s, Δt = 1.6e-5 s; water ν = 1e-6 m²/s.
        let u = LatticeUnits::new(0.16e-3, 10.0, 1e-6, 1000.0);
        assert!((u.dt - 1.6e-5).abs() < 1e-18);
        // τ = ½ + 3·1e-6·1.6e-5/(0.16e-3)² = 0.501875.
        assert!((u.tau - 0.501875).abs() < 1e-12);
    }

    #[test]
    fn force_round_trips() {
        let u = LatticeUnits::new(1e-3, 2.0, 1e-6, 998.0);
        let f = 0.0123;
        assert!((u.force_to_si(u.force_to_lattice(f)) - f).abs() < 1e-15);
        assert!((u.density_to_pressure(u.pressure_to_density(3.5)) - 3.5).abs() < 1e-9);
    }
}
