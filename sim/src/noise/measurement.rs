//! Measurement noise: what the controller sees of each robot's state. Normal, σ per quantity
//! (`position-sd` on x and y each, `heading-sd` on θ, wrapped back into (−π, π],
//! `velocity-sd` on the forward speed v, `yaw-rate-sd` on ω), fresh at every published tick.
//! Everything else in the state (the wheels' spin, the status, the referee's verdict, the
//! reference) is as the sim has it.

use fleet_protocol::angle::wrap;
use fleet_protocol::rng::draws;
use fleet_protocol::scenario::Noise;
use fleet_protocol::wire::RobotState;

use super::stream;

/// Writes into `seen` what the controller sees of `truth` at `tick`.
pub fn measure(
    noise: &Noise,
    seed: u64,
    tick: u64,
    truth: &[RobotState],
    seen: &mut Vec<RobotState>,
) {
    seen.clear();
    seen.extend(truth.iter().enumerate().map(|(i, s)| {
        let mut rng = draws(seed, stream::MEASUREMENT, i as u64, tick);
        // Always five draws, in this order: one σ on never moves another's draws.
        let (dx, dy) = (rng.normal(noise.position_sd), rng.normal(noise.position_sd));
        let dtheta = rng.normal(noise.heading_sd);
        let (dv, domega) = (rng.normal(noise.velocity_sd), rng.normal(noise.yaw_rate_sd));
        RobotState {
            x: s.x + dx,
            y: s.y + dy,
            theta: if noise.heading_sd > 0.0 {
                wrap(s.theta + dtheta)
            } else {
                s.theta
            },
            v: s.v + dv,
            omega: s.omega + domega,
            ..*s
        }
    }));
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn states() -> Vec<RobotState> {
        (0..50)
            .map(|i| RobotState {
                x: i as f64,
                y: -(i as f64),
                theta: PI - 1e-3,
                v: 0.5,
                omega: 0.1,
                wheel_left: 3.0,
                task_done: 1,
                ..Default::default()
            })
            .collect()
    }

    #[test]
    fn the_controller_sees_noisy_poses_and_speeds_and_the_rest_as_it_is() {
        let noise = Noise {
            position_sd: 0.01,
            heading_sd: 0.05,
            velocity_sd: 0.02,
            yaw_rate_sd: 0.03,
            ..Noise::default()
        };
        let truth = states();
        let mut seen = Vec::new();
        measure(&noise, 7, 3, &truth, &mut seen);
        assert_eq!(seen.len(), truth.len());
        for (s, t) in seen.iter().zip(&truth) {
            assert_ne!((s.x, s.y, s.v, s.omega), (t.x, t.y, t.v, t.omega));
            assert!((s.x - t.x).abs() < 0.1 && (s.v - t.v).abs() < 0.2);
            // Near π: wrapped, never past it.
            assert!(s.theta > -PI && s.theta <= PI, "{}", s.theta);
            assert_eq!((s.wheel_left, s.task_done), (t.wheel_left, t.task_done));
        }
        // Some headings went past π and were wrapped to near −π.
        assert!(seen.iter().any(|s| s.theta < 0.0));
        // (The states hold NaN references: compared by what noise touches.)
        let measured = |s: &[RobotState]| -> Vec<[f64; 5]> {
            s.iter()
                .map(|s| [s.x, s.y, s.theta, s.v, s.omega])
                .collect()
        };
        let mut again = Vec::new();
        measure(&noise, 7, 3, &truth, &mut again);
        assert_eq!(measured(&seen), measured(&again));
        measure(&noise, 7, 4, &truth, &mut again);
        assert_ne!(measured(&seen), measured(&again));
    }

    #[test]
    fn position_noise_leaves_the_velocity_draws_alone() {
        let truth = states();
        let velocity = Noise {
            velocity_sd: 0.02,
            ..Noise::default()
        };
        let both = Noise {
            position_sd: 0.01,
            ..velocity
        };
        let (mut a, mut b) = (Vec::new(), Vec::new());
        measure(&velocity, 7, 3, &truth, &mut a);
        measure(&both, 7, 3, &truth, &mut b);
        for ((a, b), t) in a.iter().zip(&b).zip(&truth) {
            assert_eq!(a.v, b.v);
            assert_eq!((a.x, a.theta), (t.x, t.theta));
            assert_ne!(b.x, t.x);
        }
    }
}
