//! The watchdog: which robots the sim has stopped for want of fresh commands, and, per
//! controller group, since when its active controller last sent any.

use std::time::Instant;

use fleet_protocol::group_set::GroupSet;

use crate::intake::Counters;
use crate::record::Applied;
use crate::world::FleetWorld;

pub struct Watchdog {
    /// Robots stopped by the watchdog, until their next fresh command.
    stopped: Vec<bool>,
    /// Per group: its robots (ids, ascending).
    members: Vec<Vec<usize>>,
    /// Per group: when its last applied sample came in.
    last_fresh: Vec<Instant>,
}

impl Watchdog {
    /// A watchdog over `robots` robots in the groups `members` (each a list of robot ids).
    pub fn new(robots: usize, members: Vec<Vec<usize>>) -> Self {
        let now = Instant::now();
        Self {
            stopped: vec![false; robots],
            last_fresh: vec![now; members.len()],
            members,
        }
    }

    /// A fresh command for every robot of group `g` has just been applied.
    pub fn fed(&mut self, g: usize) {
        for &r in &self.members[g] {
            self.stopped[r] = false;
        }
        self.last_fresh[g] = Instant::now();
    }

    /// Seconds since group `g`'s last applied sample.
    pub fn starved_for(&self, g: usize) -> f64 {
        self.last_fresh[g].elapsed().as_secs_f64()
    }

    /// Stops the wheels of every robot of group `g`: no fresh command arrived in time. Each
    /// robot's stop counts once until it gets a fresh command.
    pub fn stop_group(
        &mut self,
        g: usize,
        world: &mut FleetWorld,
        applied: &mut [Applied],
        counters: &mut Counters,
    ) {
        for &r in &self.members[g] {
            if !self.stopped[r] {
                counters.watchdog_stop(g);
                self.stopped[r] = true;
            }
            world.set_command(r, 0.0, 0.0);
            applied[r] = Applied::STOP;
        }
    }

    /// Stops every group's robots.
    pub fn stop_all(
        &mut self,
        world: &mut FleetWorld,
        applied: &mut [Applied],
        counters: &mut Counters,
    ) {
        for g in 0..self.members.len() {
            self.stop_group(g, world, applied, counters);
        }
    }

    /// Each robot: stopped by the watchdog.
    pub fn stopped(&self) -> &[bool] {
        &self.stopped
    }

    pub fn active(&self) -> bool {
        self.stopped.iter().any(|w| *w)
    }

    /// The groups of which the watchdog holds some robot stopped.
    pub fn groups_stopped(&self) -> GroupSet {
        self.members
            .iter()
            .enumerate()
            .filter(|(_, robots)| robots.iter().any(|&r| self.stopped[r]))
            .map(|(g, _)| g)
            .collect()
    }
}
