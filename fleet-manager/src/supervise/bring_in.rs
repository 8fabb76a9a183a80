//! Swaps: the next scripted `[[events]]` swap shortly before its time, and `fleet swap`
//! requests. Each resolves its settings over the run's frozen scenario (bad settings never
//! start a process), freezes them with the epoch's program into the epoch's own copy, and
//! brings the new controller in ([`Supervisor::bring_in`]).

use fleet_protocol::scenario::{self, settings, ControllerProgram, Overrides, ResolvedScenario};
use fleet_protocol::wire::RunPhase;
use serde_json::json;

use super::controller_launch::EpochLaunch;
use super::swap_server::{answer, refuse, SwapServer};
use super::{Purpose, Supervisor, Takeover, SCRIPTED_LEAD};

impl Supervisor<'_> {
    /// Brings in the standby of the next scripted swap, shortly before its time.
    pub(super) fn start_scripted_swap(&mut self) {
        let swaps = &self.setup.scenario.swaps;
        let ending = self.run_ending();
        let phase = RunPhase::from_wire(self.status.phase);
        let running = (phase == Some(RunPhase::Running) || self.status.tick > 0) && !ending;
        if !running
            || self.standby.is_some()
            || self.active.is_none()
            || self.restart_at.is_some()
            || self.next_script >= swaps.len()
        {
            return;
        }
        let i = self.next_script;
        // Not long before its time: a standby in flight holds off `fleet swap` and restarts.
        // (A lockstep sim that gets there first waits for it.)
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
            .unwrap_or_else(|| self.active_program());
        let started = self
            .resolve_swap(&swap.set, None, program.clone())
            .and_then(|s| self.write_frozen(epoch, &s))
            .and_then(|()| self.bring_in(epoch, Purpose::Scripted(i), Takeover::Handover, tick));
        match started {
            Ok(_) => self.events.log(
                self.status.sim_time,
                "swap-requested",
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
                self.events.log(
                    self.status.sim_time,
                    "swap-failed",
                    json!({ "epoch": epoch, "program": program.to_json(), "why": e }),
                );
                self.next_script = i + 1;
            }
        }
    }

    /// Takes `fleet swap` requests: checked first (bad settings never start a process).
    pub(super) fn take_swap_requests(&mut self, server: &SwapServer) {
        let Ok(Some(ask)) = server.next() else { return };
        let active = self.active.as_ref().map_or(0, |(e, _)| *e);
        if self.standby.is_some() || self.active.is_none() || self.restart_at.is_some() {
            answer(
                ask.reply,
                false,
                active,
                0,
                0,
                "another swap or a restart is in progress: try again",
            );
            return;
        }
        let epoch = self.next_epoch;
        let resolved = ask
            .program
            .clone()
            .map(|p| p.unwrap_or_else(|| self.active_program()))
            .and_then(|program| self.resolve_swap(&ask.sets, ask.controller.as_deref(), program));
        let resolved = match resolved {
            Ok(s) => s,
            Err(why) => {
                self.events
                    .log(self.status.sim_time, "swap-refused", json!({ "why": why }));
                refuse(ask.reply, active, &why);
                return;
            }
        };
        let program = resolved.controller_program.clone();
        if let Err(why) = self.write_frozen(epoch, &resolved) {
            self.events
                .log(self.status.sim_time, "swap-failed", json!({ "why": why }));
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
        match self.bring_in(epoch, Purpose::Cli(Some(ask.reply)), Takeover::Handover, 0) {
            Ok(_) => self
                .events
                .log(self.status.sim_time, "swap-requested", fields),
            Err(why) => self.events.log(
                self.status.sim_time,
                "swap-failed",
                json!({ "epoch": epoch, "program": program.to_json(), "why": why }),
            ),
        }
    }

    /// The program of the controller in charge (what a swap that names none keeps).
    fn active_program(&self) -> ControllerProgram {
        let active = self.active.as_ref().map_or(1, |(e, _)| *e);
        self.program_of(active)
    }

    /// The settings of a swap: the run's frozen scenario with `sets` and the `[controller]`
    /// table (TOML text, from `fleet swap --scenario`) laid over it, run by `program`. They
    /// must resolve, change only the controller, and give buildable references (an error
    /// here is the request's fault: bad input). Nothing here reads a user's file: the run's
    /// scenario is in memory, the table came over the wire.
    fn resolve_swap(
        &self,
        sets: &[String],
        controller: Option<&str>,
        program: ControllerProgram,
    ) -> Result<ResolvedScenario, String> {
        for set in sets {
            settings::check_swap_setting(set).map_err(|why| format!("--set {set}: {why}"))?;
        }
        let controller = match controller {
            None => None,
            Some(text) => {
                let mut t: toml::Table = text
                    .parse()
                    .map_err(|e| format!("the swap's [controller] table: {e}"))?;
                match t.remove("controller") {
                    Some(toml::Value::Table(c)) => Some(c),
                    _ => return Err("the swap's settings hold no [controller] table".into()),
                }
            }
        };
        let overrides = Overrides {
            sets: sets.to_vec(),
            controller,
            ..Default::default()
        };
        let origin = self.setup.frozen_path.display().to_string();
        let mut s = scenario::parse(
            self.setup.frozen_text,
            &origin,
            &self.setup.scenario.name,
            &overrides,
        )
        .map_err(|e| e.to_string())?;
        fleet_protocol::reference::check_all(&s).map_err(|e| e.to_string())?;
        s.source = self.setup.scenario.source.clone();
        s.explicit_robots = self.setup.scenario.explicit_robots;
        s.controller_program = program;
        Ok(s)
    }

    /// Freezes `s` into `<out>/scenario-e<epoch>.toml` for the controller of `epoch`, whose
    /// program is `s`'s.
    fn write_frozen(&mut self, epoch: u32, s: &ResolvedScenario) -> Result<(), String> {
        let file = self.setup.out_dir.join(format!("scenario-e{epoch}.toml"));
        let text = scenario::freeze::to_toml(s).map_err(|e| e.to_string())?;
        let sha256 = scenario::freeze::write(&file, &text)
            .map_err(|e| format!("cannot write {}: {e}", file.display()))?;
        self.launches.insert(
            epoch,
            EpochLaunch {
                path: file,
                sha256,
                program: s.controller_program.clone(),
            },
        );
        Ok(())
    }
}
