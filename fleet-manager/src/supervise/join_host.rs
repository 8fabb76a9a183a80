//! The host of a remote group (`host = "remote"`): its controllers are its join's, on
//! another host, reached through the [`RemoteLink`](super::RemoteLink); the manager's side
//! of it is `remote_link.rs`.

use anyhow::Result;
use fleet_protocol::results::RemoteResult;
use fleet_protocol::scenario::ControllerProgram;

use super::core::GroupCore;
use super::errors::SwapError;
use super::host::{GroupHost, Link};
use super::{Purpose, Supervisor};

/// A `fleet join` over Zenoh.
pub(super) struct RemoteJoin;

impl GroupHost for RemoteJoin {
    /// Its joins, lost links and hosts.
    fn new_result(&self) -> Option<RemoteResult> {
        Some(RemoteResult::default())
    }

    /// The join starts its first controller once it connects (`remote_link.rs`).
    fn start_first(&self, _: &mut Supervisor, _: usize, _: u32) -> Result<()> {
        Ok(())
    }

    /// Its standby, by the sim's word. The link's reports (joins, lost links, exits) are
    /// taken for every remote group at once, before ([`Supervisor::take_link_events`]); a
    /// hung controller is its join's to find (no command from it while states arrive; the
    /// join kills it and reports the exit): over a slow link, the sim's watchdog alone
    /// cannot tell a hung controller from a late one.
    fn watch(&self, sup: &mut Supervisor, g: usize, link: Link) -> Result<(), String> {
        match link {
            Some(link) => sup.watch_remote_standby(link, g, None),
            None => Ok(()), // a remote group never runs without the bridge (supervise())
        }
    }

    /// An order to the join, which resolves the program a swap names on its host.
    fn bring_in_swap(
        &self,
        sup: &mut Supervisor,
        link: Link,
        epoch: u32,
        purpose: Purpose,
        named: Option<ControllerProgram>,
        not_before_tick: u64,
    ) -> Result<(), SwapError> {
        sup.bring_in_remote(link, epoch, purpose, named, not_before_tick)
    }

    /// A remote group without a controller in charge waits for its join to start one.
    fn waits_for_restart(&self, core: &GroupCore) -> bool {
        core.active == 0
    }
}
