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
    /// Robots stopped because `[noise]` dropped their commands for too long: a sample of
    /// their group does not release them, only a command of theirs that gets through.
    held: Vec<bool>,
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
            held: vec![false; robots],
            last_fresh: vec![now; members.len()],
            members,
        }
    }

    /// A fresh command for every robot of group `g` has just been applied (but to those whose
    /// commands `[noise]` keeps dropping: [`Watchdog::hold`]).
    pub fn fed(&mut self, g: usize) {
        for &r in &self.members[g] {
            if !self.held[r] {
                self.stopped[r] = false;
            }
        }
        self.last_fresh[g] = Instant::now();
    }

    /// Stops robot `r` of group `g`: `[noise]` dropped its commands for longer than the
    /// command timeout in a row. Counts once until one of its commands gets through
    /// ([`Watchdog::release`]).
    pub fn hold(
        &mut self,
        r: usize,
        g: usize,
        world: &mut FleetWorld,
        applied: &mut [Applied],
        counters: &mut Counters,
    ) {
        if !self.stopped[r] {
            counters.watchdog_stop(g);
            self.stopped[r] = true;
        }
        self.held[r] = true;
        world.set_command(r, 0.0, 0.0);
        applied[r] = Applied::STOP;
    }

    /// One of robot `r`'s commands got through `[noise]`'s link: no longer held stopped.
    pub fn release(&mut self, r: usize) {
        if self.held[r] {
            self.held[r] = false;
            self.stopped[r] = false;
        }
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
