//! A robot's speed limits: what time scaling retimes a reference to, and what the control laws
//! saturate their commands to.

use crate::scenario::RobotParams;

/// Speed limits of a robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub v_max: f64,
    pub omega_max: f64,
}

impl Limits {
    /// The limits of a robot with these parameters.
    pub fn of(params: &RobotParams) -> Self {
        Self {
            v_max: params.v_max,
            omega_max: params.omega_max,
        }
    }
}
