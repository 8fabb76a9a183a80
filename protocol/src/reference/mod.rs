//! A task's reference, built once before a run starts: the course's cubic for a trajectory
//! ([`cubic`]), a C² spline through the waypoints for a path ([`spline`]), then per-point time
//! scaling ([`time_scaling`]) to speed-margin × the robot's [`Limits`], with an acceleration
//! limit from the wheels' torque and the ground's friction. The result is a [`Reference`]
//! ([`trajectory`]) that must stay clear of the walls and obstacles ([`clearance`]).
//!
//! Here, not in a controller, because the manager checks every reference before it starts
//! anything ([`check_all`]), whatever controller program then drives the fleet; the built-in
//! controller tracks the same references ([`build`]).

pub mod clearance;
pub mod cubic;
pub mod limits;
pub mod spline;
pub mod time_scaling;
pub mod trajectory;

use nalgebra::Point2;
use thiserror::Error;

use crate::scenario::{ResolvedScenario, RobotSpec, Task, TrackingSettings, World, GRAVITY};
use cubic::BoundaryState;
pub use cubic::CubicTrajectory;
pub use limits::Limits;
pub use spline::Spline;
use spline::StartTangent;
use time_scaling::{scale, TimeScaling};
pub use trajectory::Reference;

/// Grid step of every reference (s).
pub const REFERENCE_DT: f64 = 0.02;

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

/// A tracking task's geometry before time scaling: the cubic flat outputs of a trajectory, or
/// the spline of a path with its cruise speed.
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    Cubic(CubicTrajectory),
    Spline { spline: Spline, speed: f64 },
}

/// The geometry of a robot's tracking task (None for a park task).
pub fn geometry(spec: &RobotSpec) -> Result<Option<Geometry>, ReferenceError> {
    let fail = |reason: String| ReferenceError {
        robot: spec.id,
        reason,
    };
    let s = spec.start;
    Ok(match &spec.task {
        Task::Park { .. } => None,
        Task::Trajectory {
            goal,
            duration,
            start_speed,
            goal_speed,
        } => {
            let start = BoundaryState::new(s.x, s.y, s.theta, *start_speed);
            let end = BoundaryState::new(goal.x, goal.y, goal.theta, *goal_speed);
            let cubic =
                CubicTrajectory::solve(start, end, *duration).map_err(|e| fail(e.to_string()))?;
            Some(Geometry::Cubic(cubic))
        }
        Task::Path {
            waypoints, speed, ..
        } => {
            let points: Vec<Point2<f64>> =
                waypoints.iter().map(|w| Point2::new(w[0], w[1])).collect();
            let spline = Spline::through(
                Point2::new(s.x, s.y),
                &points,
                StartTangent::Heading(s.theta),
            )
            .map_err(|e| fail(e.to_string()))?;
            Some(Geometry::Spline {
                spline,
                speed: *speed,
            })
        }
    })
}

/// The time-scaled reference of a tracking task (None for a park task), checked clear of the
/// walls and obstacles.
pub fn build(
    spec: &RobotSpec,
    scenario: &ResolvedScenario,
) -> Result<Option<Reference>, ReferenceError> {
    build_in(spec, &scenario.world, &scenario.tracking)
}

/// [`build`] from the only parts of the scenario a reference depends on: the `world` (its
/// friction bounds the acceleration, its walls and obstacles the clearance) and the
/// `tracking` settings (the speed margin): for a controller, which sees the fleet, not the
/// whole scenario.
pub fn build_in(
    spec: &RobotSpec,
    world: &World,
    tracking: &TrackingSettings,
) -> Result<Option<Reference>, ReferenceError> {
    let fail = |reason: String| ReferenceError {
        robot: spec.id,
        reason,
    };
    let raw = match geometry(spec)? {
        None => return Ok(None),
        Some(Geometry::Cubic(cubic)) => cubic
            .reference(REFERENCE_DT)
            .map_err(|e| fail(e.to_string()))?,
        Some(Geometry::Spline { spline, speed }) => spline
            .reference(speed, REFERENCE_DT)
            .map_err(|e| fail(e.to_string()))?,
    };
    let options = TimeScaling {
        a_max: Some(max_acceleration(spec, world.friction)),
        ..TimeScaling::new(tracking.speed_margin)
    };
    let reference =
        scale(&raw, &Limits::of(&spec.params), &options).map_err(|e| fail(e.to_string()))?;
    clearance::check(&reference, spec, world).map_err(fail)?;
    Ok(Some(reference))
}

/// The check before a run starts: every robot's reference can be built and stays clear of
/// walls and obstacles. The first robot whose reference cannot is named.
pub fn check_all(scenario: &ResolvedScenario) -> Result<(), ReferenceError> {
    scenario
        .robots
        .iter()
        .try_for_each(|spec| build(spec, scenario).map(drop))
}

#[cfg(test)]
mod tests;
