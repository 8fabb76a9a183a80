//! Watching each group's controllers each poll: a standby the sim switched to becomes the
//! group's active controller; a standby that died, was refused or never came up is dropped
//! (the old one stays in charge); an active controller that died or hung is replaced per
//! `[supervision]` (each group has its own restarts), the group detached meanwhile.

use std::time::{Duration, Instant};

use serde_json::json;

use super::group::{Probation, Retiring, PROBATION, RETIRE_LIMIT};
use super::swap_server::answer;
use super::{
    failure, notice, with_log_tail, Purpose, Standby, Supervisor, Takeover, EXIT_ZERO_HOLD,
    HUNG_AFTER,
};
use crate::cleanup::{remove_dead_nodes, DEAD_NODE_LIMIT};
use crate::launch::describe;

impl Supervisor<'_> {
    /// Process exits, promotion of a standby the sim switched to, hung, refused and failed
    /// controllers, and a restart that is due, group by group. An error ends the run (why,
    /// naming the group when the run has several).
    pub(super) fn watch_controllers(&mut self) -> Result<(), String> {
        for g in 0..self.groups.len() {
            if !self.groups[g].host.is_local() {
                continue; // the bridge's (supervise/remote.rs)
            }
            self.watch_group(g)
                .map_err(|why| format!("{}{why}", self.groups[g].named(self.several())))?;
        }
        Ok(())
    }

    fn watch_group(&mut self, g: usize) -> Result<(), String> {
        self.watch_retiring(g);
        self.promote_standby(g);
        self.check_standby(g)?;
        if let Some(why) = self.active_failure(g)? {
            self.replace_failed_active(g, why)?;
        }
        self.start_due_restart(g)
    }

    /// The sim switched group `g` to its standby: it is the group's active controller now.
    fn promote_standby(&mut self, g: usize) {
        let switched = self.seen(g).active_epoch();
        let Some(sb) = self.groups[g].standby.take_if(|s| s.epoch == switched) else {
            return;
        };
        let (epoch, tick) = (sb.epoch, self.status.tick);
        let group = &mut self.groups[g];
        let from = group
            .active
            .as_ref()
            .map_or(group.failed_epoch, |(e, _)| *e);
        let mut reply = None;
        let swap = !matches!(sb.purpose, Purpose::Restart);
        match sb.purpose {
            Purpose::Cli(Some(r)) => reply = Some(r),
            Purpose::Scripted(i) => group.next_script = i + 1,
            Purpose::Cli(None) | Purpose::Restart => {}
        }
        if let Some((old_epoch, old)) = group.active.take() {
            // The `fleet swap` is answered once the old one has handed over and exited, and
            // the new one is past its probation.
            group.retiring.push(Retiring {
                epoch: old_epoch,
                child: old,
                successor: epoch,
                at_tick: tick,
                reply: reply.take(),
                since: Instant::now(),
                outcome: None,
            });
            if swap {
                group.probation = Some(Probation {
                    from: old_epoch,
                    epoch,
                    since: Instant::now(),
                });
            }
        }
        let fields = json!({
            "from_epoch": from,
            "to_epoch": epoch,
            "tick": tick,
            "from_program": self.program_of(from).to_json(),
            "to_program": self.program_of(epoch).to_json(),
        });
        self.event(g, "swap-done", fields);
        let group = &mut self.groups[g];
        if let Some(reply) = reply {
            answer(reply, true, from, epoch, tick, "swapped");
        }
        group.active = Some((epoch, sb.child));
        group.watchdog_since = None;
        group.exit_zero_since = None;
    }

    /// The controllers of group `g` that a swap retired: one that exited is gone, and the
    /// `fleet swap` that retired it is answered once its successor is past [`PROBATION`]; one
    /// still there past [`RETIRE_LIMIT`] is killed, and the swap's handover counts as lost.
    fn watch_retiring(&mut self, g: usize) {
        let group = &mut self.groups[g];
        group.probation = group.probation.filter(|p| p.since.elapsed() < PROBATION);
        let on_probation = group.probation.map(|p| p.epoch);
        let retiring = std::mem::take(&mut group.retiring);
        for mut r in retiring {
            if r.outcome.is_none() {
                r.outcome = self.retiring_outcome(g, &mut r);
            }
            match (&r.outcome, on_probation == Some(r.successor)) {
                (Some(message), false) => {
                    if let Some(reply) = r.reply.take() {
                        answer(reply, true, r.epoch, r.successor, r.at_tick, message);
                    }
                }
                _ => self.groups[g].retiring.push(r),
            }
        }
    }

    /// How a retiring controller's handover went, once it has exited (or, past
    /// [`RETIRE_LIMIT`], been killed).
    fn retiring_outcome(&mut self, g: usize, r: &mut Retiring) -> Option<String> {
        match r.child.try_exit() {
            Some(status) if status.success() => Some("swapped".to_owned()),
            Some(status) => {
                let why = failure(&r.child, status);
                self.event(
                    g,
                    "retired-controller-failed",
                    json!({ "epoch": r.epoch, "why": why }),
                );
                Some(format!(
                    "swapped, but the handover may be lost: the old controller (epoch {}) \
                     {} while it handed over",
                    r.epoch,
                    describe(status)
                ))
            }
            None if r.since.elapsed() > RETIRE_LIMIT => {
                r.child.signal(libc::SIGKILL);
                r.child.wait_or_kill(Duration::from_secs(1));
                let why = format!(
                    "the old controller {} (epoch {}) had not handed over and exited {:.0} s \
                     after the swap: killed; the handover was lost, and epoch {} rebuilt its \
                     state from the measured state",
                    r.child.label,
                    r.epoch,
                    RETIRE_LIMIT.as_secs_f64(),
                    r.successor
                );
                self.event(
                    g,
                    "retired-controller-killed",
                    json!({ "epoch": r.epoch, "why": why }),
                );
                let group = self.groups[g].named(self.several());
                notice(&format!("fleet: warning: {group}{why}"));
                Some(format!("swapped, but {why}"))
            }
            None => None,
        }
    }

    /// A standby of group `g` that died, whose samples the sim refused, or that never came
    /// up: the old controller stays in charge. An error if it was a restart that cannot be
    /// retried.
    fn check_standby(&mut self, g: usize) -> Result<(), String> {
        let Some(epoch) = self.groups[g].standby.as_ref().map(|s| s.epoch) else {
            return Ok(());
        };
        let refused = self.refusal_of(epoch);
        let startup_timeout = self.setup.startup_timeout;
        let sb = self.groups[g].standby.as_mut().expect("checked");
        let exited = sb.child.try_exit();
        let too_slow = sb.since.elapsed() > startup_timeout;
        if exited.is_none() && refused.is_none() && !too_slow {
            return Ok(());
        }
        let mut sb: Standby = self.groups[g].standby.take().expect("checked");
        let why = match (exited, refused) {
            (Some(status), _) => failure(&sb.child, status),
            (None, Some(refusal)) => {
                sb.child.signal(libc::SIGKILL);
                with_log_tail(&sb.child, self.refused_message(sb.epoch, refusal))
            }
            (None, None) => {
                sb.child.signal(libc::SIGKILL);
                format!(
                    "the new controller ({}) did not take over within {:?}",
                    self.program_of(sb.epoch),
                    startup_timeout
                )
            }
        };
        sb.child.wait_or_kill(Duration::from_secs(1));
        let active = self.groups[g].active_epoch();
        if active != 0 {
            self.request_activation(g, active, 0); // withdraw the pending switch
        }
        let program = self.program_of(sb.epoch).to_json();
        self.event(
            g,
            "swap-failed",
            json!({ "epoch": sb.epoch, "program": program, "why": why }),
        );
        match sb.purpose {
            Purpose::Cli(Some(reply)) => answer(reply, false, active, sb.epoch, 0, &why),
            Purpose::Scripted(i) => self.groups[g].next_script = i + 1,
            Purpose::Restart if refused.is_some() => {
                // Restarting the same program would be refused the same way.
                return Err(format!("the restarted controller failed: {why}"));
            }
            Purpose::Restart if exited.is_none() => {
                return Err(format!(
                    "the restarted controller (epoch {}) never became ready within the \
                     startup timeout ({:.1} s) and was killed; its robots stood stopped",
                    sb.epoch,
                    startup_timeout.as_secs_f64()
                ))
            }
            Purpose::Restart => {
                // One more failure: restarted again while [supervision] allows.
                self.groups[g].failed_epoch = sb.epoch;
                self.controller_failed(g, sb.epoch, &why, "the restarted ");
                if !self.schedule_restart(g) {
                    return Err(format!("the restarted controller failed: {why}"));
                }
            }
            Purpose::Cli(None) => {}
        }
        Ok(())
    }

    /// Why group `g`'s active controller failed, if it did: it died, exited 0 while nobody
    /// asked it to, or hung (the sim's watchdog holds the group's robots). An error if the
    /// sim refuses its samples before it ever answered (restarting it would be refused the
    /// same way).
    fn active_failure(&mut self, g: usize) -> Result<Option<String>, String> {
        let run_ending = self.run_ending();
        let tick = self.status.tick;
        let (watchdog, sim_epoch) = (self.seen(g).watchdog(), self.seen(g).active_epoch());
        let standby = self.groups[g].standby.is_some();
        let epoch = match self.groups[g].active_epoch() {
            0 => return Ok(None),
            e => e,
        };
        if let Some(refusal) = self.refusal_of(epoch) {
            let why = self.refused_message(epoch, refusal);
            let (_, mut child) = self.groups[g].active.take().expect("checked");
            child.signal(libc::SIGKILL);
            child.wait_or_kill(Duration::from_secs(1));
            let why = with_log_tail(&child, why);
            self.controller_failed(g, epoch, &why, "");
            return Err(why);
        }
        let group = &mut self.groups[g];
        let (_, child) = group.active.as_mut().expect("checked");
        if let Some(status) = child.try_exit() {
            if !status.success() {
                return Ok(Some(failure(child, status)));
            }
            if run_ending {
                return Ok(None);
            }
            // Exit 0 is asked for only at the end of the run and when a swap retires the
            // controller: the sim says either before the state that causes it.
            let since = *group.exit_zero_since.get_or_insert_with(Instant::now);
            if since.elapsed() <= EXIT_ZERO_HOLD {
                return Ok(None);
            }
            let why = format!(
                "{} (epoch {epoch}) exited with code 0 at tick {tick} while the run went on \
                 (nobody asked it to stop)",
                child.label
            );
            return Ok(Some(with_log_tail(child, why)));
        }
        if watchdog && sim_epoch == epoch && !standby {
            let since = *group.watchdog_since.get_or_insert_with(Instant::now);
            if since.elapsed() > HUNG_AFTER {
                child.signal(libc::SIGKILL);
                return Ok(Some(format!(
                    "{} (epoch {epoch}) stopped answering: the sim's watchdog stopped its robots",
                    child.label
                )));
            }
        } else {
            group.watchdog_since = None;
        }
        Ok(None)
    }

    /// Group `g`'s active controller failed (`why`): cleaned up after, and a restart
    /// scheduled if `[supervision]` allows the group one (an error ends the run otherwise).
    /// A swap in flight loses its old controller: the standby cannot get a handover.
    fn replace_failed_active(&mut self, g: usize, why: String) -> Result<(), String> {
        let group = &mut self.groups[g];
        let (epoch, mut child) = group.active.take().expect("a failed active controller");
        group.failed_epoch = epoch;
        group.exit_zero_since = None;
        child.wait_or_kill(Duration::from_secs(1));
        self.controller_failed(g, epoch, &why, "");
        // Its iceoryx2 node is dead now: remove its ports and files before a successor comes.
        // Bounded: iceoryx2 can wait forever on a storage the dead process left half-made.
        let cleaned = remove_dead_nodes(self.setup.domain, DEAD_NODE_LIMIT);
        self.event(
            g,
            "dead-nodes-cleaned",
            json!({ "epoch": epoch, "nodes": cleaned, "finished": cleaned.is_some() }),
        );
        let restarting = self.schedule_restart(g);
        self.roll_back_failed_swap(g, epoch, &why, restarting);
        if !restarting {
            return Err(why);
        }
        if let Some(sb) = self.groups[g].standby.take() {
            let mut child = sb.child;
            child.signal(libc::SIGKILL);
            if let Purpose::Cli(Some(reply)) = sb.purpose {
                answer(
                    reply,
                    false,
                    epoch,
                    sb.epoch,
                    0,
                    "the active controller failed during the swap",
                );
            }
        }
        Ok(())
    }

    /// Group `g`'s controller `epoch`, brought in by a swap, failed on probation: the group's
    /// restart (if `restarting`: a rollback is one of `max-restarts`) runs the program it
    /// replaced, and the swap is answered as failed.
    fn roll_back_failed_swap(&mut self, g: usize, epoch: u32, why: &str, restarting: bool) {
        let group = &mut self.groups[g];
        let Some(p) = group.probation.take_if(|p| p.epoch == epoch) else {
            return;
        };
        let first = why.lines().next().unwrap_or_default();
        let then = if restarting {
            group.rollback_to = Some(p.from);
            format!(
                "the swap is rolled back: the group's restart runs epoch {}'s program and \
                 settings",
                p.from
            )
        } else {
            "no restart is allowed ([supervision]), so the run ends".to_owned()
        };
        let message = format!(
            "the new controller (epoch {epoch}) failed {:.1} s after it took over: {first}; \
             {then}",
            p.since.elapsed().as_secs_f64(),
        );
        for r in &mut group.retiring {
            if let (true, Some(reply)) = (r.successor == epoch, r.reply.take()) {
                answer(reply, false, p.from, epoch, r.at_tick, &message);
            }
        }
        self.event(
            g,
            "swap-rolled-back",
            json!({ "epoch": epoch, "to_program_of": p.from, "why": message }),
        );
        let named = self.groups[g].named(self.several());
        notice(&format!("fleet: warning: {named}{message}"));
    }

    /// A restart of group `g` whose backoff is over: the program and settings of the
    /// controller it replaces (or, for a swap rolled back, of the one before), under a new
    /// epoch, rebuilding from the measured state (its activation attaches the group again).
    fn start_due_restart(&mut self, g: usize) -> Result<(), String> {
        let group = &self.groups[g];
        if group.restart_at.is_none_or(|at| Instant::now() < at) || group.standby.is_some() {
            return Ok(());
        }
        let group = &mut self.groups[g];
        group.restart_at = None;
        group.restarts += 1;
        let (restarts, failed) = (group.restarts, group.failed_epoch);
        let failed = group.rollback_to.take().unwrap_or(failed);
        let epoch = self.next_epoch;
        let replaced = self.launch_of(failed);
        self.launches.insert(epoch, replaced);
        let pid = self
            .bring_in(epoch, Purpose::Restart, Takeover::Rebuild, 0)
            .map_err(|e| format!("cannot restart the controller: {e}"))?;
        let program = self.program_of(epoch).to_json();
        self.event(
            g,
            "controller-restarted",
            json!({ "epoch": epoch, "restart": restarts, "pid": pid, "program": program }),
        );
        let group = self.groups[g].named(self.several());
        notice(&format!(
            "fleet: {group}restarting the controller as epoch {epoch} (restart {restarts} of at \
             most {})",
            self.setup.scenario.supervision.max_restarts
        ));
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
    ) -> Result<u32, String> {
        self.next_epoch = self.next_epoch.max(epoch + 1);
        let g = self.launch_of(epoch).group;
        let child = match self.spawn_controller(epoch, takeover) {
            Ok(child) => child,
            Err(e) => {
                let why = format!("cannot start {}: {e:#}", self.program_of(epoch));
                if let Purpose::Cli(Some(reply)) = purpose {
                    answer(reply, false, self.groups[g].active_epoch(), epoch, 0, &why);
                }
                return Err(why);
            }
        };
        let pid = child.pid();
        self.request_activation(g, epoch, not_before_tick);
        self.groups[g].standby = Some(Standby {
            epoch,
            child,
            purpose,
            since: Instant::now(),
        });
        Ok(pid)
    }
}
