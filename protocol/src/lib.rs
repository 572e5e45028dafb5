//! Everything the LBM service and the DEM adapter must agree on, written once: the scene
//! schema (`scene`), the conversion between SI and lattice units (`units`), the coupling
//! messages (`messages`), the exchange and its state machine (`coupling`), and the
//! transport that carries it (`transport`: iceoryx2 shared memory between processes, or
//! channels between threads for tests).
//!
//! Neither engine depends on the other; both depend on this crate. See [`coupling`] for
//! the order of messages, every field's unit, and how failures are reported; see
//! [`checkpoint`] for the files a checkpoint of a coupled run consists of.

pub mod checkpoint;
pub mod coupling;
pub mod messages;
pub mod scene;
pub mod transport;
pub mod units;
