//! What the LBM service and the DEM adapter exchange, written once: the coupling messages
//! (`messages`, with the hashes of the scene and particles the handshake compares), the
//! exchange and its state machine (`coupling`), the transport that carries it
//! (`transport`: iceoryx2 shared memory between processes, or channels between threads for
//! tests), and the files of a checkpoint (`checkpoint`). The scene files both sides read
//! are the `scene` crate's.
//!
//! Neither engine depends on the other; both depend on this crate and on `scene`. See [`coupling`] for
//! the order of messages, every field's unit, and how failures are reported; see
//! [`checkpoint`] for the files a checkpoint of a coupled run consists of.

pub mod checkpoint;
pub mod coupling;
pub mod interrupt;
pub mod messages;
pub mod transport;
