//! Swaps: each group's next scripted `[[events]]` swap shortly before its time, and `fleet
//! swap` requests (of the group they name). Each resolves its settings over the run's frozen
//! scenario and the group's settings (bad settings never start a process), freezes them with
//! the epoch's program into the epoch's own copy, and brings the new controller in
//! ([`Supervisor::bring_in`]). A swap of one group leaves the others driving.

use std::time::Instant;

use fleet_protocol::event_kind::EventKind;
use fleet_protocol::scenario::groups::{self, GroupChoice};
use fleet_protocol::scenario::ControllerProgram;
use fleet_protocol::wire::RunPhase;
use serde_json::json;

use super::core::Event;
use super::epoch_scenario;
use super::errors::{EpochScenarioError, StartError, SwapError};
use super::swap_server::{answer, refuse, SwapAsk, SwapServer};
use super::{Purpose, RemoteLink, Standby, Supervisor, Takeover, SCRIPTED_LEAD};

impl Supervisor<'_> {
    /// Brings in the standby of each group's next scripted swap, shortly before its time.
    pub(super) fn start_scripted_swaps(
        &mut self,
        mut link: Option<&mut (dyn RemoteLink + 'static)>,
    ) {
        for g in 0..self.groups.len() {
            self.start_scripted_swap(g, link.as_deref_mut());
        }
    }

    fn start_scripted_swap(&mut self, g: usize, link: Option<&mut (dyn RemoteLink + 'static)>) {
        let swaps = &self.setup.scenario.swaps;
        // This group's next one: the scenario's swaps of other groups are theirs.
        let group = &mut self.groups[g];
        while swaps.get(group.next_script).is_some_and(|s| s.group != g) {
            group.next_script += 1;
        }
        let ending = self.run_ending();
        let phase = RunPhase::from_wire(self.status.phase);
        let running = (phase == Some(RunPhase::Running) || self.status.tick > 0) && !ending;
        let group = &self.groups[g];
        if !running || group.busy() || group.next_script >= swaps.len() {
            return;
        }
        let i = group.next_script;
        // Not long before its time: a standby in flight holds off `fleet swap` and restarts
        // of this group. (A lockstep sim that gets there first waits for it.)
        if self.status.sim_time < swaps[i].at - SCRIPTED_LEAD {
            return;
        }
        let swap = swaps[i].clone();
        let epoch = self.next_epoch;
        let hz = self.setup.scenario.timing.control_hz as f64;
        let tick = (swap.at * hz - 1e-9).ceil().max(0.0) as u64;
        let program = swap
            .command
            .clone()
            .unwrap_or_else(|| self.active_program(g));
        let named = swap.command.clone();
        let started = epoch_scenario::resolve(self.setup, g, &swap.set, None)
            .and_then(|s| self.write_frozen(epoch, g, &s, program.clone()))
            .map_err(SwapError::from)
            .and_then(|()| self.bring_in_swap(link, epoch, Purpose::Scripted(i), named, tick));
        match started {
            Ok(_) => self.event(
                g,
                EventKind::SwapRequested,
                json!({
                    "epoch": epoch,
                    "at": swap.at,
                    "tick": tick,
                    "set": swap.set,
                    "program": program.to_json(),
                    "scripted": true,
                }),
            ),
            Err(e) => {
                self.next_epoch = self.next_epoch.max(epoch + 1);
                self.event(
                    g,
                    EventKind::SwapFailed,
                    json!({ "epoch": epoch, "program": program.to_json(), "why": e.to_string() }),
                );
                self.groups[g].next_script = i + 1;
            }
        }
    }

    /// The group a `fleet swap` request names: its index, or why not (the request is refused:
    /// bad input).
    fn group_of_request(&self, ask: &SwapAsk) -> Result<usize, String> {
        let names: Vec<&str> = self.groups.iter().map(|g| g.name.as_str()).collect();
        groups::choose(&names, ask.group.as_deref()).map_err(|e| match e {
            GroupChoice::Ambiguous { names } => format!(
                "this run has groups {}: say which with --group",
                groups::group_names(&names)
            ),
            GroupChoice::Unknown { name, names } => format!(
                "this run has no group {name:?} (its groups: {})",
                groups::group_names(&names)
            ),
        })
    }

    /// Takes `fleet swap` requests: checked first (bad settings never start a process).
    pub(super) fn take_swap_requests(
        &mut self,
        server: &SwapServer,
        link: Option<&mut (dyn RemoteLink + 'static)>,
    ) {
        let Ok(Some(ask)) = server.next() else { return };
        let g = match self.group_of_request(&ask) {
            Ok(g) => g,
            Err(why) => {
                self.events.log(
                    self.status.sim_time,
                    EventKind::SwapRefused,
                    json!({ "why": why }),
                );
                refuse(ask.reply, 0, &why);
                return;
            }
        };
        let group = &self.groups[g];
        let active = group.active_epoch();
        if group.busy() {
            let busy = format!(
                "{}another swap or a restart is in progress: try again",
                group.named(self.several())
            );
            answer(ask.reply, false, active, 0, 0, &busy);
            return;
        }
        let epoch = self.next_epoch;
        // A remote group's program is resolved on its host (by its join).
        let named = ask.program.clone().ok().flatten();
        let resolved = ask
            .program
            .clone()
            .map(|p| p.unwrap_or_else(|| self.active_program(g)))
            .and_then(|program| {
                // The refusal's text (the request's settings are bad input).
                epoch_scenario::resolve(self.setup, g, &ask.sets, ask.controller.as_deref())
                    .map(|s| (s, program))
                    .map_err(|e| e.to_string())
            });
        let (resolved, program) = match resolved {
            Ok(s) => s,
            Err(why) => {
                self.event(g, EventKind::SwapRefused, json!({ "why": why }));
                refuse(ask.reply, active, &why);
                return;
            }
        };
        if let Err(e) = self.write_frozen(epoch, g, &resolved, program.clone()) {
            let why = e.to_string();
            self.event(g, EventKind::SwapFailed, json!({ "why": why }));
            answer(ask.reply, false, active, 0, 0, &why);
            return;
        }
        let fields = json!({
            "epoch": epoch,
            "set": ask.sets,
            "controller": ask.controller,
            "program": program.to_json(),
            "scenario": self.launches.get(&epoch).map(|f| &f.path),
            "scripted": false,
        });
        let purpose = Purpose::Cli(Some(ask.reply));
        match self.bring_in_swap(link, epoch, purpose, named, 0) {
            Ok(()) => self.event(g, EventKind::SwapRequested, fields),
            Err(e) => self.event(
                g,
                EventKind::SwapFailed,
                json!({ "epoch": epoch, "program": program.to_json(), "why": e.to_string() }),
            ),
        }
    }

    /// The program of group `g`'s controller in charge (what a swap that names none keeps).
    fn active_program(&self, g: usize) -> ControllerProgram {
        let active = match self.groups[g].active_epoch() {
            0 => g as u32 + 1,
            e => e,
        };
        self.program_of(active)
    }

    /// Brings in a swap's standby under `epoch` by the means of its group's host: a process
    /// here, or an order to a remote group's join (`named`: the program a swap names, which
    /// the join resolves on its host).
    fn bring_in_swap(
        &mut self,
        link: Option<&mut (dyn RemoteLink + 'static)>,
        epoch: u32,
        purpose: Purpose,
        named: Option<ControllerProgram>,
        not_before_tick: u64,
    ) -> Result<(), SwapError> {
        let g = self.launch_of(epoch).group;
        let host = self.groups[g].host;
        host.bring_in_swap(self, link, epoch, purpose, named, not_before_tick)
    }

    /// Freezes `s` into `<out>/scenario-e<epoch>.toml` for the controller of `epoch` (group
    /// `g`), run by `program`.
    fn write_frozen(
        &mut self,
        epoch: u32,
        g: usize,
        s: &fleet_protocol::scenario::ResolvedScenario,
        program: ControllerProgram,
    ) -> Result<(), EpochScenarioError> {
        let launch = epoch_scenario::freeze(self.setup, epoch, g, s, program)?;
        self.launches.insert(epoch, launch);
        Ok(())
    }

    /// The one sequence that brings in a new controller: the epoch's program started from
    /// its launch (already in `launches`, which names its group), the sim asked to switch
    /// the group to it from `not_before_tick`, and it held as the group's standby until the
    /// sim switches. The epoch is taken (`next_epoch` moves on) whether or not the start
    /// succeeds. Returns its pid, or why it could not start (a `fleet swap` that asked for it
    /// is answered so).
    pub(super) fn bring_in(
        &mut self,
        epoch: u32,
        purpose: Purpose,
        takeover: Takeover,
        not_before_tick: u64,
    ) -> Result<u32, StartError> {
        self.next_epoch = self.next_epoch.max(epoch + 1);
        let g = self.launch_of(epoch).group;
        let child = match self.spawn_controller(epoch, takeover) {
            Ok(child) => child,
            Err(e) => {
                let e = StartError {
                    program: self.program_of(epoch).to_string(),
                    reason: format!("{e:#}"),
                };
                if let Purpose::Cli(Some(reply)) = purpose {
                    let why = e.to_string();
                    answer(reply, false, self.groups[g].active_epoch(), epoch, 0, &why);
                }
                return Err(e);
            }
        };
        let pid = child.pid();
        self.request_activation(g, epoch, not_before_tick);
        let role = purpose.role();
        self.groups[g].standby = Some(Standby {
            epoch,
            child,
            purpose,
        });
        let started = Event::StandbyStarted { epoch, role };
        self.groups[g].core.on(Instant::now(), started);
        Ok(pid)
    }
}
