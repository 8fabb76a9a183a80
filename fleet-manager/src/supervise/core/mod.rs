//! The supervisor's core for one controller group: a state machine with no processes, no
//! iceoryx2, no Zenoh and no clock of its own (sans-I/O, as quinn-proto, h2 and the sim's
//! `Intake`). The loop around it (`supervise/watch.rs`) turns what it polled into
//! [`Event`]s, hands them in with the time, and performs the [`Action`]s that come out:
//! starting, killing, activating, detaching, answering swaps, logging. Everything it decides
//! (promotion, a standby that failed, a crash, a hang, an unasked exit 0, the backoff, the
//! give-up, a swap rolled back) is unit-tested here without a process (`tests.rs`).

mod active;
pub mod hang;
mod remote;
pub use remote::HostStart;
mod restart;
mod standby;
#[cfg(test)]
mod tests;

use std::time::{Duration, Instant};

use fleet_protocol::scenario::{RestartPolicy, Supervision};
use fleet_protocol::wire::Refusal;

/// The rules a group is supervised by: `[supervision]` and the startup timeout.
#[derive(Debug, Clone, Copy)]
pub struct Rules {
    pub restart: RestartPolicy,
    pub max_restarts: u32,
    /// Seconds before the first restart, doubled for each further one.
    pub backoff: f64,
    /// How long a standby may take to take over.
    pub startup_timeout: Duration,
}

impl Rules {
    pub fn new(supervision: &Supervision, startup_timeout: Duration) -> Self {
        Self {
            restart: supervision.restart,
            max_restarts: supervision.max_restarts,
            backoff: supervision.backoff,
            startup_timeout,
        }
    }
}

/// Why a standby is being brought in (a `fleet swap`'s pending reply is the loop's, by epoch).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The scenario's `[[events]]` swap number i.
    Scripted(usize),
    /// `fleet swap`.
    Cli,
    /// The active controller failed.
    Restart,
}

impl Role {
    /// A swap (scripted or asked for), not a restart.
    pub fn is_swap(self) -> bool {
        !matches!(self, Self::Restart)
    }
}

/// What happened to the group, as the loop saw it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// The sim's newest word on the group.
    Status(Seen),
    /// A controller of the group exited (`clean`: with code 0).
    Exited { epoch: u32, clean: bool },
    /// The sim refuses `epoch`'s samples (and has never taken one, or they answer stale
    /// ticks).
    Refused { epoch: u32, refusal: Refusal },
    /// The loop started a standby under `epoch` and asked the sim to switch to it.
    StandbyStarted { epoch: u32, role: Role },
    /// The loop started the group's first controller under `epoch`.
    Started { epoch: u32 },
}

/// What the sim's status says of the group.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Seen {
    /// The epoch whose commands the sim applies to the group.
    pub sim_active: u32,
    /// The sim's watchdog holds the group's robots stopped.
    pub watchdog: bool,
    /// The sim said the run is ending (controllers are asked to exit).
    pub run_ending: bool,
    pub tick: u64,
}

/// Why an active controller failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Failure {
    /// It exited with an error, or was killed.
    Died,
    /// It exited with 0 while the run went on and nobody asked it to (at `tick`).
    ExitZero { tick: u64 },
    /// The sim refuses its samples (restarting it would be refused the same way).
    Refused(Refusal),
    /// The sim's watchdog held its robots past the hung rule.
    Hung,
}

/// Why a standby was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StandbyFailure {
    Exited,
    Refused(Refusal),
    /// It did not take over within the startup timeout.
    TimedOut,
}

/// Why the group ends the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GiveUp {
    /// The active controller's failure just reported, with no restart allowed (or its
    /// samples refused: a restart would be refused the same way).
    ActiveFailed,
    /// The restart's standby was refused (the same program would be again).
    RestartRefused,
    /// The restart's standby never became ready within the startup timeout.
    RestartNeverReady { epoch: u32 },
    /// The restart's standby died, with no restart left.
    RestartFailed,
}

/// What the loop is to do, in order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// Kill the controller of `epoch` (SIGKILL).
    Kill { epoch: u32 },
    /// Ask the sim to apply `epoch`'s commands to the group (withdraws a pending switch).
    Activate { epoch: u32 },
    /// Ask the sim not to wait for the group while `epoch` is down (0: whichever it has).
    Detach { epoch: u32 },
    /// The sim switched to the standby `to`: it is in charge; `from` hands over (if it runs).
    Promote {
        from: u32,
        to: u32,
        tick: u64,
        role: Role,
    },
    /// The standby `epoch` is dropped; the controller in charge (`active`, 0: none) stays.
    StandbyFailed {
        epoch: u32,
        role: Role,
        why: StandbyFailure,
        active: u32,
    },
    /// A swap's standby is dropped because the controller in charge failed under it.
    StandbyAbandoned { epoch: u32, role: Role, active: u32 },
    /// The controller of `epoch` failed (`restarted`: it was a restart's standby).
    ControllerFailed {
        epoch: u32,
        failure: Failure,
        restarted: bool,
    },
    /// Remove the iceoryx2 nodes the dead controller of `epoch` left, before a successor.
    CleanDeadNodes { epoch: u32 },
    /// The swap that brought `epoch` in is rolled back: the restart runs `from`'s program
    /// (`restarting`; otherwise the run ends), `after` its takeover.
    RolledBack {
        epoch: u32,
        from: u32,
        after: Duration,
        restarting: bool,
    },
    /// The backoff is over: start restart number `restart` with the program and settings of
    /// `like` (the failed epoch, or for a rollback the one before).
    StartRestart { like: u32, restart: u32 },
    /// The group ends the run.
    GiveUp(GiveUp),
}

/// A swap's new controller on probation: one that fails within [`PROBATION`] is rolled back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Probation {
    /// The epoch it replaced (the program a rollback restarts).
    pub from: u32,
    pub epoch: u32,
    pub since: Instant,
}

/// How long a controller a swap brought in is on probation: one that fails within it (it
/// raised while it thawed, it died at its first tick) is rolled back — the group's restart
/// runs the program it replaced, not the broken one again, and the swap counts as failed.
pub const PROBATION: Duration = Duration::from_secs(2);

/// A standby being brought in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Standby {
    pub epoch: u32,
    pub role: Role,
    pub since: Instant,
    /// It exited: dropped at the next [`GroupCore::poll`] (unless the sim switched to it).
    pub exited: bool,
    /// The sim refused its samples: dropped at the next poll.
    pub refused: Option<Refusal>,
}

/// The supervision state of one group.
#[derive(Debug, Clone)]
pub struct GroupCore {
    pub rules: Rules,
    /// The epoch in charge (0: none).
    pub active: u32,
    pub standby: Option<Standby>,
    /// Restarts of this group so far (`max-restarts` bounds each group's).
    pub restarts: u32,
    pub restart_at: Option<Instant>,
    /// The epoch that failed last (what a restart replaces).
    pub failed_epoch: u32,
    pub probation: Option<Probation>,
    /// The epoch whose program the next restart runs, when not the failed one's (a rollback).
    pub rollback_to: Option<u32>,
    /// Since when the sim's watchdog has held the active controller's robots.
    pub watchdog_since: Option<Instant>,
    /// Since when the active controller has been seen exited with 0, before the sim said why.
    pub exit_zero_since: Option<Instant>,
    /// The active controller died (exited not cleanly) and awaits [`GroupCore::poll`].
    active_died: bool,
    /// The sim refused the active controller's samples.
    active_refused: Option<Refusal>,
    /// The newest status.
    seen: Seen,
}

impl GroupCore {
    pub fn new(rules: Rules) -> Self {
        Self {
            rules,
            active: 0,
            standby: None,
            restarts: 0,
            restart_at: None,
            failed_epoch: 0,
            probation: None,
            rollback_to: None,
            watchdog_since: None,
            exit_zero_since: None,
            active_died: false,
            active_refused: None,
            seen: Seen::default(),
        }
    }

    /// Whether a swap must wait: a standby in flight, no controller in charge, or a restart
    /// pending.
    pub fn busy(&self) -> bool {
        self.standby.is_some() || self.active == 0 || self.restart_at.is_some()
    }

    /// Takes in what happened at `now`; [`Self::poll`] then decides.
    pub fn on(&mut self, now: Instant, event: Event) {
        match event {
            Event::Status(seen) => self.seen = seen,
            Event::Started { epoch } => self.active = epoch,
            Event::StandbyStarted { epoch, role } => {
                self.standby = Some(Standby {
                    epoch,
                    role,
                    since: now,
                    exited: false,
                    refused: None,
                })
            }
            Event::Exited { epoch, clean } => self.exited(now, epoch, clean),
            Event::Refused { epoch, refusal } => self.refused(epoch, refusal),
        }
    }

    /// What is to be done at `now`, given the events so far: the promotion of a standby the
    /// sim switched to, a standby that failed or is too slow, a failed active controller,
    /// a restart that is due. `others_drive`: whether another group drives (only then is
    /// this one detached while it is down).
    pub fn poll(&mut self, now: Instant, others_drive: bool) -> Vec<Action> {
        let mut out = self.poll_standby(now, others_drive);
        if matches!(out.last(), Some(Action::GiveUp(_))) {
            return out;
        }
        if let Some(failure) = self.active_failure(now, &mut out) {
            self.replace_failed_active(now, failure, others_drive, &mut out);
            if matches!(out.last(), Some(Action::GiveUp(_))) {
                return out;
            }
        }
        self.due_restart(now, &mut out);
        out
    }

    /// The run is over: a swap in flight is cut short. Its standby's epoch and the epoch in
    /// charge, which its answer names (the swap failed: the run ended before it).
    pub fn run_over(&mut self) -> Option<(u32, u32)> {
        let sb = self.standby.take()?;
        Some((sb.epoch, self.active))
    }

    /// The standby's part of [`Self::poll`], the whole of it for a group whose host finds
    /// its failures itself (a join): its promotion, or its failure.
    pub fn poll_standby(&mut self, now: Instant, others_drive: bool) -> Vec<Action> {
        let mut out = Vec::new();
        if self
            .probation
            .is_some_and(|p| now.saturating_duration_since(p.since) >= PROBATION)
        {
            self.probation = None;
        }
        self.promote(now, &mut out);
        self.check_standby(now, others_drive, &mut out);
        out
    }
}
