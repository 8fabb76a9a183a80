//! The one interface between the supervision loop and a group's host: what differs between
//! a group run by processes here and one run by a join over Zenoh (a ROS 2 group would be a
//! third). The decisions stay the group's [`GroupCore`](super::core::GroupCore); a host only
//! says what happened to the group (events in) and performs what the core decides (actions
//! out) by its own means. Each group's host is chosen once, when the group is set up
//! ([`host_of`]), and the loop dispatches through it instead of asking where the group runs.

use anyhow::Result;
use fleet_protocol::results::RemoteResult;
use fleet_protocol::scenario::{ControllerProgram, Host};

use super::core::GroupCore;
use super::errors::SwapError;
use super::join_host::RemoteJoin;
use super::local_host::LocalProcesses;
use super::remote_link::RemoteLink;
use super::{Purpose, Supervisor};

/// The link to the remote groups' joins, when the run has one (the loop lends it to a host
/// for one call).
pub(super) type Link<'l> = Option<&'l mut (dyn RemoteLink + 'static)>;

/// What the loop needs of the host of a group: the few operations whose means differ
/// between hosts. Hosts keep no state of their own here: a group's processes, standbys and
/// results are its [`GroupSup`](super::group::GroupSup)'s, so a host is told the supervisor
/// and the group's index.
pub(super) trait GroupHost {
    /// The group's results beside the sim's (`summary.json`'s `remote` for a join's group).
    fn new_result(&self) -> Option<RemoteResult>;

    /// Starts group `g`'s first controller under `epoch` (its launch already in
    /// `launches`), or leaves it to the host's own side (a join starts its own once it
    /// connects).
    fn start_first(&self, sup: &mut Supervisor, g: usize, epoch: u32) -> Result<()>;

    /// One poll of group `g`: what its host saw goes into the core as events, and the
    /// actions that come out are performed. An error ends the run (why).
    fn watch(&self, sup: &mut Supervisor, g: usize, link: Link) -> Result<(), String>;

    /// Brings in a swap's standby of the group under `epoch` (its launch in `launches`),
    /// the sim asked to switch to it from `not_before_tick` (`named`: the program the swap
    /// names, `None` to keep the one in charge). The epoch is taken whether or not it
    /// starts; a `fleet swap` that asked is answered if it cannot.
    fn bring_in_swap(
        &self,
        sup: &mut Supervisor,
        link: Link,
        epoch: u32,
        purpose: Purpose,
        named: Option<ControllerProgram>,
        not_before_tick: u64,
    ) -> Result<(), SwapError>;

    /// Whether the group, by `core`'s account, is down and waits for its host to restart
    /// it (beside a restart the core has scheduled itself): a run that ends then did not
    /// complete under control.
    fn waits_for_restart(&self, core: &GroupCore) -> bool;
}

/// The host of a group that runs on `host` (the scenario's word): chosen once, when the
/// group is set up.
pub(super) fn host_of(host: Host) -> &'static dyn GroupHost {
    match host {
        Host::Local => &LocalProcesses,
        Host::Remote => &RemoteJoin,
    }
}
