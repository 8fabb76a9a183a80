//! The supervision of remote groups (`host = "remote"`): the manager never starts their
//! controllers; a [`RemoteLink`] (the Zenoh bridge, `supervise/remote.rs`) reports each
//! group's join and carries the manager's orders to it. The epochs, activations, detaches and
//! restarts stay the manager's, as for a local group: a join's first controller runs under
//! the group's first epoch (g + 1), and every later one (after a lost link, an exit, a hang)
//! under the run's next epoch, counted as a restart of the group under `[supervision]`.

use std::time::Instant;

use fleet_protocol::scenario::RestartPolicy;
use serde_json::json;

use super::controller_launch::{EpochLaunch, Takeover};
use super::{notice, Supervisor, HUNG_AFTER};

/// What a remote group's link reports (`group`: the group's index in the scenario's
/// `groups`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RemoteEvent {
    /// A join of `group` waits for its epoch (a [`RemoteOrder::Start`]): one that just
    /// connected from `host` (`connected`), or the one there whose controller exited.
    Joined {
        group: usize,
        program: String,
        host: String,
        connected: bool,
    },
    /// The join of `group` is gone (its process, or the link).
    Lost { group: usize, why: String },
    /// The join of `group` says its controller of `epoch` exited.
    Exited {
        group: usize,
        epoch: u32,
        why: String,
    },
    /// A join was refused (it got no epoch); counted, the run goes on.
    Refused { reason: String },
    /// The link of `group` failed for good: its samples no longer cross (ends the run).
    Failed { group: usize, reason: String },
}

/// What the manager asks of a remote group's join.
#[derive(Debug, Clone)]
pub enum RemoteOrder {
    /// Start the group's controller under `epoch`, from `launch`'s frozen scenario.
    Start {
        epoch: u32,
        launch: EpochLaunch,
        takeover: Takeover,
    },
    /// Kill the controller of `epoch` (hung).
    Kill { epoch: u32 },
}

/// The link to the remote groups' joins (implemented by the bridge).
pub trait RemoteLink {
    /// Everything that happened since the last call.
    fn poll(&mut self) -> Vec<RemoteEvent>;
    /// Carries `order` to the join of group `group`; why not, if it cannot.
    fn order(&mut self, group: usize, order: RemoteOrder) -> Result<(), String>;
    /// The run is over (`reason`): stop every join and the link.
    fn stop(self: Box<Self>, reason: &str);
}

impl Supervisor<'_> {
    /// Takes the link's reports and watches the remote groups for a hang. An error ends the
    /// run (why, naming the group).
    pub(super) fn watch_remote(&mut self, link: &mut dyn RemoteLink) -> Result<(), String> {
        for event in link.poll() {
            match event {
                RemoteEvent::Joined {
                    group,
                    program,
                    host,
                    connected,
                } => {
                    if let (true, Some(r)) = (connected, self.groups[group].remote.as_mut()) {
                        r.joins += 1;
                        r.hosts.push(host);
                    }
                    self.remote_joined(link, group, &program)?
                }
                RemoteEvent::Lost { group, why } => {
                    if let Some(r) = self.groups[group].remote.as_mut() {
                        r.links_lost += 1;
                    }
                    self.remote_down(group, None, &why)?
                }
                RemoteEvent::Exited { group, epoch, why } => {
                    self.remote_down(group, Some(epoch), &why)?
                }
                RemoteEvent::Refused { reason } => {
                    self.joins_refused += 1;
                    self.events.log(
                        self.status.sim_time,
                        "join-refused",
                        json!({ "why": reason }),
                    );
                }
                RemoteEvent::Failed { group, reason } => {
                    return Err(format!(
                        "group {:?}: its link failed: {reason}",
                        self.groups[group].name
                    ))
                }
            }
        }
        for g in 0..self.groups.len() {
            let Some(epoch) = self.groups[g].remote_epoch else {
                continue;
            };
            let held = self.seen(g).watchdog() && self.seen(g).active_epoch() == epoch;
            if !held {
                self.groups[g].watchdog_since = None;
                continue;
            }
            let since = *self.groups[g]
                .watchdog_since
                .get_or_insert_with(Instant::now);
            if since.elapsed() > HUNG_AFTER {
                let _ = link.order(g, RemoteOrder::Kill { epoch });
                let why = format!(
                    "the remote controller (epoch {epoch}) stopped answering: the sim's \
                     watchdog stopped its robots"
                );
                self.remote_down(g, Some(epoch), &why)?;
            }
        }
        Ok(())
    }

    /// A join of remote group `g` waits: its epoch (the group's first on its first join, else
    /// the run's next, a restart), the sim asked to switch to it, and the join told to start.
    fn remote_joined(
        &mut self,
        link: &mut dyn RemoteLink,
        g: usize,
        program: &str,
    ) -> Result<(), String> {
        if let Some(epoch) = self.groups[g].remote_epoch {
            // The join in charge came again (it reconnected): the old epoch is down.
            self.remote_down(g, Some(epoch), "its join connected again")?;
        }
        let first = g as u32 + 1;
        let never_ran = self.groups[g].failed_epoch == 0;
        let (epoch, takeover) = if never_ran {
            (first, Takeover::Handover)
        } else {
            let policy = &self.setup.scenario.supervision;
            let group = &mut self.groups[g];
            if policy.restart == RestartPolicy::Never || group.restarts >= policy.max_restarts {
                return Err(format!(
                    "group {:?}: its remote controller failed and [supervision] allows no more \
                     restarts ({} so far)",
                    group.name, group.restarts
                ));
            }
            group.restarts += 1;
            let failed = group.failed_epoch;
            let epoch = self.next_epoch;
            self.next_epoch += 1;
            let replaced = self.launch_of(failed);
            self.launches.insert(epoch, replaced);
            (epoch, Takeover::Rebuild)
        };
        let launch = self.launch_of(epoch);
        link.order(
            g,
            RemoteOrder::Start {
                epoch,
                launch,
                takeover,
            },
        )
        .map_err(|why| format!("group {:?}: {why}", self.groups[g].name))?;
        if !never_ran {
            self.request_activation(g, epoch, 0);
        }
        self.groups[g].remote_epoch = Some(epoch);
        self.groups[g].watchdog_since = None;
        let event = if never_ran {
            "controller-started"
        } else {
            "controller-restarted"
        };
        let restarts = self.groups[g].restarts;
        self.event(
            g,
            event,
            json!({ "epoch": epoch, "host": "remote", "program": program, "restart": restarts }),
        );
        Ok(())
    }

    /// Remote group `g`'s controller (`epoch`, or whichever is in charge) is down (`why`):
    /// the group detached while another drives, and a restart expected from its join (an
    /// error if `[supervision]` allows the group none).
    fn remote_down(&mut self, g: usize, epoch: Option<u32>, why: &str) -> Result<(), String> {
        let Some(active) = self.groups[g].remote_epoch else {
            return Ok(()); // already down
        };
        if epoch.is_some_and(|e| e != active) {
            return Ok(()); // an older epoch's word
        }
        self.groups[g].remote_epoch = None;
        self.groups[g].failed_epoch = active;
        self.groups[g].watchdog_since = None;
        self.controller_failed(g, active, why, "the remote controller: ");
        let others_drive = self
            .groups
            .iter()
            .any(|o| o.index != g && o.active_epoch() != 0 && o.restart_at.is_none());
        if others_drive {
            self.request_detach(g, active);
        }
        let policy = &self.setup.scenario.supervision;
        let allowed =
            policy.restart != RestartPolicy::Never && self.groups[g].restarts < policy.max_restarts;
        if !allowed {
            return Err(format!(
                "group {:?}: the remote controller (epoch {active}) failed: {why}",
                self.groups[g].name
            ));
        }
        notice(&format!(
            "fleet: group {:?} waits for its join to start the controller again",
            self.groups[g].name
        ));
        Ok(())
    }
}
