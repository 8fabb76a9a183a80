//! The join's decisions, without processes or a link (sans-I/O, as the manager's
//! `supervise/core`): what the exit of its controller in charge or of a swap's standby means,
//! and when the one in charge is hung (the hung rule the join applies, `HangWatch`). The
//! serving loop (`serve.rs`) feeds it what it polled and does what it says.

use std::time::Instant;

use crate::supervise::core::hang::HangWatch;

/// The join's controllers by epoch: the one in charge, and a swap's standby beside it.
#[derive(Debug, Default)]
pub struct JoinSide {
    pub active: Option<u32>,
    pub standby: Option<u32>,
    hang: HangWatch,
    /// The epoch killed as hung (its exit is reported so).
    hung: Option<u32>,
}

/// What an exit of the controller in charge means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActiveExit {
    /// The run ended and it exited 0: the join is done (the standby, if any, waited for).
    RunOver,
    /// It handed over to the standby `to` (a swap): the standby is in charge.
    HandedOver { from: u32, to: u32 },
    /// It failed (`hung`: the join killed it as hung): reported; a standby is stopped (it
    /// cannot get a handover now); the join waits for the run's next epoch.
    Failed {
        epoch: u32,
        hung: bool,
        stop_standby: bool,
    },
}

impl JoinSide {
    /// The run's manager ordered the group's controller under `epoch` (any other stopped).
    pub fn started(&mut self, epoch: u32) {
        self.active = Some(epoch);
        self.standby = None;
    }

    /// The epoch to kill as hung at `now`, `states` and `commands` relayed so far: the one
    /// in charge, once it answered, quiet for the hung rule while states came; never while
    /// a standby is beside it (it is handing over).
    pub fn hung(&mut self, now: Instant, states: u64, commands: u64) -> Option<u32> {
        let epoch = self.active?;
        if self.standby.is_some() || !self.hang.hung(now, epoch, states, commands) {
            return None;
        }
        self.hung = Some(epoch);
        Some(epoch)
    }

    /// The controller in charge exited (`clean`: 0), the run's end seen or not.
    pub fn active_exited(&mut self, clean: bool, end_seen: bool) -> Option<ActiveExit> {
        let epoch = self.active?;
        if clean && end_seen {
            return Some(ActiveExit::RunOver);
        }
        if let (true, Some(to)) = (clean, self.standby) {
            self.active = self.standby.take();
            return Some(ActiveExit::HandedOver { from: epoch, to });
        }
        self.active = None;
        let stop_standby = self.standby.take().is_some();
        let hung = self.hung.take() == Some(epoch);
        Some(ActiveExit::Failed {
            epoch,
            hung,
            stop_standby,
        })
    }

    /// The standby exited: its epoch, and whether the join has no controller now (it waits
    /// for an epoch).
    pub fn standby_exited(&mut self) -> Option<(u32, bool)> {
        let epoch = self.standby.take()?;
        Some((epoch, self.active.is_none()))
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;
    use crate::supervise::timing::HUNG_AFTER;

    fn serving(epoch: u32) -> JoinSide {
        let mut side = JoinSide::default();
        side.started(epoch);
        side
    }

    #[test]
    fn an_exit_0_at_the_end_of_the_run_ends_the_join() {
        let mut side = serving(2);
        assert_eq!(side.active_exited(true, true), Some(ActiveExit::RunOver));
    }

    #[test]
    fn an_exit_0_beside_a_standby_is_its_handover() {
        let mut side = serving(2);
        side.standby = Some(5);
        let handed = ActiveExit::HandedOver { from: 2, to: 5 };
        assert_eq!(side.active_exited(true, false), Some(handed));
        assert_eq!((side.active, side.standby), (Some(5), None));
    }

    #[test]
    fn a_crash_is_reported_and_a_standby_stopped() {
        let mut side = serving(2);
        side.standby = Some(5);
        let failed = ActiveExit::Failed {
            epoch: 2,
            hung: false,
            stop_standby: true,
        };
        assert_eq!(side.active_exited(false, false), Some(failed));
        assert_eq!((side.active, side.standby), (None, None));
        assert_eq!(side.active_exited(false, false), None, "nothing in charge");
    }

    #[test]
    fn an_exit_0_nobody_asked_for_is_a_failure() {
        let mut side = serving(2);
        let out = side.active_exited(true, false);
        assert!(matches!(out, Some(ActiveExit::Failed { epoch: 2, .. })));
    }

    #[test]
    fn a_hung_controller_is_killed_and_its_exit_said_so() {
        let t0 = Instant::now();
        let mut side = serving(3);
        assert_eq!(side.hung(t0, 10, 0), None);
        assert_eq!(side.hung(t0, 11, 1), None, "it answered");
        let later = t0 + HUNG_AFTER + Duration::from_millis(10);
        assert_eq!(side.hung(later, 20, 1), Some(3));
        let failed = ActiveExit::Failed {
            epoch: 3,
            hung: true,
            stop_standby: false,
        };
        assert_eq!(side.active_exited(false, false), Some(failed));
    }

    #[test]
    fn a_controller_handing_over_is_never_taken_for_hung() {
        let t0 = Instant::now();
        let mut side = serving(3);
        side.standby = Some(4);
        side.hung(t0, 10, 0);
        side.hung(t0, 11, 1);
        let later = t0 + HUNG_AFTER * 3;
        assert_eq!(side.hung(later, 40, 1), None);
    }

    #[test]
    fn a_standby_that_exits_is_reported_with_whether_the_join_waits() {
        let mut side = serving(3);
        side.standby = Some(4);
        assert_eq!(side.standby_exited(), Some((4, false)));
        assert_eq!(side.standby_exited(), None);
        let mut alone = JoinSide {
            standby: Some(6),
            ..Default::default()
        };
        assert_eq!(alone.standby_exited(), Some((6, true)));
    }
}
