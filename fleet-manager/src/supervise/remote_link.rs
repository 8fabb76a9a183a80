//! The supervision of remote groups (`host = "remote"`): the manager never starts their
//! controllers; a [`RemoteLink`] (the Zenoh bridge, `supervise/remote.rs`) reports each
//! group's join and carries the manager's orders to it. The epochs, activations, detaches and
//! restarts stay the manager's, as for a local group: a join's first controller runs under
//! the group's first epoch (g + 1), and every later one (after a lost link, an exit, a hang)
//! under the run's next epoch, counted as a restart of the group under `[supervision]`.

use fleet_protocol::event_kind::EventKind;
use std::time::Instant;

use fleet_protocol::scenario::command::BUILTIN;
use fleet_protocol::scenario::ControllerProgram;
use serde_json::json;

use super::controller_launch::{EpochLaunch, Takeover};
use super::group::{Purpose, RemoteStandby};
use super::swap_server::answer;
use super::{notice, Supervisor};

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
    /// Start a standby of the group under `epoch` beside the controller in charge (a swap:
    /// the old one hands over to it on the join's side); `program`: the one a swap names
    /// (resolved on the join's host), `None`: the join's own.
    Standby {
        epoch: u32,
        launch: EpochLaunch,
        program: Option<ControllerProgram>,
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
    /// Takes the link's reports and watches the remote groups' standbys. An error ends the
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
                    // A join that just connected runs its own program (the one it names in
                    // its hello); the one there runs the program of the epoch that went down.
                    let runs = connected.then(|| join_program(&program));
                    self.remote_joined(link, group, runs)?
                }
                RemoteEvent::Lost { group, why } => {
                    if let Some(r) = self.groups[group].remote.as_mut() {
                        r.links_lost += 1;
                    }
                    self.remote_down(group, None, &why)?
                }
                RemoteEvent::Exited { group, epoch, why } => {
                    if self.groups[group]
                        .remote_standby
                        .as_ref()
                        .is_some_and(|sb| sb.epoch == epoch)
                    {
                        self.remote_standby_failed(group, &why);
                    } else {
                        self.remote_down(group, Some(epoch), &why)?
                    }
                }
                RemoteEvent::Refused { reason } => {
                    self.joins_refused += 1;
                    self.events.log(
                        self.status.sim_time,
                        EventKind::JoinRefused,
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
        // A hung remote controller is its join's to find (no command from it while states
        // arrive; the join kills it and reports the exit): over a slow link, the sim's
        // watchdog alone cannot tell a hung controller from a late one.
        for g in 0..self.groups.len() {
            self.watch_remote_standby(link, g);
        }
        Ok(())
    }

    /// Brings in a standby of remote group `g` under `epoch` (its launch in `launches`): the
    /// join is told to start it beside the controller in charge, the sim asked to switch the
    /// group to it from `not_before_tick`. The epoch is taken whether or not the order goes
    /// out; a `fleet swap` that asked is answered if it cannot.
    pub(super) fn bring_in_remote(
        &mut self,
        link: Option<&mut (dyn RemoteLink + 'static)>,
        epoch: u32,
        purpose: Purpose,
        program: Option<ControllerProgram>,
        not_before_tick: u64,
    ) -> Result<(), String> {
        self.next_epoch = self.next_epoch.max(epoch + 1);
        let launch = self.launch_of(epoch);
        let g = launch.group;
        let sent = match link {
            Some(link) => link.order(
                g,
                RemoteOrder::Standby {
                    epoch,
                    launch,
                    program,
                },
            ),
            None => Err("the run has no bridge".into()),
        };
        if let Err(why) = sent {
            let why = format!("cannot order the standby from the join: {why}");
            if let Purpose::Cli(Some(reply)) = purpose {
                answer(reply, false, self.groups[g].active_epoch(), epoch, 0, &why);
            }
            return Err(why);
        }
        self.request_activation(g, epoch, not_before_tick);
        self.groups[g].remote_standby = Some(RemoteStandby {
            epoch,
            purpose,
            since: Instant::now(),
        });
        Ok(())
    }

    /// Remote group `g`'s standby: in charge once the sim switched to it; dropped (and
    /// killed) if it never took over within the startup timeout.
    fn watch_remote_standby(&mut self, link: &mut dyn RemoteLink, g: usize) {
        let Some(sb) = self.groups[g].remote_standby.as_ref() else {
            return;
        };
        let epoch = sb.epoch;
        if self.seen(g).active_epoch() == epoch {
            let sb = self.groups[g].remote_standby.take().expect("checked");
            let from = self.groups[g]
                .remote_epoch
                .unwrap_or(self.groups[g].core.failed_epoch);
            let tick = self.status.tick;
            self.groups[g].remote_epoch = Some(epoch);
            let fields = json!({
                "from_epoch": from,
                "to_epoch": epoch,
                "tick": tick,
                "from_program": self.program_of(from).to_json(),
                "to_program": self.program_of(epoch).to_json(),
                "host": "remote",
            });
            self.event(g, EventKind::SwapDone, fields);
            match sb.purpose {
                Purpose::Cli(Some(reply)) => answer(reply, true, from, epoch, tick, "swapped"),
                Purpose::Scripted(i) => self.groups[g].next_script = i + 1,
                Purpose::Cli(None) | Purpose::Restart => {}
            }
        } else if sb.since.elapsed() > self.setup.startup_timeout {
            let _ = link.order(g, RemoteOrder::Kill { epoch });
            let why = format!(
                "the new remote controller (epoch {epoch}) did not take over within {:?}",
                self.setup.startup_timeout
            );
            self.remote_standby_failed(g, &why);
        }
    }

    /// Remote group `g`'s standby failed (`why`): the controller in charge stays.
    fn remote_standby_failed(&mut self, g: usize, why: &str) {
        let Some(sb) = self.groups[g].remote_standby.take() else {
            return;
        };
        let active = self.groups[g].active_epoch();
        if active != 0 {
            self.request_activation(g, active, 0); // withdraw the pending switch
        }
        let program = self.program_of(sb.epoch).to_json();
        self.event(
            g,
            EventKind::SwapFailed,
            json!({ "epoch": sb.epoch, "program": program, "why": why, "host": "remote" }),
        );
        match sb.purpose {
            Purpose::Cli(Some(reply)) => answer(reply, false, active, sb.epoch, 0, why),
            Purpose::Scripted(i) => self.groups[g].next_script = i + 1,
            Purpose::Cli(None) | Purpose::Restart => {}
        }
    }

    /// A join of remote group `g` waits: its epoch (the group's first on its first join, else
    /// the run's next, a restart), the sim asked to switch to it, and the join told to start.
    /// `program`: what the join runs, when it is not the program of the epoch that went down
    /// (a join that just connected runs its own); the epoch's program in the results.
    fn remote_joined(
        &mut self,
        link: &mut dyn RemoteLink,
        g: usize,
        program: Option<ControllerProgram>,
    ) -> Result<(), String> {
        if let Some(epoch) = self.groups[g].remote_epoch {
            // The join in charge came again (it reconnected): the old epoch is down.
            self.remote_down(g, Some(epoch), "its join connected again")?;
        }
        let first = g as u32 + 1;
        let never_ran = self.groups[g].core.failed_epoch == 0;
        let (epoch, takeover) = if never_ran {
            (first, Takeover::Handover)
        } else {
            let group = &mut self.groups[g];
            if !group.core.may_restart() {
                return Err(format!(
                    "group {:?}: its remote controller failed and [supervision] allows no more \
                     restarts ({} so far)",
                    group.name, group.core.restarts
                ));
            }
            group.core.restarts += 1;
            let failed = group.core.failed_epoch;
            let epoch = self.next_epoch;
            self.next_epoch += 1;
            let replaced = self.launch_of(failed);
            self.launches.insert(epoch, replaced);
            (epoch, Takeover::Rebuild)
        };
        if let Some(program) = program {
            let launch = self.launch_of(epoch);
            self.launches
                .insert(epoch, EpochLaunch { program, ..launch });
        }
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
        let event = if never_ran {
            EventKind::ControllerStarted
        } else {
            EventKind::ControllerRestarted
        };
        let restarts = self.groups[g].core.restarts;
        let program = self.program_of(epoch).to_json();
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
        // A swap in flight loses its old controller (its join stops the standby too).
        if let Some(sb) = self.groups[g].remote_standby.take() {
            if let Purpose::Cli(Some(reply)) = sb.purpose {
                let why = "the active controller failed during the swap";
                answer(reply, false, active, sb.epoch, 0, why);
            }
        }
        self.groups[g].remote_epoch = None;
        self.groups[g].core.failed_epoch = active;
        self.controller_failed(g, active, why, "the remote controller: ");
        if super::group::others_drive(&self.groups, g) {
            self.request_detach(g, active);
        }
        if !self.groups[g].core.may_restart() {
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

/// The program a join names in its hello: `builtin`, or its words as a shell would read them
/// back (`ControllerProgram`'s display form, which `fleet join` sends). Text that does not
/// split into words is kept as one word, so that it is never taken for the built-in one.
fn join_program(text: &str) -> ControllerProgram {
    if text == BUILTIN {
        return ControllerProgram::Builtin;
    }
    shlex::split(text)
        .and_then(|words| ControllerProgram::from_words(words).ok())
        .unwrap_or_else(|| ControllerProgram::Command(vec![text.to_owned()]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_joins_program_reads_back_from_its_hello() {
        for p in [
            ControllerProgram::Builtin,
            ControllerProgram::Command(vec!["python3".into(), "track.py".into()]),
            ControllerProgram::Command(vec!["/opt/my ctl".into(), "it's".into(), "-x".into()]),
        ] {
            assert_eq!(join_program(&p.to_string()), p, "{p}");
        }
        assert_eq!(
            join_program("'unclosed"),
            ControllerProgram::Command(vec!["'unclosed".into()])
        );
    }
}
