//! Turns a [`RawScenario`] into a [`ResolvedScenario`], refusing anything that makes no sense
//! with the key that is wrong.

use std::collections::HashMap;

use super::groups::GroupChoice;
use super::limits::{MAX_ANGLE_RAD, MAX_MAGNITUDE, MAX_SEED};
use super::raw::{RawObstacle, RawScenario, RobotEntry, RobotSection};
use super::{
    fleet, geometry, ControllerProgram, Obstacle, Overrides, ParkingSettings, Pose,
    ResolvedScenario, RobotParams, RobotSpec, ScenarioError, Supervision, SwapEvent, Task, Timing,
    TrackingSettings, World,
};
use crate::ranges::{
    self, Zero, MAX_BACKOFF_S, MAX_CONTROL_HZ, MAX_DURATION_S, MAX_PHYSICS_HZ, MAX_RESTARTS,
    MAX_TIMEOUT_S,
};

/// rapier's worker threads, at most.
const MAX_PHYSICS_THREADS: u32 = 64;

/// Builds [`ScenarioError::Invalid`] for one key.
pub(super) struct Checker<'a> {
    pub origin: &'a str,
}

impl Checker<'_> {
    pub fn fail(&self, key: impl Into<String>, message: impl Into<String>) -> ScenarioError {
        ScenarioError::Invalid {
            path: self.origin.to_owned(),
            key: key.into(),
            message: message.into(),
        }
    }

    /// Finite, and within [`MAX_MAGNITUDE`]: every such number may reach the physics
    /// engine's `f32`s, where a larger one is infinite.
    pub fn finite(&self, key: &str, values: &[f64]) -> Result<(), ScenarioError> {
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(self.fail(key, format!("must be a finite number, got {v}")));
        }
        match values.iter().find(|v| v.abs() > MAX_MAGNITUDE) {
            Some(v) => Err(self.fail(
                key,
                format!(
                    "must be within ±{MAX_MAGNITUDE:e} (the physics engine's 32-bit floats), \
                     got {v:e}"
                ),
            )),
            None => Ok(()),
        }
    }

    /// An angle (rad): finite and within ±[`MAX_ANGLE_RAD`].
    pub fn angle(&self, key: &str, value: f64) -> Result<(), ScenarioError> {
        if !value.is_finite() {
            return Err(self.fail(key, format!("must be a finite number, got {value}")));
        }
        if value.abs() > MAX_ANGLE_RAD {
            return Err(self.fail(
                key,
                format!("must be an angle within ±{MAX_ANGLE_RAD} rad, got {value:e}"),
            ));
        }
        Ok(())
    }

    /// A pose `[x, y, heading]`: finite, its heading an [`angle`](Self::angle).
    pub fn pose(&self, key: &str, pose: &[f64; 3]) -> Result<(), ScenarioError> {
        self.finite(key, &pose[..2])?;
        self.angle(&format!("{key}[2]"), pose[2])
    }

    pub fn positive(&self, key: &str, values: &[f64]) -> Result<(), ScenarioError> {
        self.finite(key, values)?;
        match values.iter().find(|v| **v <= 0.0) {
            Some(v) => Err(self.fail(key, format!("must be greater than zero, got {v}"))),
            None => Ok(()),
        }
    }
}

/// Longest `scenario.name`: it is shown in every report and names the results folder.
const MAX_NAME_CHARS: usize = 128;

pub(super) fn resolve(
    raw: RawScenario,
    origin: &str,
    default_name: &str,
    overrides: &Overrides,
) -> Result<ResolvedScenario, ScenarioError> {
    let c = Checker { origin };
    seconds(
        &c,
        "scenario.duration",
        raw.scenario.duration,
        Zero::Refused,
        MAX_DURATION_S,
    )?;
    if raw.scenario.seed > MAX_SEED {
        return Err(c.fail(
            "scenario.seed",
            format!(
                "must be in [0, {MAX_SEED}] (a TOML integer, as every process reads it), got {}",
                raw.scenario.seed
            ),
        ));
    }
    let name = raw.scenario.name.unwrap_or_else(|| default_name.to_owned());
    if name.trim().is_empty() {
        return Err(c.fail("scenario.name", "must not be empty"));
    }
    let name_chars = name.chars().count();
    if name_chars > MAX_NAME_CHARS {
        return Err(c.fail(
            "scenario.name",
            format!(
                "is {name_chars} characters long, over the limit of {MAX_NAME_CHARS} (without a \
                 name, the file's name is used)"
            ),
        ));
    }

    let timing = timing(&c, &raw.timing, overrides)?;
    let world = world(&c, &raw.world)?;
    let defaults = robot_params(&c, "robot", &raw.robot)?;
    let controller_program = match &raw.controller.command {
        None => ControllerProgram::Builtin,
        Some(v) => {
            ControllerProgram::from_value(v).map_err(|why| c.fail("controller.command", why))?
        }
    };

    let (parking, tracking, avoidance) = controller_settings(&c, &raw.controller)?;

    let sup = &raw.supervision;
    seconds(
        &c,
        "supervision.backoff",
        sup.backoff,
        Zero::Allowed,
        MAX_BACKOFF_S,
    )?;
    ranges::count(sup.max_restarts.into(), 0, MAX_RESTARTS.into())
        .map_err(|e| c.fail("supervision.max-restarts", e))?;
    let supervision = Supervision {
        restart: sup.restart,
        max_restarts: sup.max_restarts,
        backoff: sup.backoff,
    };
    let mut swaps = Vec::new();
    for (i, e) in raw.events.iter().enumerate() {
        let key = format!("events[{i}]");
        let at = format!("{key}.at");
        seconds(&c, &at, e.at, Zero::Allowed, MAX_DURATION_S)?;
        let Some(swap) = &e.swap_controller else {
            return Err(c.fail(
                &key,
                "names no event: give it `swap-controller = { set = { … } }`",
            ));
        };
        let mut set = Vec::new();
        for (k, v) in &swap.set {
            super::settings::check_swap_setting(k).map_err(|why| {
                c.fail(
                    format!("{key}.swap-controller.set"),
                    format!("`{k}`: {why}"),
                )
            })?;
            set.push(format!("{k}={v}"));
        }
        let command = swap
            .command
            .as_ref()
            .map(|v| {
                ControllerProgram::from_value(v)
                    .map_err(|why| c.fail(format!("{key}.swap-controller.command"), why))
            })
            .transpose()?;
        swaps.push((
            SwapEvent {
                at: e.at,
                set,
                command,
                group: 0,
            },
            swap.group.clone(),
        ));
    }

    super::limits::check_fleet_size(&c, "robots", raw.robots.len())?;
    let mut robots = Vec::with_capacity(raw.robots.len());
    for (i, entry) in raw.robots.iter().enumerate() {
        robots.push(explicit_robot(&c, i, entry, &raw.robot)?);
    }
    let explicit_robots = robots.len();

    let generated = match (overrides.robots, &raw.fleet) {
        (Some(total), _) if total < explicit_robots => {
            return Err(c.fail(
                "--robots",
                format!("{total} is fewer than the {explicit_robots} robots listed in [[robots]]"),
            ))
        }
        (Some(total), _) => total - explicit_robots,
        (None, Some(f)) => f.count,
        (None, None) => 0,
    };
    // Refused before anything is generated: the key that asked for too many.
    let size_key = if overrides.robots.is_some() {
        "--robots"
    } else {
        "fleet.count"
    };
    super::limits::check_fleet_size(&c, size_key, explicit_robots.saturating_add(generated))?;
    if generated > 0 {
        let default_fleet = super::raw::FleetSection {
            count: generated,
            layout: Default::default(),
            goals: Default::default(),
            spacing: None,
            start_region: None,
            goal_region: None,
            goal_offset: None,
            start_heading: Default::default(),
            goal_heading: Default::default(),
        };
        let section = raw.fleet.as_ref().unwrap_or(&default_fleet);
        let spec = fleet::FleetRequest {
            count: generated,
            section,
            params: defaults,
            world: &world,
            seed: raw.scenario.seed,
            first_id: explicit_robots,
        };
        robots.extend(fleet::generate(&c, &spec, &robots)?);
    }
    if robots.is_empty() {
        return Err(c.fail(
            "robots",
            "the scenario has no robot: add [[robots]] entries or a [fleet] with count > 0",
        ));
    }
    check_placement(&c, &world, &robots)?;

    let explicit_groups = !raw.controllers.is_empty();
    let groups = if explicit_groups {
        super::groups::resolve(&c, &raw.controllers, &raw.controller, robots.len())?
    } else {
        vec![super::Group::whole_fleet(
            robots.len(),
            controller_program.clone(),
            avoidance.enabled,
        )]
    };
    let mut swaps = swaps
        .into_iter()
        .enumerate()
        .map(|(i, (mut swap, group))| {
            swap.group = swap_group(&c, i, group.as_deref(), &groups)?;
            Ok(swap)
        })
        .collect::<Result<Vec<_>, ScenarioError>>()?;
    // In time order (a stable sort: a tie keeps the file's order), whatever the file's: the
    // sim and the manager walk this one list (`[[events]]` are often written per group), and
    // the frozen scenario writes it back sorted. Errors above name the file's indices.
    swaps.sort_by(|a, b| a.at.total_cmp(&b.at));

    Ok(ResolvedScenario {
        name,
        seed: raw.scenario.seed,
        duration: raw.scenario.duration,
        stop_when_done: raw.scenario.stop_when_done,
        timing,
        world,
        parking,
        tracking,
        avoidance,
        controller_program,
        groups,
        explicit_groups,
        supervision,
        swaps,
        robots,
        explicit_robots,
        source: None,
    })
}

/// The group an `[[events]]` swap names: required when there are several (a remote group's
/// standby is started on its host, by its `fleet join`, on the manager's order).
fn swap_group(
    c: &Checker,
    event: usize,
    name: Option<&str>,
    groups: &[super::Group],
) -> Result<usize, ScenarioError> {
    let key = format!("events[{event}].swap-controller.group");
    let names: Vec<&str> = groups.iter().map(|g| g.name.as_str()).collect();
    // Quoted, as TOML writes them.
    let quoted = |names: &[String]| {
        let quoted: Vec<String> = names.iter().map(|n| format!("{n:?}")).collect();
        super::groups::group_names(&quoted)
    };
    let g = super::groups::choose(&names, name).map_err(|e| match e {
        GroupChoice::Ambiguous { names } => c.fail(
            &key,
            format!(
                "the run has several controller groups ({}): say which one this swap swaps",
                quoted(&names)
            ),
        ),
        GroupChoice::Unknown { name, names } => c.fail(
            &key,
            format!(
                "{name:?} is not a group of this run (its groups: {})",
                quoted(&names)
            ),
        ),
    })?;
    Ok(g)
}

/// The laws' settings of a `[controller]` table, checked (the run's, or a group's with its
/// `settings` laid over it).
pub(super) fn controller_settings(
    c: &Checker,
    controller: &super::raw::ControllerSection,
) -> Result<(ParkingSettings, TrackingSettings, super::AvoidanceSettings), ScenarioError> {
    let p = &controller.parking;
    c.positive("controller.parking.k1", &[p.k1])?;
    c.positive("controller.parking.k2", &[p.k2])?;
    c.positive("controller.parking.k3", &[p.k3])?;
    c.positive(
        "controller.parking.position-tolerance",
        &[p.position_tolerance],
    )?;
    c.positive(
        "controller.parking.heading-tolerance",
        &[p.heading_tolerance],
    )?;
    let parking = ParkingSettings {
        k1: p.k1,
        k2: p.k2,
        k3: p.k3,
        position_tolerance: p.position_tolerance,
        heading_tolerance: p.heading_tolerance,
    };

    let t = &controller.tracking;
    c.positive("controller.tracking.kp", &t.kp)?;
    c.positive("controller.tracking.kd", &t.kd)?;
    c.positive("controller.tracking.switch-distance", &[t.switch_distance])?;
    c.positive("controller.tracking.speed-margin", &[t.speed_margin])?;
    if t.speed_margin > 1.0 {
        return Err(c.fail(
            "controller.tracking.speed-margin",
            format!(
                "{} is above 1: the reference would exceed the limits",
                t.speed_margin
            ),
        ));
    }
    let pp = &controller.pure_pursuit;
    c.positive("controller.pure-pursuit.lookahead", &[pp.lookahead])?;
    c.positive("controller.pure-pursuit.min-speed", &[pp.min_speed])?;
    let tracking = TrackingSettings {
        kp: t.kp,
        kd: t.kd,
        switch_distance: t.switch_distance,
        speed_margin: t.speed_margin,
        lookahead: pp.lookahead,
        min_speed: pp.min_speed,
    };

    let avoidance = super::avoidance::check(c, &controller.avoidance)?;
    Ok((parking, tracking, avoidance))
}

fn timing(
    c: &Checker,
    t: &super::raw::TimingSection,
    overrides: &Overrides,
) -> Result<Timing, ScenarioError> {
    ranges::count(t.physics_hz.into(), 1, MAX_PHYSICS_HZ.into())
        .map_err(|e| c.fail("timing.physics-hz", e))?;
    ranges::count(t.control_hz.into(), 1, MAX_CONTROL_HZ.into())
        .map_err(|e| c.fail("timing.control-hz", e))?;
    if !t.physics_hz.is_multiple_of(t.control_hz) {
        return Err(c.fail(
            "timing.control-hz",
            format!(
                "{} does not divide physics-hz = {}",
                t.control_hz, t.physics_hz
            ),
        ));
    }
    let timeout = |key, value| seconds(c, key, value, Zero::Refused, MAX_TIMEOUT_S);
    timeout("timing.command-timeout", t.command_timeout)?;
    timeout("timing.lockstep-timeout", t.lockstep_timeout)?;
    let mode = overrides.mode.unwrap_or(t.mode);
    if t.pipeline && mode == super::Mode::Realtime {
        return Err(c.fail(
            "timing.pipeline",
            "realtime already pipelines (the sim steps physics while the controller computes): \
             pipeline = true is for lockstep; drop it or use --set timing.pipeline=false",
        ));
    }
    ranges::count(t.physics_threads.into(), 0, MAX_PHYSICS_THREADS.into())
        .map_err(|e| c.fail("timing.physics-threads", e))?;
    Ok(Timing {
        physics_hz: t.physics_hz,
        control_hz: t.control_hz,
        mode,
        command_timeout: t.command_timeout,
        lockstep_timeout: t.lockstep_timeout,
        pipeline: t.pipeline,
        physics_threads: t.physics_threads,
    })
}

/// A number of seconds within its range (`crate::ranges`), or the error naming `key`.
fn seconds(c: &Checker, key: &str, value: f64, zero: Zero, max: f64) -> Result<(), ScenarioError> {
    ranges::seconds(value, zero, max).map_err(|e| c.fail(key, e))?;
    Ok(())
}

fn world(c: &Checker, w: &super::raw::WorldSection) -> Result<World, ScenarioError> {
    c.positive("world.size", &w.size)?;
    c.positive("world.friction", &[w.friction])?;
    let mut obstacles = Vec::with_capacity(w.obstacles.len());
    for (i, o) in w.obstacles.iter().enumerate() {
        let key = format!("world.obstacles[{i}]");
        obstacles.push(match *o {
            RawObstacle::Box {
                center,
                size,
                angle,
            } => {
                c.finite(&format!("{key}.box.center"), &center)?;
                c.positive(&format!("{key}.box.size"), &size)?;
                c.angle(&format!("{key}.box.angle"), angle)?;
                Obstacle::Box {
                    center,
                    size,
                    angle,
                }
            }
            RawObstacle::Circle { center, radius } => {
                c.finite(&format!("{key}.circle.center"), &center)?;
                c.positive(&format!("{key}.circle.radius"), &[radius])?;
                Obstacle::Circle { center, radius }
            }
        });
    }
    Ok(World {
        size: w.size,
        friction: w.friction,
        obstacles,
    })
}

/// A `[robot]` section's values as parameters, as they are (the checks are [`robot_params`]).
pub(super) fn unchecked_params(r: &RobotSection) -> RobotParams {
    RobotParams {
        mass: r.mass,
        footprint: r.footprint,
        wheel_radius: r.wheel_radius,
        wheel_separation: r.wheel_separation,
        max_wheel_torque: r.max_wheel_torque,
        v_max: r.v_max,
        omega_max: r.omega_max,
    }
}

fn robot_params(c: &Checker, key: &str, r: &RobotSection) -> Result<RobotParams, ScenarioError> {
    c.positive(&format!("{key}.mass"), &[r.mass])?;
    c.positive(&format!("{key}.footprint"), &r.footprint)?;
    c.positive(&format!("{key}.wheel-radius"), &[r.wheel_radius])?;
    c.positive(&format!("{key}.wheel-separation"), &[r.wheel_separation])?;
    c.positive(&format!("{key}.max-wheel-torque"), &[r.max_wheel_torque])?;
    c.positive(&format!("{key}.v-max"), &[r.v_max])?;
    c.positive(&format!("{key}.omega-max"), &[r.omega_max])?;
    if r.wheel_separation > r.footprint[1] * 1.5 {
        return Err(c.fail(
            format!("{key}.wheel-separation"),
            format!(
                "{} m is far wider than the chassis ({} m wide)",
                r.wheel_separation, r.footprint[1]
            ),
        ));
    }
    Ok(unchecked_params(r))
}

/// The one task of a `[[robots]]` entry.
fn task(
    c: &Checker,
    key: &str,
    e: &RobotEntry,
    params: &RobotParams,
) -> Result<Task, ScenarioError> {
    let given = [e.park.is_some(), e.trajectory.is_some(), e.path.is_some()];
    match given.iter().filter(|g| **g).count() {
        0 => {
            return Err(c.fail(
                key,
                "has no task: give it one of `park`, `trajectory` or `path`",
            ))
        }
        1 => {}
        _ => {
            return Err(c.fail(
                key,
                "has more than one task: give it only one of `park`, `trajectory`, `path`",
            ))
        }
    }
    let cruise_default = 0.5 * params.v_max;
    if let Some(goal) = e.park {
        c.pose(&format!("{key}.park"), &goal)?;
        return Ok(Task::Park {
            goal: Pose::from_array(goal),
        });
    }
    if let Some(t) = &e.trajectory {
        let k = format!("{key}.trajectory");
        c.pose(&format!("{k}.goal"), &t.goal)?;
        c.positive(&format!("{k}.duration"), &[t.duration])?;
        let start_speed = t.start_speed.unwrap_or(cruise_default);
        let goal_speed = t.goal_speed.unwrap_or(cruise_default);
        // The heading at each end is that of the velocity: it must not vanish.
        c.positive(&format!("{k}.start-speed"), &[start_speed])?;
        c.positive(&format!("{k}.goal-speed"), &[goal_speed])?;
        return Ok(Task::Trajectory {
            goal: Pose::from_array(t.goal),
            duration: t.duration,
            start_speed,
            goal_speed,
        });
    }
    let p = e.path.as_ref().expect("one task is given");
    let k = format!("{key}.path");
    if p.waypoints.is_empty() {
        return Err(c.fail(format!("{k}.waypoints"), "needs at least one waypoint"));
    }
    let mut previous = [e.start[0], e.start[1]];
    for (j, w) in p.waypoints.iter().enumerate() {
        c.finite(&format!("{k}.waypoints[{j}]"), w)?;
        if (w[0] - previous[0]).hypot(w[1] - previous[1]) < 1e-6 {
            let what = if j == 0 {
                "the start position"
            } else {
                "the waypoint before it"
            };
            return Err(c.fail(format!("{k}.waypoints[{j}]"), format!("repeats {what}")));
        }
        previous = *w;
    }
    let speed = p.speed.unwrap_or(cruise_default);
    c.positive(&format!("{k}.speed"), &[speed])?;
    if let Some(park) = p.park {
        c.pose(&format!("{k}.park"), &park)?;
    }
    Ok(Task::Path {
        waypoints: p.waypoints.clone(),
        speed,
        tracker: p.tracker,
        park: p.park.map(Pose::from_array),
    })
}

fn explicit_robot(
    c: &Checker,
    i: usize,
    e: &RobotEntry,
    defaults: &RobotSection,
) -> Result<RobotSpec, ScenarioError> {
    let key = format!("robots[{i}]");
    let merged = RobotSection {
        mass: e.mass.unwrap_or(defaults.mass),
        footprint: e.footprint.unwrap_or(defaults.footprint),
        wheel_radius: e.wheel_radius.unwrap_or(defaults.wheel_radius),
        wheel_separation: e.wheel_separation.unwrap_or(defaults.wheel_separation),
        max_wheel_torque: e.max_wheel_torque.unwrap_or(defaults.max_wheel_torque),
        v_max: e.v_max.unwrap_or(defaults.v_max),
        omega_max: e.omega_max.unwrap_or(defaults.omega_max),
    };
    let params = robot_params(c, &key, &merged)?;
    c.pose(&format!("{key}.start"), &e.start)?;
    let task = task(c, &key, e, &params)?;
    Ok(RobotSpec {
        id: i,
        params,
        start: Pose::from_array(e.start),
        task,
    })
}

/// Every start and goal inside the arena and clear of obstacles; starts clear of each other,
/// goals clear of each other.
fn check_placement(c: &Checker, world: &World, robots: &[RobotSpec]) -> Result<(), ScenarioError> {
    let obstacles: Vec<_> = world.obstacles.iter().map(geometry::obstacle).collect();
    for r in robots {
        let goal = r.task.final_goal();
        for (what, pose) in [("start", r.start), (goal_key(&r.task), goal)] {
            let key = format!("{}.{what}", robot_key(r));
            if !geometry::inside_arena(&r.params, pose, world.size) {
                return Err(c.fail(
                    key,
                    format!(
                        "({}, {}) puts the robot outside the {} × {} m arena",
                        pose.x, pose.y, world.size[0], world.size[1]
                    ),
                ));
            }
            let shape = geometry::robot(&r.params, pose);
            if let Some(j) = obstacles.iter().position(|o| shape.intersects(o)) {
                return Err(c.fail(
                    key,
                    format!("({}, {}) overlaps world.obstacles[{j}]", pose.x, pose.y),
                ));
            }
        }
    }
    for r in robots {
        let Task::Path { waypoints, .. } = &r.task else {
            continue;
        };
        for (j, w) in waypoints.iter().enumerate() {
            let key = format!("{}.path.waypoints[{j}]", robot_key(r));
            let at = Pose::new(w[0], w[1], 0.0);
            let radius = 0.5 * r.params.footprint[1];
            if w[0].abs() + radius > world.size[0] / 2.0
                || w[1].abs() + radius > world.size[1] / 2.0
            {
                return Err(c.fail(key, format!("({}, {}) is outside the arena", w[0], w[1])));
            }
            let disc = geometry::disc(at.x, at.y, radius);
            if let Some(o) = obstacles.iter().position(|o| disc.intersects(o)) {
                return Err(c.fail(
                    key,
                    format!("({}, {}) is inside world.obstacles[{o}]", w[0], w[1]),
                ));
            }
        }
    }
    find_overlap(robots, |r| r.start).map_or(Ok(()), |(a, b)| {
        Err(c.fail(
            format!("{}.start", robot_key(b)),
            format!("overlaps the start of {}", robot_key(a)),
        ))
    })?;
    find_overlap(robots, |r| r.task.final_goal()).map_or(Ok(()), |(a, b)| {
        Err(c.fail(
            format!("{}.{}", robot_key(b), goal_key(&b.task)),
            format!("overlaps the goal of {}", robot_key(a)),
        ))
    })
}

/// The key under which a task's end pose is written.
fn goal_key(task: &Task) -> &'static str {
    match task {
        Task::Park { .. } => "park",
        Task::Trajectory { .. } => "trajectory.goal",
        Task::Path { park: Some(_), .. } => "path.park",
        Task::Path { .. } => "path.waypoints",
    }
}

/// How a robot is named in errors: its `[[robots]]` index, or its generated id.
fn robot_key(r: &RobotSpec) -> String {
    format!("robots[{}]", r.id)
}

/// The first pair of robots whose chassis overlap at the poses `pose_of` gives, using a hash
/// grid so that thousands of robots cost little.
fn find_overlap(
    robots: &[RobotSpec],
    pose_of: impl Fn(&RobotSpec) -> Pose,
) -> Option<(&RobotSpec, &RobotSpec)> {
    let cell = 2.0
        * robots
            .iter()
            .map(|r| r.params.bounding_radius())
            .fold(0.0, f64::max);
    let key = |p: Pose| ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (i, r) in robots.iter().enumerate() {
        let p = pose_of(r);
        let (kx, ky) = key(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for &j in grid.get(&(kx + dx, ky + dy)).into_iter().flatten() {
                    let other = &robots[j];
                    let q = pose_of(other);
                    let reach = r.params.bounding_radius() + other.params.bounding_radius();
                    if (p.x - q.x).hypot(p.y - q.y) < reach
                        && geometry::robot(&r.params, p)
                            .intersects(&geometry::robot(&other.params, q))
                    {
                        return Some((other, r));
                    }
                }
            }
        }
        grid.entry((kx, ky)).or_default().push(i);
    }
    None
}
