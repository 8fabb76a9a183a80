//! One control tick of each mode, over the run's parts ([`Run`]'s steps).
//!
//! - Lockstep: state k out, then the commands of tick k awaited, then physics k → k+1 with
//!   them. Serial: the controller and physics take turns.
//! - Pipelined lockstep (`timing.pipeline`): the commands of tick k−1 awaited (as lockstep
//!   awaits, with `lockstep-timeout` and the watchdog), then state k out, then physics
//!   k → k+1 with the commands of k−1 while the controller computes k: realtime's one tick
//!   of actuation delay without its clock, so the two processes work at once. Tick 0 awaits
//!   its own commands (as realtime's first tick), so a pipelined run is exactly what a
//!   realtime run does when every deadline is met. The wait comes before state k, not after:
//!   a swap at tick k then happens between the old epoch's last answer (k−1) and the new
//!   one's first (k), as in realtime.
//! - Realtime: tick k starts at `origin + k/control-hz` of wall clock; the commands of tick
//!   k−1, taken as they came, drive physics k → k+1 (one tick of actuation delay); what is
//!   not there by the start of tick k is a deadline miss (of that group: each group's answer
//!   counts on its own). Tick 0 waits for its commands as lockstep does.

use std::time::{Duration, Instant};

use anyhow::Result;
use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::group_set::GroupSet;
use fleet_protocol::results::{DeadlineMiss, SimOverrun};
use fleet_protocol::scenario::{Mode, Timing};
use fleet_protocol::shutdown;
use fleet_protocol::wire::WaitReason;
use tracing::{debug, error};

use super::parts::{EndedBy, Run};
use super::waits::{self, MAX_WAIT};
use crate::intake::Due;
use crate::timings::Stamps;

/// Realtime: the last part of the wait for the next tick is slept precisely (nanosleep), in
/// steps of FINE_STEP, instead of on the event's socket timeout, which the kernel rounds up
/// to its own tick.
const FINE_APPROACH: Duration = Duration::from_millis(10);
const FINE_STEP: Duration = Duration::from_millis(1);

/// How ticks follow each other: the mode as the loop runs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cadence {
    Lockstep,
    Pipelined,
    Realtime,
}

impl Cadence {
    pub fn of(timing: &Timing) -> Self {
        match timing.mode {
            Mode::Lockstep if timing.pipeline => Cadence::Pipelined,
            Mode::Lockstep => Cadence::Lockstep,
            Mode::Realtime => Cadence::Realtime,
        }
    }
}

impl Run<'_> {
    /// One tick of `cadence`; returns why the run ends, if it ends at this tick.
    pub fn tick(&mut self, cadence: Cadence) -> Result<Option<EndedBy>> {
        match cadence {
            Cadence::Lockstep => self.lockstep_tick(),
            Cadence::Pipelined => self.pipelined_tick(),
            Cadence::Realtime => self.realtime_tick(),
        }
    }

    fn lockstep_tick(&mut self) -> Result<Option<EndedBy>> {
        self.before_state(true)?;
        if let Some(end) = self.publish_state()? {
            return Ok(Some(end));
        }
        let stamps = self.waiting_since_publish();
        waits::for_answer(self, self.tick, stamps)?;
        self.record_and_step()?;
        self.next_tick()?;
        Ok(None)
    }

    fn pipelined_tick(&mut self) -> Result<Option<EndedBy>> {
        if self.tick > 0 {
            // State k−1 went out before physics k−1 → k; the wait for its answer starts now.
            let stamps = Stamps {
                published_ns: self.published_ns,
                waiting_since_ns: Some(monotonic_ns()),
            };
            waits::for_answer(self, self.tick - 1, stamps)?;
        }
        self.before_state(true)?;
        if let Some(end) = self.publish_state()? {
            return Ok(Some(end));
        }
        if self.tick == 0 {
            let stamps = self.waiting_since_publish();
            waits::for_answer(self, 0, stamps)?;
        }
        self.record_and_step()?;
        self.next_tick()?;
        Ok(None)
    }

    fn realtime_tick(&mut self) -> Result<Option<EndedBy>> {
        if self.tick > 0 {
            self.take_at_slot()?;
        }
        self.before_state(false)?;
        if let Some(end) = self.publish_state()? {
            return Ok(Some(end));
        }
        if self.tick == 0 {
            let stamps = self.waiting_since_publish();
            waits::for_answer(self, 0, stamps)?;
            self.origin = Instant::now();
        }
        self.record_and_step()?;
        self.pace_to_next_slot()?;
        self.next_tick()?;
        Ok(None)
    }

    /// The round trip's stamps of a wait that starts as state k goes out.
    fn waiting_since_publish(&self) -> Stamps {
        Stamps {
            published_ns: self.published_ns,
            waiting_since_ns: Some(self.published_ns),
        }
    }

    /// Realtime, at the start of tick k: the jitter, what arrived for tick k−1 at the very
    /// boundary (it was due by now), per group a deadline miss if its answer is not there,
    /// and the watchdog for the robots of a group that sent nothing fresh for
    /// `command-timeout`.
    fn take_at_slot(&mut self) -> Result<()> {
        let slot = self.origin + Duration::from_secs_f64(self.t());
        let late = Instant::now().saturating_duration_since(slot);
        self.timings.tick_jitter_us.push(late.as_secs_f64() * 1e6);
        let due = Due {
            oldest: self.tick - 1,
            takeover_at: None,
        };
        let stamps = Stamps {
            published_ns: self.published_ns,
            waiting_since_ns: None,
        };
        self.take_commands(due, stamps)?;
        let late = self.counters.deadline_missed(&self.intake, self.tick - 1);
        if !late.is_empty() {
            debug!(tick = self.tick, groups = late.to_wire(), "deadline miss");
            self.locate_misses(late);
        }
        let starved = (0..self.intake.groups.len())
            .filter(|&g| self.watchdog.starved_for(g) > self.s.timing.command_timeout)
            .collect();
        self.stop_groups(starved);
        Ok(())
    }

    /// Locates the deadline misses of the groups in `groups`: their answer to the tick
    /// before this one was not there at its start.
    fn locate_misses(&mut self, groups: GroupSet) {
        let tick = self.tick - 1;
        let waited_us = monotonic_ns().saturating_sub(self.published_ns) as f64 / 1e3;
        let at_s = tick as f64 * self.s.timing.control_dt();
        let mut written = Ok(());
        for (g, gate) in self.intake.groups.iter().enumerate() {
            if !groups.contains(g) {
                continue;
            }
            let this = self.late.missed(DeadlineMiss {
                tick,
                at_s,
                group: gate.name.clone(),
                epoch: gate.active_epoch,
                taking_over: gate.open_swap.is_some(),
                swapping_to: gate.pending.map(|p| p.epoch),
                waited_us,
            });
            written = written.and(this);
        }
        self.note_written(written);
    }

    /// A located miss or overrun that could not be written ends the run, as a CSV row that
    /// cannot be written does.
    fn note_written(&mut self, written: Result<()>) {
        if let Err(e) = written {
            error!("{e:#}; ending the run");
            self.write_failed.get_or_insert(e);
        }
    }

    /// Realtime, after physics: an overrun if physics ended past the next tick's start, then
    /// the commands of this tick taken as they come until that start. Blocks on the
    /// commands-ready event while the next tick is far; a socket timeout is rounded up to the
    /// kernel's tick (4 ms here, so up to 8 ms late), so the last FINE_APPROACH is slept with
    /// nanosleep, looking at the commands every FINE_STEP.
    fn pace_to_next_slot(&mut self) -> Result<()> {
        let dt = self.s.timing.control_dt();
        let next = self.origin + Duration::from_secs_f64((self.tick + 1) as f64 * dt);
        let now = Instant::now();
        if now > next {
            self.counters.sim_overruns += 1;
            let overrun = SimOverrun {
                tick: self.tick,
                at_s: self.t(),
                tick_us: self.timings.sim_us.last().copied().unwrap_or(0.0),
                late_us: (now - next).as_secs_f64() * 1e6,
            };
            let written = self.late.overran(overrun);
            self.note_written(written);
        }
        let due = Due {
            oldest: self.tick,
            takeover_at: None,
        };
        let stamps = Stamps {
            published_ns: self.published_ns,
            waiting_since_ns: Some(monotonic_ns()),
        };
        loop {
            self.take_commands(due, stamps)?;
            let now = Instant::now();
            if now >= next || shutdown::requested().is_some() {
                return Ok(());
            }
            let remaining = next - now;
            if remaining > FINE_APPROACH {
                self.ports
                    .wait_for_commands((remaining - FINE_APPROACH).min(MAX_WAIT))?;
                self.beat
                    .keep_alive(&self.ports, self.tick, WaitReason::Nothing)?;
            } else {
                std::thread::sleep(remaining.min(FINE_STEP));
            }
        }
    }
}
