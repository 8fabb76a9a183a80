//! Watching the controllers each poll: a standby the sim switched to becomes the active
//! controller; a standby that died, was refused or never came up is dropped (the old one
//! stays in charge); an active controller that died or hung is replaced per `[supervision]`.

use std::time::{Duration, Instant};

use serde_json::json;

use super::swap_server::answer;
use super::{
    failure, notice, with_log_tail, Purpose, Standby, Supervisor, Takeover, EXIT_ZERO_HOLD,
    HUNG_AFTER,
};
use crate::cleanup::{remove_dead_nodes, DEAD_NODE_LIMIT};

impl Supervisor<'_> {
    /// Process exits, promotion of a standby the sim switched to, hung, refused and failed
    /// controllers, and a restart that is due. An error ends the run (why).
    pub(super) fn watch_controllers(&mut self) -> Result<(), String> {
        self.retiring.retain_mut(|c| c.try_exit().is_none());
        self.promote_standby();
        self.check_standby()?;
        if let Some(why) = self.active_failure()? {
            self.replace_failed_active(why)?;
        }
        self.start_due_restart()
    }

    /// The sim switched to the standby: it is the active controller now.
    fn promote_standby(&mut self) {
        let Some(sb) = self
            .standby
            .take_if(|s| s.epoch == self.status.active_epoch)
        else {
            return;
        };
        let (epoch, tick) = (sb.epoch, self.status.tick);
        let from = self.active.as_ref().map_or(self.failed_epoch, |(e, _)| *e);
        if let Some((_, old)) = self.active.take() {
            self.retiring.push(old);
        }
        self.events.log(
            self.status.sim_time,
            "swap-done",
            json!({
                "from_epoch": from,
                "to_epoch": epoch,
                "tick": tick,
                "from_program": self.program_of(from).to_json(),
                "to_program": self.program_of(epoch).to_json(),
            }),
        );
        match sb.purpose {
            Purpose::Cli(Some(reply)) => answer(reply, true, from, epoch, tick, "swapped"),
            Purpose::Scripted(i) => self.next_script = i + 1,
            Purpose::Cli(None) | Purpose::Restart => {}
        }
        self.active = Some((epoch, sb.child));
        self.watchdog_since = None;
        self.exit_zero_since = None;
    }

    /// A standby that died, whose samples the sim refused, or that never came up: the old
    /// controller stays in charge. An error if it was a restart that cannot be retried.
    fn check_standby(&mut self) -> Result<(), String> {
        let Some(epoch) = self.standby.as_ref().map(|s| s.epoch) else {
            return Ok(());
        };
        let refused = self.refusal_of(epoch);
        let sb = self.standby.as_mut().expect("checked");
        let exited = sb.child.try_exit();
        let too_slow = sb.since.elapsed() > self.setup.startup_timeout;
        if exited.is_none() && refused.is_none() && !too_slow {
            return Ok(());
        }
        let mut sb = self.standby.take().expect("checked");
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
                    self.setup.startup_timeout
                )
            }
        };
        sb.child.wait_or_kill(Duration::from_secs(1));
        let active = self.active.as_ref().map_or(0, |(e, _)| *e);
        self.request_activation(active, 0); // withdraw the pending switch
        self.events.log(
            self.status.sim_time,
            "swap-failed",
            json!({ "epoch": sb.epoch, "program": self.program_of(sb.epoch).to_json(), "why": why }),
        );
        match sb.purpose {
            Purpose::Cli(Some(reply)) => answer(reply, false, active, sb.epoch, 0, &why),
            Purpose::Scripted(i) => self.next_script = i + 1,
            Purpose::Restart if refused.is_some() => {
                // Restarting the same program would be refused the same way.
                return Err(format!("the restarted controller failed: {why}"));
            }
            Purpose::Restart if exited.is_none() => {
                return Err(format!(
                    "the restarted controller (epoch {}) never became ready within the \
                     startup timeout ({:.1} s) and was killed; the fleet stood stopped",
                    sb.epoch,
                    self.setup.startup_timeout.as_secs_f64()
                ))
            }
            Purpose::Restart => {
                // One more failure: restarted again while [supervision] allows.
                self.failed_epoch = sb.epoch;
                self.controller_failed(sb.epoch, &why, "the restarted ");
                if !self.schedule_restart() {
                    return Err(format!("the restarted controller failed: {why}"));
                }
            }
            Purpose::Cli(None) => {}
        }
        Ok(())
    }

    /// Why the active controller failed, if it did: it died, exited 0 while nobody asked it
    /// to, or hung (the sim's watchdog holds the fleet). An error if the sim refuses its
    /// samples before it ever answered (restarting it would be refused the same way).
    fn active_failure(&mut self) -> Result<Option<String>, String> {
        let run_ending = self.run_ending();
        let (tick, watchdog, active_epoch) = (
            self.status.tick,
            self.status.watchdog_active != 0,
            self.status.active_epoch,
        );
        let standby = self.standby.is_some();
        let Some((epoch, _)) = self.active.as_ref() else {
            return Ok(None);
        };
        let epoch = *epoch;
        if let Some(refusal) = self.refusal_of(epoch) {
            let why = self.refused_message(epoch, refusal);
            let (_, mut child) = self.active.take().expect("checked");
            child.signal(libc::SIGKILL);
            child.wait_or_kill(Duration::from_secs(1));
            let why = with_log_tail(&child, why);
            self.controller_failed(epoch, &why, "");
            return Err(why);
        }
        let (_, child) = self.active.as_mut().expect("checked");
        if let Some(status) = child.try_exit() {
            if !status.success() {
                return Ok(Some(failure(child, status)));
            }
            if run_ending {
                return Ok(None);
            }
            // Exit 0 is asked for only at the end of the run and when a swap retires the
            // controller: the sim says either before the state that causes it.
            let since = *self.exit_zero_since.get_or_insert_with(Instant::now);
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
        if watchdog && active_epoch == epoch && !standby {
            let since = *self.watchdog_since.get_or_insert_with(Instant::now);
            if since.elapsed() > HUNG_AFTER {
                child.signal(libc::SIGKILL);
                return Ok(Some(format!(
                    "{} (epoch {epoch}) stopped answering: the sim's watchdog stopped the fleet",
                    child.label
                )));
            }
        } else {
            self.watchdog_since = None;
        }
        Ok(None)
    }

    /// The active controller failed (`why`): cleaned up after, and a restart scheduled if
    /// `[supervision]` allows one (an error ends the run otherwise). A swap in flight loses
    /// its old controller: the standby cannot get a handover.
    fn replace_failed_active(&mut self, why: String) -> Result<(), String> {
        let (epoch, mut child) = self.active.take().expect("a failed active controller");
        self.failed_epoch = epoch;
        self.exit_zero_since = None;
        child.wait_or_kill(Duration::from_secs(1));
        self.controller_failed(epoch, &why, "");
        // Its iceoryx2 node is dead now: remove its ports and files before a successor comes.
        // Bounded: iceoryx2 can wait forever on a storage the dead process left half-made.
        let cleaned = remove_dead_nodes(self.setup.domain, DEAD_NODE_LIMIT);
        self.events.log(
            self.status.sim_time,
            "dead-nodes-cleaned",
            json!({ "epoch": epoch, "nodes": cleaned, "finished": cleaned.is_some() }),
        );
        if !self.schedule_restart() {
            return Err(why);
        }
        if let Some(sb) = self.standby.take() {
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

    /// A restart whose backoff is over: the program and settings of the controller it
    /// replaces, under a new epoch, rebuilding from the measured state.
    fn start_due_restart(&mut self) -> Result<(), String> {
        if self.restart_at.is_none_or(|at| Instant::now() < at) || self.standby.is_some() {
            return Ok(());
        }
        self.restart_at = None;
        self.restarts += 1;
        let epoch = self.next_epoch;
        let replaced = self.launch_of(self.failed_epoch);
        self.launches.insert(epoch, replaced);
        let pid = self
            .bring_in(epoch, Purpose::Restart, Takeover::Rebuild, 0)
            .map_err(|e| format!("cannot restart the controller: {e}"))?;
        self.events.log(
            self.status.sim_time,
            "controller-restarted",
            json!({
                "epoch": epoch,
                "restart": self.restarts,
                "pid": pid,
                "program": self.program_of(epoch).to_json(),
            }),
        );
        notice(&format!(
            "fleet: restarting the controller as epoch {epoch} (restart {} of at most {})",
            self.restarts, self.setup.scenario.supervision.max_restarts
        ));
        Ok(())
    }

    /// The one sequence that brings in a new controller: the epoch's program started from
    /// its launch (already in `launches`), the sim asked to switch to it from
    /// `not_before_tick`, and it held as the standby until the sim switches. The epoch is
    /// taken (`next_epoch` moves on) whether or not the start succeeds. Returns its pid, or
    /// why it could not start (a `fleet swap` that asked for it is answered so).
    pub(super) fn bring_in(
        &mut self,
        epoch: u32,
        purpose: Purpose,
        takeover: Takeover,
        not_before_tick: u64,
    ) -> Result<u32, String> {
        self.next_epoch = self.next_epoch.max(epoch + 1);
        let child = match self.spawn_controller(epoch, takeover) {
            Ok(child) => child,
            Err(e) => {
                let why = format!("cannot start {}: {e:#}", self.program_of(epoch));
                if let Purpose::Cli(Some(reply)) = purpose {
                    let active = self.active.as_ref().map_or(0, |(e, _)| *e);
                    answer(reply, false, active, epoch, 0, &why);
                }
                return Err(why);
            }
        };
        let pid = child.pid();
        self.request_activation(epoch, not_before_tick);
        self.standby = Some(Standby {
            epoch,
            child,
            purpose,
            since: Instant::now(),
        });
        Ok(pid)
    }
}
