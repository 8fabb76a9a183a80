//! The link's noise: control latency and dropped command samples, per robot.
//!
//! - `latency-ticks` K: each robot's command goes through a FIFO of K samples, so the command
//!   a controller sends for tick k is applied with the sample of tick k + K (K control ticks
//!   late when every tick is answered, as lockstep always is). Until its first command comes
//!   out, the robot behaves as with no command yet (it stands).
//! - `drop-probability` p: each robot's command in each sample is dropped with probability p
//!   (a draw per robot and tick), after the sim received the sample, so lockstep still
//!   advances. The robot keeps the command it had. The watchdog's rule applies as for a real
//!   drop: a robot whose commands were dropped for longer than `timing.command-timeout` of
//!   simulated time in a row is stopped (a watchdog stop) until one gets through.

use std::collections::VecDeque;

use fleet_protocol::rng::draws;
use fleet_protocol::scenario::Noise;
use fleet_protocol::wire::RobotCommand;

use super::stream;

/// What the link does with one robot's command of a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Delivery {
    /// Apply this command now (the one sent K samples ago).
    Apply(RobotCommand),
    /// The command due now was dropped: the robot keeps the one it had.
    Dropped,
    /// Nothing has come out of the latency's FIFO yet: the robot keeps standing.
    NotYet,
}

pub struct Link {
    latency: usize,
    drop_probability: f64,
    seed: u64,
    /// Per robot: the commands in flight (None: dropped), oldest first.
    queues: Vec<VecDeque<Option<RobotCommand>>>,
    /// Per robot: how many commands in a row were dropped.
    streak: Vec<u64>,
    /// Commands dropped over the run (one per robot and sample).
    pub dropped: u64,
}

impl Link {
    /// The link of `robots` robots, or None when `noise` neither delays nor drops.
    pub fn new(noise: Option<&Noise>, seed: u64, robots: usize) -> Option<Self> {
        let noise = noise.filter(|n| n.link())?;
        let latency = noise.latency_ticks as usize;
        Some(Self {
            latency,
            drop_probability: noise.drop_probability,
            seed,
            queues: vec![VecDeque::with_capacity(latency + 1); robots],
            streak: vec![0; robots],
            dropped: 0,
        })
    }

    /// Robot `robot`'s command `cmd` of the sample for `tick`, received now: what to do with
    /// the robot.
    pub fn pass(&mut self, robot: usize, tick: u64, cmd: RobotCommand) -> Delivery {
        let dropped = self.drop_probability > 0.0
            && draws(self.seed, stream::DROP, robot as u64, tick).next_f64()
                < self.drop_probability;
        if dropped {
            self.dropped += 1;
        }
        let queue = &mut self.queues[robot];
        queue.push_back((!dropped).then_some(cmd));
        if queue.len() <= self.latency {
            return Delivery::NotYet;
        }
        match queue.pop_front().flatten() {
            Some(cmd) => {
                self.streak[robot] = 0;
                Delivery::Apply(cmd)
            }
            None => {
                self.streak[robot] += 1;
                Delivery::Dropped
            }
        }
    }

    /// How many of robot `robot`'s commands in a row were dropped, up to now.
    pub fn dropped_in_a_row(&self, robot: usize) -> u64 {
        self.streak[robot]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(v: f64) -> RobotCommand {
        RobotCommand {
            v,
            ..Default::default()
        }
    }

    fn link(latency: u32, p: f64) -> Link {
        let noise = Noise {
            latency_ticks: latency,
            drop_probability: p,
            ..Noise::default()
        };
        Link::new(Some(&noise), 7, 2).unwrap()
    }

    #[test]
    fn off_is_no_link() {
        assert!(Link::new(None, 7, 2).is_none());
        assert!(Link::new(Some(&Noise::default()), 7, 2).is_none());
        let measured = Noise {
            position_sd: 0.1,
            ..Noise::default()
        };
        assert!(Link::new(Some(&measured), 7, 2).is_none());
    }

    #[test]
    fn latency_applies_each_command_k_samples_late() {
        let mut l = link(2, 0.0);
        assert_eq!(l.pass(0, 0, cmd(0.1)), Delivery::NotYet);
        assert_eq!(l.pass(0, 1, cmd(0.2)), Delivery::NotYet);
        assert_eq!(l.pass(0, 2, cmd(0.3)), Delivery::Apply(cmd(0.1)));
        assert_eq!(l.pass(0, 3, cmd(0.4)), Delivery::Apply(cmd(0.2)));
        // Each robot has its own FIFO.
        assert_eq!(l.pass(1, 3, cmd(9.0)), Delivery::NotYet);
        assert_eq!(l.dropped, 0);
    }

    #[test]
    fn drops_follow_their_probability_are_counted_and_reproducible() {
        let mut l = link(0, 0.3);
        let outcomes: Vec<Delivery> = (0..2000).map(|t| l.pass(0, t, cmd(0.5))).collect();
        let dropped = outcomes.iter().filter(|d| **d == Delivery::Dropped).count();
        assert_eq!(dropped as u64, l.dropped);
        assert!((500..700).contains(&dropped), "{dropped}");
        assert!(outcomes
            .iter()
            .all(|d| matches!(d, Delivery::Dropped | Delivery::Apply(_))));
        let mut again = link(0, 0.3);
        let second: Vec<Delivery> = (0..2000).map(|t| again.pass(0, t, cmd(0.5))).collect();
        assert_eq!(outcomes, second);
        assert!(link(0, 1.0).pass(0, 0, cmd(0.5)) == Delivery::Dropped);
    }

    #[test]
    fn a_dropped_command_keeps_its_place_in_the_latency_and_streaks_count() {
        let mut l = link(1, 1.0);
        assert_eq!(l.pass(0, 0, cmd(0.1)), Delivery::NotYet);
        assert_eq!(l.pass(0, 1, cmd(0.2)), Delivery::Dropped);
        assert_eq!(l.pass(0, 2, cmd(0.3)), Delivery::Dropped);
        assert_eq!(l.dropped_in_a_row(0), 2);
        assert_eq!(l.dropped, 3);
        l.drop_probability = 0.0;
        assert_eq!(l.pass(0, 3, cmd(0.4)), Delivery::Dropped); // tick 2's, dropped on the way
        assert_eq!(l.pass(0, 4, cmd(0.5)), Delivery::Apply(cmd(0.4)));
        assert_eq!(l.dropped_in_a_row(0), 0);
    }
}
