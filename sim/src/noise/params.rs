//! The per-robot spread of the physical parameters: each robot's mass, wheel radius, grip (its
//! wheels' friction, against `world.friction`) and motor torque limit (`max-wheel-torque`)
//! scaled by a factor drawn once, uniform in [1 − spread, 1 + spread), when the world is built.
//! The controller keeps the nominal parameters (the description's): the sim's robot is not
//! quite the one it was told of. With the wheel radius spread, the wheels still spin at the
//! speeds the nominal radius asks for, so the robot drives a little faster or slower than
//! commanded.

use fleet_protocol::rng::draws;
use fleet_protocol::scenario::{Noise, RobotParams};

use super::stream;

/// What a robot really is: its physical parameters after the spread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Physical {
    pub mass: f64,
    pub wheel_radius: f64,
    /// The ground friction coefficient μ under its wheels.
    pub grip: f64,
    pub max_wheel_torque: f64,
}

impl Physical {
    /// The robot as the scenario gives it (no spread).
    pub fn nominal(p: &RobotParams, friction: f64) -> Self {
        Self {
            mass: p.mass,
            wheel_radius: p.wheel_radius,
            grip: friction,
            max_wheel_torque: p.max_wheel_torque,
        }
    }

    /// Robot `robot` with `noise`'s spread drawn from `seed`.
    pub fn spread(noise: &Noise, seed: u64, robot: usize, p: &RobotParams, friction: f64) -> Self {
        let mut rng = draws(seed, stream::PARAMS, robot as u64, 0);
        // Four draws in this order whatever is on.
        let mut factor = |spread: f64| {
            let u = rng.uniform(-1.0, 1.0);
            1.0 + spread * u
        };
        let (m, r, g, t) = (
            factor(noise.mass_spread),
            factor(noise.wheel_radius_spread),
            factor(noise.grip_spread),
            factor(noise.torque_spread),
        );
        Self {
            mass: p.mass * m,
            wheel_radius: p.wheel_radius * r,
            grip: friction * g,
            max_wheel_torque: p.max_wheel_torque * t,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> RobotParams {
        RobotParams {
            mass: 10.0,
            footprint: [0.5, 0.4],
            wheel_radius: 0.1,
            wheel_separation: 0.4,
            max_wheel_torque: 5.0,
            v_max: 1.0,
            omega_max: 2.0,
        }
    }

    #[test]
    fn each_parameter_stays_within_its_spread_and_robots_differ() {
        let noise = Noise {
            mass_spread: 0.1,
            wheel_radius_spread: 0.02,
            grip_spread: 0.2,
            torque_spread: 0.3,
            ..Noise::default()
        };
        let p = params();
        let all: Vec<Physical> = (0..500)
            .map(|i| Physical::spread(&noise, 7, i, &p, 0.8))
            .collect();
        for x in &all {
            assert!((x.mass / 10.0 - 1.0).abs() <= 0.1);
            assert!((x.wheel_radius / 0.1 - 1.0).abs() <= 0.02);
            assert!((x.grip / 0.8 - 1.0).abs() <= 0.2);
            assert!((x.max_wheel_torque / 5.0 - 1.0).abs() <= 0.3);
        }
        // Spread over the range, not bunched.
        let (lo, hi) = all.iter().fold((f64::MAX, f64::MIN), |(lo, hi), x| {
            (lo.min(x.mass), hi.max(x.mass))
        });
        assert!(lo < 9.1 && hi > 10.9, "{lo} {hi}");
        assert_ne!(all[0], all[1]);
        assert_eq!(all[3], Physical::spread(&noise, 7, 3, &p, 0.8));
        assert_ne!(all[3], Physical::spread(&noise, 8, 3, &p, 0.8));
    }

    #[test]
    fn no_spread_is_the_nominal_robot_and_one_spread_leaves_the_others() {
        let p = params();
        assert_eq!(
            Physical::spread(&Noise::default(), 7, 0, &p, 0.8),
            Physical::nominal(&p, 0.8)
        );
        let mass = Noise {
            mass_spread: 0.1,
            ..Noise::default()
        };
        let both = Noise {
            torque_spread: 0.1,
            ..mass
        };
        let (a, b) = (
            Physical::spread(&mass, 7, 0, &p, 0.8),
            Physical::spread(&both, 7, 0, &p, 0.8),
        );
        assert_eq!(a.mass, b.mass);
        assert_eq!(a.max_wheel_torque, 5.0);
        assert_ne!(b.max_wheel_torque, 5.0);
    }
}
