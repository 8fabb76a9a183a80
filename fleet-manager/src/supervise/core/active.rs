//! The controller in charge: a crash, an exit 0 nobody asked for, a hang, refused samples;
//! and what follows its failure (the restart's schedule, a swap rolled back, the give-up).

use std::time::Instant;

use fleet_protocol::wire::Refusal;

use super::{Action, Failure, GiveUp, GroupCore};
use crate::supervise::timing::{EXIT_ZERO_HOLD, HUNG_AFTER};

impl GroupCore {
    /// A controller of the group exited: the standby, or the one in charge. (A retiring
    /// one's exit is the loop's.)
    pub(super) fn exited(&mut self, now: Instant, epoch: u32, clean: bool) {
        if let Some(sb) = self.standby.as_mut().filter(|s| s.epoch == epoch) {
            sb.exited = true;
        } else if epoch == self.active && epoch != 0 {
            if clean {
                // Exit 0 is asked for only at the end of the run and when a swap retires the
                // controller: the sim says either before the state that causes it, so it is
                // held for that word.
                self.exit_zero_since.get_or_insert(now);
            } else {
                self.active_died = true;
            }
        }
    }

    pub(super) fn refused(&mut self, epoch: u32, refusal: Refusal) {
        if let Some(sb) = self.standby.as_mut().filter(|s| s.epoch == epoch) {
            sb.refused = Some(refusal);
        } else if epoch == self.active && epoch != 0 {
            self.active_refused = Some(refusal);
        }
    }

    /// Why the controller in charge failed, if it did. Refused samples end the run at once
    /// (the give-up is pushed here); a hung one is killed.
    pub(super) fn active_failure(
        &mut self,
        now: Instant,
        out: &mut Vec<Action>,
    ) -> Option<Failure> {
        let epoch = self.active;
        if epoch == 0 {
            return None;
        }
        if let Some(refusal) = self.active_refused {
            self.active = 0;
            out.push(Action::Kill { epoch });
            out.push(Action::ControllerFailed {
                epoch,
                failure: Failure::Refused(refusal),
                restarted: false,
            });
            out.push(Action::GiveUp(GiveUp::ActiveFailed));
            return None;
        }
        if self.active_died {
            return Some(Failure::Died);
        }
        if let Some(since) = self.exit_zero_since {
            let held = now.saturating_duration_since(since) <= EXIT_ZERO_HOLD;
            return (!self.seen.run_ending && !held).then_some(Failure::ExitZero {
                tick: self.seen.tick,
            });
        }
        let held = self.seen.watchdog && self.seen.sim_active == epoch && self.standby.is_none();
        if !held {
            self.watchdog_since = None;
            return None;
        }
        let since = *self.watchdog_since.get_or_insert(now);
        if now.saturating_duration_since(since) > HUNG_AFTER {
            out.push(Action::Kill { epoch });
            return Some(Failure::Hung);
        }
        None
    }

    /// The controller in charge failed: reported, a restart scheduled if `[supervision]`
    /// allows one (else the give-up), a swap on probation rolled back, and a swap in flight
    /// abandoned (its standby cannot get a handover now).
    pub(super) fn replace_failed_active(
        &mut self,
        now: Instant,
        failure: Failure,
        others_drive: bool,
        out: &mut Vec<Action>,
    ) {
        let epoch = std::mem::take(&mut self.active);
        self.failed_epoch = epoch;
        self.exit_zero_since = None;
        self.watchdog_since = None;
        self.active_died = false;
        out.push(Action::ControllerFailed {
            epoch,
            failure,
            restarted: false,
        });
        out.push(Action::CleanDeadNodes { epoch });
        let restarting = self.schedule_restart(now, others_drive, out);
        if let Some(p) = self.probation.take_if(|p| p.epoch == epoch) {
            if restarting {
                self.rollback_to = Some(p.from);
            }
            out.push(Action::RolledBack {
                epoch,
                from: p.from,
                after: now.saturating_duration_since(p.since),
                restarting,
            });
        }
        if !restarting {
            out.push(Action::GiveUp(GiveUp::ActiveFailed));
            return;
        }
        if let Some(sb) = self.standby.take() {
            out.push(Action::StandbyAbandoned {
                epoch: sb.epoch,
                role: sb.role,
                active: epoch,
            });
        }
    }
}
