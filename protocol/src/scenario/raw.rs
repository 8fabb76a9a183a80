//! The scenario file as written: serde types that mirror the TOML one to one.
//!
//! Keys are kebab-case and unknown keys are rejected. The sections whose every key is a plain
//! setting live in [`super::section`], each with its checks beside it; the robots, the
//! generated fleet, the tasks, the groups and the events are here, checked in `validate.rs`.

use serde::{Deserialize, Serialize};

pub use super::section::{
    AvoidanceSection, ContactSection, ControllerSection, LidarSection, NeighboursSection,
    NoiseSection, ParkingSection, PurePursuitSection, ScenarioSection, SensorsSection,
    SupervisionSection, TimingSection, TrackingSection, WorldSection,
};

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawScenario {
    pub scenario: ScenarioSection,
    #[serde(default)]
    pub timing: TimingSection,
    pub world: WorldSection,
    #[serde(default)]
    pub robot: RobotSection,
    #[serde(default)]
    pub controller: ControllerSection,
    #[serde(default)]
    pub robots: Vec<RobotEntry>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fleet: Option<FleetSection>,
    #[serde(default)]
    pub supervision: SupervisionSection,
    /// `[noise]`: absent, a run without noise; written back only when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseSection>,
    /// `[sensors]`: absent, no sensor; written back only when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<SensorsSection>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<RawEvent>,
    /// `[[controllers]]`: controller groups ([`super::groups`]); none: one group with every
    /// robot.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub controllers: Vec<RawGroup>,
}

/// `[[controllers]]`: one controller group.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawGroup {
    pub name: String,
    /// `"rest"`, or ids and inclusive ranges: `[0, 1, "10-19"]` (checked in `groups.rs`).
    pub robots: toml::Value,
    /// As `[controller] command`; absent: the built-in controller.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command: Option<toml::Value>,
    /// `controller.*` settings for this group only: `{ "controller.parking.k1" = 0.8 }`.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub settings: toml::Table,
    #[serde(default, skip_serializing_if = "super::groups::Host::is_local")]
    pub host: super::groups::Host,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// Restart a controller that crashed or hung, under a new epoch.
    #[default]
    OnFailure,
    /// A failed controller ends the run (exit 1).
    Never,
}

/// `[[events]]`: things that happen at a simulated time.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawEvent {
    pub at: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub swap_controller: Option<RawSwap>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawSwap {
    /// Dotted `controller.*` keys and their new values.
    #[serde(default)]
    pub set: toml::Table,
    /// The program to swap to (`["python3", "park.py"]` or `"builtin"`, checked by
    /// [`super::command::ControllerProgram::from_value`]); absent: the program of the epoch in charge.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command: Option<toml::Value>,
    /// The group to swap (its `[[controllers]]` name); required when the run has several.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub group: Option<String>,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// The sim waits for each tick's commands: deterministic, as fast as the processes allow.
    #[default]
    Lockstep,
    /// Paced to the wall clock; late commands are deadline misses.
    Realtime,
}

impl Mode {
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub enum RawObstacle {
    Box {
        center: [f64; 2],
        size: [f64; 2],
        #[serde(default)]
        angle: f64,
    },
    Circle {
        center: [f64; 2],
        radius: f64,
    },
}

/// `[robot]`: physical defaults for every robot.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct RobotSection {
    pub mass: f64,
    pub footprint: [f64; 2],
    pub wheel_radius: f64,
    pub wheel_separation: f64,
    pub max_wheel_torque: f64,
    pub v_max: f64,
    pub omega_max: f64,
}

impl Default for RobotSection {
    fn default() -> Self {
        Self {
            mass: 10.0,
            footprint: [0.40, 0.36],
            wheel_radius: 0.05,
            wheel_separation: 0.30,
            max_wheel_torque: 1.5,
            v_max: 0.5,
            omega_max: 1.0,
        }
    }
}

/// `trajectory = { … }`: cubic flat outputs from the start to `goal`, tracked, then parked.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawTrajectory {
    pub goal: [f64; 3],
    pub duration: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_speed: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_speed: Option<f64>,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Tracker {
    /// Dynamic feedback linearisation on the time-indexed reference.
    #[default]
    Flatness,
    /// Geometric: chase a look-ahead point on the path.
    PurePursuit,
}

impl Tracker {
    pub fn as_str(self) -> &'static str {
        match self {
            Tracker::Flatness => "flatness",
            Tracker::PurePursuit => "pure-pursuit",
        }
    }
}

/// `path = { … }`: a smooth curve from the start through the waypoints, tracked.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawPath {
    pub waypoints: Vec<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    #[serde(default)]
    pub tracker: Tracker,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub park: Option<[f64; 3]>,
}

/// One `[[robots]]` entry: a start pose, a task, and optional overrides of `[robot]`.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RobotEntry {
    pub start: [f64; 3],
    #[serde(skip_serializing_if = "Option::is_none")]
    pub park: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<RawTrajectory>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path: Option<RawPath>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub footprint: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wheel_radius: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wheel_separation: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_wheel_torque: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub v_max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub omega_max: Option<f64>,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Layout {
    /// Cells of a square grid over the start region, spread evenly over the free cells.
    #[default]
    Grid,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum GoalAssignment {
    /// Goals are a seeded permutation of the goal grid.
    #[default]
    Shuffle,
    /// The i-th generated robot gets the i-th goal cell: neighbours stay neighbours.
    Ordered,
    /// Each robot's goal is its start moved by `goal-offset`: the whole formation translates.
    Offset,
    /// Neighbours in a row of the start grid trade places pairwise (1st ↔ 2nd, 3rd ↔ 4th, …);
    /// the last robot of a row of odd length parks on its own start.
    SwapPairs,
}

/// `[fleet]`: robots generated after the explicit ones.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct FleetSection {
    #[serde(default)]
    pub count: usize,
    #[serde(default)]
    pub layout: Layout,
    #[serde(default)]
    pub goals: GoalAssignment,
    /// Grid spacing (m); default: twice the robot's diagonal.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spacing: Option<f64>,
    /// [x_min, y_min, x_max, y_max] of the start cells; default: the whole arena.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_region: Option<[f64; 4]>,
    /// [x_min, y_min, x_max, y_max] of the goal cells; default: the whole arena.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_region: Option<[f64; 4]>,
    /// With `goals = "offset"`: [dx, dy] from each start to its goal (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_offset: Option<[f64; 2]>,
    /// Heading of every start: a number (rad) or "random" (default, seeded).
    #[serde(default)]
    pub start_heading: Heading,
    /// Heading of every goal: a number (rad) or "random" (default, seeded).
    #[serde(default)]
    pub goal_heading: Heading,
}

/// A heading given as a number, or drawn from the seed.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Default)]
#[serde(untagged)]
pub enum Heading {
    Fixed(f64),
    #[default]
    #[serde(deserialize_with = "random_keyword")]
    Random,
}

impl Serialize for Heading {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Heading::Fixed(theta) => s.serialize_f64(*theta),
            Heading::Random => s.serialize_str("random"),
        }
    }
}

fn random_keyword<'de, D: serde::Deserializer<'de>>(d: D) -> Result<(), D::Error> {
    let word = String::deserialize(d)?;
    if word == "random" {
        Ok(())
    } else {
        Err(serde::de::Error::custom(format!(
            "expected a heading in radians or \"random\", got \"{word}\""
        )))
    }
}
