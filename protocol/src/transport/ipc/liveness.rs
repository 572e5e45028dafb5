//! Whether the peer is still there (the [module docs](super)' *Waiting* and
//! *Termination*): the peer's node as iceoryx2 lists it on the inbound data service, and,
//! once that node is gone, the peer's process; the live ends of a run, for the run-id-in-use
//! check; and the termination flag set by SIGINT or SIGTERM.
//!
//! A node can vanish because another process cleaned a dead one first, so an absent node
//! alone does not tell a death from a close; the process does (`/proc/{pid}/stat`: ended
//! or a zombie means it died).

use std::sync::atomic::{AtomicBool, Ordering};

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::node::{NodeState, NodeView};
use iceoryx2::prelude::*;
use iceoryx2_bb_posix::process::Process;
use iceoryx2_bb_posix::signal::SignalHandler;

use super::cleanup::remove_dead_node;
use super::errors::ipc_err;
use super::names::node_name;
use super::{Ipc, IpcRole};
use crate::transport::{RunId, Side, TransportError};

/// Result of a liveness check.
pub(super) enum Peer {
    /// Not yet seen, or alive.
    Present,
    Died,
    Gone,
    /// Never seen, and the process started to be it has ended.
    ExitedEarly,
}

/// The live ends of run `run_id` other than this process's, by their node names
/// ([`node_name`]) and process ids.
pub(super) fn live_ends(config: &Config, run_id: &RunId) -> Vec<(Side, i32)> {
    let own_pid = std::process::id() as i32;
    let mut found = Vec::new();
    let _ = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Alive(v) = &state {
            if let Some(d) = v.details() {
                let pid = d.process_id().value();
                for side in [Side::Service, Side::Adapter] {
                    if pid != own_pid && d.name().as_str() == node_name(run_id, side) {
                        found.push((side, pid));
                    }
                }
            }
        }
        CallbackProgression::Continue
    });
    found.sort_by_key(|&(side, pid)| (side == Side::Adapter, pid));
    found
}

/// Whether process `pid` is running (not ended, not a zombie awaiting its parent).
pub(super) fn process_running(pid: i32) -> bool {
    if let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // "pid (comm) S ...": the state letter follows the last ')'.
        if let Some((_, rest)) = stat.rsplit_once(')') {
            return !matches!(rest.trim_start().chars().next(), Some('Z' | 'X') | None);
        }
    }
    Process::from_pid(ProcessId::new(pid)).is_alive()
}

static TERMINATION: AtomicBool = AtomicBool::new(false);

/// Whether SIGINT or SIGTERM reached this process since an [`Ipc`] end was first opened
/// (or since [`crate::interrupt::install`], which opening an end calls). Once true it stays
/// true (iceoryx2's own flag is cleared when read, and by its shared-memory set-up; this
/// one is not).
pub fn termination_requested() -> bool {
    if TERMINATION.load(Ordering::SeqCst) || crate::interrupt::requested() {
        return true;
    }
    if SignalHandler::termination_requested() {
        TERMINATION.store(true, Ordering::SeqCst);
        return true;
    }
    false
}

impl<R: IpcRole> Ipc<R> {
    /// Records the alive nodes other than ours on the inbound data service as the peer, and
    /// connects our subscribers to the peer's publishers (which exist by now).
    ///
    /// A subscriber maps a fixed-size publisher's memory when it connects, which it does
    /// only when it looks for samples; connecting right after the handshake keeps a stop
    /// (or a refusal) that the peer sends just before it exits.
    pub(super) fn learn_peer(&mut self) -> Result<(), TransportError> {
        self.hs_sub
            .has_samples()
            .map_err(|e| ipc_err("connect to the peer's handshake publisher", e))?;
        self.data_sub
            .has_samples()
            .map_err(|e| ipc_err("connect to the peer's step publisher", e))?;
        self.stop_sub
            .has_samples()
            .map_err(|e| ipc_err("connect to the peer's stop publisher", e))?;
        if !self.peer_nodes.is_empty() {
            return Ok(());
        }
        let own = *self.node.id();
        let mut found = Vec::new();
        iceoryx2::service::port_factory::PortFactory::nodes(&self.data_in_svc, |state| {
            if let NodeState::Alive(v) = &state {
                if *v.id() != own {
                    found.push((
                        *v.id(),
                        v.details().as_ref().map(|d| d.process_id().value()),
                    ));
                }
            }
            CallbackProgression::Continue
        })
        .map_err(|e| ipc_err("list the nodes of a service", e))?;
        self.peer_nodes = found;
        Ok(())
    }

    fn is_peer(&self, id: &UniqueNodeId) -> bool {
        self.peer_nodes.iter().any(|(p, _)| p == id)
    }

    /// Looks at the nodes attached to the inbound data service; removes the resources of
    /// every dead one.
    ///
    /// A killed peer shows as `NodeState::Dead` until someone removes its resources; any
    /// process creating an iceoryx2 node may do so first, after which the peer's node is
    /// simply absent. An absent peer node is therefore told apart by its process: ended (or
    /// a zombie) means it died, still running means it closed its end.
    pub(super) fn check_peer(&mut self) -> Result<Peer, TransportError> {
        let own = *self.node.id();
        let mut alive = false;
        let mut died = false;
        let mut dead = Vec::new();
        iceoryx2::service::port_factory::PortFactory::nodes(&self.data_in_svc, |state| {
            match state {
                NodeState::Alive(v) => {
                    if *v.id() != own && (self.peer_nodes.is_empty() || self.is_peer(v.id())) {
                        alive = true;
                    }
                }
                NodeState::Dead(v) => {
                    // Before the handshake any dead node on our run's services is a peer
                    // that connected and died: leftovers of earlier runs were removed
                    // when our node was created.
                    if self.peer_nodes.is_empty() || self.is_peer(v.id()) {
                        died = true;
                    }
                    dead.push(v);
                }
                NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
            }
            CallbackProgression::Continue
        })
        .map_err(|e| ipc_err("list the nodes of a service", e))?;
        for v in dead {
            remove_dead_node(self.node.config(), v);
        }
        let never_came = !alive && self.peer_nodes.is_empty();
        // A peer that opened its end and closed it again before its first message (a
        // `--dem connect` adapter whose scene is refused after its end is open) has
        // exited too, though no process of ours watched it.
        if alive && self.peer_nodes.is_empty() {
            self.peer_seen = true;
        }
        let left = self.peer_seen || self.peer_process.is_some_and(|p| !process_running(p));
        Ok(if died {
            Peer::Died
        } else if never_came && left {
            Peer::ExitedEarly
        } else if alive || self.peer_nodes.is_empty() {
            Peer::Present
        } else if self
            .peer_nodes
            .iter()
            .any(|(_, pid)| pid.is_some_and(process_running))
        {
            Peer::Gone
        } else {
            Peer::Died
        })
    }
}
