//! What a run leaves in `/tmp/iceoryx2` and how it is removed (the [module docs](super)'
//! *Cleanup*): listing a run's leftover services and nodes, including node directories
//! iceoryx2 does not list; completing a dead node's half-written files so that iceoryx2's
//! own cleanup sees them; and, when an end closes, removing what the run's dead nodes left
//! that iceoryx2 does not remove by itself (unlisted node directories and their monitor
//! tokens). iceoryx2's file layout read here is that of iceoryx2-cal 0.10.

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::node::{DeadNodeView, NodeState, NodeView};
use iceoryx2::prelude::*;

use super::errors::ipc_err;
use super::liveness::process_running;
use super::names::{node_names, service_names};
use crate::transport::{RunId, TransportError};

/// Removes what the ended processes of run `run_id` left, as an end does when it closes
/// (`remove_stale_nodes`), for a process that ended after this one closed its end: a
/// spawned peer killed once the service's end was closed (it hung) leaves its node, its
/// ports' segments and, as their last owner, the run's services, which nobody else would
/// remove. Best effort, like every cleanup here.
pub fn remove_ended_ends(run_id: &RunId) {
    remove_stale_nodes(&Config::default(), run_id, None, &[]);
}

/// Lists the services of `run_id` that still exist, by name: empty once both ends are
/// closed or their dead nodes cleaned. Used to check that a run left nothing behind.
pub fn leftover_services(run_id: &RunId) -> Result<Vec<String>, TransportError> {
    let config = Config::default();
    let mut left = Vec::new();
    for name in service_names(run_id) {
        let sn = ServiceName::new(&name).map_err(|e| ipc_err("form a service name", e))?;
        let pattern = if name.contains("/wake-") {
            MessagingPattern::Event
        } else {
            MessagingPattern::PublishSubscribe
        };
        if ipc::Service::does_exist(&sn, &config, pattern)
            .map_err(|e| ipc_err("look up a service", e))?
        {
            left.push(name);
        }
    }
    Ok(left)
}

/// How a node entry found by [`leftover_nodes`] stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeEntryState {
    /// iceoryx2 lists the node and its process holds it.
    Alive,
    /// iceoryx2 lists the node as dead: its process ended without removing it and nobody has
    /// removed its resources yet.
    Dead,
    /// A node directory that iceoryx2 does not list, since it has no (complete) monitor
    /// token: its process was killed while creating the node, or a cleanup removed the token
    /// but not the directory. iceoryx2 never removes such a directory itself.
    Unlisted,
}

/// A node entry of a run, as found by [`leftover_nodes`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeEntry {
    /// The node's name (see [`node_name`](super::node_name)).
    pub name: String,
    /// The iceoryx2 node id, also the name of the node's directory.
    pub id: u128,
    /// The process that created the node, as its details say.
    pub pid: Option<i32>,
    /// How it stands.
    pub state: NodeEntryState,
}

/// Lists the iceoryx2 nodes of `run_id` that still exist, alive or dead, found by their
/// names ([`node_name`](super::node_name)): those [`Node::list`] reports, and node directories it does not
/// report (left by a process killed while creating its node). Empty once both ends have
/// exited and every dead one was cleaned. Used to check that a run left nothing behind.
///
/// A dead node whose details file is already gone (a cleanup that stopped half-way) can no
/// longer be told apart by name and is not listed.
pub fn leftover_nodes(run_id: &RunId) -> Result<Vec<NodeEntry>, TransportError> {
    let config = Config::default();
    let names = node_names(run_id);
    let ours = |name: &str| names.iter().any(|n| n == name);
    let mut left = Vec::new();
    let mut listed = Vec::new();
    Node::<ipc::Service>::list(&config, |state| {
        let id = state.node_id().value();
        listed.push(id);
        let (details, state) = match &state {
            NodeState::Alive(v) => (v.details(), NodeEntryState::Alive),
            NodeState::Dead(v) => (v.details(), NodeEntryState::Dead),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {
                return CallbackProgression::Continue
            }
        };
        if let Some(d) = details.as_ref().filter(|d| ours(d.name().as_str())) {
            left.push(NodeEntry {
                name: d.name().as_str().to_string(),
                id,
                pid: Some(d.process_id().value()),
                state,
            });
        }
        CallbackProgression::Continue
    })
    .map_err(|e| ipc_err("list the nodes", e))?;
    for dir in node_dirs(&config) {
        if listed.contains(&dir.id) {
            continue;
        }
        if let Some(name) = dir.name.filter(|n| ours(n)) {
            left.push(NodeEntry {
                name,
                id: dir.id,
                pid: dir.pid,
                state: NodeEntryState::Unlisted,
            });
        }
    }
    Ok(left)
}

/// Whether anything of node `id` (a [`NodeEntry::id`]) is left on this machine: its
/// directory or its monitor token files. Unlike [`leftover_nodes`] this also sees a dead node
/// whose details are already gone.
pub fn node_entry_exists(id: u128) -> bool {
    let config = Config::default();
    node_root(&config).join(id.to_string()).exists() || !token_files(&config, id).is_empty()
}

/// The monitor token files of node `id`, beside the node directories:
/// `<prefix><id><monitor suffix>`, and the same with `_owner_lock` or `_context` appended.
fn token_files(config: &Config, id: u128) -> Vec<std::path::PathBuf> {
    let token = format!(
        "{}{id}{}",
        config.global.prefix.as_str(),
        config.global.node.monitor_suffix.as_str()
    );
    node_root_entries(config)
        .filter(|e| {
            e.file_name().to_str().is_some_and(|n| {
                n.strip_prefix(&token)
                    .is_some_and(|rest| matches!(rest, "" | "_owner_lock" | "_context"))
            })
        })
        .map(|e| e.path())
        .collect()
}

/// A directory under iceoryx2's node directory (`/tmp/iceoryx2/nodes/<node id>/` by
/// default), read from the file system: iceoryx2 keeps a node's details file and its
/// service and port tags there, and its monitor token beside it.
#[derive(Debug)]
struct NodeDir {
    id: u128,
    path: std::path::PathBuf,
    /// Name and process from the details file; `None` when that is missing, empty or
    /// incomplete (its process was killed before or while writing it).
    name: Option<String>,
    pid: Option<i32>,
}

/// The top-level keys of a node's details file (TOML written by iceoryx2).
#[derive(serde::Deserialize)]
struct DetailsFile {
    process: i32,
    name: String,
}

fn node_root(config: &Config) -> std::path::PathBuf {
    std::path::PathBuf::from(config.global.node_dir().as_str())
}

/// The entries of iceoryx2's node directory; none if it cannot be read (no node was ever
/// created on this machine).
fn node_root_entries(config: &Config) -> impl Iterator<Item = std::fs::DirEntry> {
    std::fs::read_dir(node_root(config))
        .into_iter()
        .flatten()
        .flatten()
}

/// Every node directory, whatever state it is in.
fn node_dirs(config: &Config) -> Vec<NodeDir> {
    let details = format!(
        "{}node{}",
        config.global.prefix.as_str(),
        config.global.node.static_config_suffix.as_str()
    );
    node_root_entries(config)
        .filter_map(|e| {
            let id: u128 = e.file_name().to_str()?.parse().ok()?;
            if !e.file_type().ok()?.is_dir() {
                return None;
            }
            let path = e.path();
            let parsed = std::fs::read_to_string(path.join(&details))
                .ok()
                .and_then(|text| toml::from_str::<DetailsFile>(&text).ok());
            Some(NodeDir {
                id,
                path,
                name: parsed.as_ref().map(|d| d.name.clone()),
                pid: parsed.map(|d| d.process),
            })
        })
        .collect()
}

/// The mode iceoryx2 gives each file of a node's directory (details, service tags, port
/// tags) while it writes and syncs it, before making it read-only; its listings skip such a
/// file as "still being created" (`static_storage::file` in iceoryx2-cal 0.10).
const HALF_WRITTEN_MODE: u32 = 0o600;

/// Makes the files that a dead node's process left half-written (it was killed while
/// writing them, typically while opening its end) read-only like finished ones, so that
/// iceoryx2's cleanup sees them. Otherwise it skips them, so it neither removes them nor
/// what a port tag stands for, and then fails to remove the node's directory, every time.
/// Returns how many there were.
fn complete_half_written(dir: &std::path::Path) -> usize {
    use std::os::unix::fs::PermissionsExt;
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    entries
        .flatten()
        .filter(|e| {
            e.metadata()
                .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o777 == HALF_WRITTEN_MODE)
                && std::fs::set_permissions(e.path(), std::fs::Permissions::from_mode(0o400))
                    .is_ok()
        })
        .count()
}

/// Removes a dead node's resources with iceoryx2's cleanup, after completing what its
/// process left half-written. Best effort: another process may be cleaning it already.
pub(super) fn remove_dead_node(config: &Config, node: DeadNodeView<ipc::Service>) {
    // The process is gone (its monitor lock is released), so nothing writes there any more.
    complete_half_written(&node_root(config).join(node.id().value().to_string()));
    // Fails when another process cleans it or has done so, or for reasons beyond repair
    // here (permissions, another iceoryx2 version); the next cleanup tries again.
    let _ = node.try_remove_stale_resources();
}

/// Removes what is left of the other nodes of run `run_id` once their processes are gone,
/// including what iceoryx2 does not remove by itself:
///
/// * dead nodes it lists that are named for the run, are one of `peers`, or have no details
///   left (a cleanup that stopped half-way removed them): [`remove_dead_node`];
/// * node directories it does not list ([`NodeEntryState::Unlisted`]) whose details name
///   the run and whose process has ended: the directory and any monitor token files.
///
/// `own` (this end's node, if it has one) and nodes of processes still running are never
/// touched; neither is a directory without readable details, since it cannot be told apart.
pub(super) fn remove_stale_nodes(
    config: &Config,
    run_id: &RunId,
    own: Option<&UniqueNodeId>,
    peers: &[UniqueNodeId],
) {
    let names = node_names(run_id);
    let ours = |name: &str| names.iter().any(|n| n == name);
    let mut dead = Vec::new();
    let mut listed = Vec::new();
    let _ = Node::<ipc::Service>::list(config, |state| {
        listed.push(state.node_id().value());
        if let NodeState::Dead(v) = state {
            let named_ours = v.details().as_ref().is_none_or(|d| ours(d.name().as_str()));
            if named_ours || peers.contains(v.id()) {
                dead.push(v);
            }
        }
        CallbackProgression::Continue
    });
    for v in dead {
        remove_dead_node(config, v);
    }
    let own_pid = std::process::id() as i32;
    for dir in node_dirs(config) {
        if listed.contains(&dir.id) || own.is_some_and(|o| dir.id == o.value()) {
            continue;
        }
        let (Some(name), Some(pid)) = (&dir.name, dir.pid) else {
            continue;
        };
        if !ours(name) || pid == own_pid || process_running(pid) {
            continue;
        }
        let _ = std::fs::remove_dir_all(&dir.path);
        // A token whose creation was cut short, which iceoryx2 does not list either.
        for f in token_files(config, dir.id) {
            let _ = std::fs::remove_file(f);
        }
    }
}
