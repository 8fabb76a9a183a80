//! Scenario files: what a user writes (`raw`), the checks (`validate`), the geometry the checks
//! use (`geometry`), the generated part of a fleet (`fleet`), and the checked result
//! ([`ResolvedScenario`]) that every process works from.
//!
//! `fleet run` resolves the user's file once and hands its processes the frozen result
//! ([`freeze`]: every robot and default written out); each resolves that with [`load`], so
//! robot ids, start poses and goals agree between the sim and the controller without being
//! sent over the wire, and an edit of the user's file mid-run reaches nobody. Files are read
//! regular-only, bounded and without blocking ([`read`]); what a scenario may ask is bounded
//! in [`limits`].

mod checker;
pub mod command;
mod fleet;
pub mod freeze;
pub mod geometry;
pub mod groups;
pub mod jitter;
pub mod limits;
pub mod raw;
pub mod read;
pub mod section;
pub mod settings;
mod validate;

use std::path::{Path, PathBuf};

pub use command::ControllerProgram;
pub use groups::{Group, Host, DEFAULT_GROUP};
pub use raw::{GoalAssignment, Layout, Mode, RestartPolicy, Tracker};
use thiserror::Error;

/// A planar pose: position (m) and heading (rad).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

impl Pose {
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }

    pub fn from_array(a: [f64; 3]) -> Self {
        Self::new(a[0], a[1], a[2])
    }

    pub fn to_array(self) -> [f64; 3] {
        [self.x, self.y, self.theta]
    }
}

/// `[timing]` resolved: the section itself, `--mode` laid over its `mode`.
pub type Timing = section::TimingSection;

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "shape", rename_all = "kebab-case")]
pub enum Obstacle {
    /// A box: centre, full size (width along its own x, height along its own y), rotation.
    Box {
        center: [f64; 2],
        size: [f64; 2],
        angle: f64,
    },
    Circle {
        center: [f64; 2],
        radius: f64,
    },
}

/// Standard gravity (m/s²): the ground's friction bounds a wheel's force at μ·g per unit of
/// mass (the sim's contact patches, the references' acceleration bound).
pub const GRAVITY: f64 = 9.81;

#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// Arena width and height (m); the origin is at its centre, walls around it.
    pub size: [f64; 2],
    /// Ground friction coefficient μ.
    pub friction: f64,
    pub obstacles: Vec<Obstacle>,
}

/// Physical parameters of one robot (serialised as in the fleet description's `params`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RobotParams {
    pub mass: f64,
    /// Chassis length (along heading) and width (m).
    pub footprint: [f64; 2],
    pub wheel_radius: f64,
    pub wheel_separation: f64,
    pub max_wheel_torque: f64,
    pub v_max: f64,
    pub omega_max: f64,
}

impl RobotParams {
    /// Radius of the circle around the chassis.
    pub fn bounding_radius(&self) -> f64 {
        0.5 * self.footprint[0].hypot(self.footprint[1])
    }
}

/// The parking law's gains and the tolerances that say a robot is parked: the
/// `[controller.parking]` section itself.
pub type ParkingSettings = section::ParkingSection;

/// `[controller.avoidance]` resolved: the section itself.
pub type AvoidanceSettings = section::AvoidanceSection;

/// `[noise]` resolved: the section itself (the sim's `noise` module and [`jitter`] apply it).
pub type Noise = section::NoiseSection;

/// `[sensors]` resolved: the section itself (nothing simulates them yet: only off is accepted).
pub type Sensors = section::SensorsSection;

/// Gains of the tracking laws and the reference's time scaling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingSettings {
    pub kp: [f64; 2],
    pub kd: [f64; 2],
    /// Hand over to the parking law this close to the end of the reference (m).
    pub switch_distance: f64,
    /// The reference is time-scaled to this fraction of v-max / omega-max.
    pub speed_margin: f64,
    /// Pure pursuit's look-ahead distance (m, straight line from the robot).
    pub lookahead: f64,
    /// Pure pursuit's regulated speed never drops below this before the end (m/s).
    pub min_speed: f64,
}

/// A robot's task.
#[derive(Debug, Clone, PartialEq)]
pub enum Task {
    /// Park at this pose with the Lyapunov parking law.
    Park { goal: Pose },
    /// Cubic flat outputs from the start pose to `goal` in `duration` s (start and end speeds
    /// given), time-scaled to the limits, tracked with the flatness law, then parked at `goal`.
    Trajectory {
        goal: Pose,
        duration: f64,
        start_speed: f64,
        goal_speed: f64,
    },
    /// A smooth curve from the start position through `waypoints`, at cruise `speed`,
    /// time-scaled, tracked; then parked at `park` if given.
    Path {
        waypoints: Vec<[f64; 2]>,
        speed: f64,
        tracker: Tracker,
        park: Option<Pose>,
    },
}

impl Task {
    pub fn kind(&self) -> &'static str {
        match self {
            Task::Park { .. } => "park",
            Task::Trajectory { .. } => "trajectory",
            Task::Path { .. } => "path",
        }
    }

    /// The pose the robot should end at. A path without `park` ends at its last waypoint,
    /// heading along its last leg.
    pub fn final_goal(&self) -> Pose {
        match self {
            Task::Park { goal } | Task::Trajectory { goal, .. } => *goal,
            Task::Path { park: Some(p), .. } => *p,
            Task::Path { waypoints, .. } => {
                let n = waypoints.len();
                let last = waypoints[n - 1];
                let before = if n >= 2 { waypoints[n - 2] } else { last };
                Pose::new(
                    last[0],
                    last[1],
                    (last[1] - before[1]).atan2(last[0] - before[0]),
                )
            }
        }
    }

    /// Whether the task ends with the parking law (so heading matters at the end).
    pub fn ends_parked(&self) -> bool {
        !matches!(self, Task::Path { park: None, .. })
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct RobotSpec {
    pub id: usize,
    pub params: RobotParams,
    pub start: Pose,
    pub task: Task,
}

/// What the manager does when the controller fails: the `[supervision]` section itself.
pub type Supervision = section::SupervisionSection;

/// A scripted live swap: at the first control tick with t ≥ `at`, hand control to a new
/// controller whose settings are the run's with `set` applied.
#[derive(Debug, Clone, PartialEq)]
pub struct SwapEvent {
    pub at: f64,
    /// `KEY=VALUE` overrides (`controller.*` keys), in the form `--set` takes.
    pub set: Vec<String>,
    /// The program to swap to; `None`: the program of the epoch in charge.
    pub command: Option<ControllerProgram>,
    /// The group it swaps (an index into [`ResolvedScenario::groups`]).
    pub group: usize,
}

/// A checked scenario with its whole fleet resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedScenario {
    pub name: String,
    pub seed: u64,
    /// Simulated seconds.
    pub duration: f64,
    pub stop_when_done: bool,
    pub timing: Timing,
    pub world: World,
    pub parking: ParkingSettings,
    pub tracking: TrackingSettings,
    pub avoidance: AvoidanceSettings,
    /// The program of the run's first controller (`[controller] command`); with
    /// `[[controllers]]`, each group's is in [`Group::program`] and this is the built-in one.
    pub controller_program: ControllerProgram,
    /// The controller groups: without `[[controllers]]`, one ([`DEFAULT_GROUP`]) with every
    /// robot and `controller_program`. Every robot is in exactly one.
    pub groups: Vec<Group>,
    /// Whether the groups were given (`[[controllers]]`), so the frozen form writes them back.
    pub explicit_groups: bool,
    pub supervision: Supervision,
    /// `[noise]` as given (`None`: no table, and the frozen form writes none).
    pub noise: Option<Noise>,
    /// `[sensors]` as given (`None`: no table, and the frozen form writes none).
    pub sensors: Option<Sensors>,
    pub swaps: Vec<SwapEvent>,
    /// Each robot's start.
    pub robots: Vec<RobotSpec>,
    /// With `[noise]`'s start jitter on: each robot's start before the jitter (what the frozen
    /// form writes, so that resolving it again jitters once); empty otherwise.
    pub nominal_starts: Vec<Pose>,
    /// How many of `robots` were listed explicitly (the rest were generated by `[fleet]`).
    pub explicit_robots: usize,
    /// The file it came from, if any.
    pub source: Option<PathBuf>,
}

impl ResolvedScenario {
    /// Makes the relative path words of the controller commands (`[controller] command`,
    /// the swaps' `command`) absolute against `folder`, the scenario file's.
    pub fn resolve_program_paths(&mut self, folder: &Path) {
        self.controller_program = std::mem::take(&mut self.controller_program).resolved_in(folder);
        for swap in &mut self.swaps {
            swap.command = swap.command.take().map(|p| p.resolved_in(folder));
        }
        for group in &mut self.groups {
            group.program = std::mem::take(&mut group.program).resolved_in(folder);
        }
    }

    /// Each robot's group (an index into `groups`), by robot id.
    pub fn group_of_robots(&self) -> Vec<usize> {
        let mut of = vec![0; self.robots.len()];
        for (g, group) in self.groups.iter().enumerate() {
            for &r in &group.robots {
                of[r] = g;
            }
        }
        of
    }

    /// The index of the group named `name`.
    pub fn group_index(&self, name: &str) -> Option<usize> {
        self.groups.iter().position(|g| g.name == name)
    }

    /// Control ticks in the whole duration (the last tick is at or after `duration`).
    pub fn total_ticks(&self) -> u64 {
        (self.duration * self.timing.control_hz as f64).ceil() as u64
    }
}

/// Why a scenario was refused.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The file could not be read, is not a regular file, or is over its size limit.
    #[error(transparent)]
    Read(#[from] read::ReadError),
    /// The frozen form could not be written (a value TOML cannot hold).
    #[error("cannot write the resolved scenario: {0}")]
    Freeze(#[from] toml::ser::Error),
    /// Syntax and type errors: toml's message carries the line, column and the offending text.
    #[error("{path}: {message}")]
    Parse { path: String, message: String },
    /// A frozen scenario whose text is not the one the manager wrote for the run.
    #[error(
        "{path}: the run's frozen scenario changed after the run started (its SHA-256 is not \
         the one fleet gave): refusing to run anything but what was validated"
    )]
    Changed { path: PathBuf },
    /// A value that parses but makes no sense; `key` names it as written in the file.
    #[error("{path}: `{key}`: {message}")]
    Invalid {
        path: String,
        key: String,
        message: String,
    },
}

/// Options that a command line may lay over the file.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// The fleet's total size (`--robots`).
    pub robots: Option<usize>,
    /// The timing mode (`--mode`).
    pub mode: Option<Mode>,
    /// `KEY=VALUE` settings laid over the file (`--set`), dotted TOML keys.
    pub sets: Vec<String>,
    /// A file whose `[controller]` table replaces the scenario's (`fleet-controller
    /// --controller-settings`).
    pub controller_from: Option<PathBuf>,
    /// A `[controller]` table that replaces the scenario's (`fleet swap --scenario`, whose
    /// client reads the file and sends the table); empty: the defaults.
    pub controller: Option<toml::Table>,
}

/// Reads, checks and resolves a scenario file (a regular file of at most
/// [`limits::MAX_USER_FILE_BYTES`], or a frozen one of at most
/// [`limits::MAX_FROZEN_FILE_BYTES`], read without blocking: [`read`]).
pub fn load(path: &Path, overrides: &Overrides) -> Result<ResolvedScenario, ScenarioError> {
    let text = read::read_user_file(path)?;
    from_text(&text, path, overrides)
}

/// [`load`], refusing a file whose [`freeze::fingerprint`] is not `sha256` (a frozen copy
/// edited after the manager wrote it).
pub fn load_fingerprinted(
    path: &Path,
    sha256: &str,
    overrides: &Overrides,
) -> Result<ResolvedScenario, ScenarioError> {
    let text = read::read_user_file(path)?;
    if !freeze::fingerprint(&text).eq_ignore_ascii_case(sha256.trim()) {
        return Err(ScenarioError::Changed {
            path: path.to_owned(),
        });
    }
    from_text(&text, path, overrides)
}

fn from_text(
    text: &str,
    path: &Path,
    overrides: &Overrides,
) -> Result<ResolvedScenario, ScenarioError> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scenario".into());
    let mut resolved = parse(text, &path.display().to_string(), &stem, overrides)?;
    resolved.source = Some(path.to_owned());
    resolved.resolve_program_paths(path.parent().unwrap_or(Path::new(".")));
    Ok(resolved)
}

/// Checks and resolves scenario text. `origin` names it in errors; `default_name` is the
/// scenario's name when the file gives none.
pub fn parse(
    text: &str,
    origin: &str,
    default_name: &str,
    overrides: &Overrides,
) -> Result<ResolvedScenario, ScenarioError> {
    let parse_error = |e: toml::de::Error| ScenarioError::Parse {
        path: origin.to_owned(),
        message: e.to_string(),
    };
    if is_plain(overrides) {
        let raw: raw::RawScenario = toml::from_str(text).map_err(parse_error)?;
        return validate::resolve(raw, origin, default_name, overrides);
    }
    let table: toml::Table = toml::from_str(text).map_err(parse_error)?;
    resolve_table(table, origin, default_name, overrides)
}

/// Checks and resolves a scenario already in its serde form (the fleet description's), with
/// `overrides` laid over it as over a file.
pub fn resolve_raw(
    raw: raw::RawScenario,
    origin: &str,
    default_name: &str,
    overrides: &Overrides,
) -> Result<ResolvedScenario, ScenarioError> {
    if is_plain(overrides) {
        return validate::resolve(raw, origin, default_name, overrides);
    }
    let table = match toml::Value::try_from(&raw)? {
        toml::Value::Table(table) => table,
        _ => unreachable!("a scenario serialises to a table"),
    };
    resolve_table(table, origin, default_name, overrides)
}

/// No settings laid over the text: it can be read straight into its serde form.
fn is_plain(overrides: &Overrides) -> bool {
    overrides.sets.is_empty()
        && overrides.controller_from.is_none()
        && overrides.controller.is_none()
}

fn resolve_table(
    mut table: toml::Table,
    origin: &str,
    default_name: &str,
    overrides: &Overrides,
) -> Result<ResolvedScenario, ScenarioError> {
    if let Some(path) = &overrides.controller_from {
        let controller = settings::read_controller_table(path)?;
        settings::replace_controller(&mut table, controller);
    }
    if let Some(controller) = &overrides.controller {
        settings::replace_controller(&mut table, controller.clone());
    }
    let before_sets = table.clone();
    for set in &overrides.sets {
        if settings::is_program_key(set) {
            return Err(ScenarioError::Invalid {
                path: origin.to_owned(),
                key: format!("--set {set}"),
                message: settings::PROGRAM_NOT_A_SETTING.into(),
            });
        }
        settings::apply_set(&mut table, set)?;
    }
    let raw: raw::RawScenario = table.try_into().map_err(|e: toml::de::Error| {
        // Name the setting that does not fit: the first that fails on its own.
        let culprit = overrides.sets.iter().find(|set| {
            let mut alone = before_sets.clone();
            settings::apply_set(&mut alone, set).is_ok()
                && alone.try_into::<raw::RawScenario>().is_err()
        });
        ScenarioError::Invalid {
            path: origin.to_owned(),
            key: culprit.map_or_else(|| "--set".into(), |set| format!("--set {set}")),
            message: e.message().to_owned(),
        }
    })?;
    validate::resolve(raw, origin, default_name, overrides)
}

#[cfg(test)]
mod tests;
