//! The numerical kernel of the fluid: the D2Q9 velocity set, the populations and their
//! storage (f64, or f32 as deviations from the rest equilibrium), the collision operators
//! (BGK, MRT), the boundary conditions, the geometry of nodes and links, the in-place
//! stream–collide step (AA pattern), the partially saturated cells (coverage of disks,
//! collision, force summation), the interpolated bounce-back of moving disks, and the
//! momentum-balance bookkeeping.
//!
//! It does no I/O and knows no scene file or protocol message: the application layer (the
//! rest of this library) maps a scene into the kernel's parameters
//! (`crate::fluid_setup`) and drives it.

pub mod boundary;
pub mod collision;
pub mod coverage;
pub mod fluid;
pub mod geometry;
pub mod ibb;
pub mod lattice;
pub mod momentum_balance;
pub mod populations;
pub mod psm;
pub mod storage;
pub mod stream_collide;
