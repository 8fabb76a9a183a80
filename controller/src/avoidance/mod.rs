//! Collision avoidance between each robot's task law and its command: reciprocal velocity
//! obstacles (ORCA, van den Berg et al. 2011) adapted to the differential drive.
//!
//! [`Avoidance::apply`] is a pure function of one tick's state sample (every robot's pose,
//! speed and the referee's `task_done`) and every robot's preferred command (the task law's
//! (V, ω)): it keeps no state from one tick to the next (its buffers are only reused), so a
//! controller that calls it needs nothing in its handover, and any controller can use it.
//! Per robot, not parked:
//!
//! 1. The preferred command as a velocity, V along the heading ([`drive`]).
//! 2. Half-planes of allowed velocities ([`orca`]): one per wall or obstacle within reach of
//!    the obstacle horizon (kept whatever happens), one per neighbour among the `neighbours`
//!    nearest within reach of the time horizon, found through a grid built once per tick
//!    ([`grid`]). A moving neighbour takes half the avoidance; a parked one (the referee's
//!    verdict) is a static obstacle and this robot takes all of it. Neighbours are the whole
//!    fleet, every controller group's robots: a moving robot of a group whose controller runs
//!    no avoidance (`groups[..].avoidance == false`) is non-cooperative, it will not yield,
//!    so this robot takes all of the avoidance against it too (reciprocal avoidance across
//!    groups holds only between groups that all run it). Against anything that
//!    stands still (walls, obstacles, parked robots) the radius is the footprint's
//!    circumscribed circle plus [`STILL_MARGIN`] (none: nothing there moves unforeseen; the
//!    rows of `configs/crowd.toml` are too tight for the full margin), shrunk to
//!    what the robot's own goal leaves, so a robot whose goal lies between parked ones, or
//!    close beside one, still gets in and parks.
//! 3. If a parked neighbour stands between the robot and its goal, the preferred velocity is
//!    the tangent past it instead of the task law's ([`detour`]).
//! 4. If the preferred velocity is the law's and allowed, the command is the law's, bit for bit.
//!    Otherwise, if a moving neighbour is in the way, the allowed velocity nearest the
//!    preferred one turned by [`SIDE_BIAS`] to the right ([`lp`]): a consistent side rule
//!    that breaks the symmetry of head-on and circle encounters, deterministically; a robot
//!    that this leaves nearly stopped ([`BLOCKED`]) steps aside to its right instead. If only
//!    what stands still is in the way, the allowed velocity nearest the preferred one (the
//!    side rule would fight the task law's own turn toward the goal), or, if that leaves the
//!    robot blocked (head-on into it), the task law's turn if it turns, else a turn to the
//!    right, until it can slide along ([`drive::turn_aside`]). The velocity goes back to
//!    (V, ω) ([`drive`]).

pub mod detour;
pub mod drive;
pub mod grid;
pub mod lp;
pub mod orca;
pub mod statics;

use fleet_api::fleet::{AvoidanceSettings, Fleet};
use fleet_protocol::reference::Limits;
use fleet_protocol::wire::RobotState;
use nalgebra::Rotation2;

use crate::laws::Command;
use grid::NeighbourGrid;
use lp::{Line, V2};
use orca::Body;
pub use statics::Statics;

/// When its preferred velocity is not allowed, a robot seeks the allowed velocity nearest the
/// preferred one turned this far clockwise (rad): everyone passes on their right.
pub const SIDE_BIAS: f64 = 0.3;

/// A robot whose safe velocity is below this fraction of its preferred speed is blocked: it
/// seeks the allowed velocity nearest the preferred one turned a right angle clockwise
/// instead (steps aside to its right), so that a ring of robots that closes in on itself
/// turns into a roundabout rather than freezing.
pub const BLOCKED: f64 = 0.25;

/// A robot going around a parked one in its way ([`detour`]) goes at least this fraction of
/// v_max.
pub const DETOUR_SPEED: f64 = 0.2;

/// Against what stands still, a robot keeps its footprint's circumscribed circle plus this
/// much clear of it (m). 0.02 m left a robot of `configs/crowd.toml` stuck between two parked
/// ones 1.2 m apart; the circle of a 0.40 m × 0.36 m footprint is itself a margin sideways.
pub const STILL_MARGIN: f64 = 0.0;

/// Against what stands still, the radius leaves at least this much of the robot's goal free
/// (m).
const GOAL_CLEARANCE: f64 = 0.01;

/// A neighbour farther than this (m) is not considered, however long the time horizon: the
/// neighbour search scans the grid cells around a robot, and cells as large as a 60 s horizon
/// makes them (60 m at 0.5 m/s each) would hold most of a large fleet. At the default horizon
/// (2 s) and speeds up to 2 m/s the reach is below this anyway.
pub const MAX_REACH: f64 = 10.0;

/// The unit vector robot `i` is pushed along when it stands on robot `j` with the same
/// velocity: along +x for the lower id, −x for the higher, so the two part.
pub fn away_if_coincident(i: usize, j: usize) -> V2 {
    if i < j {
        V2::new(1.0, 0.0)
    } else {
        V2::new(-1.0, 0.0)
    }
}

/// One robot as avoidance needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotProfile {
    /// Its avoidance radius (m).
    pub radius: f64,
    /// Its footprint's circumscribed circle (m).
    pub body: f64,
    pub limits: Limits,
    /// Where its task ends.
    pub goal: V2,
}

/// The avoidance layer of a fleet: its robots, walls, obstacles and settings, and buffers.
#[derive(Debug, Clone)]
pub struct Avoidance {
    robots: Vec<RobotProfile>,
    /// Per robot: the distance from its goal to the nearest wall or obstacle.
    goal_room: Vec<f64>,
    /// Per robot: whether it takes its half of the avoidance (its group runs avoidance);
    /// against one that does not, a robot takes all of it.
    cooperative: Vec<bool>,
    statics: Statics,
    settings: AvoidanceSettings,
    dt: f64,
    max_radius: f64,
    max_speed: f64,
    grid: NeighbourGrid,
    positions: Vec<V2>,
    bodies: Vec<Body>,
    lines: Vec<Line>,
    scratch: Vec<Line>,
    nearest: Vec<(f64, usize)>,
}

impl Avoidance {
    /// The layer for `robots` (in robot id order) among `statics`, stepping every `dt` (s).
    pub fn new(
        robots: Vec<RobotProfile>,
        statics: Statics,
        settings: AvoidanceSettings,
        dt: f64,
    ) -> Self {
        let goal_room = robots.iter().map(|r| statics.distance(r.goal)).collect();
        let max_radius = robots.iter().map(|r| r.radius).fold(0.0, f64::max);
        let max_speed = robots.iter().map(|r| r.limits.v_max).fold(0.0, f64::max);
        let cooperative = vec![true; robots.len()];
        Self {
            robots,
            goal_room,
            cooperative,
            statics,
            settings,
            dt,
            max_radius,
            max_speed,
            grid: NeighbourGrid::default(),
            positions: Vec::new(),
            bodies: Vec::new(),
            lines: Vec::new(),
            scratch: Vec::new(),
            nearest: Vec::new(),
        }
    }

    /// Says which robots take their half of the avoidance (`cooperative[i]`: robot `i`'s
    /// group runs avoidance); every robot does until this is called.
    pub fn with_cooperative(mut self, cooperative: Vec<bool>) -> Self {
        assert_eq!(cooperative.len(), self.robots.len(), "one flag per robot");
        self.cooperative = cooperative;
        self
    }

    /// The layer of a fleet, with its `[controller.avoidance]` settings; a robot of a group
    /// without avoidance (`fleet.groups[..].avoidance`) is non-cooperative.
    pub fn for_fleet(fleet: &Fleet) -> Self {
        let robots = fleet
            .robots
            .iter()
            .map(|r| {
                let goal = r.task.final_goal();
                RobotProfile {
                    radius: fleet.avoidance.radius_of(&r.params),
                    body: r.params.bounding_radius(),
                    limits: Limits::of(&r.params),
                    goal: V2::new(goal.x, goal.y),
                }
            })
            .collect();
        let cooperative = fleet
            .group_of_robots()
            .iter()
            .map(|&g| fleet.groups[g].avoidance)
            .collect();
        Self::new(
            robots,
            Statics::of(&fleet.world),
            fleet.avoidance,
            fleet.timing.control_dt(),
        )
        .with_cooperative(cooperative)
    }

    /// How far a neighbour of robot `i` can be and still matter within the horizon (m), at
    /// most [`MAX_REACH`].
    fn reach(&self, i: usize) -> f64 {
        let r = &self.robots[i];
        let within_horizon = self.settings.time_horizon * (r.limits.v_max + self.max_speed)
            + r.radius
            + self.max_radius;
        within_horizon.min(MAX_REACH)
    }

    /// The commands for one tick: `out[i]` is `preferred[i]` where that is safe, else the
    /// nearest safe command. `states`, `preferred` and `out` are in robot id order, one per
    /// robot of the layer.
    pub fn apply(&mut self, states: &[RobotState], preferred: &[Command], out: &mut [Command]) {
        let n = self.robots.len();
        assert!(
            states.len() == n && preferred.len() == n && out.len() == n,
            "one state, preferred command and output per robot"
        );
        self.prepare(states);
        for i in 0..n {
            out[i] = self.command(i, states, preferred[i]);
        }
    }

    /// The commands of some robots (a controller group's) for one tick, among the whole
    /// fleet: `out[j]` is for robot `robots[j]`, from `preferred[j]`; `states` is every
    /// robot's, in robot id order (all of them are neighbours). A robot id out of range gets
    /// its preferred command.
    pub fn apply_to(
        &mut self,
        states: &[RobotState],
        robots: &[usize],
        preferred: &[Command],
        out: &mut [Command],
    ) {
        let n = self.robots.len();
        assert!(
            states.len() == n && preferred.len() == robots.len() && out.len() == robots.len(),
            "every robot's state, one preferred command and output per robot driven"
        );
        self.prepare(states);
        for ((o, &i), &p) in out.iter_mut().zip(robots).zip(preferred) {
            *o = if i < n { self.command(i, states, p) } else { p };
        }
    }

    /// Every robot's body and the neighbour grid of this tick's states.
    fn prepare(&mut self, states: &[RobotState]) {
        let n = self.robots.len();
        self.bodies.clear();
        self.bodies.extend(states.iter().map(|s| Body {
            position: V2::new(s.x, s.y),
            velocity: if s.v.is_finite() && s.theta.is_finite() {
                s.v * drive::heading(s.theta)
            } else {
                V2::zeros()
            },
        }));
        self.positions.clear();
        self.positions
            .extend(self.bodies.iter().map(|b| b.position));
        let cell = (0..n).map(|i| self.reach(i)).fold(0.0, f64::max);
        self.grid.build(&self.positions, cell);
    }

    /// Robot `i`'s command.
    fn command(&mut self, i: usize, states: &[RobotState], preferred: Command) -> Command {
        let s = &states[i];
        let me = self.bodies[i];
        let finite = me.position.x.is_finite() && me.position.y.is_finite() && s.theta.is_finite();
        if s.task_done != 0 || !finite || !preferred.is_finite() {
            return preferred;
        }
        let profile = self.robots[i];
        let settings = self.settings;
        self.lines.clear();
        // Walls and obstacles: rigid.
        let still = profile.radius.min(profile.body + STILL_MARGIN);
        let radius = still.min(self.goal_room[i] - GOAL_CLEARANCE).max(0.0);
        let static_reach = radius + profile.limits.v_max * settings.obstacle_horizon;
        let (lines, dt) = (&mut self.lines, self.dt);
        self.statics.for_each_near(me.position, static_reach, |q| {
            lines.extend(orca::static_line(
                me.position,
                q,
                radius,
                settings.obstacle_horizon,
                dt,
            ));
        });
        let rigid = self.lines.len();
        let mut moving_from = rigid;
        let mut detour = None;
        // The nearest neighbours within reach, nearest first (ties by id).
        let reach = self.reach(i);
        let (nearest, positions, k) = (
            &mut self.nearest,
            &self.positions,
            settings.neighbours as usize,
        );
        nearest.clear();
        self.grid.for_each_around(me.position, |j| {
            let d2 = (positions[j] - me.position).norm_squared();
            if j == i || d2 >= reach * reach {
                return;
            }
            let at = nearest.partition_point(|&(e, m)| (e, m) < (d2, j));
            if at < k {
                if nearest.len() == k {
                    nearest.pop();
                }
                nearest.insert(at, (d2, j));
            }
        });
        // Parked neighbours first, then the moving ones.
        for parked in [true, false] {
            if !parked {
                moving_from = self.lines.len();
            }
            for &(_, j) in &self.nearest {
                if (states[j].task_done != 0) != parked {
                    continue;
                }
                let other = &self.robots[j];
                let line = if parked {
                    let room = (profile.goal - self.positions[j]).norm() - GOAL_CLEARANCE;
                    let combined = (still + other.radius.min(other.body + STILL_MARGIN)).min(room);
                    if combined <= 0.0 {
                        continue;
                    }
                    if detour.is_none() {
                        detour =
                            detour::around(me.position, profile.goal, self.positions[j], combined);
                    }
                    let standing = Body {
                        position: self.positions[j],
                        velocity: V2::zeros(),
                    };
                    orca::neighbour_line(
                        &me,
                        &standing,
                        combined,
                        1.0,
                        settings.time_horizon,
                        dt,
                        away_if_coincident(i, j),
                    )
                } else {
                    let combined = profile.radius + other.radius;
                    // Half against a robot that yields too; all of it against one that won't.
                    let responsibility = if self.cooperative[j] { 0.5 } else { 1.0 };
                    orca::neighbour_line(
                        &me,
                        &self.bodies[j],
                        combined,
                        responsibility,
                        settings.time_horizon,
                        dt,
                        away_if_coincident(i, j),
                    )
                };
                debug_assert!(
                    line.point
                        .iter()
                        .chain(line.direction.iter())
                        .all(|c| c.is_finite()),
                    "robot {i}'s half-plane against robot {j} is not finite: {line:?}"
                );
                self.lines.push(line);
            }
        }
        let max_speed = profile.limits.v_max;
        let wanted = match detour {
            Some(d) => d * preferred.v.abs().clamp(DETOUR_SPEED * max_speed, max_speed),
            None => drive::velocity_of(s.theta, preferred),
        };
        if self.lines.iter().all(|l| l.violation(wanted) <= 0.0) {
            if detour.is_some() {
                return drive::command_for(
                    s.theta,
                    wanted,
                    preferred,
                    &profile.limits,
                    &self.lines,
                );
            }
            return preferred;
        }
        let mut u;
        if self.lines[moving_from..]
            .iter()
            .any(|l| l.violation(wanted) > 0.0)
        {
            // An encounter with a moving robot: the side rule.
            let target = Rotation2::new(-SIDE_BIAS) * wanted;
            u = lp::solve(&self.lines, rigid, max_speed, target, &mut self.scratch);
            if u.norm() < BLOCKED * wanted.norm() {
                // Blocked: step aside to the right instead.
                let aside = Rotation2::new(-std::f64::consts::FRAC_PI_2) * wanted;
                u = lp::solve(&self.lines, rigid, max_speed, aside, &mut self.scratch);
            }
        } else {
            // Only what stands still is in the way: the nearest way past it.
            u = lp::solve(&self.lines, rigid, max_speed, wanted, &mut self.scratch);
            if u.norm() < BLOCKED * wanted.norm() {
                // Head-on into it: turn (the law's way if it turns, else right).
                return drive::turn_aside(s.theta, u, preferred, &profile.limits, &self.lines);
            }
        }
        drive::command_for(s.theta, u, preferred, &profile.limits, &self.lines)
    }
}

#[cfg(test)]
mod tests;
