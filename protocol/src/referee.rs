//! The referee: whether a robot's task is done, judged by the sim from the measured state and
//! the tolerances of the scenario as resolved at start — the same for every controller, and
//! unchanged by a swap's settings (which change how a controller drives, never how it is
//! judged). Each state sample carries the verdict ([`crate::wire::RobotState::task_done`]);
//! the run ends "all-done" when every verdict is done.
//!
//! A task ending with parking (a park task, a trajectory, a path with `park`) is done when the
//! robot is within `position-tolerance` of its final pose, within `heading-tolerance` of its
//! heading, and at rest. A path without `park` is done at its last waypoint, at rest, whatever
//! the heading. A tracking task (trajectory, path) is not judged before its nominal duration:
//! the trajectory's `duration`, or the waypoints' polyline length over the path's speed (both
//! at most the time-scaled reference's), so a robot whose course ends where it starts is not
//! done at tick 0.

use serde::{Deserialize, Serialize};

use crate::angle::wrap;
use crate::scenario::{Pose, ResolvedScenario, RobotSpec, Task};
use crate::wire::RobotState;

/// At rest: forward speed at most this (m/s)…
pub const REST_SPEED: f64 = 0.02;
/// …and yaw rate at most this (rad/s).
pub const REST_YAW_RATE: f64 = 0.05;

/// The tolerances every verdict of a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Referee {
    /// m, from `[controller.parking] position-tolerance` as resolved at start.
    pub position_tolerance: f64,
    /// rad, from `[controller.parking] heading-tolerance` as resolved at start.
    pub heading_tolerance: f64,
    /// m/s ([`REST_SPEED`]).
    pub rest_speed: f64,
    /// rad/s ([`REST_YAW_RATE`]).
    pub rest_yaw_rate: f64,
}

/// What one robot is judged against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// The pose the task ends at ([`Task::final_goal`]).
    pub pose: Pose,
    /// Whether the heading counts ([`Task::ends_parked`]).
    pub heading_counts: bool,
    /// Simulated time before which the task cannot be done (s).
    pub not_before: f64,
}

impl Goal {
    pub fn of(spec: &RobotSpec) -> Self {
        Self {
            pose: spec.task.final_goal(),
            heading_counts: spec.task.ends_parked(),
            not_before: nominal_duration(spec),
        }
    }
}

/// The shortest time the task's reference can take: 0 for a park task.
pub fn nominal_duration(spec: &RobotSpec) -> f64 {
    match &spec.task {
        Task::Park { .. } => 0.0,
        Task::Trajectory { duration, .. } => *duration,
        Task::Path {
            waypoints, speed, ..
        } => {
            let mut length = 0.0;
            let mut at = [spec.start.x, spec.start.y];
            for w in waypoints {
                length += (w[0] - at[0]).hypot(w[1] - at[1]);
                at = *w;
            }
            length / speed
        }
    }
}

impl Referee {
    pub fn of(s: &ResolvedScenario) -> Self {
        Self {
            position_tolerance: s.parking.position_tolerance,
            heading_tolerance: s.parking.heading_tolerance,
            rest_speed: REST_SPEED,
            rest_yaw_rate: REST_YAW_RATE,
        }
    }

    /// The verdict on a robot in `state` at simulated time `time`.
    pub fn done(&self, goal: &Goal, state: &RobotState, time: f64) -> bool {
        let distance = (state.x - goal.pose.x).hypot(state.y - goal.pose.y);
        let heading_ok = !goal.heading_counts
            || wrap(state.theta - goal.pose.theta).abs() <= self.heading_tolerance;
        time >= goal.not_before
            && distance <= self.position_tolerance
            && heading_ok
            && state.v.abs() <= self.rest_speed
            && state.omega.abs() <= self.rest_yaw_rate
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{RobotParams, Tracker};

    fn referee() -> Referee {
        Referee {
            position_tolerance: 0.05,
            heading_tolerance: 0.1,
            rest_speed: REST_SPEED,
            rest_yaw_rate: REST_YAW_RATE,
        }
    }

    fn at(x: f64, y: f64, theta: f64, v: f64, omega: f64) -> RobotState {
        RobotState {
            x,
            y,
            theta,
            v,
            omega,
            ..Default::default()
        }
    }

    fn spec(task: Task) -> RobotSpec {
        RobotSpec {
            id: 0,
            params: RobotParams {
                mass: 1.0,
                footprint: [0.3, 0.2],
                wheel_radius: 0.05,
                wheel_separation: 0.2,
                max_wheel_torque: 1.0,
                v_max: 1.0,
                omega_max: 2.0,
            },
            start: Pose::new(0.0, 0.0, 0.0),
            task,
        }
    }

    #[test]
    fn a_park_task_is_done_within_tolerance_and_at_rest_only() {
        let goal = Goal::of(&spec(Task::Park {
            goal: Pose::new(1.0, 0.0, 0.0),
        }));
        let r = referee();
        assert!(r.done(&goal, &at(1.03, 0.0, 0.05, 0.0, 0.0), 0.0));
        assert!(
            !r.done(&goal, &at(1.06, 0.0, 0.0, 0.0, 0.0), 0.0),
            "too far"
        );
        assert!(!r.done(&goal, &at(1.0, 0.0, 0.2, 0.0, 0.0), 0.0), "heading");
        assert!(!r.done(&goal, &at(1.0, 0.0, 0.0, 0.05, 0.0), 0.0), "moving");
        assert!(!r.done(&goal, &at(1.0, 0.0, 0.0, 0.0, 0.1), 0.0), "turning");
        // Headings wrap: -π + ε is π - ε.
        let goal = Goal::of(&spec(Task::Park {
            goal: Pose::new(1.0, 0.0, std::f64::consts::PI - 0.01),
        }));
        assert!(r.done(
            &goal,
            &at(1.0, 0.0, -std::f64::consts::PI + 0.01, 0.0, 0.0),
            0.0
        ));
    }

    #[test]
    fn a_path_without_park_ignores_heading_but_not_its_nominal_duration() {
        // Out and back to the start: 2 m at 0.5 m/s.
        let s = spec(Task::Path {
            waypoints: vec![[1.0, 0.0], [0.0, 0.0]],
            speed: 0.5,
            tracker: Tracker::PurePursuit,
            park: None,
        });
        let goal = Goal::of(&s);
        assert_eq!(goal.not_before, 4.0);
        let r = referee();
        let home = at(0.0, 0.0, 1.0, 0.0, 0.0);
        assert!(
            !r.done(&goal, &home, 0.0),
            "at its start, before the path could be driven"
        );
        assert!(r.done(&goal, &home, 4.0), "heading free at a path's end");
    }
}
