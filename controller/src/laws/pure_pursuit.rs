//! Pure pursuit (`docs/CONTROL.md`, "Pure pursuit with regulated speed"), with the speed regulated the way
//! Nav2's Regulated Pure Pursuit does it.
//!
//! Each step:
//! 1. Progress: the closest point of the path to the robot, searched only in
//!    [progress, progress + search_distance] of arc length, becomes the new progress. Progress
//!    never goes backwards, so a path that passes near itself (a loop, a return leg) is
//!    followed in order. It is the controller's state ([`PursuitState`]), freezable for a swap.
//! 2. Look-ahead point: walking the path forward from the closest point, the first point at
//!    straight-line distance L_d from the robot (circle–segment intersection). If the closest
//!    point is already farther than L_d, it is the look-ahead point (head straight for the path);
//!    if no point ahead reaches L_d (near the end), the last point.
//! 3. With (x_r, y_r) the look-ahead point in the robot frame and d its distance (d = L_d except
//!    in the two cases above), the arc through it tangent to the heading has curvature
//!    κ = 2 y_r / d².
//! 4. Speed: V = cruise · min(1, R/R_min, remaining/approach_distance), with R = 1/|κ| and the
//!    remaining arc length from the closest point to the end, floored at min_speed; then lowered
//!    to ω_max/|κ| if that is needed to keep the curvature (but not below min_speed), and to
//!    v_max. ω = V κ, and [`saturate`] clips what is left.
//! 5. Arrived: on the final stretch (remaining arc ≤ L_d: a path may pass near its own end
//!    earlier, as a loop does) within goal_tolerance of the last point, or at the end of the
//!    path (remaining arc below goal_tolerance) with the last point behind the robot (it has
//!    passed it). The command is zero then; the caller switches to the parking law for the
//!    final pose.

use nalgebra::{Isometry2, Point2, Vector2};

use fleet_protocol::reference::trajectory::{Nearest, Path};
use fleet_protocol::scenario::Pose;

use super::limits::{saturate, Limits};
use super::Command;

/// Parameters of the law (lengths in m, speeds in m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PursuitParams {
    /// Look-ahead distance L_d, > 0.
    pub lookahead: f64,
    /// Speed on straight, open path.
    pub cruise_speed: f64,
    /// Lowest regulated speed before arrival.
    pub min_speed: f64,
    /// Curvature radius below which the speed is scaled down by R / min_radius.
    pub min_radius: f64,
    /// Remaining arc length below which the speed is scaled down proportionally.
    pub approach_distance: f64,
    /// Distance to the last point that counts as arrived.
    pub goal_tolerance: f64,
    /// How far ahead of the progress the closest point is searched.
    pub search_distance: f64,
}

impl Default for PursuitParams {
    /// Nav2's defaults where it has them (0.6 m look-ahead, 0.9 m min radius, 0.6 m approach).
    fn default() -> Self {
        Self {
            lookahead: 0.6,
            cruise_speed: 0.4,
            min_speed: 0.05,
            min_radius: 0.9,
            approach_distance: 0.6,
            goal_tolerance: 0.05,
            search_distance: 2.0,
        }
    }
}

/// The controller's state: arc length of the last closest point (m), never decreasing.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PursuitState {
    pub progress: f64,
}

/// Whether the robot is still following the path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PursuitStatus {
    Tracking,
    Arrived,
}

/// The result of one step, with what it was computed from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PursuitOutput {
    pub command: Command,
    pub status: PursuitStatus,
    /// The closest point of the path within the search window.
    pub closest: Nearest,
    pub lookahead_point: Point2<f64>,
    /// κ = 2 y_r / d² (1/m).
    pub curvature: f64,
}

/// The pure pursuit controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PurePursuit {
    pub params: PursuitParams,
    state: PursuitState,
}

impl PurePursuit {
    /// A controller at the start of its path (progress 0).
    pub fn new(params: PursuitParams) -> Self {
        Self::from_state(params, PursuitState::default())
    }

    /// A controller for a robot anywhere along `path`: its progress starts at the nearest point
    /// of the whole path (ties to the smaller arc length). [`PurePursuit::new`] starts at the
    /// path's start and finds the robot only within `search_distance` of it.
    pub fn starting_at(params: PursuitParams, path: &Path, pose: Pose) -> Self {
        let progress = path.nearest(Point2::new(pose.x, pose.y)).arc_length;
        Self::from_state(params, PursuitState { progress })
    }

    /// A controller continuing from a frozen state.
    pub fn from_state(params: PursuitParams, state: PursuitState) -> Self {
        let progress = if state.progress.is_finite() {
            state.progress.max(0.0)
        } else {
            0.0
        };
        Self {
            params,
            state: PursuitState { progress },
        }
    }

    /// The state to freeze (for a live swap).
    pub fn state(&self) -> PursuitState {
        self.state
    }

    /// One control step for the robot at `pose` following `path`.
    pub fn update(&mut self, path: &Path, pose: Pose, limits: &Limits) -> PursuitOutput {
        let p = &self.params;
        let robot = Point2::new(pose.x, pose.y);
        let from = self.state.progress;
        let closest = path.nearest_between(robot, from, from + p.search_distance);
        if !(closest.distance.is_finite() && pose.theta.is_finite()) {
            return stopped(closest, closest.point, PursuitStatus::Tracking);
        }
        self.state.progress = closest.arc_length.max(from);
        let target = lookahead_point(path, &closest, robot, p.lookahead);
        let frame = Isometry2::new(Vector2::new(pose.x, pose.y), pose.theta);
        let local = frame.inverse_transform_point(&target);
        let last = path.points()[path.points().len() - 1];
        let remaining = (path.length() - closest.arc_length).max(0.0);
        // Only on the final stretch: a path may pass near its own end earlier (a loop).
        let at_end = remaining <= p.lookahead && (robot - last).norm() < p.goal_tolerance;
        let passed_end =
            remaining < p.goal_tolerance && frame.inverse_transform_point(&last).x <= 0.0;
        if at_end || passed_end {
            return stopped(closest, target, PursuitStatus::Arrived);
        }
        let d2 = local.coords.norm_squared();
        let curvature = if d2 > 0.0 { 2.0 * local.y / d2 } else { 0.0 };
        let v = regulated_speed(p, curvature, remaining, limits);
        let command = saturate(limits, Command::new(v, v * curvature));
        PursuitOutput {
            command,
            status: PursuitStatus::Tracking,
            closest,
            lookahead_point: target,
            curvature,
        }
    }
}

fn stopped(closest: Nearest, target: Point2<f64>, status: PursuitStatus) -> PursuitOutput {
    PursuitOutput {
        command: Command::ZERO,
        status,
        closest,
        lookahead_point: target,
        curvature: 0.0,
    }
}

/// Step 4 of the module documentation.
fn regulated_speed(p: &PursuitParams, curvature: f64, remaining: f64, limits: &Limits) -> f64 {
    let k = curvature.abs();
    let mut scale = 1.0f64;
    if k * p.min_radius > 1.0 {
        scale = scale.min(1.0 / (k * p.min_radius));
    }
    if remaining < p.approach_distance {
        scale = scale.min(remaining / p.approach_distance);
    }
    let mut v = (p.cruise_speed * scale).max(p.min_speed);
    if k > 0.0 {
        v = v.min((limits.omega_max / k).max(p.min_speed));
    }
    v.min(limits.v_max)
}

/// Step 2 of the module documentation.
fn lookahead_point(
    path: &Path,
    closest: &Nearest,
    robot: Point2<f64>,
    lookahead: f64,
) -> Point2<f64> {
    if closest.distance >= lookahead {
        return closest.point;
    }
    let pts = path.points();
    let mut a = closest.point;
    for b in pts.iter().skip(closest.segment + 1) {
        // |a + t (b − a) − robot| = L_d with |a − robot| < L_d: the one root in [0, 1] if b is
        // outside the circle.
        let (f, d) = (a - robot, b - a);
        if (b - robot).norm() >= lookahead {
            let (qa, qb, qc) = (
                d.norm_squared(),
                2.0 * f.dot(&d),
                f.norm_squared() - lookahead * lookahead,
            );
            let t = (-qb + (qb * qb - 4.0 * qa * qc).max(0.0).sqrt()) / (2.0 * qa);
            return a + d * t.clamp(0.0, 1.0);
        }
        a = *b;
    }
    pts[pts.len() - 1]
}

#[cfg(test)]
mod tests;
