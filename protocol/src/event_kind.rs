//! The kinds of event in a run's `events.jsonl`, one word each. Users' scripts read the
//! words (`"event": "swap-done"`), so each stays exactly as it is; the manager and the sim
//! write them through this enum only, and a test holds each variant to its word.

use serde::{Deserialize, Serialize};

/// One kind of line in `events.jsonl` (the manager's supervision, and the sim's located
/// events it copies in).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EventKind {
    /// A group's first controller was started (locally, or by its join).
    ControllerStarted,
    /// A controller failed (died, hung, exited 0 unasked, refused), or the run did.
    ControllerFailed,
    /// A failed controller was started again under a new epoch.
    ControllerRestarted,
    /// The iceoryx2 nodes a dead controller left were removed.
    DeadNodesCleaned,
    /// A join was refused (no group for it); the run goes on.
    JoinRefused,
    /// A controller a swap retired failed while it handed over.
    RetiredControllerFailed,
    /// A controller a swap retired did not exit in time and was killed.
    RetiredControllerKilled,
    /// A swap's standby is being brought in.
    SwapRequested,
    /// The sim switched a group to its standby.
    SwapDone,
    /// A swap's standby did not take over (the old controller stays).
    SwapFailed,
    /// A `fleet swap` whose settings were bad: nothing was started.
    SwapRefused,
    /// A swap's new controller failed on probation: the restart runs the old program.
    SwapRolledBack,
    /// The sim failed (died, hung, stopped).
    SimFailed,
    /// The run was interrupted by a signal.
    Interrupted,
    /// A process that left a child's process group was stopped.
    StrayStopped,
    /// The sim's event line the manager could not take as one (a line too long, a word it
    /// does not know).
    SimEvent,
    /// A line of the sim's events that is not JSON.
    SimEventUnreadable,
    /// Realtime: a tick's commands came after its deadline (the sim's).
    DeadlineMiss,
    /// Realtime: the sim's own step overran its period (the sim's).
    SimOverrun,
    /// The count of deadline misses past the ones listed (the sim's).
    DeadlineMissesNotListed,
    /// The count of sim overruns past the ones listed (the sim's).
    SimOverrunsNotListed,
}

impl EventKind {
    /// Every kind, for the tests that hold each to its word.
    pub const ALL: [Self; 21] = [
        Self::ControllerStarted,
        Self::ControllerFailed,
        Self::ControllerRestarted,
        Self::DeadNodesCleaned,
        Self::JoinRefused,
        Self::RetiredControllerFailed,
        Self::RetiredControllerKilled,
        Self::SwapRequested,
        Self::SwapDone,
        Self::SwapFailed,
        Self::SwapRefused,
        Self::SwapRolledBack,
        Self::SimFailed,
        Self::Interrupted,
        Self::StrayStopped,
        Self::SimEvent,
        Self::SimEventUnreadable,
        Self::DeadlineMiss,
        Self::SimOverrun,
        Self::DeadlineMissesNotListed,
        Self::SimOverrunsNotListed,
    ];

    /// The word in `events.jsonl`'s `"event"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::ControllerStarted => "controller-started",
            Self::ControllerFailed => "controller-failed",
            Self::ControllerRestarted => "controller-restarted",
            Self::DeadNodesCleaned => "dead-nodes-cleaned",
            Self::JoinRefused => "join-refused",
            Self::RetiredControllerFailed => "retired-controller-failed",
            Self::RetiredControllerKilled => "retired-controller-killed",
            Self::SwapRequested => "swap-requested",
            Self::SwapDone => "swap-done",
            Self::SwapFailed => "swap-failed",
            Self::SwapRefused => "swap-refused",
            Self::SwapRolledBack => "swap-rolled-back",
            Self::SimFailed => "sim-failed",
            Self::Interrupted => "interrupted",
            Self::StrayStopped => "stray-stopped",
            Self::SimEvent => "sim-event",
            Self::SimEventUnreadable => "sim-event-unreadable",
            Self::DeadlineMiss => "deadline-miss",
            Self::SimOverrun => "sim-overrun",
            Self::DeadlineMissesNotListed => "deadline-misses-not-listed",
            Self::SimOverrunsNotListed => "sim-overruns-not-listed",
        }
    }

    /// The kind whose word is `word`; `None` for any other word.
    pub fn parse(word: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.as_str() == word)
    }
}

impl std::fmt::Display for EventKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_event_kind_is_its_word_as_it_was() {
        let words = [
            "controller-started",
            "controller-failed",
            "controller-restarted",
            "dead-nodes-cleaned",
            "join-refused",
            "retired-controller-failed",
            "retired-controller-killed",
            "swap-requested",
            "swap-done",
            "swap-failed",
            "swap-refused",
            "swap-rolled-back",
            "sim-failed",
            "interrupted",
            "stray-stopped",
            "sim-event",
            "sim-event-unreadable",
            "deadline-miss",
            "sim-overrun",
            "deadline-misses-not-listed",
            "sim-overruns-not-listed",
        ];
        assert_eq!(EventKind::ALL.len(), words.len());
        for (kind, word) in EventKind::ALL.into_iter().zip(words) {
            assert_eq!(kind.as_str(), word);
            assert_eq!(EventKind::parse(word), Some(kind));
            assert_eq!(serde_json::to_string(&kind).unwrap(), format!("\"{word}\""));
        }
        assert_eq!(EventKind::parse("Swap-Done"), None);
    }
}
