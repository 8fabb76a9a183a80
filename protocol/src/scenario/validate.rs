//! Turns a [`RawScenario`] into a [`ResolvedScenario`], refusing anything that makes no sense
//! with the key that is wrong. The plain sections check themselves ([`super::section`]); the
//! robots, the generated fleet, the tasks, the groups and the events are checked here.

use std::collections::HashMap;

use super::groups::GroupChoice;
use super::raw::{ControllerSection, RawEvent, RawScenario, RobotEntry, RobotSection};
use super::section::{Keys, Section};
use super::{
    fleet, geometry, ControllerProgram, Overrides, Pose, ResolvedScenario, RobotParams, RobotSpec,
    ScenarioError, SwapEvent, Task, World,
};
use crate::ranges::{self, Zero, MAX_DURATION_S};

pub(super) use super::checker::Checker;

pub(super) fn resolve(
    raw: RawScenario,
    origin: &str,
    default_name: &str,
    overrides: &Overrides,
) -> Result<ResolvedScenario, ScenarioError> {
    let c = Checker { origin };
    raw.scenario.checked(&c)?;
    let name = raw.scenario.name(&Keys::new(&c), default_name)?;
    let mut timing = raw.timing.clone();
    timing.mode = overrides.mode.unwrap_or(timing.mode);
    timing.checked(&c)?;
    raw.world.checked(&c)?;
    let world = raw.world.resolved();
    let defaults = robot_params(&c, "robot", &raw.robot)?;
    let controller_program = match &raw.controller.command {
        None => ControllerProgram::Builtin,
        Some(v) => {
            ControllerProgram::from_value(v).map_err(|why| c.fail("controller.command", why))?
        }
    };
    let (parking, tracking, avoidance) = controller_settings(&c, &raw.controller)?;
    raw.supervision.checked(&c)?;
    if let Some(noise) = &raw.noise {
        noise.checked(&c)?;
    }
    if let Some(sensors) = &raw.sensors {
        sensors.check_all(&c, timing.control_hz)?;
    }
    let swaps = swap_events(&c, &raw.events)?;
    let (mut robots, explicit_robots) = fleet_robots(&c, &raw, overrides, defaults, &world)?;
    let nominal_starts = jitter_starts(raw.noise.as_ref(), raw.scenario.seed, &mut robots);
    check_placement(&c, &world, &robots).map_err(|e| after_jitter(e, &nominal_starts))?;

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
        supervision: raw.supervision,
        noise: raw.noise,
        sensors: raw.sensors,
        swaps,
        robots,
        nominal_starts,
        explicit_robots,
        source: None,
    })
}

/// `[noise]`'s start jitter laid over every robot's start (`jitter`); returns the starts
/// before it (empty when the jitter is off, the starts untouched).
fn jitter_starts(noise: Option<&super::Noise>, seed: u64, robots: &mut [RobotSpec]) -> Vec<Pose> {
    let Some(noise) = noise.filter(|n| n.jitters_starts()) else {
        return Vec::new();
    };
    robots
        .iter_mut()
        .map(|r| {
            let nominal = r.start;
            r.start = super::jitter::jittered(noise, seed, r.id, nominal);
            nominal
        })
        .collect()
}

/// A placement refused after the start jitter: says that the jitter moved the start (the
/// message names the robot and the pose it got).
fn after_jitter(e: ScenarioError, nominal_starts: &[Pose]) -> ScenarioError {
    match e {
        ScenarioError::Invalid { path, key, message }
            if !nominal_starts.is_empty() && key.ends_with(".start") =>
        {
            ScenarioError::Invalid {
                path,
                key,
                message: format!(
                    "{message}, after noise.start-position-sd / start-heading-sd jittered its \
                     start (drawn from scenario.seed): lower the jitter, space the robots out, \
                     or try another seed"
                ),
            }
        }
        e => e,
    }
}

/// The `[[events]]` swaps, in the file's order, each with the group it names (resolved once
/// the groups are).
fn swap_events(
    c: &Checker,
    events: &[RawEvent],
) -> Result<Vec<(SwapEvent, Option<String>)>, ScenarioError> {
    let mut swaps = Vec::new();
    for (i, e) in events.iter().enumerate() {
        let key = format!("events[{i}]");
        let at = format!("{key}.at");
        seconds(c, &at, e.at, Zero::Allowed, MAX_DURATION_S)?;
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
    Ok(swaps)
}

/// The whole fleet: the `[[robots]]`, then the robots `[fleet]` (or `--robots`) generates;
/// and how many were listed.
fn fleet_robots(
    c: &Checker,
    raw: &RawScenario,
    overrides: &Overrides,
    defaults: RobotParams,
    world: &World,
) -> Result<(Vec<RobotSpec>, usize), ScenarioError> {
    super::limits::check_fleet_size(c, "robots", raw.robots.len())?;
    let mut robots = Vec::with_capacity(raw.robots.len());
    for (i, entry) in raw.robots.iter().enumerate() {
        robots.push(explicit_robot(c, i, entry, &raw.robot)?);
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
    super::limits::check_fleet_size(c, size_key, explicit_robots.saturating_add(generated))?;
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
            world,
            seed: raw.scenario.seed,
            first_id: explicit_robots,
        };
        robots.extend(fleet::generate(c, &spec, &robots)?);
    }
    if robots.is_empty() {
        return Err(c.fail(
            "robots",
            "the scenario has no robot: add [[robots]] entries or a [fleet] with count > 0",
        ));
    }
    Ok((robots, explicit_robots))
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
    controller: &ControllerSection,
) -> Result<super::section::Laws, ScenarioError> {
    controller.laws(c)
}

/// A number of seconds within its range (`crate::ranges`), or the error naming `key`.
fn seconds(c: &Checker, key: &str, value: f64, zero: Zero, max: f64) -> Result<(), ScenarioError> {
    ranges::seconds(value, zero, max).map_err(|e| c.fail(key, e))?;
    Ok(())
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
