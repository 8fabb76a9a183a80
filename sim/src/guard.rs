//! The sim's guard on incoming commands: nothing a controller sends is applied as given unless
//! it is finite and within the robot's limits.

use fleet_protocol::scenario::RobotParams;
use fleet_protocol::wire::RobotCommand;

/// What the guard did to one command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Applied,
    /// NaN or ±inf: the robot is stopped instead.
    Rejected,
    /// Beyond v-max or omega-max: clamped to the limits.
    Clamped,
}

/// The (V, ω) to apply for `cmd`, and what was done to it.
pub fn check(cmd: &RobotCommand, limits: &RobotParams) -> ((f64, f64), Verdict) {
    if !(cmd.v.is_finite() && cmd.omega.is_finite()) {
        return ((0.0, 0.0), Verdict::Rejected);
    }
    let v = cmd.v.clamp(-limits.v_max, limits.v_max);
    let omega = cmd.omega.clamp(-limits.omega_max, limits.omega_max);
    let verdict = if v != cmd.v || omega != cmd.omega {
        Verdict::Clamped
    } else {
        Verdict::Applied
    };
    ((v, omega), verdict)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> RobotParams {
        RobotParams {
            mass: 10.0,
            footprint: [0.4, 0.36],
            wheel_radius: 0.05,
            wheel_separation: 0.3,
            max_wheel_torque: 1.5,
            v_max: 0.5,
            omega_max: 1.0,
        }
    }

    fn cmd(v: f64, omega: f64) -> RobotCommand {
        RobotCommand::parking(v, omega, false)
    }

    #[test]
    fn good_commands_pass_unchanged() {
        assert_eq!(
            check(&cmd(0.2, -0.5), &params()),
            ((0.2, -0.5), Verdict::Applied)
        );
    }

    #[test]
    fn non_finite_commands_stop_the_robot() {
        for c in [
            cmd(f64::NAN, 0.0),
            cmd(0.1, f64::INFINITY),
            cmd(f64::NEG_INFINITY, 0.0),
        ] {
            assert_eq!(check(&c, &params()), ((0.0, 0.0), Verdict::Rejected));
        }
    }

    #[test]
    fn out_of_range_commands_are_clamped() {
        assert_eq!(
            check(&cmd(3.0, -7.0), &params()),
            ((0.5, -1.0), Verdict::Clamped)
        );
    }
}
