//! What can go wrong while opening an end ([`OpenError`]), and how iceoryx2's errors are
//! mapped onto it and onto [`TransportError::Ipc`].
//!
//! iceoryx2 refusing a third node on a service, or a second port of a kind, means that
//! another live run holds the run id; [`OpenFailure::Taken`] carries that out of
//! [`Ipc::create`](super::Ipc) so that [`Ipc::open`](super::Ipc::open) can name the run's
//! live ends in [`OpenError::RunIdInUse`], with what to do about it.

use std::fmt::Debug;

use iceoryx2::port::listener::ListenerCreateError;
use iceoryx2::port::notifier::NotifierCreateError;
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;

use crate::transport::{Side, TransportError};

/// Why an [`Ipc`](super::Ipc) end could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The iceoryx2 node could not be created.
    #[error("cannot create the iceoryx2 node: {0}")]
    Node(String),
    /// A service name derived from the run id was refused by iceoryx2.
    #[error("invalid service name {name:?}: {detail}")]
    ServiceName {
        /// The name.
        name: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// A service could not be opened or created, e.g. because the peer was built with
    /// different message types.
    #[error("cannot open or create service {name:?}: {detail}")]
    Service {
        /// The service's name.
        name: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// A port (publisher, subscriber, notifier, listener) could not be created.
    #[error("cannot create a {port} on {name:?}: {detail}")]
    Port {
        /// Which kind of port.
        port: &'static str,
        /// The service's name.
        name: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// Another live process plays this side of the run, or both sides are taken: the run
    /// id belongs to a run in progress. Found before anything is opened (a live node of
    /// this side's name), or from iceoryx2 refusing a third node or a second port of a
    /// kind (`ExceedsMaxNumberOfNodes`, `ExceedsMaxSupportedPublishers`, …).
    #[error("{}", run_id_in_use(.run_id, .side, .holders))]
    RunIdInUse {
        /// The run id asked for.
        run_id: String,
        /// The side this process was to play.
        side: Side,
        /// The live ends of the run found, with their process ids (empty if they ended
        /// before they could be listed).
        holders: Vec<(Side, i32)>,
    },
}

impl OpenError {
    /// Whether this is [`OpenError::RunIdInUse`].
    pub fn is_run_id_in_use(&self) -> bool {
        matches!(self, OpenError::RunIdInUse { .. })
    }
}

fn run_id_in_use(run_id: &str, side: &Side, holders: &[(Side, i32)]) -> String {
    let who = match side {
        Side::Service => "an LBM service",
        Side::Adapter => "a DEM adapter",
    };
    if holders.is_empty() {
        return format!(
            "run id {run_id:?} is in use by another run ({who} cannot join it): pick another \
             `--run-id` (on both sides), or wait for that run to end"
        );
    }
    let list = holders
        .iter()
        .map(|(s, pid)| format!("{s}, process {pid}"))
        .collect::<Vec<_>>()
        .join("; ");
    let pids = holders
        .iter()
        .map(|(_, pid)| pid.to_string())
        .collect::<Vec<_>>()
        .join(" ");
    format!(
        "run id {run_id:?} is in use by a live run ({list}), so {who} cannot join it: pick \
         another `--run-id` (on both sides), or wait for that run to end, or end it (`kill \
         {pids}`)"
    )
}

fn service_err(name: &str, e: impl Debug) -> OpenError {
    OpenError::Service {
        name: name.to_string(),
        detail: format!("{e:?}"),
    }
}

/// What an [`Ipc::open`](super::Ipc::open) step failed on: a run already taken, or anything else.
pub(super) enum OpenFailure {
    /// iceoryx2 refused a third node on a service, or a second port of a kind: another
    /// live run holds the run id.
    Taken,
    /// Any other failure.
    Other(OpenError),
}

impl From<OpenError> for OpenFailure {
    fn from(e: OpenError) -> Self {
        OpenFailure::Other(e)
    }
}

pub(super) fn pub_sub_failure(name: &str, e: PublishSubscribeOpenOrCreateError) -> OpenFailure {
    use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError as E;
    match e {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            E::ExceedsMaxNumberOfNodes,
        ) => OpenFailure::Taken,
        e => OpenFailure::Other(service_err(name, e)),
    }
}

pub(super) fn event_failure(name: &str, e: EventOpenOrCreateError) -> OpenFailure {
    use iceoryx2::service::builder::event::EventOpenError as E;
    match e {
        EventOpenOrCreateError::EventOpenError(E::ExceedsMaxNumberOfNodes) => OpenFailure::Taken,
        e => OpenFailure::Other(service_err(name, e)),
    }
}

/// An iceoryx2 error from creating a port: which kind of port it is, and whether the port
/// was refused because the service has its one port of that kind already.
pub(super) trait PortCreateError: Debug {
    /// The kind of port, as [`OpenError::Port`] names it.
    const PORT: &'static str;
    /// Whether the service's one port of this kind exists already.
    fn exceeds_max(&self) -> bool;
}

impl PortCreateError for PublisherCreateError {
    const PORT: &'static str = "publisher";
    fn exceeds_max(&self) -> bool {
        matches!(self, Self::ExceedsMaxSupportedPublishers)
    }
}

impl PortCreateError for SubscriberCreateError {
    const PORT: &'static str = "subscriber";
    fn exceeds_max(&self) -> bool {
        matches!(self, Self::ExceedsMaxSupportedSubscribers)
    }
}

impl PortCreateError for NotifierCreateError {
    const PORT: &'static str = "notifier";
    fn exceeds_max(&self) -> bool {
        matches!(self, Self::ExceedsMaxSupportedNotifiers)
    }
}

impl PortCreateError for ListenerCreateError {
    const PORT: &'static str = "listener";
    fn exceeds_max(&self) -> bool {
        matches!(self, Self::ExceedsMaxSupportedListeners)
    }
}

/// Maps the failure to create a port on service `name` (the suffix, as the [`IpcRole`]
/// constants give it): [`OpenFailure::Taken`] when the service has its one port of that
/// kind already (another live run holds the run id), else [`OpenError::Port`].
///
/// [`IpcRole`]: super::IpcRole
pub(super) fn port_failure<E: PortCreateError>(
    name: &'static str,
) -> impl FnOnce(E) -> OpenFailure {
    move |e| {
        if e.exceeds_max() {
            OpenFailure::Taken
        } else {
            OpenFailure::Other(OpenError::Port {
                port: E::PORT,
                name: name.to_string(),
                detail: format!("{e:?}"),
            })
        }
    }
}

pub(super) fn ipc_err(operation: &'static str, e: impl Debug) -> TransportError {
    TransportError::Ipc {
        operation,
        detail: format!("{e:?}"),
    }
}
