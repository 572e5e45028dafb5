//! Opening an end: the run-id-in-use check, the node, the eight services with the same
//! settings on both ends (so either may create them, in any order) and the side's ports.
//! Settings: one publisher, one subscriber and two nodes per service, `history_size(0)`, a
//! subscriber buffer of 2 (the exchange is lock-step: at most a step and a stop in flight);
//! see the [module docs](super) for why stops travel on fixed-size services of their own.

use std::fmt::Debug;
use std::marker::PhantomData;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::Builder as PubSubBuilder;
use iceoryx2::service::port_factory::{event, publish_subscribe};

use super::errors::{event_failure, port_failure, pub_sub_failure, OpenError, OpenFailure};
use super::liveness::live_ends;
use super::names::{node_name, service_name};
use super::waiting::SpinPolicy;
use super::{termination_requested, Ipc, IpcConfig, IpcRole, MAX_LOANED_SAMPLES, SLICE_ALLOCATION};
use crate::messages::StepHeader;
use crate::transport::RunId;

impl<R: IpcRole> Ipc<R> {
    /// Opens this side's end of run `run_id`: creates a node and every service and port of
    /// the side (see the module docs). Does not wait for the peer.
    ///
    /// A run id whose side is played by a live process already, or whose two sides are
    /// both taken, gives [`OpenError::RunIdInUse`] naming the processes; that run goes on
    /// undisturbed.
    pub fn open(run_id: &RunId, config: &IpcConfig) -> Result<Self, OpenError> {
        // iceoryx2 installs its signal handler on first use: do it before the node exists,
        // so that SIGINT from here on sets the flag instead of killing the process while it
        // writes its node's files or later mid-exchange; then our flag in front of it,
        // which iceoryx2's set-up of the node's shared memory cannot clear.
        let _ = termination_requested();
        crate::interrupt::install();
        let in_use = |holders| OpenError::RunIdInUse {
            run_id: run_id.to_string(),
            side: R::SIDE,
            holders,
        };
        let holders = live_ends(&Config::default(), run_id);
        if holders.iter().any(|&(side, _)| side == R::SIDE) {
            return Err(in_use(holders));
        }
        match Self::create(run_id, config) {
            Ok(end) => Ok(end),
            Err(OpenFailure::Other(e)) => Err(e),
            // Our node is gone again by now: what is listed is the other run.
            Err(OpenFailure::Taken) => Err(in_use(live_ends(&Config::default(), run_id))),
        }
    }

    /// [`Ipc::open`] past its check for a live run of the same id.
    fn create(run_id: &RunId, config: &IpcConfig) -> Result<Self, OpenFailure> {
        let name = node_name(run_id, R::SIDE);
        let node_name = NodeName::new(&name)
            .map_err(|e| OpenError::Node(format!("invalid node name {name:?}: {e:?}")))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&Config::default())
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(|e| OpenError::Node(format!("{e:?}")))?;

        let hs_out_svc = fixed_service::<R::HandshakeOut>(&node, run_id, R::HANDSHAKE_OUT)?;
        let hs_in_svc = fixed_service::<R::HandshakeIn>(&node, run_id, R::HANDSHAKE_IN)?;
        let data_out_svc = slice_service::<R::Out>(&node, run_id, R::DATA_OUT)?;
        let data_in_svc = slice_service::<R::In>(&node, run_id, R::DATA_IN)?;
        let stop_out_svc = fixed_service::<StepHeader>(&node, run_id, R::STOP_OUT)?;
        let stop_in_svc = fixed_service::<StepHeader>(&node, run_id, R::STOP_IN)?;
        let wake_out_svc = event_service(&node, run_id, R::WAKE_OUT)?;
        let wake_in_svc = event_service(&node, run_id, R::WAKE_IN)?;

        let hs_pub = fixed_publisher(&hs_out_svc, R::HANDSHAKE_OUT)?;
        let hs_sub = subscriber(&hs_in_svc, R::HANDSHAKE_IN)?;
        let data_pub = data_out_svc
            .publisher_builder()
            .initial_max_slice_len(config.initial_max_slice_len.max(1))
            .allocation_strategy(SLICE_ALLOCATION)
            .max_loaned_samples(MAX_LOANED_SAMPLES)
            .create()
            .map_err(port_failure(R::DATA_OUT))?;
        let data_sub = subscriber(&data_in_svc, R::DATA_IN)?;
        let stop_pub = fixed_publisher(&stop_out_svc, R::STOP_OUT)?;
        let stop_sub = subscriber(&stop_in_svc, R::STOP_IN)?;
        let notifier = wake_out_svc
            .notifier_builder()
            .create()
            .map_err(port_failure(R::WAKE_OUT))?;
        let listener = wake_in_svc
            .listener_builder()
            .create()
            .map_err(port_failure(R::WAKE_IN))?;

        Ok(Ipc {
            hs_pub,
            hs_sub,
            data_pub,
            data_sub,
            stop_pub,
            stop_sub,
            notifier,
            listener,
            hs_out_svc,
            data_out_svc,
            data_in_svc,
            stop_out_svc,
            wake_out_svc,
            _hs_in_svc: hs_in_svc,
            _stop_in_svc: stop_in_svc,
            _wake_in_svc: wake_in_svc,
            peer_nodes: Vec::new(),
            spin: SpinPolicy::new(),
            hint_spin: SpinPolicy::new(),
            peer_process: None,
            peer_seen: false,
            config: config.clone(),
            run_id: run_id.clone(),
            node,
            _role: PhantomData,
        })
    }
}
/// Opens (or creates) a fixed-size publish–subscribe service.
fn fixed_service<T: Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    run_id: &RunId,
    suffix: &str,
) -> Result<publish_subscribe::PortFactory<ipc::Service, T, ()>, OpenFailure> {
    let (name, sn) = service_name(run_id, suffix)?;
    one_to_one(node.service_builder(&sn).publish_subscribe::<T>())
        .open_or_create()
        .map_err(|e| pub_sub_failure(&name, e))
}

/// Opens (or creates) a slice publish–subscribe service with a [`StepHeader`].
fn slice_service<T: Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    run_id: &RunId,
    suffix: &str,
) -> Result<publish_subscribe::PortFactory<ipc::Service, [T], StepHeader>, OpenFailure> {
    let (name, sn) = service_name(run_id, suffix)?;
    let builder = node.service_builder(&sn).publish_subscribe::<[T]>();
    one_to_one(builder.user_header::<StepHeader>())
        .open_or_create()
        .map_err(|e| pub_sub_failure(&name, e))
}

/// The settings both ends give every publish–subscribe service, so that either end may
/// create it: one publisher, one subscriber, two nodes, no history, a buffer of 2 (a step
/// and a stop) and one sample borrowed at a time.
fn one_to_one<P: IceoryxSend + Debug + ?Sized, H: Debug + ZeroCopySend>(
    builder: PubSubBuilder<P, H, ipc::Service>,
) -> PubSubBuilder<P, H, ipc::Service> {
    builder
        .max_publishers(1)
        .max_subscribers(1)
        .max_nodes(2)
        .history_size(0)
        .subscriber_max_buffer_size(2)
        .subscriber_max_borrowed_samples(1)
}

/// Opens (or creates) an event service: one notifier, one listener, two nodes.
fn event_service(
    node: &Node<ipc::Service>,
    run_id: &RunId,
    suffix: &str,
) -> Result<event::PortFactory<ipc::Service>, OpenFailure> {
    let (name, sn) = service_name(run_id, suffix)?;
    node.service_builder(&sn)
        .event()
        .max_notifiers(1)
        .max_listeners(1)
        .max_nodes(2)
        .open_or_create()
        .map_err(|e| event_failure(&name, e))
}

/// This end's publisher on fixed-size service `svc` (`name`: its suffix, for the error).
fn fixed_publisher<T: Debug + ZeroCopySend>(
    svc: &publish_subscribe::PortFactory<ipc::Service, T, ()>,
    name: &'static str,
) -> Result<Publisher<ipc::Service, T, ()>, OpenFailure> {
    svc.publisher_builder()
        .max_loaned_samples(MAX_LOANED_SAMPLES)
        .create()
        .map_err(port_failure(name))
}

/// This end's subscriber on service `svc` (`name`: its suffix, for the error).
fn subscriber<P: IceoryxSend + Debug + ?Sized, H: Debug + ZeroCopySend>(
    svc: &publish_subscribe::PortFactory<ipc::Service, P, H>,
    name: &'static str,
) -> Result<Subscriber<ipc::Service, P, H>, OpenFailure> {
    svc.subscriber_builder()
        .create()
        .map_err(port_failure(name))
}
