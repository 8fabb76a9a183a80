//! A fleet controller to start from: every robot turns towards its goal and drives there,
//! then turns in place to the goal's heading and stops. Build it with
//! `cargo build --release --manifest-path examples/rust/Cargo.toml`, run it with
//! `fleet run configs/demo.toml --controller-bin target/release/example-controller`.

use std::f64::consts::PI;
use std::process::ExitCode;

use fleet_controller::api::{self, Controller, RobotCommand, Setup, TaskStatus, Tick};

/// Forward speed per metre to go (1/s) and yaw rate per radian of heading error (1/s).
const K_V: f64 = 0.8;
const K_W: f64 = 2.0;

struct GoToGoal {
    /// Per robot: goal [x, y, θ], limits (v_max, ω_max), and whether it has arrived.
    goals: Vec<[f64; 3]>,
    limits: Vec<(f64, f64)>,
    arrived: Vec<bool>,
    position_tolerance: f64,
    heading_tolerance: f64,
}

/// An angle in (−π, π].
fn wrap(a: f64) -> f64 {
    PI - (PI - a).rem_euclid(2.0 * PI)
}

impl Controller for GoToGoal {
    fn step(&mut self, tick: &Tick, commands: &mut [RobotCommand]) {
        for (i, (s, c)) in tick.states.iter().zip(commands).enumerate() {
            let [gx, gy, gtheta] = self.goals[i];
            let (v_max, omega_max) = self.limits[i];
            let (dx, dy) = (gx - s.x, gy - s.y);
            let distance = dx.hypot(dy);
            // Arrive within half the tolerance; leave only when pushed beyond it.
            let limit = if self.arrived[i] { 1.0 } else { 0.5 } * self.position_tolerance;
            self.arrived[i] = distance < limit;
            let (v, omega, done) = if !self.arrived[i] {
                // Drive forwards or backwards, whichever faces the goal.
                let error = wrap(dy.atan2(dx) - s.theta);
                let (error, sign) = match error.abs() > PI / 2.0 {
                    true => (wrap(error + PI), -1.0),
                    false => (error, 1.0),
                };
                (
                    sign * K_V * distance * error.cos().max(0.0),
                    K_W * error,
                    false,
                )
            } else {
                let error = wrap(gtheta - s.theta);
                match error.abs() < 0.5 * self.heading_tolerance {
                    true => (0.0, 0.0, true),
                    false => (0.0, K_W * error, false),
                }
            };
            c.v = v.clamp(-v_max, v_max);
            c.omega = omega.clamp(-omega_max, omega_max);
            c.task_status = if done {
                TaskStatus::Done
            } else {
                TaskStatus::Active
            } as u32;
        }
    }
}

fn make(setup: &Setup) -> anyhow::Result<GoToGoal> {
    let robots = &setup.fleet.robots;
    Ok(GoToGoal {
        goals: robots
            .iter()
            .map(|r| r.task.final_goal().to_array())
            .collect(),
        limits: robots
            .iter()
            .map(|r| (r.params.v_max, r.params.omega_max))
            .collect(),
        arrived: vec![false; robots.len()],
        position_tolerance: setup.fleet.parking.position_tolerance,
        heading_tolerance: setup.fleet.parking.heading_tolerance,
    })
}

fn main() -> ExitCode {
    api::run("example-controller", make)
}
