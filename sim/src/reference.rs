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
const PROGRESS_SKIN: f64 = 0.02;

/// A path's points are thinned to at least this far apart (m) for the referee, as the built-in
/// pure pursuit thins its path: a third of the reference's points at 0.4 m/s to search, and a
/// chord error below a tenth of a millimetre on the curves a robot can drive.
const PATH_SPACING: f64 = 0.02;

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
    Trajectory {
        /// The first grid point whose arc length is past the end − switch-distance: from its
        /// time on, the tracking part is over.
        end_index: usize,
    },
    Path {
        /// The path the referee measures against: the reference's positions, thinned.
        path: Path,
        /// The referee's progress along the path (m).
        progress: f64,
        /// The path's segment of the progress (where the next search starts).
        segment: usize,
        /// How far ahead of the progress the nearest point is searched (m).
        window: f64,
        /// Arc length past which the tracking part is over: the end − switch-distance (m).
        end_arc: f64,
    },
}

struct RobotReference {
    reference: Reference,
    kind: Kind,
    error: TrackingError,
    /// The tracking part is over (near the end, or done): no longer measured.
    over: bool,
}

/// Robots ahead whose reference samples are fetched into the cache while one is computed:
/// each robot's reference is its own allocation, cold at every tick, so without it every
/// robot waits for a cache (and TLB) miss.
const PREFETCH_AHEAD: usize = 4;

/// Every robot's reference (None for a park task) and the referee's error to it.
pub struct TaskReferences {
    tasks: Vec<Option<RobotReference>>,
    control_dt: f64,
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
                let end_arc = reference.length() - s.tracking.switch_distance;
                let kind = match spec.task {
                    Task::Path { .. } => {
                        let path = reference.path().thinned(PATH_SPACING);
                        Kind::Path {
                            end_arc: path.length() - s.tracking.switch_distance,
                            path,
                            progress: 0.0,
                            segment: 0,
                            window: 2.0 * spec.params.v_max * control_dt + PROGRESS_SKIN,
                        }
                    }
                    _ => Kind::Trajectory {
                        end_index: reference
                            .path()
                            .arc_lengths()
                            .partition_point(|&a| a <= end_arc),
                    },
                };
                Ok(Some(RobotReference {
                    reference,
                    kind,
                    error: TrackingError::default(),
                    over: false,
                }))
            })
            .collect::<Result<Vec<_>, ReferenceError>>()?;
        Ok(Self { tasks, control_dt })
    }

    /// Whether any robot has a trajectory or path task.
    pub fn any(&self) -> bool {
        self.tasks.iter().any(Option::is_some)
    }

    /// Fills each state's reference fields for `tick` and measures the referee's error. The
    /// states hold this tick's measured poses and verdicts (`task_done`).
    pub fn fill(&mut self, states: &mut [RobotState], tick: u64) {
        let t = tick as f64 * self.control_dt;
        for i in 0..self.tasks.len().min(states.len()) {
            if let Some(ahead) = self.tasks.get(i + PREFETCH_AHEAD) {
                prefetch(ahead.as_ref(), t);
            }
            let (Some(task), state) = (&mut self.tasks[i], &mut states[i]) else {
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
            let (error, ended) = match &mut task.kind {
                Kind::Trajectory { end_index } => (
                    (here - r.position()).norm(),
                    (t / task.reference.dt())
                        .floor()
                        .min((task.reference.samples().len() - 1) as f64)
                        >= *end_index as f64,
                ),
                Kind::Path {
                    path,
                    progress,
                    segment,
                    window,
                    end_arc,
                } => {
                    let nearest =
                        path.nearest_between_from(here, *progress, *progress + *window, segment);
                    *progress = nearest.arc_length;
                    state.path_progress = nearest.arc_length;
                    state.path_x = nearest.point.x;
                    state.path_y = nearest.point.y;
                    (nearest.distance, nearest.arc_length > *end_arc)
                }
            };
            // Tick 0 is always measured, however short the reference.
            task.over = task.over || state.task_done != 0 || (ended && task.error.samples > 0);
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
            Kind::Trajectory { .. } => None,
        }
    }

    /// The length of robot `i`'s path as the referee measures progress along it (m; None
    /// unless a path task).
    pub fn path_length(&self, i: usize) -> Option<f64> {
        match &self.tasks[i].as_ref()?.kind {
            Kind::Path { path, .. } => Some(path.length()),
            Kind::Trajectory { .. } => None,
        }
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

/// Asks the cache for what [`TaskReferences::fill`] will read of `task` at time `t`: its
/// reference's samples around t, and a path's segment of its progress.
fn prefetch(task: Option<&RobotReference>, t: f64) {
    let Some(task) = task else {
        return;
    };
    let samples = task.reference.samples();
    let k = ((t / task.reference.dt()).max(0.0) as usize).min(samples.len() - 1);
    let at = samples.as_ptr().wrapping_add(k).cast::<u8>();
    touch(at);
    touch(at.wrapping_add(64));
    touch(at.wrapping_add(128));
    if let Kind::Path { path, segment, .. } = &task.kind {
        // The search reads a window's segments on: 16 points and their arc lengths.
        let segment = *segment;
        let points = path.points().as_ptr().wrapping_add(segment).cast::<u8>();
        let arcs = path
            .arc_lengths()
            .as_ptr()
            .wrapping_add(segment)
            .cast::<u8>();
        for line in 0..4 {
            touch(points.wrapping_add(64 * line));
        }
        touch(arcs);
        touch(arcs.wrapping_add(64));
        // Its length: the last arc length.
        touch(
            path.arc_lengths()
                .last()
                .map_or(arcs, |a| (a as *const f64).cast()),
        );
    }
}

/// A prefetch hint for the cache line of `at` (nothing where the CPU has none): it never
/// reads `at` as a value, so any address is fine.
#[inline(always)]
fn touch(at: *const u8) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint; it does not fault on any address.
    #[allow(unused_unsafe)]
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(at.cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = at;
}

#[cfg(test)]
mod tests;
