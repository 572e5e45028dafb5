//! `dem`: a 2D discrete element model of disks for the chimney co-simulation (Ngoma et al.,
//! Phys. Rev. E 97, 052902, 2018, Sec. II B).
//!
//! - [`contact`]: the contact law shared by all detectors — linear spring–dashpot normal
//!   force (Eq. 18) with damping from restitution (Eq. 21), viscous-regularized Coulomb
//!   friction (Eq. 19), torques from the contact point.
//! - [`detect`]: the [`detect::ContactDetector`] trait, with a native cell list and a
//!   rapier2d-f64 backend; the model sums forces in a canonical contact order, so both give
//!   bit-identical trajectories.
//! - [`model`]: [`Dem`], velocity-Verlet integration, external (hydrodynamic) forces held
//!   over sub-steps ([`Dem::set_external`], [`Dem::advance`]), blow-up guards.
//! - [`setup`]: from a scene's `[dem]` table to a model, with the time-step check of Eq. 20.
//! - [`deposit`], [`packing`]: deposition from a grid, packing files, bed measurement.
//! - [`output`]: `series.csv`, VTK `.vtp` particles, PNG pictures, `summary.json`.
//!
//! Units: SI, per unit depth (masses kg/m, forces N/m, stiffness N/m²).

pub mod checkpoint;
pub mod contact;
pub mod deposit;
pub mod detect;
pub mod model;
pub mod output;
pub mod packing;
pub mod rng;
pub mod serve;
pub mod setup;
pub mod walls;

pub use model::{BlowUp, Dem, DemParams, Disk};
