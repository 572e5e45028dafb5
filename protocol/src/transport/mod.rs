//! How messages travel between the two ends: a narrow [`Transport`] trait and its two
//! implementations, [`in_process`] (threads of one process, for unit tests of the protocol
//! logic) and [`ipc`] (iceoryx2 shared memory between two processes).
//!
//! A transport is one *end* of the link, typed by its [`Role`]: the LBM service's end
//! ([`ServiceRole`]) sends [`Hello`]'s answer and forces and receives states; the DEM
//! adapter's end ([`AdapterRole`]) the reverse. A transport moves messages and reports the
//! peer's failures; it knows nothing of the order of the exchange, which is
//! [`crate::coupling`]'s business.

use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use crate::messages::{HandshakeReply, Hello, HydroForce, ParticleState, StepHeader};

pub mod in_process;
pub mod ipc;

/// One of the two processes of a coupled run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// The fluid side, `lbm-service`, which owns the clock.
    Service,
    /// The particle side, `dem-adapter`.
    Adapter,
}

impl Side {
    /// The other side.
    pub fn peer(self) -> Side {
        match self {
            Side::Service => Side::Adapter,
            Side::Adapter => Side::Service,
        }
    }
}

impl fmt::Display for Side {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Side::Service => "the LBM service (lbm-service)",
            Side::Adapter => "the DEM adapter",
        })
    }
}

/// The message types one end sends and receives.
pub trait Role: 'static {
    /// The side this end plays.
    const SIDE: Side;
    /// Handshake message this end sends.
    type HandshakeOut: Copy + fmt::Debug + Send + 'static;
    /// Handshake message this end receives.
    type HandshakeIn: Copy + fmt::Debug + Send + 'static;
    /// Payload element of the step messages this end sends.
    type Out: Copy + fmt::Debug + Send + 'static;
    /// Payload element of the step messages this end receives.
    type In: Copy + fmt::Debug + Send + 'static;
}

/// The LBM service's end: receives [`Hello`] and [`ParticleState`]s, sends
/// [`HandshakeReply`] and [`HydroForce`]s.
#[derive(Debug, Clone, Copy)]
pub enum ServiceRole {}

/// The DEM adapter's end: sends [`Hello`] and [`ParticleState`]s, receives
/// [`HandshakeReply`] and [`HydroForce`]s.
#[derive(Debug, Clone, Copy)]
pub enum AdapterRole {}

impl Role for ServiceRole {
    const SIDE: Side = Side::Service;
    type HandshakeOut = HandshakeReply;
    type HandshakeIn = Hello;
    type Out = HydroForce;
    type In = ParticleState;
}

impl Role for AdapterRole {
    const SIDE: Side = Side::Adapter;
    type HandshakeOut = Hello;
    type HandshakeIn = HandshakeReply;
    type Out = ParticleState;
    type In = HydroForce;
}

/// One end of the link. Sending never blocks on the peer; receiving blocks (without
/// spinning for more than a moment) until a message arrives, the peer fails, the timeout
/// expires or termination is requested.
pub trait Transport {
    /// Which end this is.
    type Role: Role;

    /// Blocks until the peer's receiving ports exist, so that nothing sent afterwards is
    /// lost (messages are not kept for late subscribers).
    fn wait_for_peer(&mut self, timeout: Duration) -> Result<(), TransportError>;

    /// Sends a handshake message.
    fn send_handshake(
        &mut self,
        msg: &<Self::Role as Role>::HandshakeOut,
    ) -> Result<(), TransportError>;

    /// Receives a handshake message.
    fn recv_handshake(
        &mut self,
        timeout: Duration,
    ) -> Result<<Self::Role as Role>::HandshakeIn, TransportError>;

    /// Sends one step (or stop) message: `header.count` must equal `payload.len()`.
    fn send_step(
        &mut self,
        header: &StepHeader,
        payload: &[<Self::Role as Role>::Out],
    ) -> Result<(), TransportError>;

    /// Receives one step message into `payload`, whose length must equal the message's
    /// count, or a stop message (count 0, `payload` untouched). Returns its header.
    fn recv_step(
        &mut self,
        payload: &mut [<Self::Role as Role>::In],
        timeout: Duration,
    ) -> Result<StepHeader, TransportError>;

    /// Whether this process was asked to terminate (SIGINT/SIGTERM for [`ipc`]). Once true
    /// it stays true; a blocked receive returns [`TransportError::TerminationRequested`].
    fn termination_requested(&self) -> bool;

    /// Tells the peer that a step message follows shortly, so that a peer asleep in a
    /// receive wakes while this side finishes it (for [`ipc`] a wake-up event of its own,
    /// after which the peer polls for up to its spin time before it sleeps again). Only a
    /// hint: no message, nothing the peer must answer. Default: nothing.
    fn hint_message_soon(&mut self) -> Result<(), TransportError> {
        Ok(())
    }
}

/// Why a transport operation failed.
#[derive(Debug)]
pub enum TransportError {
    /// The peer's process ended without sending a stop (killed, crashed, exited); its
    /// stale shared-memory resources have been removed.
    PeerDied {
        /// The side that died.
        peer: Side,
    },
    /// The peer closed its end without sending a stop while its process goes on (or, in
    /// process, dropped its end).
    PeerGone {
        /// The side that left.
        peer: Side,
    },
    /// Nothing arrived from the peer within the timeout though its process is alive: it
    /// hangs, or is slower than the timeout allows.
    Timeout {
        /// The side that stopped answering.
        peer: Side,
        /// How long this end waited.
        waited: Duration,
    },
    /// The peer never showed up (handshake): no process opened the other end in time.
    NoPeer {
        /// The side awaited.
        peer: Side,
        /// How long this end waited.
        waited: Duration,
    },
    /// The peer's process, which this end started ([`ipc::Ipc::watch_peer_process`]),
    /// exited before it connected.
    PeerExitedEarly {
        /// The side awaited.
        peer: Side,
    },
    /// SIGINT or SIGTERM was received by this process while waiting.
    TerminationRequested,
    /// A received step message's payload length differs from what the receiver expects.
    PayloadLength {
        /// The sender.
        peer: Side,
        /// Elements the receiver provided room for.
        expected: usize,
        /// Elements in the message.
        received: usize,
    },
    /// A message's header contradicts its payload (header count vs. slice length).
    Malformed {
        /// The sender.
        peer: Side,
        /// What is wrong.
        detail: String,
    },
    /// The underlying iceoryx2 operation failed.
    Ipc {
        /// What was attempted.
        operation: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
}

impl fmt::Display for TransportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.fmt_naming(f, None)
    }
}

impl std::error::Error for TransportError {}

impl TransportError {
    /// The message with the peer called `peer` (e.g. the DEM adapter by the backend it
    /// announced) instead of by its side.
    pub fn naming<'a>(&'a self, peer: &'a str) -> impl fmt::Display + 'a {
        struct Named<'a>(&'a TransportError, &'a str);
        impl fmt::Display for Named<'_> {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                self.0.fmt_naming(f, Some(self.1))
            }
        }
        Named(self, peer)
    }

    fn fmt_naming(&self, f: &mut fmt::Formatter<'_>, name: Option<&str>) -> fmt::Result {
        let who = |side: &Side| name.map_or_else(|| side.to_string(), str::to_string);
        match self {
            TransportError::PeerDied { peer } => {
                write!(
                    f,
                    "{} died: its process ended without sending a stop",
                    who(peer)
                )
            }
            TransportError::PeerGone { peer } => {
                write!(
                    f,
                    "{} closed the connection without sending a stop",
                    who(peer)
                )
            }
            TransportError::Timeout { peer, waited } => write!(
                f,
                "{} stopped answering: nothing received for {waited:?} (timeout)",
                who(peer)
            ),
            TransportError::NoPeer { peer, waited } => write!(
                f,
                "{} did not connect within {waited:?} (is it running, with the same run id?)",
                who(peer)
            ),
            TransportError::PeerExitedEarly { peer } => {
                write!(f, "{} exited before it connected", who(peer))
            }
            TransportError::TerminationRequested => {
                f.write_str("termination requested (SIGINT/SIGTERM)")
            }
            TransportError::PayloadLength {
                peer,
                expected,
                received,
            } => write!(
                f,
                "{} sent {received} payload elements, expected {expected}",
                who(peer)
            ),
            TransportError::Malformed { peer, detail } => {
                write!(f, "malformed message from {}: {detail}", who(peer))
            }
            TransportError::Ipc { operation, detail } => {
                write!(f, "iceoryx2 failed to {operation}: {detail}")
            }
        }
    }

    /// The side the failure is attributed to, if it is the peer's.
    pub fn peer(&self) -> Option<Side> {
        match self {
            TransportError::PeerDied { peer }
            | TransportError::PeerGone { peer }
            | TransportError::Timeout { peer, .. }
            | TransportError::NoPeer { peer, .. }
            | TransportError::PeerExitedEarly { peer }
            | TransportError::PayloadLength { peer, .. }
            | TransportError::Malformed { peer, .. } => Some(*peer),
            TransportError::TerminationRequested | TransportError::Ipc { .. } => None,
        }
    }
}

/// Identifies one coupled run; part of every service name, so concurrent runs never see
/// each other's messages.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunId(String);

/// Why a string is not a [`RunId`].
#[derive(Debug, thiserror::Error)]
pub enum RunIdError {
    /// Empty, or longer than [`RunId::MAX_LEN`] bytes.
    #[error("run id must have 1 to {max} characters, got {len}")]
    Length {
        /// Its length.
        len: usize,
        /// The limit.
        max: usize,
    },
    /// Contains a character outside `[A-Za-z0-9_.-]`.
    #[error("run id {id:?} contains {ch:?}; allowed are ASCII letters, digits, '_', '.', '-'")]
    Character {
        /// The id given.
        id: String,
        /// The first character not allowed.
        ch: char,
    },
}

impl RunId {
    /// Longest run id accepted (bytes); keeps service names well inside iceoryx2's limit.
    pub const MAX_LEN: usize = 64;

    /// Validates a run id given by a user or a parent process.
    pub fn new(id: &str) -> Result<RunId, RunIdError> {
        if id.is_empty() || id.len() > Self::MAX_LEN {
            return Err(RunIdError::Length {
                len: id.len(),
                max: Self::MAX_LEN,
            });
        }
        if let Some(ch) = id
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-')))
        {
            return Err(RunIdError::Character {
                id: id.to_string(),
                ch,
            });
        }
        Ok(RunId(id.to_string()))
    }

    /// A run id unique on this machine: process id, wall-clock nanoseconds and a counter.
    pub fn fresh() -> RunId {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let nanos = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        RunId(format!("{}-{nanos:x}-{n}", std::process::id()))
    }

    /// The id as text.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::str::FromStr for RunId {
    type Err = RunIdError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        RunId::new(s)
    }
}

/// Checks a step message about to be sent by `side`: its header's count must equal the
/// payload's length. Shared by the implementations so that they refuse the same messages.
pub(crate) fn check_send_count<T>(
    side: Side,
    header: &StepHeader,
    payload: &[T],
) -> Result<(), TransportError> {
    if header.count != payload.len() as u64 {
        return Err(TransportError::Malformed {
            peer: side,
            detail: format!(
                "sending header count {} with {} elements",
                header.count,
                payload.len()
            ),
        });
    }
    Ok(())
}

/// Checks a received step message against the receiver's buffer and copies it in; shared
/// by the implementations so that they agree on what is malformed.
pub(crate) fn copy_payload<T: Copy>(
    peer: Side,
    header: &StepHeader,
    received: &[T],
    out: &mut [T],
) -> Result<(), TransportError> {
    if header.count != received.len() as u64 {
        return Err(TransportError::Malformed {
            peer,
            detail: format!(
                "header says {} elements, message holds {}",
                header.count,
                received.len()
            ),
        });
    }
    if header.is_stop() {
        if received.is_empty() {
            return Ok(());
        }
        return Err(TransportError::Malformed {
            peer,
            detail: format!("stop message carries {} elements", received.len()),
        });
    }
    if received.len() != out.len() {
        return Err(TransportError::PayloadLength {
            peer,
            expected: out.len(),
            received: received.len(),
        });
    }
    out.copy_from_slice(received);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_id_validation() {
        assert!(RunId::new("abc-1.2_x").is_ok());
        assert!(matches!(RunId::new(""), Err(RunIdError::Length { .. })));
        assert!(matches!(
            RunId::new(&"a".repeat(65)),
            Err(RunIdError::Length { .. })
        ));
        assert!(matches!(
            RunId::new("a/b"),
            Err(RunIdError::Character { ch: '/', .. })
        ));
        let (a, b) = (RunId::fresh(), RunId::fresh());
        assert_ne!(a, b);
        assert!(RunId::new(a.as_str()).is_ok());
    }

    #[test]
    fn copy_payload_checks_lengths() {
        let mut out = [0u32; 2];
        let h = StepHeader::step(0, 0.0, 2);
        copy_payload(Side::Adapter, &h, &[1, 2], &mut out).unwrap();
        assert_eq!(out, [1, 2]);
        assert!(matches!(
            copy_payload(
                Side::Adapter,
                &StepHeader::step(0, 0.0, 3),
                &[1, 2, 3],
                &mut out
            ),
            Err(TransportError::PayloadLength {
                expected: 2,
                received: 3,
                ..
            })
        ));
        assert!(matches!(
            copy_payload(Side::Adapter, &h, &[1], &mut out),
            Err(TransportError::Malformed { .. })
        ));
        let stop = StepHeader::stop(1, 0.0, false, "done");
        copy_payload(Side::Service, &stop, &[], &mut out).unwrap();
    }
}
