//! Control laws of `docs/CONTROL.md`, with no IPC in them: functions of the robot's
//! pose, its goal and the gains, returning a command. The references they track, the poses
//! and the limits are the protocol crate's ([`fleet_protocol::reference`]), shared with the
//! manager's checks.

pub mod flatness;
pub mod limits;
pub mod parking;
pub mod pure_pursuit;
pub mod unicycle;

/// A velocity command in the `cmd_vel` convention: forward speed (m/s), yaw rate (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    pub v: f64,
    pub omega: f64,
}

impl Command {
    pub const ZERO: Command = Command { v: 0.0, omega: 0.0 };

    pub const fn new(v: f64, omega: f64) -> Self {
        Self { v, omega }
    }

    pub fn is_finite(&self) -> bool {
        self.v.is_finite() && self.omega.is_finite()
    }
}
