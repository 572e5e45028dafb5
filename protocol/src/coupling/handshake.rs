//! What the handshake agrees on: the timeouts, what the service expects of the adapter's
//! hello, what each side learns of the other, and why a hello is refused.

use std::time::Duration;

use crate::transport::TransportError;

/// How long each side waits for the other.
#[derive(Debug, Clone, Copy)]
pub struct Timeouts {
    /// For the handshake: the peer may still be starting (default 30 s).
    pub handshake: Duration,
    /// For every step message: the peer's compute time for one step must stay below it
    /// (default 1.5 s, so a hung peer is reported within 2 s). Finish set-up work before
    /// the handshake: from then on each side must answer within this.
    pub step: Duration,
}

impl Default for Timeouts {
    fn default() -> Self {
        Timeouts {
            handshake: Duration::from_secs(30),
            step: Duration::from_millis(1500),
        }
    }
}

/// What the service requires of the adapter's [`Hello`](crate::messages::Hello).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Expected {
    /// Particles in the service's scene.
    pub particle_count: usize,
    /// [`crate::messages::scene_hash`] of the service's scene file.
    pub scene_hash: u64,
    /// [`crate::messages::particles_hash`] of the disks the service loaded from the
    /// scene's packing file (of no disks for a scene without one).
    pub particles_hash: u64,
    /// The run asks for checkpoints: an adapter without [`Hello::CAN_CHECKPOINT`](crate::messages::Hello::CAN_CHECKPOINT) is
    /// refused.
    pub checkpoints: bool,
}

/// What the adapter announced, as accepted by the service.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PeerInfo {
    /// The adapter's protocol version (equal to ours once accepted).
    pub protocol_version: u32,
    /// The adapter's contact-detection backend.
    pub backend: String,
    /// Particle count, fixed for the run.
    pub particle_count: usize,
    /// The adapter's scene hash.
    pub scene_hash: u64,
    /// The adapter's particle hash (equal to the service's once accepted).
    pub particles_hash: u64,
    /// Whether the adapter writes checkpoints when asked ([`Hello::CAN_CHECKPOINT`](crate::messages::Hello::CAN_CHECKPOINT)).
    pub can_checkpoint: bool,
}

/// Why the service refused a [`Hello`](crate::messages::Hello); its `Display` is the reason sent to the adapter.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    /// Different [`PROTOCOL_VERSION`](crate::messages::PROTOCOL_VERSION).
    #[error(
        "protocol version mismatch: service speaks {service}, adapter {adapter}; run an \
         adapter that speaks version {service} (docs/protocol.md)"
    )]
    Version {
        /// The service's version.
        service: u32,
        /// The adapter's version.
        adapter: u32,
    },
    /// Different particle count.
    #[error(
        "particle count mismatch: service's scene has {service}, adapter announced {adapter} \
         (both sides must load the same scene and packing file)"
    )]
    ParticleCount {
        /// The service's count.
        service: usize,
        /// The adapter's count.
        adapter: u64,
    },
    /// Different scene file.
    #[error(
        "scene mismatch: service's scene hash {service:016x}, adapter's {adapter:016x} \
         (both sides must load the same scene file)"
    )]
    SceneHash {
        /// The service's hash.
        service: u64,
        /// The adapter's hash.
        adapter: u64,
    },
    /// Same scene file, other particle data: the packing file the adapter read differs
    /// from the service's (another file of the same name, or edited since). The text
    /// names no file (each side knows its own and adds it to what it reports).
    #[error(
        "particle data mismatch: the adapter loaded different particles than the service \
         (particle data hash {adapter:016x}, the service's {service:016x}); rerun both with \
         the same scene and packing file"
    )]
    Particles {
        /// The service's particle hash.
        service: u64,
        /// The adapter's particle hash.
        adapter: u64,
    },
    /// The run asks for checkpoints and the adapter cannot write them.
    #[error(
        "the run asks for checkpoints (scene keys `output.checkpoint_every_steps` / \
         `output.checkpoint_every_minutes`), but the DEM adapter cannot write them: start it \
         with `--checkpoint-dir RUN_DIR/checkpoints` (lbm-service does so when it spawns it), \
         or set both keys to 0"
    )]
    NoCheckpoints,
}

/// Why a handshake failed.
#[derive(Debug, thiserror::Error)]
pub enum HandshakeError {
    /// (Service side) the adapter's hello did not match; the refusal was sent to it.
    #[error("the DEM adapter was refused at the handshake: {0}")]
    Refused(Refusal),
    /// (Adapter side) the service refused our hello, saying why.
    #[error("the LBM service refused this adapter at the handshake: {reason}")]
    RefusedByService {
        /// The service's reason.
        reason: String,
    },
    /// This driver already completed (or failed) a handshake.
    #[error("handshake already done")]
    AlreadyDone,
    /// The transport failed (peer died, timed out, termination requested, …).
    #[error(transparent)]
    Transport(#[from] TransportError),
}

/// What the service said when it accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServiceInfo {
    /// The service's protocol version.
    pub protocol_version: u32,
}
