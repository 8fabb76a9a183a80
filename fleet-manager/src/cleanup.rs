//! Removing what a run leaves in iceoryx2's files: first through iceoryx2 (dead nodes' stale
//! resources, the domain's global segment), then a sweep of the files and sockets that still
//! carry the domain's prefix (folders only where iceoryx2 makes them: empty node folders).
//! Only ever called for a domain none of whose processes is alive.

use std::fs;
use std::path::Path;
use std::sync::mpsc;
use std::time::Duration;

use fleet_protocol::domain::{domain_config, DomainFiles};
use fleet_protocol::services::Ipc;
use fleet_protocol::shutdown;
use iceoryx2::node::{Node, NodeState};
use iceoryx2::prelude::CallbackProgression;
use tracing::{debug, warn};

pub use fleet_protocol::domain::SHM_DIR;

/// What a cleanup removed.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Cleaned {
    /// Dead nodes whose stale resources iceoryx2 removed.
    pub dead_nodes: usize,
    /// Files and folders the sweep had to remove after that.
    pub swept: usize,
}

/// How long iceoryx2's dead-node cleanup may take before the manager goes on without it.
pub const DEAD_NODE_LIMIT: Duration = Duration::from_secs(3);

/// Removes the stale resources of the domain's dead nodes through iceoryx2; returns how many
/// nodes it cleaned, or `None` if it did not finish within `limit`.
///
/// Bounded because iceoryx2 0.10 can wait forever here: a process killed while it created a
/// shared-memory storage leaves it zero-sized, and opening one retries a zero-sized mapping
/// with no timeout (`posix_shared_memory::open_impl`, `MappingSizeIsZero`). The work runs on a
/// thread of its own; one that overruns is left behind (it sleeps 1 ms between tries and ends
/// once the file is gone, e.g. swept by [`clean_domain`]).
pub fn remove_dead_nodes(domain: &str, limit: Duration) -> Option<usize> {
    let config = domain_config(domain).ok()?;
    let (done, result) = mpsc::channel();
    let worker = shutdown::with_stop_signals_blocked(|| {
        std::thread::Builder::new()
            .name("dead-node-cleanup".into())
            .spawn(move || {
                let mut dead = Vec::new();
                let _ = Node::<Ipc>::list(&config, |state| {
                    if let NodeState::Dead(view) = state {
                        dead.push(view);
                    }
                    CallbackProgression::Continue
                });
                let removed = dead
                    .into_iter()
                    .map(|view| view.try_remove_stale_resources())
                    .filter(Result::is_ok)
                    .count();
                let _ = done.send(removed);
            })
    });
    if worker.is_err() {
        warn!(domain, "cannot start the dead-node cleanup thread");
        return None;
    }
    match result.recv_timeout(limit) {
        Ok(removed) => Some(removed),
        Err(_) => {
            warn!(
                domain,
                ?limit,
                "iceoryx2's dead-node cleanup did not finish (a storage left half-made?)"
            );
            None
        }
    }
}

/// Cleans every file of `domain`. The caller guarantees that no process of the domain is
/// alive (iceoryx2's global segment may only be removed then).
pub fn clean_domain(domain: &str) -> Cleaned {
    let mut cleaned = Cleaned::default();
    let Ok(config) = domain_config(domain) else {
        return cleaned;
    };
    cleaned.dead_nodes = remove_dead_nodes(domain, DEAD_NODE_LIMIT).unwrap_or(0);
    // SAFETY (iceoryx2's contract): no process of this domain is running.
    let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<Ipc>(&config) };

    let files = DomainFiles::of(domain);
    for folder in &files.folders {
        cleaned.swept += sweep(folder, &files);
    }
    // Node folders are named by node id alone: one that held the domain's files is the
    // domain's node's, removed once empty (another domain's, even an empty one, stays).
    for dir in files.node_folders() {
        let removed = sweep(&dir, &files);
        if removed > 0 {
            let _ = fs::remove_dir(&dir);
            cleaned.swept += removed;
        }
    }
    if cleaned.swept > 0 {
        debug!(
            domain,
            swept = cleaned.swept,
            "swept files iceoryx2 did not remove"
        );
    }
    cleaned
}

/// True while some process of `domain` is alive: iceoryx2 sees a live (or unreadable) node of
/// it, or a process's command line names it. Its files must then stay.
pub fn domain_in_use(domain: &str) -> bool {
    let Ok(config) = domain_config(domain) else {
        return false;
    };
    let mut live = 0;
    let _ = Node::<Ipc>::list(&config, |state| {
        if matches!(state, NodeState::Alive(_) | NodeState::Inaccessible(_)) {
            live += 1;
        }
        CallbackProgression::Continue
    });
    live > 0 || !crate::process_info::processes_of_domain(domain).is_empty()
}

/// Removes the files of `dir` that are the domain's; returns how many.
fn sweep(dir: &Path, files: &DomainFiles) -> usize {
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    // Only what iceoryx2 makes: files and sockets carrying the prefix, never a folder or a
    // link (`--out /dev/shm/fleet_<domain>.results` is the user's).
    entries
        .flatten()
        .map(|e| e.path())
        .filter(|path| files.holds(path))
        .filter(|path| fs::remove_file(path).is_ok())
        .count()
}

/// Files of `domain` still present (for checks and tests).
pub fn leftovers(domain: &str) -> Vec<String> {
    DomainFiles::of(domain)
        .existing()
        .iter()
        .map(|p| p.display().to_string())
        .collect()
}
