//! Restarts: the backoff (doubled per restart, bounded), `max-restarts`, and the restart
//! that is due.

use std::time::{Duration, Instant};

use fleet_protocol::ranges;
use fleet_protocol::scenario::RestartPolicy;

use super::{Action, GroupCore};

impl GroupCore {
    /// Schedules a restart after the backoff if `[supervision]` allows the group one more,
    /// and detaches the group meanwhile if another group drives (lockstep goes on with
    /// those); false if not allowed.
    pub(super) fn schedule_restart(
        &mut self,
        now: Instant,
        others_drive: bool,
        out: &mut Vec<Action>,
    ) -> bool {
        if !self.may_restart() {
            return false;
        }
        self.restart_at = Some(now + self.backoff());
        if others_drive {
            // Epoch 0: whichever the sim has in charge or pending. The group has no live
            // controller now, and the sim may never have switched to the one that failed (a
            // restart that died before it took over) or may have switched already to a
            // swap's standby that is killed with the failed one.
            out.push(Action::Detach { epoch: 0 });
        }
        true
    }

    /// Whether `[supervision]` allows the group one more restart.
    pub fn may_restart(&self) -> bool {
        self.rules.restart != RestartPolicy::Never && self.restarts < self.rules.max_restarts
    }

    /// The wait before the next restart: doubled per restart, at most the longest backoff
    /// allowed (no overflow).
    pub fn backoff(&self) -> Duration {
        let doublings = self.restarts.min(32) as i32;
        let backoff = (self.rules.backoff * 2f64.powi(doublings)).min(ranges::MAX_BACKOFF_S);
        Duration::from_secs_f64(backoff)
    }

    /// A restart whose backoff is over (and no standby in flight): the program and settings
    /// of the controller it replaces, or for a swap rolled back, of the one before.
    pub(super) fn due_restart(&mut self, now: Instant, out: &mut Vec<Action>) {
        if self.restart_at.is_none_or(|at| now < at) || self.standby.is_some() {
            return;
        }
        self.restart_at = None;
        self.restarts += 1;
        let like = self.rollback_to.take().unwrap_or(self.failed_epoch);
        out.push(Action::StartRestart {
            like,
            restart: self.restarts,
        });
    }
}
