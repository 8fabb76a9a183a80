//! Building a task's reference once: the course's cubic for a trajectory, a C² spline through
//! the waypoints for a path, then per-point time scaling to speed-margin × the limits, with an
//! acceleration limit from the wheels' torque and the ground's friction.

use fleet_protocol::scenario::{geometry, ResolvedScenario, RobotSpec, Task};
use nalgebra::Point2;
use thiserror::Error;

use crate::laws::cubic::{BoundaryState, CubicTrajectory};
use crate::laws::limits::Limits;
use crate::laws::spline::{Spline, StartTangent};
use crate::laws::time_scaling::{scale, TimeScaling};
use crate::laws::trajectory::Reference;

/// Grid step of every reference (s).
pub const REFERENCE_DT: f64 = 0.02;
/// Standard gravity, for the friction bound on acceleration.
const GRAVITY: f64 = 9.81;

#[derive(Debug, Error)]
#[error("robot {robot}: cannot build its reference: {reason}")]
pub struct ReferenceError {
    pub robot: usize,
    pub reason: String,
}

/// The acceleration a robot can reach: both motors at their torque limit, or the ground's
/// friction, whichever is lower (m/s²).
pub fn max_acceleration(spec: &RobotSpec, friction: f64) -> f64 {
    let p = &spec.params;
    (2.0 * p.max_wheel_torque / (p.wheel_radius * p.mass)).min(friction * GRAVITY)
}

/// The time-scaled reference of a tracking task (None for a park task).
pub fn build(
    spec: &RobotSpec,
    scenario: &ResolvedScenario,
) -> Result<Option<Reference>, ReferenceError> {
    let fail = |reason: String| ReferenceError {
        robot: spec.id,
        reason,
    };
    let s = spec.start;
    let raw = match &spec.task {
        Task::Park { .. } => return Ok(None),
        Task::Trajectory {
            goal,
            duration,
            start_speed,
            goal_speed,
        } => {
            let start = BoundaryState::new(s.x, s.y, s.theta, *start_speed);
            let end = BoundaryState::new(goal.x, goal.y, goal.theta, *goal_speed);
            CubicTrajectory::solve(start, end, *duration)
                .map_err(|e| fail(e.to_string()))?
                .reference(REFERENCE_DT)
                .map_err(|e| fail(e.to_string()))?
        }
        Task::Path {
            waypoints, speed, ..
        } => {
            let points: Vec<Point2<f64>> =
                waypoints.iter().map(|w| Point2::new(w[0], w[1])).collect();
            Spline::through(
                Point2::new(s.x, s.y),
                &points,
                StartTangent::Heading(s.theta),
            )
            .map_err(|e| fail(e.to_string()))?
            .reference(*speed, REFERENCE_DT)
            .map_err(|e| fail(e.to_string()))?
        }
    };
    let limits = Limits {
        v_max: spec.params.v_max,
        omega_max: spec.params.omega_max,
    };
    let options = TimeScaling {
        a_max: Some(max_acceleration(spec, scenario.world.friction)),
        ..TimeScaling::new(scenario.tracking.speed_margin)
    };
    let reference = scale(&raw, &limits, &options).map_err(|e| fail(e.to_string()))?;
    check_clearance(&reference, spec, scenario).map_err(fail)?;
    Ok(Some(reference))
}

/// A reference must keep the robot inside the arena and off the obstacles (there is no
/// collision avoidance: a reference through a wall is a scenario error, not something to
/// discover by crashing). Checked with a disc of the chassis's half width around each point.
fn check_clearance(
    reference: &Reference,
    spec: &RobotSpec,
    scenario: &ResolvedScenario,
) -> Result<(), String> {
    let radius = 0.5 * spec.params.footprint[1];
    let half = [
        scenario.world.size[0] / 2.0 - radius,
        scenario.world.size[1] / 2.0 - radius,
    ];
    let obstacles: Vec<_> = scenario
        .world
        .obstacles
        .iter()
        .map(geometry::obstacle)
        .collect();
    for p in reference.samples() {
        if p.x.abs() > half[0] || p.y.abs() > half[1] {
            return Err(format!(
                "the {} leaves the arena at ({:.2}, {:.2}), t = {:.2} s: move its waypoints or goal inward",
                spec.task.kind(), p.x, p.y, p.t
            ));
        }
        let disc = geometry::disc(p.x, p.y, radius);
        if let Some(i) = obstacles.iter().position(|o| disc.intersects(o)) {
            return Err(format!(
                "the {} runs into world.obstacles[{i}] at ({:.2}, {:.2}), t = {:.2} s",
                spec.task.kind(),
                p.x,
                p.y,
                p.t
            ));
        }
    }
    Ok(())
}
