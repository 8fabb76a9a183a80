//! The hung rule where the sim's watchdog cannot decide: on a remote group's host (`fleet
//! join`), over a slow link, the sim's watchdog cannot tell a hung controller from a late
//! one, so the join watches its controller in charge itself: once it has answered, no command
//! sample for [`HUNG_AFTER`] while states keep arriving. The time is an argument.

use std::time::Instant;

use crate::supervise::timing::HUNG_AFTER;

/// The watch of one controller in charge, by the counts of states and commands relayed.
#[derive(Debug, Default)]
pub struct HangWatch {
    epoch: u32,
    commands: u64,
    /// States relayed when the last command came (or the epoch was first seen).
    states: u64,
    since: Option<Instant>,
    /// The controller has sent a command since it started.
    answered: bool,
}

impl HangWatch {
    /// Whether the controller of `epoch` is hung at `now`, `states` and `commands` relayed
    /// so far; true once per epoch.
    pub fn hung(&mut self, now: Instant, epoch: u32, states: u64, commands: u64) -> bool {
        if epoch != self.epoch {
            *self = Self {
                epoch,
                commands,
                states,
                since: Some(now),
                answered: false,
            };
            return false;
        }
        if commands != self.commands {
            self.commands = commands;
            self.states = states;
            self.since = Some(now);
            self.answered = true;
            return false;
        }
        let quiet = self
            .since
            .is_some_and(|t| now.saturating_duration_since(t) > HUNG_AFTER);
        // Two states at least: one may be the one it is still answering.
        if self.answered && quiet && states >= self.states + 2 {
            self.since = None; // once per epoch
            self.answered = false;
            return true;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;

    #[test]
    fn a_controller_that_answered_then_went_quiet_while_states_came_is_hung() {
        let t0 = Instant::now();
        let past = |n: u32| t0 + (HUNG_AFTER + Duration::from_millis(50)) * n;
        let mut w = HangWatch::default();
        assert!(!w.hung(t0, 2, 10, 0), "a new epoch starts the watch");
        assert!(
            !w.hung(past(1), 2, 50, 0),
            "it never answered: still starting up"
        );
        assert!(!w.hung(past(1), 2, 51, 1), "it answered");
        assert!(!w.hung(past(1), 2, 60, 1), "quiet, but not for long yet");
        assert!(
            w.hung(past(2), 2, 70, 1),
            "quiet for a second while states came"
        );
        assert!(!w.hung(past(3), 2, 90, 1), "reported once");
        assert!(!w.hung(past(3), 3, 90, 1), "the next epoch is watched anew");
    }

    #[test]
    fn a_quiet_controller_is_not_hung_when_no_state_comes() {
        let t0 = Instant::now();
        let mut w = HangWatch::default();
        w.hung(t0, 2, 10, 0);
        w.hung(t0, 2, 11, 1);
        let later = t0 + HUNG_AFTER * 2;
        assert!(
            !w.hung(later, 2, 12, 1),
            "one state more may be the one it answers"
        );
    }
}
