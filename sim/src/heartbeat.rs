//! The sim's reports on the status service: a full report a few times a second as the run
//! goes, and the last report kept alive during every wait, saying what the sim waits for. So
//! the manager can tell a waiting sim (reports keep coming, each wait within its bound) from a
//! stopped or stuck one (silence, or a wait longer than its bound).

use std::time::{Duration, Instant};

use anyhow::Result;
use fleet_protocol::wire::{RunStatus, WaitReason};

use crate::exchange::SimPorts;

/// How often the sim tells the manager how far it is (also while it waits).
pub const STATUS_INTERVAL: Duration = Duration::from_millis(100);

pub struct Heartbeat {
    /// The last report (the run loop fills it in full; waits only move its tick and reason).
    pub status: RunStatus,
    /// The last report sent, and the last one filled in full (the repeats during waits must
    /// not hold back the full ones: a run of long waits would repeat a stale watchdog flag).
    last: Instant,
    last_full: Instant,
    control_dt: f64,
}

impl Heartbeat {
    pub fn new(status: RunStatus, control_dt: f64) -> Self {
        Self {
            status,
            last: Instant::now(),
            last_full: Instant::now(),
            control_dt,
        }
    }

    /// Whether the last report is old enough for a new one.
    pub fn due(&self) -> bool {
        self.last.elapsed() >= STATUS_INTERVAL
    }

    /// Whether the last report filled in full is old enough for a new one.
    pub fn full_due(&self) -> bool {
        self.last_full.elapsed() >= STATUS_INTERVAL
    }

    /// Publishes, now, the report the caller has just filled in full, at `tick`, waiting for
    /// `reason`.
    pub fn report(&mut self, ports: &SimPorts, tick: u64, reason: WaitReason) -> Result<()> {
        self.last_full = Instant::now();
        self.waiting(ports, tick, reason)
    }

    /// Publishes the report now.
    pub fn publish(&mut self, ports: &SimPorts) -> Result<()> {
        ports.publish_status(self.status)?;
        self.last = Instant::now();
        Ok(())
    }

    /// Publishes, now, that the sim waits at `tick` for `reason` (for the groups in
    /// `status.waiting_groups`, which the waits set; no wait: none).
    pub fn waiting(&mut self, ports: &SimPorts, tick: u64, reason: WaitReason) -> Result<()> {
        self.status.tick = tick;
        self.status.sim_time = tick as f64 * self.control_dt;
        self.status.waiting_for = reason as u32;
        if reason == WaitReason::Nothing {
            self.status.waiting_groups = 0;
        }
        self.publish(ports)
    }

    /// During a wait at `tick` for `reason`: repeats the report if the last one is old.
    pub fn keep_alive(&mut self, ports: &SimPorts, tick: u64, reason: WaitReason) -> Result<()> {
        if self.due() {
            self.waiting(ports, tick, reason)?;
        }
        Ok(())
    }
}
