//! A fleet controller to start from: every robot of its controller group turns towards its
//! goal and drives there, then turns in place to the goal's heading and stops. Build it with
//! `cargo build --release --manifest-path examples/rust/Cargo.toml`, run it with
//! `fleet run configs/demo.toml --controller-bin target/release/example-controller`.

use std::f64::consts::PI;
use std::process::ExitCode;

use fleet_api::{Controller, RobotCommand, Setup, TaskStatus, Tick};

/// Forward speed per metre to go (1/s) and yaw rate per radian of heading error (1/s).
const K_V: f64 = 0.8;
const K_W: f64 = 2.0;

/// Per robot of its group: whether it has arrived at its goal position.
struct GoToGoal {
    arrived: Vec<bool>,
}

/// An angle in (−π, π].
fn wrap(a: f64) -> f64 {
    PI - (PI - a).rem_euclid(2.0 * PI)
}

impl Controller for GoToGoal {
    fn step(&mut self, tick: &Tick, commands: &mut [RobotCommand]) {
        // This epoch's position and heading tolerances.
        let tolerance = &tick.fleet.parking;
        // commands[j] drives the j-th robot of the group (every robot without
        // [[controllers]]); tick.states holds the whole fleet, by robot id.
        let mine = tick.group_states();
        for ((id, s), (c, arrived)) in mine.zip(commands.iter_mut().zip(&mut self.arrived)) {
            let robot = &tick.fleet.robots[id];
            let goal = robot.task.final_goal();
            let (dx, dy) = (goal.x - s.x, goal.y - s.y);
            // Arrive within half the tolerance; leave only when pushed beyond it.
            let limit = if *arrived { 1.0 } else { 0.5 } * tolerance.position_tolerance;
            *arrived = dx.hypot(dy) < limit;
            let (v, omega) = if !*arrived {
                // Drive forwards or backwards, whichever faces the goal.
                let error = wrap(dy.atan2(dx) - s.theta);
                let (sign, error) = match error.abs() > PI / 2.0 {
                    true => (-1.0, wrap(error + PI)),
                    false => (1.0, error),
                };
                (sign * K_V * dx.hypot(dy) * error.cos(), K_W * error)
            } else {
                let error = wrap(goal.theta - s.theta);
                let turned = error.abs() < 0.5 * tolerance.heading_tolerance;
                (0.0, if turned { 0.0 } else { K_W * error })
            };
            c.v = v.clamp(-robot.params.v_max, robot.params.v_max);
            c.omega = omega.clamp(-robot.params.omega_max, robot.params.omega_max);
            let done = *arrived && omega == 0.0;
            c.task_status = TaskStatus::of(done) as u32; // its own view: the sim's referee judges
        }
    }
}

fn make(setup: &Setup) -> anyhow::Result<GoToGoal> {
    Ok(GoToGoal {
        arrived: vec![false; setup.group.robots.len()],
    })
}

fn main() -> ExitCode {
    fleet_api::run("example-controller", make)
}
