//! One controller group under supervision: its controller in charge, the standby being brought
//! in, the ones retiring, its restarts, and what the sim's status says of it.

use std::time::{Duration, Instant};

use fleet_protocol::group_set::GroupSet;
use fleet_protocol::results::RemoteResult;
use fleet_protocol::scenario::Host;
use fleet_protocol::wire::{ControlRequest, RunStatus, MAX_GROUPS};

use crate::launch::ChildProcess;

use super::core::{GroupCore, Role, Rules};
use super::host::{host_of, GroupHost};
use super::swap_server::PendingReply;

/// Why a standby is being brought in.
pub(super) enum Purpose {
    /// The scenario's `[[events]]` swap number i.
    Scripted(usize),
    /// `fleet swap`, answered when done.
    Cli(Option<PendingReply>),
    /// The active controller failed.
    Restart,
}

impl Purpose {
    /// The core's word for it (the reply is the loop's).
    pub fn role(&self) -> Role {
        match self {
            Self::Scripted(i) => Role::Scripted(*i),
            Self::Cli(_) => Role::Cli,
            Self::Restart => Role::Restart,
        }
    }
}

/// A local group's standby process (its state is the core's: [`super::core::Standby`]).
pub(super) struct Standby {
    pub epoch: u32,
    pub child: ChildProcess,
    pub purpose: Purpose,
}

/// How long a controller a swap retired may take to hand over and exit: its successor waits
/// for the handover up to 2 s (lockstep; 0.25 s in realtime), and it keeps the handover
/// published up to 2.5 s; past this it is killed (it hung while it froze its state, say) and
/// the swap's handover counts as lost.
pub const RETIRE_LIMIT: Duration = Duration::from_secs(6);

/// A controller a swap deactivated, handing over to epoch `successor` and then exiting; the
/// `fleet swap` that asked for the swap is answered once it has (whether the handover went)
/// and the successor's [`PROBATION`] is over.
pub(super) struct Retiring {
    pub epoch: u32,
    pub child: ChildProcess,
    pub successor: u32,
    pub at_tick: u64,
    pub reply: Option<PendingReply>,
    pub since: Instant,
    /// How it went, once it has exited or been killed (the answer for the `fleet swap`).
    pub outcome: Option<String>,
}

/// A remote group's standby: its join runs it beside the controller in charge, which hands
/// over to it on the join's side (its state is the core's; the `fleet swap` to answer is
/// here).
pub(super) struct RemoteStandby {
    pub epoch: u32,
    pub purpose: Purpose,
}

/// The supervision of group `index` (its index in the scenario's and the description's
/// `groups`).
pub(super) struct GroupSup {
    pub index: usize,
    pub name: String,
    /// Where the group runs, as the scenario says (`fleet list` shows it).
    pub host_kind: Host,
    /// What performs the core's actions there (chosen once, from `host_kind`): processes
    /// here, or a join over the bridge; a remote group has no child here.
    pub host: &'static dyn GroupHost,
    /// A local group's controller in charge (its epoch is the core's `active`).
    pub active: Option<(u32, ChildProcess)>,
    pub standby: Option<Standby>,
    /// A remote group's standby (its join runs it).
    pub remote_standby: Option<RemoteStandby>,
    pub retiring: Vec<Retiring>,
    /// The group's supervision state: its epochs, restarts, backoff, probation and timers.
    pub core: GroupCore,
    /// The first of the scenario's `[[events]]` swaps not yet carried out (or skipped); this
    /// group's next one is the first from here whose group is this one.
    pub next_script: usize,
    /// This group's newest control request (repeated while a standby waits).
    pub last_request: Option<ControlRequest>,
    pub last_sent: Instant,
    /// A remote group's joins and lost links, for `summary.json` (`None`: a local group).
    pub remote: Option<RemoteResult>,
}

impl GroupSup {
    pub fn new(index: usize, name: &str, host: Host, rules: Rules) -> Self {
        Self {
            index,
            name: name.to_owned(),
            host_kind: host,
            host: host_of(host),
            active: None,
            standby: None,
            remote_standby: None,
            retiring: Vec::new(),
            core: GroupCore::new(rules),
            next_script: 0,
            last_request: None,
            last_sent: Instant::now(),
            remote: host_of(host).new_result(),
        }
    }

    /// The epoch of the controller in charge of this group (0: none).
    pub fn active_epoch(&self) -> u32 {
        self.core.active
    }

    /// Whether a swap must wait: a standby in flight, no controller in charge, or a restart
    /// pending.
    pub fn busy(&self) -> bool {
        self.core.busy()
    }

    /// Every process of this group that lives (for sampling and the registry).
    pub fn children(&self) -> impl Iterator<Item = &ChildProcess> {
        self.active
            .iter()
            .map(|(_, c)| c)
            .chain(self.standby.iter().map(|s| &s.child))
            .chain(self.retiring.iter().map(|r| &r.child))
    }

    /// `group "candidate"`: how messages name it (empty for the one group of a run without
    /// `[[controllers]]`, so that those messages read as before).
    pub fn named(&self, several: bool) -> String {
        if several {
            format!("group {:?}: ", self.name)
        } else {
            String::new()
        }
    }
}

/// Whether a group other than `g` drives now (a controller in charge, local or remote, and
/// no restart pending): only then is `g` detached while it is down, since a lockstep sim with
/// every group detached would race to the end of the run waiting for nobody.
pub(super) fn others_drive(groups: &[GroupSup], g: usize) -> bool {
    groups
        .iter()
        .any(|o| o.index != g && o.active_epoch() != 0 && o.core.restart_at.is_none())
}

/// What the sim's status says of group `g`. A sim that does not fill the per-group words
/// (`group_count` 0) has one group, whose words are the scalars.
pub(super) struct GroupStatus<'a>(pub &'a RunStatus, pub usize);

impl GroupStatus<'_> {
    fn per_group(&self) -> bool {
        self.0.group_count > 0 && self.1 < MAX_GROUPS
    }

    /// The epoch whose commands the sim applies to this group's robots.
    pub fn active_epoch(&self) -> u32 {
        if self.per_group() {
            self.0.active_epochs[self.1]
        } else {
            self.0.active_epoch
        }
    }

    /// The highest epoch of this group the sim has taken a well-formed sample from.
    pub fn newest_epoch_seen(&self) -> u32 {
        if self.per_group() {
            self.0.newest_epochs_seen[self.1]
        } else {
            self.0.newest_epoch_seen
        }
    }

    /// Whether the sim's watchdog holds this group's robots stopped.
    pub fn watchdog(&self) -> bool {
        if self.per_group() {
            GroupSet::from_wire(self.0.watchdog_groups).contains(self.1)
        } else {
            self.0.watchdog_active != 0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_remote_group_in_charge_drives_and_one_that_is_down_does_not() {
        let rules = Rules {
            restart: fleet_protocol::scenario::RestartPolicy::OnFailure,
            max_restarts: 1,
            backoff: 0.5,
            startup_timeout: Duration::from_secs(5),
        };
        let mut groups = vec![
            GroupSup::new(0, "a", Host::Local, rules),
            GroupSup::new(1, "b", Host::Remote, rules),
        ];
        // a's controller failed; b's join runs epoch 2.
        groups[1].core.active = 2;
        assert!(others_drive(&groups, 0), "b drives, remotely");
        groups[1].core.active = 0;
        assert!(!others_drive(&groups, 0), "b is down too");
        assert!(!others_drive(&groups, 1), "a has no controller");
    }

    #[test]
    fn a_groups_words_are_its_own_and_an_old_status_is_one_group() {
        let mut s = RunStatus {
            active_epoch: 1,
            newest_epoch_seen: 1,
            watchdog_active: 1,
            ..Default::default()
        };
        assert_eq!(GroupStatus(&s, 0).active_epoch(), 1);
        assert!(GroupStatus(&s, 0).watchdog());
        s.group_count = 2;
        s.active_epochs[..2].copy_from_slice(&[1, 5]);
        s.newest_epochs_seen[..2].copy_from_slice(&[1, 4]);
        s.watchdog_groups = 0b10;
        let b = GroupStatus(&s, 1);
        assert_eq!(
            (b.active_epoch(), b.newest_epoch_seen(), b.watchdog()),
            (5, 4, true)
        );
        assert!(!GroupStatus(&s, 0).watchdog());
    }
}
