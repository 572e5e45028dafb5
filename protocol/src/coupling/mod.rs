//! The coupling exchange: who sends what, in which order, and the drivers both binaries
//! call ([`ServiceSide`] in `lbm-service`, [`AdapterSide`] in `dem-adapter`), generic over
//! the [`Transport`].
//!
//! # State machine
//!
//! ```text
//!            DEM adapter                                  LBM service
//!            -----------                                  -----------
//!  open end, wait for the service's ports          open end
//!   Hello{version, backend, count, scene_hash,    ──▶ AwaitHello
//!         particles_hash}                           checks version == PROTOCOL_VERSION,
//!                                                   count == scene's, hash == scene's,
//!                                                   particles hash == its packing's
//!  AwaitReply ◀── HandshakeReply{accepted | refused + reason}
//!     refused: both report the reason and exit (no further message)
//!
//!  for n = n0, n0+1, ...:
//!   ParticleState[n]  (header step n, time t_n) ──▶ AwaitStates(n)
//!                                                   map disks, fluid step t_n → t_n+1,
//!                                  (wake-up hint) ◀── forces_soon (no message)
//!                                                   sum forces
//!  AwaitForces(n) ◀── HydroForce[n]  (header step n, time t_n)
//!   N_sub DEM sub-steps with HydroForce[n] held
//!   constant, then ParticleState[n+1] ──▶ ...
//!
//!  checkpoint at step n (the service asks; only an adapter that announced
//!  CAN_CHECKPOINT in its Hello is asked):
//!  AwaitForces(n-1) ◀── HydroForce[n-1] with flag CHECKPOINT
//!   N_sub sub-steps, then write the DEM state        writes the fluid state after n
//!   after n steps into partial_dir(n), fsync,         steps into partial_dir(n)
//!   then ParticleState[n] ──▶ AwaitStates(n)
//!                                                   on receipt: both halves are on disk;
//!                                                   write the manifest, rename
//!                                                   partial_dir(n) → step_<n>
//!
//!  interrupt of the adapter (SIGINT/SIGTERM reached it):
//!   ParticleState[n] with flag INTERRUPT ──▶ AwaitStates(n)
//!                                                   as on its own interrupt: a checkpoint
//!                                                   (CHECKPOINT on the forces of step n,
//!                                                   answered as above), then
//!  ◀── StepHeader{STOP, reason "interrupted (SIGINT/SIGTERM)…"} instead of forces
//!
//!  stop: either side, instead of its next message, sends a StepHeader with STOP
//!  (| ERROR for a failure) and a reason, then sends nothing more. The service stops
//!  normally after receiving the last state it needs; the adapter stops only on failure
//!  (or, without ERROR, when the service does not end an interrupted run in time).
//!  Whoever receives a stop answers nothing and ends.
//! ```
//!
//! - The first state's step `n0` is chosen by the adapter (0, or a checkpoint's step);
//!   from then on every message's step is checked: states come as `n0, n0+1, …`, and
//!   forces for step `n` answer states of step `n`. A wrong step is a protocol error.
//! - A checkpoint cuts the run between two coupling steps: the fluid after `n` steps and
//!   the particles after `n` steps, i.e. exactly what a run restarted at `n` needs before
//!   it receives `ParticleState[n]` (computed by the restarted adapter from its restored
//!   state). The adapter that cannot write the state it was asked for stops with ERROR
//!   and the reason instead of sending the states; an adapter restarted from a
//!   checkpoint sends `n0 = n` as its first step. A service that requires checkpoints
//!   refuses a hello without [`Hello::CAN_CHECKPOINT`] ([`Refusal::NoCheckpoints`]).
//!   Either side may take longer than [`Timeouts::step`] for the step after a checkpoint
//!   (writing to disk): both wait up to [`Timeouts::handshake`] for that message.
//! - The hint ([`ServiceSide::forces_soon`], [`Transport::hint_message_soon`]) carries
//!   no data and changes no state: a waiting adapter wakes early and polls briefly, so
//!   its wake-up overlaps the service's last work. A program that ignores it is correct.
//! - Particle ids are array indices, fixed for the run; every step message carries exactly
//!   the announced particle count.
//! - A peer that dies (its process ends without a stop), disconnects, or sends nothing
//!   within [`Timeouts::step`] ends the exchange with a [`TransportError`] naming the side;
//!   SIGINT/SIGTERM end a blocked wait with [`TransportError::TerminationRequested`].
//!   The service then finishes the step under way (its checkpoint included) and sends a
//!   stop (see [`ServiceSide::stop`]); the adapter goes on stepping, its states flagged
//!   [`StepHeader::INTERRUPT`] ([`AdapterSide::send_states`]), until the service's stop.
//!   Either keeps receiving with [`despite_termination`].
//! - SIGINT/SIGTERM before the exchange starts: an adapter whose hello is sent still waits
//!   for the answer (up to [`Timeouts::step`]) and starts the exchange, its states flagged
//!   `INTERRUPT`; an adapter that has not found its service yet, and a service that has
//!   no hello yet, get [`TransportError::TerminationRequested`] from the handshake at once:
//!   the run is interrupted before it started (the programs report it as an interrupt,
//!   not a failure).
//!
//! # Fields and units
//!
//! All SI, per unit depth (2D).
//!
//! | message | field | unit | meaning |
//! |---|---|---|---|
//! | [`Hello`] | `protocol_version` | – | [`PROTOCOL_VERSION`] of the adapter |
//! | | `particle_count` | – | disks in the adapter's scene |
//! | | `scene_hash` | – | [`crate::messages::scene_hash`] of the scene file's bytes |
//! | | `particles_hash` | – | [`crate::messages::particles_hash`] of the disks loaded from the packing file (of no disks without one) |
//! | | `capabilities` | – | `CAN_CHECKPOINT`: writes its state when asked |
//! | | `backend` | – | the adapter's name for itself (`dem-adapter`: its contact-detection backend); the service's messages name the adapter by it |
//! | [`HandshakeReply`] | `accepted` | – | 1 accepted, 0 refused |
//! | | `protocol_version` | – | the service's version |
//! | | `reason` | – | why refused |
//! | [`StepHeader`] | `step` | – | coupling step `n` |
//! | | `time` | s | `t_n` |
//! | | `count` | – | payload elements (particles), 0 for a stop |
//! | | `flags` | – | `STOP`, `ERROR`, `CHECKPOINT` (on forces: write the state after the next step), `INTERRUPT` (on states: the adapter was interrupted) |
//! | | `reason` | – | why stopped |
//! | [`ParticleState`] | `x`, `y` | m | centre at `t_n` |
//! | | `vx`, `vy` | m/s | velocity at `t_n` |
//! | | `omega` | rad/s | angular velocity at `t_n`, counter-clockwise |
//! | | `radius` | m | disk radius (hydraulic factor applied by the LBM) |
//! | | `flags` | – | `FIXED`: held in place by the DEM |
//! | [`HydroForce`] | `fx`, `fy` | N/m | force over `[t_n, t_n+1]` |
//! | | `torque` | N·m/m | torque about the centre, counter-clockwise |
//!
//! **Forces are conserved, velocities sampled.** A force is the momentum the fluid gave the
//! disk during the step; it travels bit for bit and the DEM applies exactly it, so fluid
//! plus particle momentum is conserved to round-off. States are instantaneous samples the
//! LBM reads where it needs them; nothing is conserved in their mapping.
//!
//! # How the binaries use it
//!
//! ```no_run
//! use protocol::coupling::{Expected, Incoming, ServiceSide, Timeouts};
//! use protocol::messages::{particles_hash, scene_hash, HydroForce, ParticleState};
//! use protocol::transport::ipc::{IpcConfig, IpcService};
//! use protocol::transport::{RunId, TransportError};
//! use protocol::coupling::StepError;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let (scene_bytes, n, last_step) = (Vec::<u8>::new(), 10usize, 100u64);
//! # let packing = vec![[0.01, 0.01, 0.002]; n]; // `[x, y, r]` per disk, from the packing file
//! let run_id = RunId::fresh(); // passed to the adapter, e.g. `--run-id {run_id}`
//! let end = IpcService::open(&run_id, &IpcConfig::default())?;
//! let mut svc = ServiceSide::new(end, Timeouts::default());
//! let peer = svc.handshake(&Expected {
//!     particle_count: n,
//!     scene_hash: scene_hash(&scene_bytes),
//!     particles_hash: particles_hash(packing.iter().copied()),
//!     checkpoints: false,
//! })?;
//! eprintln!("DEM adapter connected, backend {}", peer.backend);
//! let (mut states, mut forces) = (vec![ParticleState::default(); n], vec![HydroForce::default(); n]);
//! loop {
//!     let step = match svc.recv_states(&mut states) {
//!         Ok(Incoming::Step(s)) => s,
//!         Ok(Incoming::Stopped(stop)) => return Err(stop.reason.into()), // the adapter failed
//!         Err(StepError::Transport(TransportError::TerminationRequested)) => {
//!             svc.stop(0, 0.0, false, "interrupted (SIGINT/SIGTERM)")?; // keep outputs, exit
//!             return Ok(());
//!         }
//!         Err(e) => return Err(e.into()), // names the side: died, hung, closed
//!     };
//!     if step.interrupt {
//!         // SIGINT/SIGTERM reached the adapter: the same end as our own interrupt.
//!         svc.stop(step.step, step.time, false, "interrupted (SIGINT/SIGTERM)")?;
//!         return Ok(());
//!     }
//!     if step.step == last_step {
//!         svc.stop(step.step, step.time, false, "end of run")?;
//!         return Ok(());
//!     }
//!     // ... map `states`, run the fluid step, sum `forces` ...
//!     svc.send_forces(step.step, step.time, &forces)?;
//! }
//! # }
//! ```
//!
//! The adapter mirrors it with [`AdapterSide`]: `IpcAdapter::open(&run_id, ..)`,
//! [`AdapterSide::announce`], then `send_states(n)` / `recv_forces` until
//! [`Incoming::Stopped`].

use std::time::Duration;

use crate::messages::{
    HandshakeReply, Hello, HydroForce, ParticleState, StepHeader, PROTOCOL_VERSION,
};
use crate::transport::{AdapterRole, ServiceRole, Side, Transport, TransportError};

mod handshake;
mod step;

pub use handshake::{Expected, HandshakeError, PeerInfo, Refusal, ServiceInfo, Timeouts};
use step::peer_stop;
pub use step::{despite_termination, Incoming, PeerStop, StepError, StepInfo};

/// How the service's messages call the DEM adapter once it announced `backend`.
pub fn adapter_label(backend: &str) -> String {
    format!("the DEM adapter (backend {backend:?})")
}

mod states {
    //! The two sides' state machines, named by [`super::ServiceSide`] and
    //! [`super::AdapterSide`]: public in this private module, so that the aliases can name
    //! them while nothing outside can build or inspect a state.

    use crate::transport::{AdapterRole, Role, ServiceRole};

    /// A side's state machine: its role, where it starts and where it ends.
    pub trait Phase: Copy + PartialEq {
        /// The role of the transport end the side drives.
        type Role: Role;
        /// Before the handshake.
        const START: Self;
        /// After a stop (sent or received) or a failed handshake: nothing more to exchange.
        const ENDED: Self;
    }

    /// Where the LBM service is in the exchange.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub enum ServiceState {
        /// Awaiting the adapter's hello.
        AwaitHello,
        /// Awaiting states of the given step (`None`: the first, any step).
        AwaitStates(Option<u64>),
        /// States of the step received; its forces are due.
        OweForces(u64),
        /// Over.
        Ended,
    }

    impl Phase for ServiceState {
        type Role = ServiceRole;
        const START: Self = ServiceState::AwaitHello;
        const ENDED: Self = ServiceState::Ended;
    }

    /// Where the DEM adapter is in the exchange.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub enum AdapterState {
        /// Its hello not sent yet.
        Announce,
        /// May send states of the given step (`None`: the first, any step).
        SendStates(Option<u64>),
        /// States of the step sent; awaiting its forces.
        AwaitForces(u64),
        /// Over.
        Ended,
    }

    impl Phase for AdapterState {
        type Role = AdapterRole;
        const START: Self = AdapterState::Announce;
        const ENDED: Self = AdapterState::Ended;
    }
}

use states::{AdapterState, Phase, ServiceState};

/// One side's driver of the exchange over transport end `T`, in the side's states `S`;
/// used as [`ServiceSide`] (the LBM service) or [`AdapterSide`] (the DEM adapter). What
/// both sides do alike (the stop, the timeouts, the buffer check, access to the transport)
/// is written once here, each side's turns in its own `impl`.
pub struct Driver<T: Transport<Role = S::Role>, S: Phase> {
    transport: T,
    timeouts: Timeouts,
    state: S,
    particle_count: usize,
    /// (Service side) the backend the accepted adapter announced; the adapter's stays
    /// `None`.
    backend: Option<String>,
}

/// The LBM service's driver of the exchange.
pub type ServiceSide<T> = Driver<T, ServiceState>;

/// The DEM adapter's driver of the exchange.
pub type AdapterSide<T> = Driver<T, AdapterState>;

impl<T: Transport<Role = S::Role>, S: Phase> Driver<T, S> {
    /// A driver over an opened transport end.
    pub fn new(transport: T, timeouts: Timeouts) -> Self {
        Driver {
            transport,
            timeouts,
            state: S::START,
            particle_count: 0,
            backend: None,
        }
    }

    /// A caller's buffer of `len` elements must hold the run's particle count.
    fn check_len(&self, len: usize) -> Result<(), StepError> {
        if len != self.particle_count {
            return Err(StepError::BufferLength {
                len,
                particle_count: self.particle_count,
            });
        }
        Ok(())
    }

    /// Sends a stop (`error` for a failure) with `reason` to the peer; the exchange is
    /// over. Use it at the end of the run, after a local failure, and after
    /// [`TransportError::TerminationRequested`].
    pub fn stop(
        &mut self,
        step: u64,
        time: f64,
        error: bool,
        reason: &str,
    ) -> Result<(), TransportError> {
        self.state = S::ENDED;
        self.transport
            .send_step(&StepHeader::stop(step, time, error, reason), &[])
    }

    /// Changes the timeouts, e.g. for a step known to take longer.
    pub fn set_timeouts(&mut self, timeouts: Timeouts) {
        self.timeouts = timeouts;
    }

    /// The timeouts in force.
    pub fn timeouts(&self) -> Timeouts {
        self.timeouts
    }

    /// Whether SIGINT/SIGTERM was received (see [`Transport::termination_requested`]).
    pub fn termination_requested(&self) -> bool {
        self.transport.termination_requested()
    }

    /// The transport, e.g. to inspect it in tests.
    pub fn transport(&self) -> &T {
        &self.transport
    }

    /// Gives the transport back.
    pub fn into_transport(self) -> T {
        self.transport
    }
}

impl<T: Transport<Role = ServiceRole>> ServiceSide<T> {
    /// A transport error as a [`StepError`]: once the adapter is known, a failure of the
    /// adapter names it by its backend ([`StepError::Adapter`]).
    fn step_error(&self, e: TransportError) -> StepError {
        match &self.backend {
            Some(backend) if e.peer() == Some(Side::Adapter) => StepError::Adapter {
                backend: backend.clone(),
                source: e,
            },
            _ => StepError::Transport(e),
        }
    }

    /// Waits for the adapter's hello (up to [`Timeouts::handshake`]), checks it against
    /// `expected` and [`PROTOCOL_VERSION`], and accepts or refuses it with the reason.
    pub fn handshake(&mut self, expected: &Expected) -> Result<PeerInfo, HandshakeError> {
        if self.state != ServiceState::AwaitHello {
            return Err(HandshakeError::AlreadyDone);
        }
        self.state = ServiceState::Ended;
        let hello = self.transport.recv_handshake(self.timeouts.handshake)?;
        let refusal = if hello.protocol_version != PROTOCOL_VERSION {
            Some(Refusal::Version {
                service: PROTOCOL_VERSION,
                adapter: hello.protocol_version,
            })
        } else if hello.particle_count != expected.particle_count as u64 {
            Some(Refusal::ParticleCount {
                service: expected.particle_count,
                adapter: hello.particle_count,
            })
        } else if hello.scene_hash != expected.scene_hash {
            Some(Refusal::SceneHash {
                service: expected.scene_hash,
                adapter: hello.scene_hash,
            })
        } else if hello.particles_hash != expected.particles_hash {
            Some(Refusal::Particles {
                service: expected.particles_hash,
                adapter: hello.particles_hash,
            })
        } else if expected.checkpoints && !hello.can_checkpoint() {
            Some(Refusal::NoCheckpoints)
        } else {
            None
        };
        if let Some(r) = refusal {
            self.transport
                .send_handshake(&HandshakeReply::refuse(&r.to_string()))?;
            return Err(HandshakeError::Refused(r));
        }
        self.transport.send_handshake(&HandshakeReply::accept())?;
        self.particle_count = expected.particle_count;
        self.backend = Some(hello.backend());
        self.state = ServiceState::AwaitStates(None);
        Ok(PeerInfo {
            protocol_version: hello.protocol_version,
            backend: hello.backend(),
            particle_count: expected.particle_count,
            scene_hash: hello.scene_hash,
            particles_hash: hello.particles_hash,
            can_checkpoint: hello.can_checkpoint(),
        })
    }

    /// Receives `ParticleState[n]` into `states` (length: the particle count), or the
    /// adapter's stop. Returns the header (step `n`, time `t_n`).
    pub fn recv_states(&mut self, states: &mut [ParticleState]) -> Result<Incoming, StepError> {
        let ServiceState::AwaitStates(next) = self.state else {
            return Err(StepError::NotRunning(match self.state {
                ServiceState::OweForces(_) => "forces of the last step not sent yet",
                _ => "no accepted handshake, or stopped",
            }));
        };
        self.check_len(states.len())?;
        let h = self
            .transport
            .recv_step(states, self.timeouts.step)
            .map_err(|e| self.step_error(e))?;
        if h.is_stop() {
            self.state = ServiceState::Ended;
            return Ok(Incoming::Stopped(peer_stop(Side::Adapter, &h)));
        }
        if let Some(n) = next {
            if h.step != n {
                self.state = ServiceState::Ended;
                return Err(StepError::OutOfOrder {
                    from: Side::Adapter,
                    expected: n,
                    received: h.step,
                });
            }
        }
        self.state = ServiceState::OweForces(h.step);
        Ok(Incoming::Step(StepInfo::of(&h)))
    }

    /// Tells the adapter that the forces of the step follow shortly
    /// ([`Transport::hint_message_soon`]), so that its wake-up overlaps the rest of the
    /// fluid step; nothing changes state.
    pub fn forces_soon(&mut self) -> Result<(), StepError> {
        self.transport
            .hint_message_soon()
            .map_err(|e| self.step_error(e))
    }

    /// Sends `HydroForce[n]` for the states of step `n` just received.
    pub fn send_forces(
        &mut self,
        step: u64,
        time: f64,
        forces: &[HydroForce],
    ) -> Result<(), StepError> {
        self.send_forces_with(step, time, forces, false)
    }

    /// As [`ServiceSide::send_forces`]; with `checkpoint` the adapter is asked to write
    /// its state after step `n + 1` ([`StepHeader::CHECKPOINT`]) before it sends
    /// `ParticleState[n+1]`.
    pub fn send_forces_with(
        &mut self,
        step: u64,
        time: f64,
        forces: &[HydroForce],
        checkpoint: bool,
    ) -> Result<(), StepError> {
        let ServiceState::OweForces(n) = self.state else {
            return Err(StepError::NotRunning("no states received to answer"));
        };
        if step != n {
            return Err(StepError::OutOfOrder {
                from: Side::Service,
                expected: n,
                received: step,
            });
        }
        self.check_len(forces.len())?;
        let mut header = StepHeader::step(step, time, forces.len());
        if checkpoint {
            header.flags |= StepHeader::CHECKPOINT;
        }
        self.transport
            .send_step(&header, forces)
            .map_err(|e| self.step_error(e))?;
        self.state = ServiceState::AwaitStates(Some(n + 1));
        Ok(())
    }
}

impl<T: Transport<Role = AdapterRole>> AdapterSide<T> {
    /// Waits for the service (up to [`Timeouts::handshake`]), sends `hello` and waits for
    /// the answer.
    pub fn announce(&mut self, hello: &Hello) -> Result<ServiceInfo, HandshakeError> {
        if self.state != AdapterState::Announce {
            return Err(HandshakeError::AlreadyDone);
        }
        self.state = AdapterState::Ended;
        self.transport.wait_for_peer(self.timeouts.handshake)?;
        self.transport.send_handshake(hello)?;
        // The service answers a hello at once: once it is sent, SIGINT/SIGTERM does not cut
        // the handshake short (for up to the step timeout), so that the run starts and the
        // first states carry INTERRUPT, which the service ends as its own interrupt.
        let start = std::time::Instant::now();
        let reply = loop {
            match self.transport.recv_handshake(self.timeouts.handshake) {
                Err(TransportError::TerminationRequested)
                    if start.elapsed() < self.timeouts.step =>
                {
                    std::thread::sleep(Duration::from_millis(1));
                }
                r => break r?,
            }
        };
        if !reply.is_accepted() {
            return Err(HandshakeError::RefusedByService {
                reason: reply.reason(),
            });
        }
        self.particle_count = usize::try_from(hello.particle_count).map_err(|_| {
            HandshakeError::RefusedByService {
                reason: "particle count does not fit this machine".into(),
            }
        })?;
        self.state = AdapterState::SendStates(None);
        Ok(ServiceInfo {
            protocol_version: reply.protocol_version,
        })
    }

    /// Sends `ParticleState[n]` (step `n`, time `t_n`); once SIGINT/SIGTERM reached this
    /// process ([`Transport::termination_requested`]) flagged [`StepHeader::INTERRUPT`], so
    /// that the service ends the run as an interrupt.
    pub fn send_states(
        &mut self,
        step: u64,
        time: f64,
        states: &[ParticleState],
    ) -> Result<(), StepError> {
        let AdapterState::SendStates(next) = self.state else {
            return Err(StepError::NotRunning(match self.state {
                AdapterState::AwaitForces(_) => "forces of the last step not received yet",
                _ => "no accepted handshake, or stopped",
            }));
        };
        if let Some(n) = next {
            if step != n {
                return Err(StepError::OutOfOrder {
                    from: Side::Adapter,
                    expected: n,
                    received: step,
                });
            }
        }
        self.check_len(states.len())?;
        let mut header = StepHeader::step(step, time, states.len());
        if self.transport.termination_requested() {
            header.flags |= StepHeader::INTERRUPT;
        }
        self.transport.send_step(&header, states)?;
        self.state = AdapterState::AwaitForces(step);
        Ok(())
    }

    /// Receives `HydroForce[n]` for the states just sent, or the service's stop.
    pub fn recv_forces(&mut self, forces: &mut [HydroForce]) -> Result<Incoming, StepError> {
        let AdapterState::AwaitForces(n) = self.state else {
            return Err(StepError::NotRunning("no states sent to be answered"));
        };
        self.check_len(forces.len())?;
        let h = self.transport.recv_step(forces, self.timeouts.step)?;
        if h.is_stop() {
            self.state = AdapterState::Ended;
            return Ok(Incoming::Stopped(peer_stop(Side::Service, &h)));
        }
        if h.step != n {
            self.state = AdapterState::Ended;
            return Err(StepError::OutOfOrder {
                from: Side::Service,
                expected: n,
                received: h.step,
            });
        }
        self.state = AdapterState::SendStates(Some(n + 1));
        Ok(Incoming::Step(StepInfo::of(&h)))
    }
}

#[cfg(test)]
mod tests;
