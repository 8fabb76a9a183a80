//! The watchdog: which robots the sim has stopped for want of fresh commands, and since when
//! the active controller last sent any.

use std::time::Instant;

use crate::intake::Counters;
use crate::record::Applied;
use crate::world::FleetWorld;

pub struct Watchdog {
    /// Robots stopped by the watchdog, until their next fresh command.
    stopped: Vec<bool>,
    /// When the last applied sample came in.
    last_fresh: Instant,
}

impl Watchdog {
    pub fn new(robots: usize) -> Self {
        Self {
            stopped: vec![false; robots],
            last_fresh: Instant::now(),
        }
    }

    /// A fresh command for every robot has just been applied.
    pub fn fed(&mut self) {
        self.stopped.fill(false);
        self.last_fresh = Instant::now();
    }

    /// Seconds since the last applied sample.
    pub fn starved_for(&self) -> f64 {
        self.last_fresh.elapsed().as_secs_f64()
    }

    /// Stops every robot's wheels: no fresh command arrived in time. Each robot's stop counts
    /// once until it gets a fresh command.
    pub fn stop_all(
        &mut self,
        world: &mut FleetWorld,
        applied: &mut [Applied],
        counters: &mut Counters,
    ) {
        for (i, (stopped, a)) in self.stopped.iter_mut().zip(applied).enumerate() {
            if !*stopped {
                counters.watchdog_stops += 1;
                *stopped = true;
            }
            world.set_command(i, 0.0, 0.0);
            *a = Applied::STOP;
        }
    }

    /// Each robot: stopped by the watchdog.
    pub fn stopped(&self) -> &[bool] {
        &self.stopped
    }

    pub fn active(&self) -> bool {
        self.stopped.iter().any(|w| *w)
    }
}
