//! The sim's reports (`fleet/status`) as the manager takes them: the newest one and when it
//! came, and from them the simulated time of something the manager has just seen (a
//! controller's failure). The sim reports every 100 ms, so the newest report can be far
//! behind: a lockstep run that goes 50× faster than real time is 5 s further on.

use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use fleet_protocol::scenario::Mode;
use fleet_protocol::services;
use fleet_protocol::wire::{RunPhase, RunStatus, WaitReason};
use iceoryx2::node::Node;
use iceoryx2::port::subscriber::Subscriber;

use super::Supervisor;

/// How long the manager waits for the sim's next report to time a failure (the sim reports
/// every 100 ms, during its waits too).
const NEXT_REPORT_WAIT: Duration = Duration::from_secs(1);

pub struct StatusFeed {
    sub: Subscriber<services::Ipc, RunStatus, ()>,
    /// Reports of another fleet size are not this run's sim's.
    robots: usize,
    /// When the newest report came.
    at: Instant,
}

impl StatusFeed {
    pub fn open(node: &Node<services::Ipc>, robots: usize) -> Result<Self> {
        let sub = services::status_service(node)?
            .subscriber_builder()
            .create()
            .with_context(|| format!("{}: cannot subscribe", services::STATUS_SERVICE))?;
        Ok(Self {
            sub,
            robots,
            at: Instant::now(),
        })
    }

    /// The newest report that came since the last call, if one did.
    pub fn receive(&mut self) -> Option<RunStatus> {
        let mut newest = None;
        while let Ok(Some(sample)) = self.sub.receive() {
            let s = *sample.payload();
            if s.robots_total as usize == self.robots {
                newest = Some(s);
            }
        }
        if newest.is_some() {
            self.at = Instant::now();
        }
        newest
    }
}

impl Supervisor<'_> {
    /// Takes the sim's newest report into `status`; returns it if one came.
    pub(super) fn take_status(&mut self) -> Option<RunStatus> {
        let newest = self.feed.receive();
        if let Some(s) = newest {
            self.status = s;
            self.sim_ran |= s.phase == fleet_protocol::wire::RunPhase::Running as u32;
        }
        newest
    }

    /// The simulated time now, for a failure the manager has just seen, from the sim's next
    /// report (waited for, at most [`NEXT_REPORT_WAIT`]; the reports already in were sent
    /// before the failure was seen). Lockstep: that report's time, where the sim stands (for
    /// `lockstep-timeout`) at the tick the failed controller did not answer. Realtime: that
    /// report's tick, less the wall time from the failure being seen to the last look that
    /// found no report (so never earlier than the failure), and one tick more, as the report
    /// may come from anywhere in its tick; on a tick.
    pub(super) fn sim_time_now(&mut self) -> f64 {
        let seen = Instant::now();
        self.take_status();
        let until = seen + NEXT_REPORT_WAIT;
        let mut looked = Instant::now();
        let came = loop {
            std::thread::sleep(Duration::from_millis(5));
            if self.take_status().is_some() {
                break true;
            }
            looked = Instant::now();
            if looked >= until {
                break false;
            }
        };
        let s = &self.status;
        let timing = &self.setup.scenario.timing;
        let paced = timing.mode == Mode::Realtime
            && RunPhase::from_wire(s.phase) == Some(RunPhase::Running)
            && s.waiting_for == WaitReason::Nothing as u32;
        if !came || !paced {
            return s.sim_time;
        }
        let dt = timing.control_dt();
        let before = s.sim_time + dt - looked.duration_since(seen).as_secs_f64();
        // (1e-9: 2.8 / 0.02 is 139.99999999999997.)
        ((before / dt + 1e-9).floor() * dt).clamp(0.0, s.sim_time)
    }
}
