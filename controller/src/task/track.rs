//! Tracking a reference — the flatness law on the time-indexed reference, or pure pursuit on
//! its path — then handing over to the parking law for the final pose.

use fleet_api::fleet::{Fleet, RobotSpec, Task, Tracker};
use fleet_protocol::wire::{RobotCommand, TaskPhase, TaskStatus};

use fleet_protocol::reference::trajectory::{Path, Reference};
use fleet_protocol::reference::{self, Limits, ReferenceError};
use fleet_protocol::scenario::Pose;
use nalgebra::Point2;

use super::park::{Parking, REENGAGE_FACTOR};
use super::snapshot::TaskSnapshot;
use crate::laws::flatness::{FlatnessGains, FlatnessState, FlatnessTracker};
use crate::laws::pure_pursuit::{PurePursuit, PursuitParams, PursuitState, PursuitStatus};
use crate::laws::Command;

/// The flatness law divides by V; below this fraction of v-max it uses the floor instead.
const V_FLOOR_FRACTION: f64 = 0.05;

/// Pure pursuit follows the reference's path thinned to points this far apart (m): the
/// closest-point search then scans a few dozen segments a tick instead of hundreds (the
/// reference has a point every 20 ms), and the chord error of 2 cm chords is below a
/// tenth of a millimetre on the curves a robot can drive.
const PURSUIT_POINT_SPACING: f64 = 0.02;
/// How far ahead of its progress pure pursuit looks for the closest point (m): far more than a
/// robot covers in a tick.
const PURSUIT_SEARCH: f64 = 0.5;

#[derive(Debug, Clone)]
enum Follower {
    Flatness(FlatnessTracker),
    Pursuit(PurePursuit, Path),
}

#[derive(Debug, Clone)]
pub struct Tracking {
    reference: Reference,
    follower: Follower,
    parking: Parking,
    /// Park at the end (trajectories, paths with `park`); else done on arrival.
    park_at_end: bool,
    /// The tracking part is over: the parking law (or the arrival latch) drives now.
    finished: bool,
    /// A path without `park` arrived (latched like parking).
    arrived: bool,
    end: Point2<f64>,
    switch_distance: f64,
    limits: Limits,
    dt: f64,
}

impl Tracking {
    pub fn new(spec: &RobotSpec, fleet: &Fleet, parking: Parking) -> Result<Self, ReferenceError> {
        let reference = reference::build_in(spec, &fleet.world, &fleet.tracking)?
            .expect("a tracking task has a reference");
        let t = &fleet.tracking;
        let limits = Limits::of(&spec.params);
        let (tracker, speed, park_at_end) = match &spec.task {
            Task::Trajectory { .. } => (Tracker::Flatness, 0.0, true),
            Task::Path {
                tracker,
                speed,
                park,
                ..
            } => (*tracker, *speed, park.is_some()),
            Task::Park { .. } => unreachable!("park tasks do not track"),
        };
        let follower = match tracker {
            Tracker::Flatness => Follower::Flatness(FlatnessTracker::new(
                flatness_gains(fleet, &limits),
                reference.first().v,
            )),
            Tracker::PurePursuit => {
                let path = thinned(&reference);
                let pursuit = PurePursuit::starting_at(
                    pursuit_params(fleet, speed, parking.position_tolerance()),
                    &path,
                    spec.start,
                );
                Follower::Pursuit(pursuit, path)
            }
        };
        let last = reference.last();
        Ok(Self {
            end: Point2::new(last.x, last.y),
            reference,
            follower,
            parking,
            park_at_end,
            finished: false,
            arrived: false,
            switch_distance: t.switch_distance,
            limits,
            dt: fleet.timing.control_dt(),
        })
    }

    pub fn update(&mut self, pose: Pose, tick: u64) -> RobotCommand {
        let t = tick as f64 * self.dt;
        if !self.finished {
            if let Some(cmd) = self.track(pose, t) {
                return cmd;
            }
            self.finished = true;
        }
        let duration = self.reference.duration();
        let (cmd, done) = if self.park_at_end {
            self.parking.update(pose)
        } else {
            self.arrive(pose)
        };
        RobotCommand {
            reference_duration: duration,
            ..RobotCommand::parking(cmd.v, cmd.omega, done)
        }
    }

    /// One tick of the follower; None once the tracking part is over.
    fn track(&mut self, pose: Pose, t: f64) -> Option<RobotCommand> {
        let here = Point2::new(pose.x, pose.y);
        let to_end = (here - self.end).norm();
        let (cmd, reference_point, error) = match &mut self.follower {
            Follower::Flatness(tracker) => {
                let rp = self.reference.sample(t);
                let remaining = remaining_at(&self.reference, t);
                let ended = t >= self.reference.duration();
                let near_end =
                    remaining < self.switch_distance && to_end < 2.0 * self.switch_distance;
                if (self.park_at_end && near_end) || (!self.park_at_end && ended) {
                    return None;
                }
                let cmd = tracker.update(pose, &rp, self.dt, &self.limits);
                let p = Point2::new(rp.x, rp.y);
                (cmd, p, (here - p).norm())
            }
            Follower::Pursuit(pursuit, path) => {
                let out = pursuit.update(path, pose, &self.limits);
                let remaining = path.length() - out.closest.arc_length;
                if out.status == PursuitStatus::Arrived
                    || (self.park_at_end && remaining < self.switch_distance)
                {
                    return None;
                }
                (out.command, out.closest.point, out.closest.distance)
            }
        };
        Some(RobotCommand {
            v: cmd.v,
            omega: cmd.omega,
            ref_x: reference_point.x,
            ref_y: reference_point.y,
            tracking_error: error,
            reference_duration: self.reference.duration(),
            task_status: TaskStatus::Active as u32,
            phase: TaskPhase::Tracking as u32,
        })
    }

    /// A path without `park`: drive onto its last point and stay there (latched).
    fn arrive(&mut self, pose: Pose) -> (Command, bool) {
        let tol = self.parking.position_tolerance();
        let distance = (Point2::new(pose.x, pose.y) - self.end).norm();
        let limit = if self.arrived {
            REENGAGE_FACTOR * tol
        } else {
            tol
        };
        self.arrived = distance < limit;
        if self.arrived {
            return (Command::ZERO, true);
        }
        let (cmd, _) = self.parking.update(pose);
        (cmd, false)
    }

    pub fn freeze(&self) -> TaskSnapshot {
        let (tracker_v, progress) = match &self.follower {
            Follower::Flatness(f) => (f.state().v, 0.0),
            Follower::Pursuit(p, _) => (0.0, p.state().progress),
        };
        TaskSnapshot {
            phase: if self.finished {
                TaskPhase::Parking
            } else {
                TaskPhase::Tracking
            } as u32,
            parked: u32::from(self.parking.is_parked() || self.arrived),
            tracker_v,
            progress,
            tracking_finished: u32::from(self.finished),
        }
    }

    pub fn thaw(&mut self, s: &TaskSnapshot) {
        self.finished = s.tracking_finished != 0;
        if self.park_at_end {
            self.parking.set_parked(s.parked != 0);
        } else {
            self.arrived = s.parked != 0;
        }
        match &mut self.follower {
            Follower::Flatness(f) => {
                *f = FlatnessTracker::from_state(f.gains, FlatnessState { v: s.tracker_v })
            }
            Follower::Pursuit(p, _) => {
                *p = PurePursuit::from_state(
                    p.params,
                    PursuitState {
                        progress: s.progress,
                    },
                )
            }
        }
    }

    pub fn rebuild(&mut self, pose: Pose, measured_v: f64) {
        match &mut self.follower {
            Follower::Flatness(f) => {
                *f = FlatnessTracker::from_state(f.gains, FlatnessState { v: measured_v })
            }
            Follower::Pursuit(p, path) => {
                let nearest = path.nearest(Point2::new(pose.x, pose.y));
                *p = PurePursuit::from_state(
                    p.params,
                    PursuitState {
                        progress: nearest.arc_length,
                    },
                );
            }
        }
    }
}

/// Arc length of `reference` left after time `t`.
fn remaining_at(reference: &Reference, t: f64) -> f64 {
    let arcs = reference.path().arc_lengths();
    let i = ((t / reference.dt()).floor().max(0.0) as usize).min(arcs.len() - 1);
    reference.length() - arcs[i]
}

fn flatness_gains(s: &Fleet, limits: &Limits) -> FlatnessGains {
    FlatnessGains {
        kp: s.tracking.kp,
        kd: s.tracking.kd,
        v_floor: V_FLOOR_FRACTION * limits.v_max,
    }
}

fn pursuit_params(s: &Fleet, speed: f64, goal_tolerance: f64) -> PursuitParams {
    PursuitParams {
        lookahead: s.tracking.lookahead,
        cruise_speed: speed,
        min_speed: s.tracking.min_speed,
        goal_tolerance,
        search_distance: PURSUIT_SEARCH,
        ..PursuitParams::default()
    }
}

/// The reference's path with points at least [`PURSUIT_POINT_SPACING`] apart (ends kept).
fn thinned(reference: &Reference) -> Path {
    reference.path().thinned(PURSUIT_POINT_SPACING)
}
