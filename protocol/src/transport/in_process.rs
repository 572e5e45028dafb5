//! A [`Transport`] between two threads of one process, over `std::sync::mpsc` channels.
//!
//! It exists to test the protocol logic ([`crate::coupling`]) without spawning processes:
//! messages are copied through the channels exactly as they would be through shared
//! memory, a dropped end shows as [`TransportError::PeerGone`], silence as
//! [`TransportError::NoPeer`] before the first message and as [`TransportError::Timeout`]
//! after it, and a [`TerminationHandle`] stands in for SIGINT.

use std::collections::VecDeque;
use std::marker::PhantomData;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::{
    check_send_count, copy_payload, AdapterRole, Role, ServiceRole, Transport, TransportError,
};
use crate::messages::StepHeader;

/// Granularity at which a blocked receive looks at the termination flag.
const TERMINATION_POLL: Duration = Duration::from_millis(5);

enum Msg<H, T> {
    Handshake(H),
    Step(Box<StepHeader>, Vec<T>),
}

type Tx<R> = Sender<Msg<<R as Role>::HandshakeOut, <R as Role>::Out>>;
type Rx<R> = Receiver<Msg<<R as Role>::HandshakeIn, <R as Role>::In>>;

/// One end of an in-process link; create both with [`pair`].
pub struct InProcess<R: Role> {
    tx: Tx<R>,
    rx: Rx<R>,
    /// Messages received while waiting for the other kind, in arrival order.
    pending_steps: VecDeque<(StepHeader, Vec<R::In>)>,
    pending_handshakes: VecDeque<R::HandshakeIn>,
    terminate: Arc<AtomicBool>,
    /// Whether anything arrived yet: silence before is [`TransportError::NoPeer`].
    heard: bool,
    _role: PhantomData<R>,
}

/// Lets a test request termination of one end, as SIGINT does for [`super::ipc`].
#[derive(Debug, Clone)]
pub struct TerminationHandle(Arc<AtomicBool>);

impl TerminationHandle {
    /// Requests termination: the end's blocked and later receives return
    /// [`TransportError::TerminationRequested`].
    pub fn request(&self) {
        self.0.store(true, Ordering::SeqCst);
    }
}

/// The two connected ends of a fresh link.
pub fn pair() -> (InProcess<ServiceRole>, InProcess<AdapterRole>) {
    let (to_adapter, from_service) = mpsc::channel();
    let (to_service, from_adapter) = mpsc::channel();
    (
        InProcess::new(to_adapter, from_adapter),
        InProcess::new(to_service, from_service),
    )
}

impl<R: Role> InProcess<R> {
    fn new(tx: Tx<R>, rx: Rx<R>) -> Self {
        InProcess {
            tx,
            rx,
            pending_steps: VecDeque::new(),
            pending_handshakes: VecDeque::new(),
            terminate: Arc::new(AtomicBool::new(false)),
            heard: false,
            _role: PhantomData,
        }
    }

    /// A handle through which a test requests termination of this end.
    pub fn termination_handle(&self) -> TerminationHandle {
        TerminationHandle(self.terminate.clone())
    }

    fn send(&self, msg: Msg<R::HandshakeOut, R::Out>) -> Result<(), TransportError> {
        self.tx.send(msg).map_err(|_| TransportError::PeerGone {
            peer: R::SIDE.peer(),
        })
    }

    /// Waits for the next message of either kind and files it. After termination was
    /// requested a message already sent is still taken, as the `ipc` end's first poll
    /// does, and only an empty channel ends the wait at once.
    fn pump(&mut self, start: Instant, timeout: Duration) -> Result<(), TransportError> {
        loop {
            let terminated = self.termination_requested();
            let left = timeout.saturating_sub(start.elapsed());
            let slice = if terminated {
                Duration::ZERO
            } else {
                left.min(TERMINATION_POLL)
            };
            match self.rx.recv_timeout(slice) {
                Ok(Msg::Handshake(h)) => {
                    self.heard = true;
                    self.pending_handshakes.push_back(h);
                    return Ok(());
                }
                Ok(Msg::Step(h, p)) => {
                    self.heard = true;
                    self.pending_steps.push_back((*h, p));
                    return Ok(());
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(TransportError::PeerGone {
                        peer: R::SIDE.peer(),
                    })
                }
            }
            if terminated {
                return Err(TransportError::TerminationRequested);
            }
            if left.is_zero() {
                let (peer, waited) = (R::SIDE.peer(), start.elapsed());
                return Err(if self.heard {
                    TransportError::Timeout { peer, waited }
                } else {
                    TransportError::NoPeer { peer, waited }
                });
            }
        }
    }
}

impl<R: Role> Transport for InProcess<R> {
    type Role = R;

    fn wait_for_peer(&mut self, _timeout: Duration) -> Result<(), TransportError> {
        // Both ends exist from `pair()` on; a channel keeps what is sent before it is read.
        Ok(())
    }

    fn send_handshake(&mut self, msg: &R::HandshakeOut) -> Result<(), TransportError> {
        self.send(Msg::Handshake(*msg))
    }

    fn recv_handshake(&mut self, timeout: Duration) -> Result<R::HandshakeIn, TransportError> {
        let start = Instant::now();
        loop {
            if let Some(h) = self.pending_handshakes.pop_front() {
                return Ok(h);
            }
            self.pump(start, timeout)?;
        }
    }

    fn send_step(&mut self, header: &StepHeader, payload: &[R::Out]) -> Result<(), TransportError> {
        check_send_count(R::SIDE, header, payload)?;
        self.send(Msg::Step(Box::new(*header), payload.to_vec()))
    }

    fn recv_step(
        &mut self,
        payload: &mut [R::In],
        timeout: Duration,
    ) -> Result<StepHeader, TransportError> {
        let start = Instant::now();
        loop {
            if let Some((h, p)) = self.pending_steps.pop_front() {
                copy_payload(R::SIDE.peer(), &h, &p, payload)?;
                return Ok(h);
            }
            self.pump(start, timeout)?;
        }
    }

    fn termination_requested(&self) -> bool {
        self.terminate.load(Ordering::SeqCst)
    }
}
