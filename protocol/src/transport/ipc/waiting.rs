//! How a receive waits (the [module docs](super)' *Waiting*): poll, spin briefly while
//! spinning pays ([`SpinPolicy`]), then sleep on the wake-up event in slices of
//! [`IpcConfig::liveness_interval`](super::IpcConfig::liveness_interval), checking the
//! peer and the termination flag after each slice that expires. Sleeping on the event
//! instead of spinning leaves the CPU to a peer that computes, or shares the core.

use std::time::{Duration, Instant};

use iceoryx2::port::listener::ListenerWaitError;

use super::errors::ipc_err;
use super::liveness::Peer;
use super::{termination_requested, Ipc, IpcRole, HINT_EVENT};
use crate::transport::TransportError;

/// Whether a wait spins before it sleeps.
///
/// Spinning pays only when the message comes within the spin time and the peer has a core
/// of its own meanwhile. When the peer takes longer (a real coupling step: milliseconds),
/// or shares the core with the spinner (two processes on a loaded 2-core machine, where a
/// spin of 0.5 ms made every round trip about three times the spin), it only takes CPU from
/// the peer. So a wait spins while spinning has been catching messages; a wait that spun
/// and then had to sleep turns spinning off; and after [`SpinPolicy::PROBE_AFTER`]
/// consecutive sleeping waits that ended within the spin time, spinning is tried again.
#[derive(Debug)]
pub(super) struct SpinPolicy {
    enabled: bool,
    fast_blocks: u32,
}

impl SpinPolicy {
    const PROBE_AFTER: u32 = 64;

    pub(super) fn new() -> Self {
        SpinPolicy {
            enabled: true,
            fast_blocks: 0,
        }
    }

    /// A wait had to sleep and got its message after `waited`.
    pub(super) fn blocked(&mut self, waited: Duration, spin: Duration) {
        if self.enabled {
            self.enabled = false;
            self.fast_blocks = 0;
        } else if waited < spin {
            self.fast_blocks += 1;
            if self.fast_blocks >= Self::PROBE_AFTER {
                self.enabled = true;
                self.fast_blocks = 0;
            }
        } else {
            self.fast_blocks = 0;
        }
    }
}
impl<R: IpcRole> Ipc<R> {
    /// The hybrid wait: spin on `poll` briefly (if spinning has been paying off, see
    /// [`SpinPolicy`]), then sleep on the listener in liveness slices until `poll` yields,
    /// the peer fails, `timeout` passes or termination is requested.
    pub(super) fn wait_for<X>(
        &mut self,
        timeout: Duration,
        mut poll: impl FnMut(&Self) -> Result<Option<X>, TransportError>,
    ) -> Result<X, TransportError> {
        let start = Instant::now();
        if let Some(x) = poll(self)? {
            return Ok(x); // already there: says nothing about spinning
        }
        if self.spin.enabled {
            if let Some(x) = self.spin_on(&mut poll)? {
                return Ok(x); // the spin paid off: keep spinning
            }
        }
        let got = self.block(start, timeout, poll);
        if got.is_ok() {
            self.spin.blocked(start.elapsed(), self.config.spin);
        }
        got
    }

    /// Polls for up to [`IpcConfig::spin`].
    fn spin_on<X>(
        &self,
        poll: &mut impl FnMut(&Self) -> Result<Option<X>, TransportError>,
    ) -> Result<Option<X>, TransportError> {
        let start = Instant::now();
        while start.elapsed() < self.config.spin {
            std::hint::spin_loop();
            if let Some(x) = poll(self)? {
                return Ok(Some(x));
            }
        }
        Ok(None)
    }

    /// The sleeping part of [`Ipc::wait_for`]. A wake-up by the peer's
    /// [`Transport::hint_message_soon`] polls for up to the spin time before sleeping
    /// again, while such polls pay (`hint_spin`, the same policy as the wait's own spin):
    /// where the peer needs this core to send the message (one core), a poll in vain
    /// turns it off.
    fn block<X>(
        &mut self,
        start: Instant,
        timeout: Duration,
        mut poll: impl FnMut(&Self) -> Result<Option<X>, TransportError>,
    ) -> Result<X, TransportError> {
        // When the last hint woke this end without a poll.
        let mut hinted_at: Option<Instant> = None;
        loop {
            if termination_requested() {
                return Err(TransportError::TerminationRequested);
            }
            let elapsed = start.elapsed();
            let expired = elapsed >= timeout;
            let (mut woke, mut hinted) = (false, false);
            if !expired {
                let slice = self.config.liveness_interval.min(timeout - elapsed);
                match self.listener.timed_wait(
                    |e| {
                        woke = true;
                        hinted |= e.id == HINT_EVENT;
                    },
                    slice,
                ) {
                    Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                    Err(e) => return Err(ipc_err("wait on the wake-up event", e)),
                }
            }
            if let Some(x) = poll(self)? {
                if let Some(at) = hinted_at {
                    self.hint_spin.blocked(at.elapsed(), self.config.spin);
                }
                return Ok(x);
            }
            if hinted && self.hint_spin.enabled {
                if let Some(x) = self.spin_on(&mut poll)? {
                    return Ok(x);
                }
                self.hint_spin.blocked(self.config.spin, self.config.spin);
            } else if hinted {
                hinted_at = Some(Instant::now());
            }
            if !woke {
                let peer = self.check_peer()?;
                if !matches!(peer, Peer::Present) {
                    // A last message (a stop) may have been sent just before the exit.
                    if let Some(x) = poll(self)? {
                        return Ok(x);
                    }
                    let side = R::SIDE.peer();
                    return Err(match peer {
                        Peer::Died => TransportError::PeerDied { peer: side },
                        Peer::ExitedEarly => TransportError::PeerExitedEarly { peer: side },
                        _ => TransportError::PeerGone { peer: side },
                    });
                }
                if expired {
                    let (peer, waited) = (R::SIDE.peer(), start.elapsed());
                    return Err(if self.peer_nodes.is_empty() {
                        TransportError::NoPeer { peer, waited }
                    } else {
                        TransportError::Timeout { peer, waited }
                    });
                }
            }
        }
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spin_policy_turns_off_after_a_vain_spin_and_probes_again() {
        let spin = Duration::from_micros(500);
        let mut p = SpinPolicy::new();
        assert!(p.enabled);
        p.blocked(Duration::from_millis(3), spin); // spun in vain
        assert!(!p.enabled);
        // Slow peers keep it off.
        for _ in 0..1000 {
            p.blocked(Duration::from_millis(2), spin);
        }
        assert!(!p.enabled);
        // A run of quick sleeping waits (interrupted once) brings it back.
        for _ in 0..SpinPolicy::PROBE_AFTER - 1 {
            p.blocked(Duration::from_micros(30), spin);
        }
        p.blocked(Duration::from_millis(2), spin);
        assert!(!p.enabled);
        for _ in 0..SpinPolicy::PROBE_AFTER {
            p.blocked(Duration::from_micros(30), spin);
        }
        assert!(p.enabled);
    }
}
