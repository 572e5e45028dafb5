//! The names of a run's iceoryx2 services and nodes, all derived from its [`RunId`]: the
//! services `chimney/{run_id}/{suffix}` (one suffix per service of the table in the
//! [module docs](super)), each side's role in them ([`IpcRole`]), and the nodes
//! `chimney/{run_id}/service` and `chimney/{run_id}/adapter`. Both ends and the cleanup
//! derive every name here, so that they agree on what belongs to a run.

use iceoryx2::prelude::*;

use super::errors::OpenError;
use crate::transport::{AdapterRole, Role, RunId, ServiceRole, Side};

/// Service names of one side, and the payload types' bounds iceoryx2 needs. Implemented
/// for [`ServiceRole`] and [`AdapterRole`] only.
pub trait IpcRole:
    Role<HandshakeOut: ZeroCopySend, HandshakeIn: ZeroCopySend, Out: ZeroCopySend, In: ZeroCopySend>
{
    /// Service carrying the handshake message this end sends.
    const HANDSHAKE_OUT: &'static str;
    /// Service carrying the handshake message this end receives.
    const HANDSHAKE_IN: &'static str;
    /// Service carrying the step messages this end sends.
    const DATA_OUT: &'static str;
    /// Service carrying the step messages this end receives.
    const DATA_IN: &'static str;
    /// Service carrying the stop this end sends.
    const STOP_OUT: &'static str;
    /// Service carrying the stop this end receives.
    const STOP_IN: &'static str;
    /// Event this end notifies.
    const WAKE_OUT: &'static str;
    /// Event this end listens on.
    const WAKE_IN: &'static str;
}

impl IpcRole for ServiceRole {
    const HANDSHAKE_OUT: &'static str = "reply";
    const HANDSHAKE_IN: &'static str = "hello";
    const DATA_OUT: &'static str = "forces";
    const DATA_IN: &'static str = "particles";
    const STOP_OUT: &'static str = "stop-from-service";
    const STOP_IN: &'static str = "stop-from-adapter";
    const WAKE_OUT: &'static str = "wake-adapter";
    const WAKE_IN: &'static str = "wake-service";
}

impl IpcRole for AdapterRole {
    const HANDSHAKE_OUT: &'static str = "hello";
    const HANDSHAKE_IN: &'static str = "reply";
    const DATA_OUT: &'static str = "particles";
    const DATA_IN: &'static str = "forces";
    const STOP_OUT: &'static str = "stop-from-adapter";
    const STOP_IN: &'static str = "stop-from-service";
    const WAKE_OUT: &'static str = "wake-service";
    const WAKE_IN: &'static str = "wake-adapter";
}

/// The names of every service of a run, for diagnostics and the stale-resource check.
pub fn service_names(run_id: &RunId) -> [String; 8] {
    [
        "hello",
        "reply",
        "particles",
        "forces",
        "stop-from-adapter",
        "stop-from-service",
        "wake-service",
        "wake-adapter",
    ]
    .map(|s| format!("chimney/{run_id}/{s}"))
}

/// The iceoryx2 node name of `side`'s end of run `run_id`: `chimney/{run_id}/service` or
/// `chimney/{run_id}/adapter`. It is written into the node's details, so a node (alive,
/// dead, or a bare directory left by a process killed while creating it) can be told to
/// belong to the run.
pub fn node_name(run_id: &RunId, side: Side) -> String {
    let side = match side {
        Side::Service => "service",
        Side::Adapter => "adapter",
    };
    format!("chimney/{run_id}/{side}")
}

pub(super) fn node_names(run_id: &RunId) -> [String; 2] {
    [Side::Service, Side::Adapter].map(|side| node_name(run_id, side))
}

pub(super) fn service_name(
    run_id: &RunId,
    suffix: &str,
) -> Result<(String, ServiceName), OpenError> {
    let name = format!("chimney/{run_id}/{suffix}");
    let sn = ServiceName::new(&name).map_err(|e| OpenError::ServiceName {
        name: name.clone(),
        detail: format!("{e:?}"),
    })?;
    Ok((name, sn))
}
