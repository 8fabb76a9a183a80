//! Is the sim making progress? It reports on the status service every 100 ms while it runs and
//! while it waits, saying what it waits for (`RunStatus::waiting_for`). So silence means a
//! stopped or stuck sim, and a wait that outlasts its own bound (the startup timeout, or
//! `lockstep-timeout`) plus a margin means a livelock; `/proc` tells a stopped process (SIGSTOP)
//! from a stuck one.

use std::time::{Duration, Instant};

use fleet_protocol::group_set::GroupSet;
use fleet_protocol::wire::{RunPhase, RunStatus, WaitReason};

/// Reports come every 100 ms from a sim that runs or waits; this much silence is a stuck sim
/// (a generous margin for a loaded machine). Before its first Running report the sim may be
/// silent up to the startup timeout + MARGIN: once a controller connects it builds its physics
/// world (seconds for the largest fleets).
const SILENCE: Duration = Duration::from_secs(10);
/// A stopped process (state T in /proc) is taken for stopped after this much silence.
const STOPPED: Duration = Duration::from_secs(2);
/// After the last state the sim writes its results without reporting; it gets this long.
const FINISHING: Duration = Duration::from_secs(120);
/// Added to the sim's own bound of a wait before the wait is taken for stuck.
const MARGIN: Duration = Duration::from_secs(10);

pub struct SimWatch {
    /// The run's controller groups (named in a wait for some of them, when there are several).
    groups: Vec<String>,
    startup_timeout: Duration,
    lockstep_timeout: Duration,
    started: Instant,
    /// When the last report arrived, and what it said.
    last_report: Option<(Instant, RunStatus)>,
    /// Where the sim is (tick and what it waits for) and since when.
    position: (u64, u32),
    position_since: Instant,
}

impl SimWatch {
    pub fn new(startup_timeout: Duration, lockstep_timeout: Duration, groups: Vec<String>) -> Self {
        let now = Instant::now();
        Self {
            groups,
            startup_timeout,
            lockstep_timeout,
            started: now,
            last_report: None,
            position: (u64::MAX, u32::MAX),
            position_since: now,
        }
    }

    /// A report arrived.
    pub fn heard(&mut self, status: &RunStatus) {
        let now = Instant::now();
        let position = (status.tick, status.waiting_for);
        if position != self.position {
            self.position = position;
            self.position_since = now;
        }
        self.last_report = Some((now, *status));
    }

    /// Why the sim with `pid` is not making progress, if it is not.
    pub fn check(&self, pid: u32) -> Option<String> {
        let stopped = process_stopped(pid);
        let Some((at, status)) = self.last_report else {
            // Starting: it reports as soon as its ports are open, within its own startup bound.
            let quiet = self.started.elapsed();
            if stopped && quiet > STOPPED {
                return Some(format!(
                    "fleet-sim is stopped (state T in /proc/{pid}/stat: SIGSTOP?) and has not \
                     reported since it started {}",
                    secs(quiet)
                ));
            }
            return (quiet > self.startup_timeout + MARGIN).then(|| {
                format!(
                    "fleet-sim has not reported since it started {} (startup timeout {})",
                    secs(quiet),
                    secs(self.startup_timeout)
                )
            });
        };
        let quiet = at.elapsed();
        let phase = RunPhase::from_wire(status.phase);
        let ending = phase == Some(RunPhase::Ending);
        if stopped && quiet > STOPPED {
            return Some(format!(
                "fleet-sim is stopped (state T in /proc/{pid}/stat: SIGSTOP?) at tick {}; no \
                 report for {}",
                status.tick,
                secs(quiet)
            ));
        }
        let starting = phase == Some(RunPhase::WaitingForController);
        let allowed = if ending {
            FINISHING
        } else if starting {
            self.startup_timeout + MARGIN
        } else {
            SILENCE
        };
        if quiet > allowed {
            let doing = if ending {
                "writing its results"
            } else if starting {
                "starting"
            } else {
                "running"
            };
            return Some(format!(
                "fleet-sim stopped reporting at tick {} while {doing}: no report for {} (it \
                 reports every 0.1 s)",
                status.tick,
                secs(quiet)
            ));
        }
        let reason = WaitReason::from_wire(status.waiting_for)?;
        let bound = match reason {
            WaitReason::Nothing => return None, // stepping: the reports are its progress
            WaitReason::Commands => self.lockstep_timeout,
            WaitReason::ControllerConnect
            | WaitReason::FirstCommands
            | WaitReason::Standby
            | WaitReason::SwapRequest => self.startup_timeout,
        };
        let waited = self.position_since.elapsed();
        (waited > bound + MARGIN).then(|| {
            format!(
                "fleet-sim is stuck at tick {}: it has waited for {}{} for {}, longer than its \
                 bound of {}",
                status.tick,
                reason.as_str(),
                self.of_groups(GroupSet::from_wire(status.waiting_groups)),
                secs(waited),
                secs(bound)
            )
        })
    }
}

impl SimWatch {
    /// ` (group b)`: the groups a wait is for, when the run has several.
    fn of_groups(&self, groups: GroupSet) -> String {
        if self.groups.len() < 2 || groups.is_empty() {
            return String::new();
        }
        let names: Vec<&str> = groups
            .iter()
            .filter_map(|g| self.groups.get(g))
            .map(String::as_str)
            .collect();
        let s = if names.len() == 1 { "" } else { "s" };
        format!(" (group{s} {})", names.join(", "))
    }
}

fn secs(d: Duration) -> String {
    format!("{:.1} s", d.as_secs_f64())
}

/// Whether `/proc/PID/stat` says the process is stopped by a signal (state `T`).
pub fn process_stopped(pid: u32) -> bool {
    crate::process_info::process_state(pid) == Some('T')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wait_within_its_bound_is_progress_and_a_longer_one_is_not() {
        let mut w = SimWatch::new(
            Duration::from_secs(30),
            Duration::from_secs(5),
            vec!["a".into(), "b".into()],
        );
        let status = RunStatus {
            tick: 7,
            waiting_groups: 0b10,
            phase: RunPhase::Running as u32,
            waiting_for: WaitReason::Commands as u32,
            ..Default::default()
        };
        w.heard(&status);
        assert_eq!(w.check(std::process::id()), None);
        // The same position, heard for longer than lockstep-timeout + margin.
        w.position_since = Instant::now() - Duration::from_secs(16);
        w.heard(&status);
        let why = w.check(std::process::id()).expect("stuck");
        assert!(
            why.contains("tick 7") && why.contains("the tick's commands (group b)"),
            "{why}"
        );
        // Waiting for the standby has the startup timeout as its bound.
        w.heard(&RunStatus {
            waiting_for: WaitReason::Standby as u32,
            ..status
        });
        w.position_since = Instant::now() - Duration::from_secs(16);
        assert_eq!(w.check(std::process::id()), None);
    }

    #[test]
    fn silence_is_a_stuck_sim_except_while_it_writes_its_results() {
        let mut w = SimWatch::new(Duration::from_secs(30), Duration::from_secs(5), Vec::new());
        w.heard(&RunStatus {
            phase: RunPhase::Running as u32,
            ..Default::default()
        });
        let (_, s) = w.last_report.unwrap();
        w.last_report = Some((Instant::now() - Duration::from_secs(11), s));
        assert!(w
            .check(std::process::id())
            .unwrap()
            .contains("stopped reporting"));
        // Starting (building the world once a controller connected) has the startup bound.
        let starting = RunStatus {
            phase: RunPhase::WaitingForController as u32,
            ..s
        };
        w.last_report = Some((Instant::now() - Duration::from_secs(11), starting));
        assert_eq!(w.check(std::process::id()), None);
        w.last_report = Some((Instant::now() - Duration::from_secs(41), starting));
        assert!(w
            .check(std::process::id())
            .unwrap()
            .contains("while starting"));
        let ending = RunStatus {
            phase: RunPhase::Ending as u32,
            ..s
        };
        w.last_report = Some((Instant::now() - Duration::from_secs(11), ending));
        assert_eq!(w.check(std::process::id()), None);
    }

    #[test]
    fn this_process_is_not_stopped() {
        assert!(!process_stopped(std::process::id()));
    }
}
