//! Why a coupled run failed: one variant per cause, each naming the side and the fix.

use protocol::coupling::{HandshakeError, PeerStop, Refusal, StepError};
use protocol::transport::{Side, TransportError};

use crate::checkpoint::NotWritten;
use crate::fluidization::control;
use crate::guard::Divergence;
use crate::output::atomic::WriteError;
use crate::run::{FailedSide, Failure, FailureReason};

/// Why a coupled run failed.
#[derive(Debug, thiserror::Error)]
pub enum CoupledError {
    /// `[fluid.initial_field]` cannot be used.
    #[error(transparent)]
    InitialField(#[from] crate::initial_field::InitialFieldError),
    /// SIGINT/SIGTERM came before the DEM adapter's hello: the run is interrupted before
    /// it started (status `interrupted`, not a failure; nothing was computed).
    #[error(
        "interrupted (SIGINT/SIGTERM) before the DEM adapter's hello came: the run did not start"
    )]
    Interrupted,
    /// The handshake failed (the DEM adapter died, hung or did not connect).
    #[error("handshake with the DEM adapter failed: {0}")]
    Handshake(HandshakeError),
    /// The DEM adapter's hello does not fit the run; the refusal was sent to it.
    #[error("the DEM adapter was refused at the handshake: {0}")]
    Refused(Refusal),
    /// The exchange failed (the DEM adapter died, hung or broke the protocol).
    #[error("coupling exchange failed: {0}")]
    Exchange(#[from] StepError),
    /// The DEM adapter stopped the run.
    #[error("the DEM adapter stopped the run at step {}: {}", .0.step, .0.reason)]
    AdapterStopped(PeerStop),
    /// A stop could not be sent.
    #[error("cannot tell the DEM adapter to stop: {0}")]
    Transport(#[from] TransportError),
    /// The fluid diverged (the adapter was told to stop).
    #[error(transparent)]
    Diverged(#[from] Divergence),
    /// An output file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The picture could not be drawn or written.
    #[error("{}{}", .0, crate::output::atomic::figure_remedy(.0))]
    Figure(#[from] figures::FigureError),
    /// An output of the fluidization analysis could not be written.
    #[error(transparent)]
    Fluidization(#[from] crate::fluidization::control::OutputError),
    /// The scene lacks a table a coupled run needs.
    #[error("a coupled run needs both [fluid] and [dem] tables")]
    NotCoupled,
    /// A checkpoint could not be written (the adapter was told to stop); its partial
    /// directory is removed, the earlier checkpoints are kept.
    #[error(transparent)]
    Checkpoint(#[from] NotWritten),
    /// The checkpoint's populations do not fit the scene's lattice.
    #[error(
        "cannot resume: the checkpoint holds {found} populations, the scene's lattice {expected}"
    )]
    Populations {
        /// Populations in the checkpoint.
        found: usize,
        /// Populations of the scene's lattice.
        expected: usize,
    },
    /// The checkpoint's fluidization state does not fit the scene.
    #[error("cannot resume: {0}")]
    Restore(#[from] control::RestoreError),
    /// The adapter started at another step than the checkpoint's.
    #[error("the DEM adapter started at step {found}, the run continues from step {expected}: it was not given this checkpoint's dem.bin (--resume)")]
    StartStep {
        /// The checkpoint's step.
        expected: u64,
        /// The adapter's first step.
        found: u64,
    },
    /// The scene does not fit the particles (`output.track_particles` names a particle
    /// the packing lacks).
    #[error(transparent)]
    Scene(#[from] scene::SceneError),
}

impl From<HandshakeError> for CoupledError {
    /// A refusal is [`CoupledError::Refused`], so that its message says once what was
    /// refused and why; SIGINT/SIGTERM before the hello is [`CoupledError::Interrupted`].
    fn from(e: HandshakeError) -> Self {
        match e {
            HandshakeError::Refused(r) => CoupledError::Refused(r),
            HandshakeError::Transport(TransportError::TerminationRequested) => {
                CoupledError::Interrupted
            }
            e => CoupledError::Handshake(e),
        }
    }
}

/// The side a transport failure is the peer's, or this one's own.
fn side_of(side: Option<Side>) -> FailedSide {
    match side {
        Some(Side::Adapter) => FailedSide::DemAdapter,
        Some(Side::Service) | None => FailedSide::FluidService,
    }
}

/// The side and reason of a transport failure.
fn transport_failure(e: &TransportError) -> (FailedSide, FailureReason) {
    let reason = match e {
        TransportError::PeerDied { .. } => FailureReason::Died,
        TransportError::PeerGone { .. } => FailureReason::Disconnected,
        TransportError::Timeout { .. } => FailureReason::Hung,
        TransportError::NoPeer { .. } => FailureReason::DidNotConnect,
        TransportError::PeerExitedEarly { .. } => FailureReason::ExitedBeforeConnecting,
        TransportError::PayloadLength { .. } | TransportError::Malformed { .. } => {
            FailureReason::Protocol
        }
        TransportError::TerminationRequested | TransportError::Ipc { .. } => {
            FailureReason::Transport
        }
    };
    (side_of(e.peer()), reason)
}

impl Failure for CoupledError {
    fn failure(&self) -> (FailedSide, FailureReason) {
        use FailedSide::{DemAdapter, FluidService};
        match self {
            CoupledError::Handshake(HandshakeError::Transport(e)) | CoupledError::Transport(e) => {
                transport_failure(e)
            }
            CoupledError::Exchange(e) => match (e, e.transport()) {
                (_, Some(t)) => transport_failure(t),
                (StepError::OutOfOrder { from, .. }, None) => {
                    (side_of(Some(*from)), FailureReason::Protocol)
                }
                _ => (FluidService, FailureReason::Protocol),
            },
            CoupledError::Handshake(_) => (FluidService, FailureReason::Protocol),
            CoupledError::Refused(_) => (DemAdapter, FailureReason::Refused),
            CoupledError::AdapterStopped(_) => (DemAdapter, FailureReason::Stopped),
            CoupledError::StartStep { .. } => (DemAdapter, FailureReason::Resume),
            CoupledError::Diverged(_) => (FluidService, FailureReason::Diverged),
            CoupledError::Write(_) | CoupledError::Figure(_) | CoupledError::Fluidization(_) => {
                (FluidService, FailureReason::Output)
            }
            CoupledError::Checkpoint(_) => (FluidService, FailureReason::Checkpoint),
            CoupledError::Populations { .. } | CoupledError::Restore(_) => {
                (FluidService, FailureReason::Resume)
            }
            CoupledError::InitialField(_) | CoupledError::NotCoupled | CoupledError::Scene(_) => {
                (FluidService, FailureReason::Scene)
            }
            // Not a failure: the run's summary says `interrupted`, without a side.
            CoupledError::Interrupted => (FluidService, FailureReason::Transport),
        }
    }
}
