//! Everything the LBM service and the DEM adapter must agree on, written once: the scene
//! schema (`scene`), the conversion between SI and lattice units (`units`), and (later)
//! the messages, handshake and transport of the coupling.
//!
//! Neither engine depends on the other; both depend on this crate.

pub mod scene;
pub mod units;
