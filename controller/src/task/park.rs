//! Parking with a latch: once parked, a robot stays parked (command zero) until it is pushed
//! [`REENGAGE_FACTOR`] tolerances away, so that a nudge from a neighbour does not make it chatter
//! between parked and approaching.

use fleet_protocol::reference::Limits;
use fleet_protocol::scenario::{ParkingSettings, Pose, RobotSpec};

use crate::laws::parking::{parking_command, polar, ParkingMode};
use crate::laws::Command;

/// A parked robot is re-engaged once it is pushed this many tolerances away.
pub const REENGAGE_FACTOR: f64 = 2.0;

#[derive(Debug, Clone)]
pub struct Parking {
    goal: Pose,
    gains: ParkingSettings,
    limits: Limits,
    parked: bool,
}

impl Parking {
    pub fn new(goal: Pose, spec: &RobotSpec, gains: &ParkingSettings) -> Self {
        Self {
            goal,
            gains: *gains,
            limits: Limits::of(&spec.params),
            parked: false,
        }
    }

    /// The command at `pose`, and whether the robot is parked.
    pub fn update(&mut self, pose: Pose) -> (Command, bool) {
        if self.parked {
            let p = polar(pose, self.goal);
            let out = p.rho > REENGAGE_FACTOR * self.gains.position_tolerance
                || p.heading_error.abs() > REENGAGE_FACTOR * self.gains.heading_tolerance;
            if !out {
                return (Command::ZERO, true);
            }
            self.parked = false;
        }
        let (cmd, mode) = parking_command(pose, self.goal, &self.gains, &self.limits);
        self.parked = mode == ParkingMode::Parked;
        (cmd, self.parked)
    }

    pub fn is_parked(&self) -> bool {
        self.parked
    }

    pub fn set_parked(&mut self, parked: bool) {
        self.parked = parked;
    }

    pub fn position_tolerance(&self) -> f64 {
        self.gains.position_tolerance
    }
}
