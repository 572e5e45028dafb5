//! What a step of the exchange can bring: the peer's stop, the flags of a step, and the
//! errors of a step.

use std::time::Duration;

use super::adapter_label;
use crate::messages::StepHeader;
use crate::transport::{Side, TransportError};

/// A stop received from the peer.
#[derive(Debug, Clone, PartialEq)]
pub struct PeerStop {
    /// Who stopped.
    pub peer: Side,
    /// Step of the stop message (the step the sender was at).
    pub step: u64,
    /// Time of that step (s).
    pub time: f64,
    /// Whether the peer stops because of a failure.
    pub error: bool,
    /// The peer's reason.
    pub reason: String,
}

/// The step a received step message belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// Coupling step `n`.
    pub step: u64,
    /// Its time `t_n` (s).
    pub time: f64,
    /// (Forces) the service asks for a checkpoint after this step
    /// ([`StepHeader::CHECKPOINT`]).
    pub checkpoint: bool,
    /// (States) SIGINT/SIGTERM reached the adapter: end the run as on an interrupt of the
    /// service ([`StepHeader::INTERRUPT`]).
    pub interrupt: bool,
}

impl StepInfo {
    pub(super) fn of(h: &StepHeader) -> Self {
        StepInfo {
            step: h.step,
            time: h.time,
            checkpoint: h.is_checkpoint(),
            interrupt: h.is_interrupt(),
        }
    }
}

/// What a receive yields.
#[derive(Debug, Clone, PartialEq)]
pub enum Incoming {
    /// A step message, its payload written into the caller's buffer.
    Step(StepInfo),
    /// The peer stopped; no further message will come.
    Stopped(PeerStop),
}

/// Why a step operation failed.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    /// Called before an accepted handshake, or after a stop (sent or received).
    #[error("no exchange in progress ({0})")]
    NotRunning(&'static str),
    /// The caller's buffer does not hold the run's particle count.
    #[error("buffer of {len} elements for a run of {particle_count} particles")]
    BufferLength {
        /// Elements given.
        len: usize,
        /// Particles in the run.
        particle_count: usize,
    },
    /// A message's step is not the one the exchange requires at this point.
    #[error("{from} sent step {received}, expected step {expected}")]
    OutOfOrder {
        /// The sender.
        from: Side,
        /// The step required.
        expected: u64,
        /// The step received (or about to be sent).
        received: u64,
    },
    /// The transport failed (peer died, timed out, termination requested, …).
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// (Service side, after the handshake) the transport failed on account of the DEM
    /// adapter, which the message names by the backend it announced in its [`Hello`](crate::messages::Hello).
    #[error("{}", .source.naming(&adapter_label(.backend)))]
    Adapter {
        /// The backend the adapter announced ([`Hello::backend`](crate::messages::Hello::backend)).
        backend: String,
        /// What failed; its peer is [`Side::Adapter`].
        source: TransportError,
    },
}

impl StepError {
    /// The transport error behind this one, if the transport failed.
    pub fn transport(&self) -> Option<&TransportError> {
        match self {
            StepError::Transport(e) | StepError::Adapter { source: e, .. } => Some(e),
            _ => None,
        }
    }
}

/// Repeats `recv` while it ends on [`TransportError::TerminationRequested`], for up to
/// `limit`. After SIGINT/SIGTERM a blocking receive returns at once, but each side still
/// has a message to wait for: the service the states that end the step under way (and
/// complete its checkpoint), the adapter the forces of the step it sent, or the service's
/// stop. Past `limit` the termination is returned.
pub fn despite_termination(
    limit: Duration,
    mut recv: impl FnMut() -> Result<Incoming, StepError>,
) -> Result<Incoming, StepError> {
    let start = std::time::Instant::now();
    loop {
        match recv() {
            Err(e)
                if matches!(e.transport(), Some(TransportError::TerminationRequested))
                    && start.elapsed() < limit =>
            {
                std::thread::sleep(Duration::from_millis(1));
            }
            r => return r,
        }
    }
}

pub(super) fn peer_stop(peer: Side, h: &StepHeader) -> PeerStop {
    PeerStop {
        peer,
        step: h.step,
        time: h.time,
        error: h.is_error(),
        reason: h.reason(),
    }
}
