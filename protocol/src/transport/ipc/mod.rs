//! The [`Transport`] between two processes: iceoryx2 `ipc::Service` shared memory.
//!
//! # Services
//!
//! Eight iceoryx2 services per run, each name prefixed with `chimney/{run_id}/`:
//!
//! | name | pattern | from → to | message |
//! |---|---|---|---|
//! | `hello` | publish–subscribe | adapter → service | [`Hello`] |
//! | `reply` | publish–subscribe | service → adapter | [`HandshakeReply`] |
//! | `particles` | publish–subscribe, slice | adapter → service | [`StepHeader`] + `[ParticleState]` |
//! | `forces` | publish–subscribe, slice | service → adapter | [`StepHeader`] + `[HydroForce]` |
//! | `stop-from-adapter` | publish–subscribe | adapter → service | [`StepHeader`] with `STOP` |
//! | `stop-from-service` | publish–subscribe | service → adapter | [`StepHeader`] with `STOP` |
//! | `wake-service` | event | adapter → service | "a message is there" |
//! | `wake-adapter` | event | service → adapter | "a message is there" |
//!
//! Every publish–subscribe service has one publisher, one subscriber, two nodes at most,
//! `history_size(0)` and a subscriber buffer of 2 (the exchange is lock-step, so at most a
//! step and a stop are ever in flight). Slice publishers use
//! [`AllocationStrategy::PowerOfTwo`], so the particle count is not needed in advance.
//!
//! Stops travel apart from the steps, on fixed-size services, for one reason: a
//! subscriber maps a growing (dynamic) publisher's memory only when a message from it
//! arrives, so a message sent just before its sender exits can be lost there; fixed-size
//! memory is mapped when the ends connect (right after the handshake), so the stop (or
//! refusal) a peer sends just before it exits always arrives. A receive looks at the step
//! channel first, so a stop is seen after any step sent before it.
//!
//! Both ends create all their ports when they open, with identical service settings, in
//! any order; [`Ipc::wait_for_peer`] then waits for the peer's subscribers and listener
//! before the first message is sent, since nothing is kept for late subscribers.
//!
//! # Waiting
//!
//! A receive polls its subscriber for at most [`IpcConfig::spin`] (0.5 ms), then sleeps on
//! the event listener in slices of [`IpcConfig::liveness_interval`] (200 ms); the sender
//! notifies after every message, so a sleeping receiver wakes within tens of microseconds.
//! The spin is used only while it pays: a wait that spun in vain and had to sleep turns it
//! off, and it is tried again after a run of quick sleeping waits (`SpinPolicy`): a peer
//! that computes for milliseconds, or shares the core, is not robbed of CPU. A sender that
//! knows a message is near sends a hint first (`Transport::hint_message_soon`, its own
//! event id): a receiver it wakes polls for up to the spin time before it sleeps again, so
//! its wake-up overlaps the sender's last work instead of following the message (under
//! the same policy as the spin, so that on one core it does not hold the sender off).
//! Each slice that expires with nothing received checks the peer (about 0.1 ms): its node
//! `NodeState::Dead` (killed, crashed) gives [`TransportError::PeerDied`] after removing
//! its stale resources (`try_remove_stale_resources`). A peer node that has vanished
//! (another process may have removed a dead node's resources first) is judged by the
//! peer's process: ended or a zombie gives [`TransportError::PeerDied`], still running
//! [`TransportError::PeerGone`] (it closed its end without a stop). A peer alive but
//! silent for the whole timeout given to the receive gives [`TransportError::Timeout`];
//! no peer at all, [`TransportError::NoPeer`]. A dead peer is therefore reported 0.2 to
//! 0.4 s after its death, a hung one when the caller's timeout expires.
//!
//! Ends are not `Send` (iceoryx2 `ipc::Service` ports are not): open each end in the
//! thread that uses it.
//!
//! # Cleanup
//!
//! Each end's node is named after the run ([`node_name`]: `chimney/{run_id}/service` or
//! `chimney/{run_id}/adapter`). iceoryx2 removes a dead node's resources (its entries in
//! the services, its ports' segments, its directory under `/tmp/iceoryx2/nodes/`) whenever
//! a node is created or dropped, and an end does so for a dead peer as soon as it sees it.
//! That misses what a process killed while opening its end leaves, and most of an open
//! (about 0.1 s) is iceoryx2 writing and syncing the node's files: iceoryx2's listings skip
//! a file still being written (mode 0600), so a dead node with a half-written tag never has
//! its directory removed, and a node killed before its monitor token exists is not listed
//! at all. An end therefore makes such files of a dead node complete before cleaning it,
//! and when it closes it also removes the run's node directories iceoryx2 does not list
//! whose process has ended. A peer that ends after that (a hung child killed once the
//! service closed its end) is cleaned by [`remove_ended_ends`]. [`leftover_nodes`] lists
//! what is left of a run.
//!
//! # Termination
//!
//! Opening an end installs iceoryx2's handler for SIGINT and SIGTERM, and
//! [`crate::interrupt`]'s in front of it: from then on these signals no longer end the
//! process, they set a flag that nothing clears. [`termination_requested`] (or
//! [`Transport::termination_requested`]) reads it, and a blocked receive returns
//! [`TransportError::TerminationRequested`] within one liveness interval. The caller is
//! expected to send a stop to the peer, keep its outputs and exit.

use std::marker::PhantomData;
use std::time::Duration;

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};

use super::{
    check_send_count, copy_payload, AdapterRole, RunId, ServiceRole, Transport, TransportError,
};
use crate::messages::{HandshakeReply, Hello, HydroForce, ParticleState, StepHeader};

mod cleanup;
mod errors;
mod liveness;
mod names;
mod open;
mod waiting;

pub use cleanup::{
    leftover_nodes, leftover_services, node_entry_exists, remove_ended_ends, NodeEntry,
    NodeEntryState,
};
pub use errors::OpenError;
pub use liveness::termination_requested;
pub use names::{node_name, service_names, IpcRole};

use cleanup::remove_stale_nodes;
use errors::ipc_err;
use waiting::SpinPolicy;

/// The wake-up event that follows every message sent.
pub const MESSAGE_EVENT: EventId = EventId::new(0);
/// The wake-up event of [`Transport::hint_message_soon`]: a message follows shortly.
pub const HINT_EVENT: EventId = EventId::new(1);
/// Samples a publisher may hold loaned at once (every publisher of a run).
pub const MAX_LOANED_SAMPLES: usize = 1;
/// How a slice publisher grows its segment when a larger slice is loaned.
pub const SLICE_ALLOCATION: AllocationStrategy = AllocationStrategy::PowerOfTwo;

/// Tuning of an [`Ipc`] end; [`IpcConfig::default`] is what the binaries use.
#[derive(Debug, Clone)]
pub struct IpcConfig {
    /// How long a receive polls before it sleeps on the event (default 0.5 ms).
    pub spin: Duration,
    /// Sleep slice after which the peer's liveness is checked (default 200 ms); bounds how
    /// late a dead peer or a termination request is noticed.
    pub liveness_interval: Duration,
    /// Slice length the publishers reserve at first (default 1); larger slices grow the
    /// segment (power-of-two steps), so this is only a hint that saves the first growths.
    pub initial_max_slice_len: usize,
}

impl Default for IpcConfig {
    fn default() -> Self {
        IpcConfig {
            spin: Duration::from_micros(500),
            liveness_interval: Duration::from_millis(200),
            initial_max_slice_len: 1,
        }
    }
}

/// The LBM service's end of a run.
pub type IpcService = Ipc<ServiceRole>;
/// The DEM adapter's end of a run.
pub type IpcAdapter = Ipc<AdapterRole>;

/// One end of a run over iceoryx2 shared memory.
///
/// ```no_run
/// use protocol::transport::{ipc::{IpcConfig, IpcService}, RunId};
/// let run_id = RunId::fresh();
/// let end = IpcService::open(&run_id, &IpcConfig::default())?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct Ipc<R: IpcRole> {
    // Ports before services before the node: fields drop in declaration order.
    hs_pub: Publisher<ipc::Service, R::HandshakeOut, ()>,
    hs_sub: Subscriber<ipc::Service, R::HandshakeIn, ()>,
    data_pub: Publisher<ipc::Service, [R::Out], StepHeader>,
    data_sub: Subscriber<ipc::Service, [R::In], StepHeader>,
    stop_pub: Publisher<ipc::Service, StepHeader, ()>,
    stop_sub: Subscriber<ipc::Service, StepHeader, ()>,
    notifier: Notifier<ipc::Service>,
    listener: Listener<ipc::Service>,
    hs_out_svc: publish_subscribe::PortFactory<ipc::Service, R::HandshakeOut, ()>,
    data_out_svc: publish_subscribe::PortFactory<ipc::Service, [R::Out], StepHeader>,
    data_in_svc: publish_subscribe::PortFactory<ipc::Service, [R::In], StepHeader>,
    stop_out_svc: publish_subscribe::PortFactory<ipc::Service, StepHeader, ()>,
    wake_out_svc: event::PortFactory<ipc::Service>,
    // Kept open for the lifetime of the end; only their ports are used.
    _hs_in_svc: publish_subscribe::PortFactory<ipc::Service, R::HandshakeIn, ()>,
    _stop_in_svc: publish_subscribe::PortFactory<ipc::Service, StepHeader, ()>,
    _wake_in_svc: event::PortFactory<ipc::Service>,
    spin: SpinPolicy,
    /// Whether a wake-up by the peer's hint polls before sleeping again.
    hint_spin: SpinPolicy,
    /// The peer's node id and process id once seen; empty before.
    peer_nodes: Vec<(UniqueNodeId, Option<i32>)>,
    /// The process this end started to be its peer, if any ([`Ipc::watch_peer_process`]).
    peer_process: Option<i32>,
    /// Whether a peer's node was seen alive before its first message.
    peer_seen: bool,
    config: IpcConfig,
    run_id: RunId,
    node: Node<ipc::Service>,
    _role: PhantomData<R>,
}

impl<R: IpcRole> Ipc<R> {
    /// Watches process `pid`, which this end started to be its peer (a spawned adapter): if
    /// it ends before the peer connects, the wait reports
    /// [`TransportError::PeerExitedEarly`] at the next liveness check (0.2 s) instead of
    /// waiting out the handshake timeout.
    pub fn watch_peer_process(&mut self, pid: i32) {
        self.peer_process = Some(pid);
    }

    /// The run this end belongs to.
    pub fn run_id(&self) -> &RunId {
        &self.run_id
    }

    /// Whether the peer has opened its end: all its receiving ports exist. Non-blocking;
    /// [`Transport::wait_for_peer`] waits for it.
    pub fn peer_ports_ready(&self) -> bool {
        self.hs_out_svc.dynamic_config().number_of_subscribers() >= 1
            && self.data_out_svc.dynamic_config().number_of_subscribers() >= 1
            && self.stop_out_svc.dynamic_config().number_of_subscribers() >= 1
            && self.wake_out_svc.dynamic_config().number_of_listeners() >= 1
    }

    /// Notifies the peer's listener with the hint's event id.
    fn notify_hint(&self) -> Result<(), TransportError> {
        self.notifier
            .notify_with_custom_event_id(HINT_EVENT)
            .map(|_| ())
            .map_err(|e| ipc_err("notify the peer", e))
    }

    fn notify(&self) -> Result<(), TransportError> {
        self.notifier
            .notify_with_custom_event_id(MESSAGE_EVENT)
            .map(|_| ())
            .map_err(|e| ipc_err("notify the peer", e))
    }
}

impl<R: IpcRole> Drop for Ipc<R> {
    /// Before this end's ports, services and node go (in that order, see the fields): removes
    /// what the run's other nodes left if their processes died (`remove_stale_nodes`), so
    /// that a peer killed at any point, even while it opened its end, leaves nothing behind
    /// once this end is closed.
    fn drop(&mut self) {
        let peers: Vec<_> = self.peer_nodes.iter().map(|(id, _)| *id).collect();
        remove_stale_nodes(
            self.node.config(),
            &self.run_id,
            Some(self.node.id()),
            &peers,
        );
    }
}

impl<R: IpcRole> Transport for Ipc<R> {
    type Role = R;

    fn wait_for_peer(&mut self, timeout: Duration) -> Result<(), TransportError> {
        self.wait_for(timeout, |s| Ok(s.peer_ports_ready().then_some(())))?;
        self.learn_peer()
    }

    fn send_handshake(&mut self, msg: &R::HandshakeOut) -> Result<(), TransportError> {
        self.hs_pub
            .send_copy(*msg)
            .map_err(|e| ipc_err("send a handshake message", e))?;
        self.notify()
    }

    fn recv_handshake(&mut self, timeout: Duration) -> Result<R::HandshakeIn, TransportError> {
        let msg = self.wait_for(timeout, |s| {
            s.hs_sub
                .receive()
                .map(|o| o.map(|sample| *sample.payload()))
                .map_err(|e| ipc_err("receive a handshake message", e))
        })?;
        self.learn_peer()?;
        Ok(msg)
    }

    fn send_step(&mut self, header: &StepHeader, payload: &[R::Out]) -> Result<(), TransportError> {
        check_send_count(R::SIDE, header, payload)?;
        if header.is_stop() {
            self.stop_pub
                .send_copy(*header)
                .map_err(|e| ipc_err("send a stop message", e))?;
            return self.notify();
        }
        let mut sample = self
            .data_pub
            .loan_slice_uninit(payload.len())
            .map_err(|e| ipc_err("loan a sample", e))?;
        *sample.user_header_mut() = *header;
        sample
            .write_from_slice(payload)
            .send()
            .map_err(|e| ipc_err("send a step message", e))?;
        self.notify()
    }

    fn recv_step(
        &mut self,
        payload: &mut [R::In],
        timeout: Duration,
    ) -> Result<StepHeader, TransportError> {
        self.wait_for(timeout, |s| {
            if let Some(sample) = s
                .data_sub
                .receive()
                .map_err(|e| ipc_err("receive a step message", e))?
            {
                let header = *sample.user_header();
                copy_payload(R::SIDE.peer(), &header, sample.payload(), payload)?;
                return Ok(Some(header));
            }
            let Some(sample) = s
                .stop_sub
                .receive()
                .map_err(|e| ipc_err("receive a stop message", e))?
            else {
                return Ok(None);
            };
            let header = *sample.payload();
            if !header.is_stop() {
                return Err(TransportError::Malformed {
                    peer: R::SIDE.peer(),
                    detail: "message on the stop channel without the STOP flag".into(),
                });
            }
            copy_payload(R::SIDE.peer(), &header, &[], payload)?;
            Ok(Some(header))
        })
    }

    fn termination_requested(&self) -> bool {
        termination_requested()
    }

    fn hint_message_soon(&mut self) -> Result<(), TransportError> {
        self.notify_hint()
    }
}

// The message types must be usable in these services; checked at compile time.
const _: fn() = || {
    fn is_zcs<T: ZeroCopySend + ?Sized>() {}
    is_zcs::<Hello>();
    is_zcs::<HandshakeReply>();
    is_zcs::<[ParticleState]>();
    is_zcs::<[HydroForce]>();
    is_zcs::<StepHeader>();
};
