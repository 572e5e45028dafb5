//! Shared builders for the integration tests.
#![allow(dead_code)]

use dem::contact::{ContactLaw, LinearSpringDashpot, RegularizedCoulomb};
use dem::detect::Backend;
use dem::walls::Wall;
use dem::DemParams;

/// Parameters of the paper (Sec. III A) per unit depth, no gravity, given walls and step.
pub fn params(e: f64, mu: f64, k_t: f64, clip: bool, dt: f64, walls: Vec<Wall>) -> DemParams {
    DemParams {
        law: ContactLaw {
            normal: LinearSpringDashpot::new(1e5, e, clip),
            tangential: RegularizedCoulomb { k_t, mu },
            wall_tangential: RegularizedCoulomb { k_t, mu },
        },
        density: 2500.0,
        buoyancy_density: 0.0,
        gravity: [0.0, 0.0],
        dt,
        skin: 1e-4,
        walls,
        max_overlap_fraction: 0.5,
        backend: Backend::CellList,
    }
}
