//! The per-robot task runner: which law drives a robot, and whether its task is done.
//!
//! It adapts the scenario's task and the measured state to the pure laws and keeps the little
//! state a task needs (here: the parked latch, with hysteresis so that a parked robot nudged
//! by a neighbour does not chatter between parked and approaching).

use fleet_protocol::scenario::{ParkingSettings, RobotSpec};
use fleet_protocol::wire::{RobotCommand, RobotState};

use crate::laws::limits::Limits;
use crate::laws::parking::{parking_command, polar, ParkingGains, ParkingMode};
use crate::laws::unicycle::Pose;
use crate::laws::Command;

/// A parked robot is re-engaged once it is pushed this many tolerances away.
pub const REENGAGE_FACTOR: f64 = 2.0;

#[derive(Debug, Clone)]
pub struct RobotTask {
    goal: Pose,
    gains: ParkingGains,
    limits: Limits,
    parked: bool,
}

impl RobotTask {
    pub fn new(spec: &RobotSpec, parking: &ParkingSettings) -> Self {
        let goal = spec.task.final_goal();
        Self {
            goal: Pose::new(goal.x, goal.y, goal.theta),
            gains: ParkingGains {
                k1: parking.k1,
                k2: parking.k2,
                k3: parking.k3,
                position_tolerance: parking.position_tolerance,
                heading_tolerance: parking.heading_tolerance,
            },
            limits: Limits {
                v_max: spec.params.v_max,
                omega_max: spec.params.omega_max,
            },
            parked: false,
        }
    }

    /// One control tick: the command for the measured state.
    pub fn update(&mut self, state: &RobotState) -> RobotCommand {
        let pose = Pose::new(state.x, state.y, state.theta);
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.theta.is_finite()) {
            // A state we cannot use: stop and say we are not done.
            return wire(Command::ZERO, false);
        }
        if self.parked {
            let p = polar(pose, self.goal);
            let out = p.rho > REENGAGE_FACTOR * self.gains.position_tolerance
                || p.heading_error.abs() > REENGAGE_FACTOR * self.gains.heading_tolerance;
            if !out {
                return wire(Command::ZERO, true);
            }
            self.parked = false;
        }
        let (cmd, mode) = parking_command(pose, self.goal, &self.gains, &self.limits);
        self.parked = mode == ParkingMode::Parked;
        wire(cmd, self.parked)
    }

    pub fn is_done(&self) -> bool {
        self.parked
    }
}

fn wire(cmd: Command, done: bool) -> RobotCommand {
    RobotCommand::parking(cmd.v, cmd.omega, done)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_protocol::scenario::{Pose as ScenarioPose, RobotParams, Task};
    use fleet_protocol::wire::TaskStatus;

    fn spec() -> RobotSpec {
        RobotSpec {
            id: 0,
            params: RobotParams {
                mass: 10.0,
                footprint: [0.4, 0.36],
                wheel_radius: 0.05,
                wheel_separation: 0.3,
                max_wheel_torque: 1.5,
                v_max: 0.5,
                omega_max: 1.0,
            },
            start: ScenarioPose::new(0.0, 0.0, 0.0),
            task: Task::Park {
                goal: ScenarioPose::new(1.0, 0.0, 0.0),
            },
        }
    }

    const PARKING: ParkingSettings = ParkingSettings {
        k1: 0.5,
        k2: 1.2,
        k3: 0.8,
        position_tolerance: 0.05,
        heading_tolerance: 0.1,
    };

    fn at(x: f64, y: f64, theta: f64) -> RobotState {
        RobotState {
            x,
            y,
            theta,
            ..Default::default()
        }
    }

    #[test]
    fn parked_latch_has_hysteresis_and_re_engages() {
        let mut t = RobotTask::new(&spec(), &PARKING);
        assert_eq!(t.update(&at(0.0, 0.0, 0.0)).task_status, TaskStatus::Active as u32);
        let c = t.update(&at(0.99, 0.0, 0.0));
        assert_eq!((c.v, c.omega, c.task_status), (0.0, 0.0, TaskStatus::Done as u32));
        // Nudged a little beyond the tolerance: still parked.
        assert!(t.update(&at(0.93, 0.0, 0.0)).task_status == TaskStatus::Done as u32);
        // Pushed well out: re-engages and drives back.
        let c = t.update(&at(0.5, 0.0, 0.0));
        assert_eq!(c.task_status, TaskStatus::Active as u32);
        assert!(c.v > 0.0);
    }

    #[test]
    fn a_non_finite_state_stops_the_robot() {
        let mut t = RobotTask::new(&spec(), &PARKING);
        let c = t.update(&at(f64::NAN, 0.0, 0.0));
        assert_eq!((c.v, c.omega), (0.0, 0.0));
    }
}
