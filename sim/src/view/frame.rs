//! One recorded control tick, as the sim hands it to the recorder: a copy, so the sim goes on
//! at once. Frames are recycled through a return channel, so recording allocates no more
//! frames than can be in flight at once.

use fleet_protocol::wire::RobotState;

use crate::record::{Applied, Reported};
use crate::world::Contacts;

#[derive(Debug, Clone, Default)]
pub struct Frame {
    pub tick: u64,
    /// Simulated time (s).
    pub t: f64,
    pub states: Vec<RobotState>,
    /// The command the sim applied to each robot, with the reference the controller reported.
    pub applied: Vec<Applied>,
    pub reported: Vec<Reported>,
    /// Whether each robot's task is done.
    pub done: Vec<bool>,
    /// Each robot's contact starts and smallest clearance so far, and the starts in all.
    pub collisions: Vec<u64>,
    pub min_clearance: Vec<Option<f64>>,
    pub total_collisions: u64,
}

impl Frame {
    /// Copies the contact log's figures for `n` robots.
    pub fn take_contacts(&mut self, contacts: &Contacts, n: usize) {
        self.collisions.clear();
        self.collisions
            .extend((0..n).map(|i| contacts.collisions(i)));
        self.min_clearance.clear();
        self.min_clearance
            .extend((0..n).map(|i| contacts.min_clearance(i)));
        self.total_collisions = contacts.total();
    }

    /// Simulated time in nanoseconds: the recording's clock.
    pub fn time_ns(&self) -> u64 {
        seconds_to_ns(self.t)
    }
}

pub fn seconds_to_ns(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}
