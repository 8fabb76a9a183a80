//! Performing a local group's [`Action`]s: the processes, the sim's requests, the swap
//! answers, events.jsonl and the terminal. The texts of failures are made here, where the
//! processes (their labels, exit statuses and logs) are.

use std::time::{Duration, Instant};

use fleet_protocol::event_kind::EventKind;
use serde_json::json;

use super::core::{Action, Failure, GiveUp, StandbyFailure};
use super::group::Retiring;
use super::swap_server::answer;
use super::{failure, notice, with_log_tail, Purpose, Supervisor, Takeover};
use crate::cleanup::{remove_dead_nodes, DEAD_NODE_LIMIT};

impl Supervisor<'_> {
    /// Performs `action` of group `g`'s core. `why`: the failure reported last (set by the
    /// actions that report one, quoted by those after). An error ends the run.
    pub(super) fn perform(
        &mut self,
        g: usize,
        action: Action,
        why: &mut String,
    ) -> Result<(), String> {
        match action {
            Action::Kill { epoch } => self.kill(g, epoch),
            Action::Activate { epoch } => self.request_activation(g, epoch, 0),
            Action::Detach { epoch } => self.request_detach(g, epoch),
            Action::Promote { from, to, tick, .. } => self.promote(g, from, to, tick),
            Action::StandbyFailed {
                epoch,
                why: w,
                active,
                ..
            } => *why = self.standby_failed(g, epoch, w, active),
            Action::StandbyAbandoned { active, .. } => self.standby_abandoned(g, active),
            Action::ControllerFailed {
                epoch,
                failure,
                restarted,
            } => self.active_failed(g, epoch, failure, restarted, why),
            Action::CleanDeadNodes { epoch } => self.clean_dead_nodes(g, epoch),
            Action::RolledBack {
                epoch,
                from,
                after,
                restarting,
            } => self.rolled_back(g, epoch, from, after, restarting, why),
            Action::StartRestart { like, restart } => return self.start_restart(g, like, restart),
            Action::GiveUp(kind) => return Err(self.give_up(kind, why)),
        }
        Ok(())
    }

    /// SIGKILL to group `g`'s controller of `epoch` (the one in charge or the standby).
    fn kill(&mut self, g: usize, epoch: u32) {
        let group = &mut self.groups[g];
        let active = group.active.as_mut().filter(|(e, _)| *e == epoch);
        let standby = group.standby.as_mut().filter(|s| s.epoch == epoch);
        if let Some(child) = active.map(|(_, c)| c).or(standby.map(|s| &mut s.child)) {
            child.signal(libc::SIGKILL);
        }
    }

    /// The sim switched group `g` from `from` to its standby `to`: the standby is in charge,
    /// the old one retires (the `fleet swap` is answered once it has handed over and exited,
    /// and the new one is past its probation).
    fn promote(&mut self, g: usize, from: u32, to: u32, tick: u64) {
        let group = &mut self.groups[g];
        let Some(sb) = group.standby.take_if(|s| s.epoch == to) else {
            return;
        };
        let mut reply = None;
        match sb.purpose {
            Purpose::Cli(Some(r)) => reply = Some(r),
            Purpose::Scripted(i) => group.next_script = i + 1,
            Purpose::Cli(None) | Purpose::Restart => {}
        }
        if let Some((old_epoch, old)) = group.active.take() {
            group.retiring.push(Retiring {
                epoch: old_epoch,
                child: old,
                successor: to,
                at_tick: tick,
                reply: reply.take(),
                since: Instant::now(),
                outcome: None,
            });
        }
        group.active = Some((to, sb.child));
        self.swap_done(g, from, to, tick, json!({}));
        if let Some(reply) = reply {
            answer(reply, true, from, to, tick, "swapped");
        }
    }

    /// Group `g`'s standby `epoch` is dropped (`w`); `active` stays in charge. Returns why.
    fn standby_failed(&mut self, g: usize, epoch: u32, w: StandbyFailure, active: u32) -> String {
        let Some(mut sb) = self.groups[g].standby.take_if(|s| s.epoch == epoch) else {
            return String::new();
        };
        let why = match (w, sb.child.try_exit()) {
            (StandbyFailure::Exited, Some(status)) => failure(&sb.child, status),
            (StandbyFailure::Refused(refusal), _) => {
                with_log_tail(&sb.child, self.refused_message(epoch, refusal))
            }
            _ => format!(
                "the new controller ({}) did not take over within {:?}",
                self.program_of(epoch),
                self.setup.startup_timeout
            ),
        };
        sb.child.wait_or_kill(Duration::from_secs(1));
        let program = self.program_of(epoch).to_json();
        self.event(
            g,
            EventKind::SwapFailed,
            json!({ "epoch": epoch, "program": program, "why": why }),
        );
        match sb.purpose {
            Purpose::Cli(Some(reply)) => answer(reply, false, active, epoch, 0, &why),
            Purpose::Scripted(i) => self.groups[g].next_script = i + 1,
            Purpose::Cli(None) | Purpose::Restart => {}
        }
        why
    }

    /// Group `g`'s controller in charge (`active`) failed during a swap: its standby cannot
    /// get a handover now, and is killed.
    fn standby_abandoned(&mut self, g: usize, active: u32) {
        if let Some(sb) = self.groups[g].standby.take() {
            let mut child = sb.child;
            child.signal(libc::SIGKILL);
            if let Purpose::Cli(Some(reply)) = sb.purpose {
                let why = "the active controller failed during the swap";
                answer(reply, false, active, sb.epoch, 0, why);
            }
        }
    }

    /// Group `g`'s controller of `epoch` failed: reaped (the one in charge), said why, in
    /// events.jsonl and on the terminal. A restart's standby that died was reported by
    /// [`Self::standby_failed`], whose text `why` holds.
    fn active_failed(
        &mut self,
        g: usize,
        epoch: u32,
        f: Failure,
        restarted: bool,
        why: &mut String,
    ) {
        if restarted {
            self.controller_failed(g, epoch, why, "the restarted ");
            return;
        }
        let Some((_, mut child)) = self.groups[g].active.take_if(|(e, _)| *e == epoch) else {
            return;
        };
        *why = match (f, child.try_exit()) {
            (Failure::Refused(refusal), _) => {
                child.wait_or_kill(Duration::from_secs(1));
                with_log_tail(&child, self.refused_message(epoch, refusal))
            }
            (Failure::Hung, _) => format!(
                "{} (epoch {epoch}) stopped answering: the sim's watchdog stopped its robots",
                child.label
            ),
            (Failure::ExitZero { tick }, _) => {
                let msg = format!(
                    "{} (epoch {epoch}) exited with code 0 at tick {tick} while the run went on \
                     (nobody asked it to stop)",
                    child.label
                );
                with_log_tail(&child, msg)
            }
            (Failure::Died, Some(status)) => failure(&child, status),
            (Failure::Died, None) => format!("{} (epoch {epoch}) died", child.label),
        };
        child.wait_or_kill(Duration::from_secs(1));
        self.controller_failed(g, epoch, why, "");
    }

    /// The iceoryx2 nodes the dead controller of `epoch` left: removed before a successor
    /// comes. Bounded: iceoryx2 can wait forever on a storage the dead process left half-made.
    fn clean_dead_nodes(&mut self, g: usize, epoch: u32) {
        let cleaned = remove_dead_nodes(self.setup.domain, DEAD_NODE_LIMIT);
        self.event(
            g,
            EventKind::DeadNodesCleaned,
            json!({ "epoch": epoch, "nodes": cleaned, "finished": cleaned.is_some() }),
        );
    }

    /// Group `g`'s controller `epoch`, brought in by a swap from `from`, failed on probation
    /// `after` it took over: the group's restart (if `restarting`: a rollback is one of
    /// `max-restarts`) runs the program it replaced, and the swap is answered as failed.
    fn rolled_back(
        &mut self,
        g: usize,
        epoch: u32,
        from: u32,
        after: Duration,
        restarting: bool,
        why: &str,
    ) {
        let first = why.lines().next().unwrap_or_default();
        let then = if restarting {
            format!(
                "the swap is rolled back: the group's restart runs epoch {from}'s program and \
                 settings"
            )
        } else {
            "no restart is allowed ([supervision]), so the run ends".to_owned()
        };
        let message = format!(
            "the new controller (epoch {epoch}) failed {:.1} s after it took over: {first}; \
             {then}",
            after.as_secs_f64(),
        );
        for r in &mut self.groups[g].retiring {
            if let (true, Some(reply)) = (r.successor == epoch, r.reply.take()) {
                answer(reply, false, from, epoch, r.at_tick, &message);
            }
        }
        self.event(
            g,
            EventKind::SwapRolledBack,
            json!({ "epoch": epoch, "to_program_of": from, "why": message }),
        );
        let named = self.groups[g].named(self.several());
        notice(&format!("fleet: warning: {named}{message}"));
    }

    /// Restart number `restart` of group `g`: the program and settings of `like`, under a
    /// new epoch, rebuilding from the measured state (its activation attaches the group
    /// again).
    fn start_restart(&mut self, g: usize, like: u32, restart: u32) -> Result<(), String> {
        let epoch = self.next_epoch;
        self.launches.insert(epoch, self.launch_of(like));
        let pid = self
            .bring_in(epoch, Purpose::Restart, Takeover::Rebuild, 0)
            .map_err(|e| format!("cannot restart the controller: {e}"))?;
        let program = self.program_of(epoch).to_json();
        self.event(
            g,
            EventKind::ControllerRestarted,
            json!({ "epoch": epoch, "restart": restart, "pid": pid, "program": program }),
        );
        let group = self.groups[g].named(self.several());
        notice(&format!(
            "fleet: {group}restarting the controller as epoch {epoch} (restart {restart} of at \
             most {})",
            self.setup.scenario.supervision.max_restarts
        ));
        Ok(())
    }

    /// Why the group ends the run (`why`: the failure reported last).
    fn give_up(&self, kind: GiveUp, why: &str) -> String {
        match kind {
            GiveUp::ActiveFailed => why.to_owned(),
            GiveUp::RestartRefused | GiveUp::RestartFailed => {
                format!("the restarted controller failed: {why}")
            }
            GiveUp::RestartNeverReady { epoch } => format!(
                "the restarted controller (epoch {epoch}) never became ready within the \
                 startup timeout ({:.1} s) and was killed; its robots stood stopped",
                self.setup.startup_timeout.as_secs_f64()
            ),
        }
    }
}
