//! The supervision of remote groups (`host = "remote"`): the manager never starts their
//! controllers; a [`RemoteLink`] (the Zenoh bridge, `supervise/remote.rs`) reports each
//! group's join and carries the manager's orders to it. The epochs, activations, detaches and
//! restarts stay the manager's, as for a local group: a join's first controller runs under
//! the group's first epoch (g + 1), and every later one (after a lost link, an exit, a hang)
//! under the run's next epoch, counted as a restart of the group under `[supervision]`.

use std::time::Instant;

use fleet_protocol::event_kind::EventKind;

use fleet_protocol::scenario::command::BUILTIN;
use fleet_protocol::scenario::ControllerProgram;
use serde_json::json;

use super::controller_launch::{EpochLaunch, Takeover};
use super::core::{Action, Event, HostStart, Seen};
use super::errors::{OrderError, SwapError};
use super::group::{self, Purpose, RemoteStandby};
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
    fn order(&mut self, group: usize, order: RemoteOrder) -> Result<(), OrderError>;
    /// The run is over (`reason`): stop every join and the link.
    fn stop(self: Box<Self>, reason: &str);
}

impl Supervisor<'_> {
    /// Takes the link's reports, for every remote group at once (each group's standby is
    /// then watched by its host, `join_host.rs`). An error ends the run (why, naming the
    /// group).
    pub(super) fn take_link_events(&mut self, link: &mut dyn RemoteLink) -> Result<(), String> {
        for event in link.poll() {
            self.take_remote_event(link, event)?;
        }
        Ok(())
    }

    fn take_remote_event(
        &mut self,
        link: &mut dyn RemoteLink,
        event: RemoteEvent,
    ) -> Result<(), String> {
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
                // A join that just connected runs its own program (the one it names in its
                // hello); the one there runs the program of the epoch that went down.
                let runs = connected.then(|| join_program(&program));
                self.remote_joined(link, group, runs)
            }
            RemoteEvent::Lost { group, why } => {
                if let Some(r) = self.groups[group].remote.as_mut() {
                    r.links_lost += 1;
                }
                self.remote_down(group, None, &why)
            }
            RemoteEvent::Exited { group, epoch, why } => {
                let core = &mut self.groups[group].core;
                if core.standby.is_some_and(|sb| sb.epoch == epoch) {
                    core.on(
                        Instant::now(),
                        Event::Exited {
                            epoch,
                            clean: false,
                        },
                    );
                    self.watch_remote_standby(link, group, Some((epoch, &why)))
                } else {
                    self.remote_down(group, Some(epoch), &why)
                }
            }
            RemoteEvent::Refused { reason } => {
                self.joins_refused += 1;
                self.events.log(
                    self.status.sim_time,
                    EventKind::JoinRefused,
                    json!({ "why": reason }),
                );
                Ok(())
            }
            RemoteEvent::Failed { group, reason } => Err(format!(
                "group {:?}: its link failed: {reason}",
                self.groups[group].name
            )),
        }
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
    ) -> Result<(), SwapError> {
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
            None => Err(OrderError::NoBridge),
        };
        if let Err(e) = sent {
            let e = SwapError::from(e);
            if let Purpose::Cli(Some(reply)) = purpose {
                let why = e.to_string();
                answer(reply, false, self.groups[g].active_epoch(), epoch, 0, &why);
            }
            return Err(e);
        }
        self.request_activation(g, epoch, not_before_tick);
        let role = purpose.role();
        self.groups[g].remote_standby = Some(RemoteStandby { epoch, purpose });
        let started = Event::StandbyStarted { epoch, role };
        self.groups[g].core.on(Instant::now(), started);
        Ok(())
    }

    /// Remote group `g`'s standby, by the core's rules: in charge once the sim switched to
    /// it; dropped (and killed) if it exited (`exited`: its epoch and why, as its join said)
    /// or never took over within the startup timeout. One that exited just as the sim
    /// switched to it is in charge, and down.
    pub(super) fn watch_remote_standby(
        &mut self,
        link: &mut dyn RemoteLink,
        g: usize,
        exited: Option<(u32, &str)>,
    ) -> Result<(), String> {
        let seen = Seen {
            sim_active: self.seen(g).active_epoch(),
            tick: self.status.tick,
            ..Seen::default()
        };
        let now = Instant::now();
        self.groups[g].core.on(now, Event::Status(seen));
        let others_drive = group::others_drive(&self.groups, g);
        for action in self.groups[g].core.poll_standby(now, others_drive) {
            match action {
                Action::Promote { from, to, tick, .. } => self.remote_promoted(g, from, to, tick),
                Action::Kill { epoch } => {
                    let _ = link.order(g, RemoteOrder::Kill { epoch });
                }
                Action::Activate { epoch } => self.request_activation(g, epoch, 0),
                Action::StandbyFailed { epoch, active, .. } => {
                    let why = exited.map(|(_, why)| why).map_or_else(
                        || {
                            format!(
                                "the new remote controller (epoch {epoch}) did not take over \
                                 within {:?}",
                                self.setup.startup_timeout
                            )
                        },
                        str::to_owned,
                    );
                    self.remote_standby_failed(g, epoch, active, &why);
                }
                _ => {}
            }
        }
        match exited {
            Some((epoch, why)) if self.groups[g].core.active == epoch => {
                self.remote_down(g, Some(epoch), why)
            }
            _ => Ok(()),
        }
    }

    /// The sim switched remote group `g` from `from` to its standby `to`.
    fn remote_promoted(&mut self, g: usize, from: u32, to: u32, tick: u64) {
        let Some(sb) = self.groups[g].remote_standby.take() else {
            return;
        };
        self.swap_done(g, from, to, tick, json!({ "host": "remote" }));
        match sb.purpose {
            Purpose::Cli(Some(reply)) => answer(reply, true, from, to, tick, "swapped"),
            Purpose::Scripted(i) => self.groups[g].next_script = i + 1,
            Purpose::Cli(None) | Purpose::Restart => {}
        }
    }

    /// Remote group `g`'s standby `epoch` failed (`why`): the controller in charge
    /// (`active`) stays.
    fn remote_standby_failed(&mut self, g: usize, epoch: u32, active: u32, why: &str) {
        let Some(sb) = self.groups[g].remote_standby.take() else {
            return;
        };
        let program = self.program_of(epoch).to_json();
        self.event(
            g,
            EventKind::SwapFailed,
            json!({ "epoch": epoch, "program": program, "why": why, "host": "remote" }),
        );
        match sb.purpose {
            Purpose::Cli(Some(reply)) => answer(reply, false, active, epoch, 0, why),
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
        let active = self.groups[g].core.active;
        if active != 0 {
            // The join in charge came again (it reconnected): the old epoch is down.
            self.remote_down(g, Some(active), "its join connected again")?;
        }
        let (epoch, takeover, kind) = match self.groups[g].core.host_ready() {
            HostStart::First => (
                g as u32 + 1,
                Takeover::Handover,
                EventKind::ControllerStarted,
            ),
            HostStart::NoMore => {
                let group = &self.groups[g];
                return Err(format!(
                    "group {:?}: its remote controller failed and [supervision] allows no more \
                     restarts ({} so far)",
                    group.name, group.core.restarts
                ));
            }
            HostStart::Restart { like, .. } => {
                let epoch = self.next_epoch;
                self.next_epoch += 1;
                self.launches.insert(epoch, self.launch_of(like));
                (epoch, Takeover::Rebuild, EventKind::ControllerRestarted)
            }
        };
        if let Some(program) = program {
            let launch = self.launch_of(epoch);
            self.launches
                .insert(epoch, EpochLaunch { program, ..launch });
        }
        let launch = self.launch_of(epoch);
        let order = RemoteOrder::Start {
            epoch,
            launch,
            takeover,
        };
        link.order(g, order)
            .map_err(|why| format!("group {:?}: {why}", self.groups[g].name))?;
        if kind == EventKind::ControllerRestarted {
            self.request_activation(g, epoch, 0);
        }
        self.groups[g]
            .core
            .on(Instant::now(), Event::Started { epoch });
        let restarts = self.groups[g].core.restarts;
        let program = self.program_of(epoch).to_json();
        self.event(
            g,
            kind,
            json!({ "epoch": epoch, "host": "remote", "program": program, "restart": restarts }),
        );
        Ok(())
    }

    /// Remote group `g`'s controller (`epoch`, or whichever is in charge) is down (`why`):
    /// by the core's rules, the group detached while another drives, and a restart expected
    /// from its join (an error if `[supervision]` allows the group none).
    fn remote_down(&mut self, g: usize, epoch: Option<u32>, why: &str) -> Result<(), String> {
        let others_drive = group::others_drive(&self.groups, g);
        let actions = self.groups[g].core.host_down(epoch, others_drive);
        if actions.is_empty() {
            return Ok(()); // already down, or an older epoch's word
        }
        for action in actions {
            match action {
                Action::StandbyAbandoned { active, .. } => {
                    // Its join stops the standby too.
                    if let Some(RemoteStandby {
                        epoch: standby,
                        purpose: Purpose::Cli(Some(reply)),
                    }) = self.groups[g].remote_standby.take()
                    {
                        let why = "the active controller failed during the swap";
                        answer(reply, false, active, standby, 0, why);
                    }
                }
                Action::ControllerFailed { epoch, .. } => {
                    self.controller_failed(g, epoch, why, "the remote controller: ")
                }
                Action::Detach { epoch } => self.request_detach(g, epoch),
                Action::GiveUp(_) => {
                    return Err(format!(
                        "group {:?}: the remote controller (epoch {}) failed: {why}",
                        self.groups[g].name, self.groups[g].core.failed_epoch
                    ))
                }
                _ => {}
            }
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
