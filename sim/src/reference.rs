//! The task's reference, computed by the sim and published to every controller, and the
//! referee's measurement of how well each robot tracks it.
//!
//! Built once at start from the scenario as resolved ([`fleet_protocol::reference::build`]: the
//! same generation and time scaling the manager checks and the built-in controller tracks).
//! Every control tick, for every robot with a trajectory or path task, the state sample gets
//! the reference at the tick's time t = tick / control-hz ([`Reference::sample`]: pose, V, ω
//! and dV/dt), and a path task also its progress and the path's point nearest to the robot.
//!
//! The referee's error ([`TrackingError`]): for a trajectory, the distance from the robot to
//! the reference at the same time; for a path, the distance to the path (cross-track). Both
//! are measured from tick 0 until the tracking part of the task is over: for a trajectory
//! until the reference itself comes within `switch-distance` (`[controller.tracking]`, as
//! resolved at start) of its end by arc length, for a path until the robot's progress does,
//! or the referee judges the task done. The last stretch is the approach to the final pose,
//! judged by the parking tolerances, not as tracking. Never from what a controller reports.

use fleet_protocol::reference::trajectory::Path;
use fleet_protocol::reference::{self, Reference, ReferenceError};
use fleet_protocol::scenario::{ResolvedScenario, Task};
use fleet_protocol::wire::RobotState;
use nalgebra::Point2;

/// How far ahead of its progress (m) a path's nearest point is searched, beyond twice what the
/// robot can drive in a tick: progress never decreases, so a path that passes near itself (a
/// loop, a return leg) is measured in order, and a robot off the path is followed at up to
/// this much per tick.
const PROGRESS_SKIN: f64 = 0.05;

/// The referee's tracking error of one robot over the run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TrackingError {
    pub sum_sq: f64,
    pub samples: u64,
    pub max: f64,
    /// The error at the last tick measured.
    pub last: f64,
}

impl TrackingError {
    fn add(&mut self, e: f64) {
        self.sum_sq += e * e;
        self.samples += 1;
        self.max = self.max.max(e);
        self.last = e;
    }

    /// Root mean square over the ticks measured (0 if none).
    pub fn rms(&self) -> f64 {
        if self.samples == 0 {
            0.0
        } else {
            (self.sum_sq / self.samples as f64).sqrt()
        }
    }

    /// Several robots' errors as one: RMS over all their ticks, the largest max, the largest
    /// last error.
    pub fn combine<'a>(errors: impl IntoIterator<Item = &'a TrackingError>) -> TrackingError {
        errors
            .into_iter()
            .fold(TrackingError::default(), |a, e| TrackingError {
                sum_sq: a.sum_sq + e.sum_sq,
                samples: a.samples + e.samples,
                max: a.max.max(e.max),
                last: a.last.max(e.last),
            })
    }
}

enum Kind {
    Trajectory,
    Path {
        /// The referee's progress along the path (m).
        progress: f64,
        /// How far ahead of the progress the nearest point is searched (m).
        window: f64,
    },
}

struct RobotReference {
    reference: Reference,
    kind: Kind,
    error: TrackingError,
    /// The tracking part is over (near the end, or done): no longer measured.
    over: bool,
}

/// Every robot's reference (None for a park task) and the referee's error to it.
pub struct TaskReferences {
    tasks: Vec<Option<RobotReference>>,
    control_dt: f64,
    /// Tracking is measured until this close to the end (m, by arc length).
    switch_distance: f64,
}

impl TaskReferences {
    /// Builds every robot's reference (the manager checked them all before the run).
    pub fn build(s: &ResolvedScenario) -> Result<Self, ReferenceError> {
        let control_dt = s.timing.control_dt();
        let tasks = s
            .robots
            .iter()
            .map(|spec| {
                let Some(reference) = reference::build(spec, s)? else {
                    return Ok(None);
                };
                let kind = match spec.task {
                    Task::Path { .. } => Kind::Path {
                        progress: 0.0,
                        window: 2.0 * spec.params.v_max * control_dt + PROGRESS_SKIN,
                    },
                    _ => Kind::Trajectory,
                };
                Ok(Some(RobotReference {
                    reference,
                    kind,
                    error: TrackingError::default(),
                    over: false,
                }))
            })
            .collect::<Result<Vec<_>, ReferenceError>>()?;
        Ok(Self {
            tasks,
            control_dt,
            switch_distance: s.tracking.switch_distance,
        })
    }

    /// Whether any robot has a trajectory or path task.
    pub fn any(&self) -> bool {
        self.tasks.iter().any(Option::is_some)
    }

    /// Fills each state's reference fields for `tick` and measures the referee's error. The
    /// states hold this tick's measured poses and verdicts (`task_done`).
    pub fn fill(&mut self, states: &mut [RobotState], tick: u64) {
        let t = tick as f64 * self.control_dt;
        for (task, state) in self.tasks.iter_mut().zip(states.iter_mut()) {
            let Some(task) = task else {
                continue;
            };
            let r = task.reference.sample(t);
            state.ref_x = r.x;
            state.ref_y = r.y;
            state.ref_theta = r.theta;
            state.ref_v = r.v;
            state.ref_omega = r.omega;
            let (s, c) = r.theta.sin_cos();
            state.ref_accel = r.ax * c + r.ay * s;
            let here = Point2::new(state.x, state.y);
            let path: &Path = task.reference.path();
            let (error, along) = match &mut task.kind {
                Kind::Trajectory => ((here - r.position()).norm(), arc_at(&task.reference, t)),
                Kind::Path { progress, window } => {
                    let nearest = path.nearest_between(here, *progress, *progress + *window);
                    *progress = nearest.arc_length;
                    state.path_progress = nearest.arc_length;
                    state.path_x = nearest.point.x;
                    state.path_y = nearest.point.y;
                    (nearest.distance, nearest.arc_length)
                }
            };
            // Tick 0 is always measured, however short the reference.
            task.over = task.over
                || state.task_done != 0
                || (along > path.length() - self.switch_distance && task.error.samples > 0);
            if !task.over {
                task.error.add(error);
            }
        }
    }

    /// Robot `i`'s error to its reference so far (None for a park task).
    pub fn error(&self, i: usize) -> Option<&TrackingError> {
        self.tasks[i].as_ref().map(|t| &t.error)
    }

    /// Robot `i`'s progress along its path (None unless a path task).
    pub fn progress(&self, i: usize) -> Option<f64> {
        match self.tasks[i].as_ref()?.kind {
            Kind::Path { progress, .. } => Some(progress),
            Kind::Trajectory => None,
        }
    }

    /// Robot `i`'s reference polyline length (m; None for a park task).
    pub fn length(&self, i: usize) -> Option<f64> {
        self.tasks[i].as_ref().map(|t| t.reference.length())
    }

    /// Every robot's reference (None for a park task), in id order.
    pub fn references(&self) -> impl Iterator<Item = Option<&Reference>> {
        self.tasks.iter().map(|t| t.as_ref().map(|t| &t.reference))
    }

    /// Robot `i`'s reference duration after time scaling (None for a park task).
    pub fn duration(&self, i: usize) -> Option<f64> {
        self.tasks[i].as_ref().map(|t| t.reference.duration())
    }
}

/// Arc length of `reference`'s polyline at its grid point at or before time `t`.
fn arc_at(reference: &Reference, t: f64) -> f64 {
    let arcs = reference.path().arc_lengths();
    let i = ((t / reference.dt()).floor().max(0.0) as usize).min(arcs.len() - 1);
    arcs[i]
}

#[cfg(test)]
mod tests;
