//! The standby being brought in: in charge once the sim switched to it; dropped if it died,
//! was refused or did not take over in time (the controller in charge stays, or for a
//! restart, the next restart or the give-up).

use std::time::Instant;

use super::{Action, Failure, GiveUp, GroupCore, Probation, Role, StandbyFailure};

impl GroupCore {
    /// The sim switched the group to its standby: it is in charge now; a swap's is on
    /// probation.
    pub(super) fn promote(&mut self, now: Instant, out: &mut Vec<Action>) {
        let switched = self.seen.sim_active;
        let Some(sb) = self.standby.take_if(|s| s.epoch == switched) else {
            return;
        };
        let from = if self.active != 0 {
            self.active
        } else {
            self.failed_epoch
        };
        if self.active != 0 && sb.role.is_swap() {
            self.probation = Some(Probation {
                from: self.active,
                epoch: sb.epoch,
                since: now,
            });
        }
        out.push(Action::Promote {
            from,
            to: sb.epoch,
            tick: self.seen.tick,
            role: sb.role,
        });
        self.active = sb.epoch;
        self.watchdog_since = None;
        self.exit_zero_since = None;
        self.active_died = sb.exited;
        self.active_refused = sb.refused;
    }

    /// A standby that exited, was refused or is too slow is dropped. True when the group
    /// gives up (a restart that cannot be retried).
    pub(super) fn check_standby(
        &mut self,
        now: Instant,
        others_drive: bool,
        out: &mut Vec<Action>,
    ) -> bool {
        let Some(sb) = self.standby else {
            return false;
        };
        let too_slow = now.saturating_duration_since(sb.since) > self.rules.startup_timeout;
        let why = match (sb.exited, sb.refused) {
            (true, _) => StandbyFailure::Exited,
            (false, Some(refusal)) => StandbyFailure::Refused(refusal),
            (false, None) if too_slow => StandbyFailure::TimedOut,
            (false, None) => return false,
        };
        self.standby = None;
        if why != StandbyFailure::Exited {
            out.push(Action::Kill { epoch: sb.epoch });
        }
        if self.active != 0 {
            out.push(Action::Activate { epoch: self.active }); // withdraw the pending switch
        }
        out.push(Action::StandbyFailed {
            epoch: sb.epoch,
            role: sb.role,
            why,
            active: self.active,
        });
        let give_up = match (sb.role, why) {
            (Role::Restart, StandbyFailure::Refused(_)) => Some(GiveUp::RestartRefused),
            (Role::Restart, StandbyFailure::TimedOut) => {
                Some(GiveUp::RestartNeverReady { epoch: sb.epoch })
            }
            (Role::Restart, StandbyFailure::Exited) => {
                // One more failure: restarted again while [supervision] allows.
                self.failed_epoch = sb.epoch;
                out.push(Action::ControllerFailed {
                    epoch: sb.epoch,
                    failure: Failure::Died,
                    restarted: true,
                });
                let again = self.schedule_restart(now, others_drive, out);
                (!again).then_some(GiveUp::RestartFailed)
            }
            (Role::Scripted(_) | Role::Cli, _) => None,
        };
        if let Some(g) = give_up {
            out.push(Action::GiveUp(g));
        }
        give_up.is_some()
    }
}
