//! The fleet description: what the sim publishes once, before tick 0, on
//! [`DESCRIPTION_SERVICE`](crate::services::DESCRIPTION_SERVICE), so that a controller in any
//! language knows the world, every robot's start, task, goal and parameters (generated ones
//! included), the tolerances it is judged by, the controller settings and the timing of the run
//! without reading TOML or re-running the generator. `fleet check SCENARIO --json` prints the
//! same JSON.
//!
//! The JSON object has:
//! * `schema_version`, `layout_fingerprint` (16 hex digits with `0x`): those of the wire;
//! * `scenario`: the resolved scenario in the ordinary schema, everything explicit (the frozen
//!   form of [`freeze::to_raw`], kebab-case keys as in the TOML file: `world`, `timing`,
//!   `controller`, every robot in `robots`);
//! * `robots`: per robot, in id order, its `id`, `start` and final `goal` (`[x, y, θ]`), `task`
//!   (`park`, `trajectory`, `path`), `heading_counts`, `not_before_s` and `params`;
//! * `referee`: the tolerances every verdict uses ([`Referee`]);
//! * `groups`: the controller groups, by index (the index of `StateHeader::active_epochs`):
//!   `name`, `index`, `robots` (ascending ids: a group's command samples hold one command per
//!   robot, in this order), `host` (`local` | `remote`), `program` (`"builtin"` or the command's
//!   words) and `avoidance` (whether that group's controller avoids collisions; a group that
//!   does treats the robots of groups that do not as non-cooperative).
//!
//! A Rust controller gets it back as a [`ResolvedScenario`] ([`resolve`]), bit for bit the
//! sim's.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::layout::LAYOUT_FINGERPRINT;
use crate::referee::{Goal, Referee};
use crate::scenario::raw::RawScenario;
use crate::scenario::{
    freeze, ControllerProgram, Group, Host, Overrides, ResolvedScenario, RobotParams, RobotSpec,
};
use crate::wire::{check_wire, WireMismatch, SCHEMA_VERSION};

/// The whole description.
#[derive(Debug, Serialize, Deserialize)]
pub struct FleetDescription {
    pub schema_version: u32,
    /// `0x` and 16 hex digits (a JSON number cannot hold every u64 exactly everywhere).
    pub layout_fingerprint: String,
    pub scenario: RawScenario,
    pub robots: Vec<RobotDescription>,
    pub referee: Referee,
    pub groups: Vec<GroupDescription>,
}

/// One controller group.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupDescription {
    pub name: String,
    pub index: usize,
    pub robots: Vec<usize>,
    pub host: Host,
    /// `"builtin"`, or the command's words (`["/usr/bin/python3", "/abs/park.py"]`).
    pub program: serde_json::Value,
    pub avoidance: bool,
}

fn group(index: usize, g: &Group) -> GroupDescription {
    GroupDescription {
        name: g.name.clone(),
        index,
        robots: g.robots.clone(),
        host: g.host,
        program: match &g.program {
            ControllerProgram::Builtin => serde_json::Value::from("builtin"),
            ControllerProgram::Command(words) => serde_json::Value::from(words.clone()),
        },
        avoidance: g.avoidance,
    }
}

/// One robot, resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotDescription {
    pub id: usize,
    pub start: [f64; 3],
    /// The pose the task ends at (a path without `park`: its last waypoint, heading along its
    /// last leg).
    pub goal: [f64; 3],
    /// `park`, `trajectory` or `path` (details in `scenario.robots[id]`).
    pub task: String,
    /// Whether the referee judges the heading at the goal (false for a path without `park`).
    pub heading_counts: bool,
    /// The referee does not judge the task done before this simulated time (s).
    pub not_before_s: f64,
    /// mass, footprint, wheel_radius, wheel_separation, max_wheel_torque, v_max, omega_max.
    pub params: RobotParams,
}

fn robot(spec: &RobotSpec) -> RobotDescription {
    let goal = Goal::of(spec);
    RobotDescription {
        id: spec.id,
        start: spec.start.to_array(),
        goal: goal.pose.to_array(),
        task: spec.task.kind().to_owned(),
        heading_counts: goal.heading_counts,
        not_before_s: goal.not_before,
        params: spec.params,
    }
}

/// The description of a resolved scenario.
pub fn describe(s: &ResolvedScenario) -> FleetDescription {
    FleetDescription {
        schema_version: SCHEMA_VERSION,
        layout_fingerprint: format!("{LAYOUT_FINGERPRINT:#018x}"),
        scenario: freeze::to_raw(s),
        robots: s.robots.iter().map(robot).collect(),
        referee: Referee::of(s),
        groups: s
            .groups
            .iter()
            .enumerate()
            .map(|(i, g)| group(i, g))
            .collect(),
    }
}

/// The description as compact JSON text, as it goes on the wire.
pub fn to_json(s: &ResolvedScenario) -> String {
    serde_json::to_string(&describe(s)).expect("a description always serialises")
}

/// Why a description could not be used.
#[derive(Debug, Error)]
pub enum DescriptionError {
    #[error("the fleet description is not valid JSON of this schema: {0}")]
    Json(#[from] serde_json::Error),
    #[error(transparent)]
    Wire(#[from] WireMismatch),
    #[error("the fleet description's layout_fingerprint {0:?} is not 0x and 16 hex digits")]
    Fingerprint(String),
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
}

/// The resolved scenario the sim described, with `overrides` laid over it (a controller's own
/// `[controller]` settings: `controller_from`, `sets`); schema and layout checked first.
pub fn resolve(json: &[u8], overrides: &Overrides) -> Result<ResolvedScenario, DescriptionError> {
    let d: FleetDescription = serde_json::from_slice(json)?;
    let fingerprint = d
        .layout_fingerprint
        .strip_prefix("0x")
        .and_then(|hex| u64::from_str_radix(hex, 16).ok())
        .ok_or_else(|| DescriptionError::Fingerprint(d.layout_fingerprint.clone()))?;
    check_wire(d.schema_version, fingerprint)?;
    let name = d.scenario.scenario.name.clone().unwrap_or_default();
    Ok(crate::scenario::resolve_raw(
        d.scenario,
        "the fleet description",
        &name,
        overrides,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The description resolves back to the very scenario it describes, for every config.
    #[test]
    fn every_config_round_trips_through_its_description() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
        let mut seen = 0;
        for entry in std::fs::read_dir(&dir).unwrap().flatten() {
            let path = entry.path();
            if path.extension().is_none_or(|e| e != "toml") {
                continue;
            }
            let mut s = crate::scenario::load(&path, &Overrides::default()).unwrap();
            let json = to_json(&s);
            let mut back = resolve(json.as_bytes(), &Overrides::default()).unwrap();
            // The frozen form lists every robot: generated ones come back as listed.
            s.source = None;
            back.source = None;
            s.explicit_robots = back.explicit_robots;
            assert_eq!(back, s, "{}", path.display());
            let d: FleetDescription = serde_json::from_str(&json).unwrap();
            assert_eq!(d.robots.len(), s.robots.len());
            seen += 1;
        }
        assert!(seen >= 3, "configs found: {seen}");
    }

    #[test]
    fn another_schema_or_layout_is_refused_by_name() {
        let s = crate::scenario::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/demo.toml"),
            &Overrides::default(),
        )
        .unwrap();
        let mut d = describe(&s);
        d.layout_fingerprint = "0x0000000000000001".into();
        let e = resolve(
            serde_json::to_string(&d).unwrap().as_bytes(),
            &Overrides::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("layout fingerprint"), "{e}");
        d.schema_version = 99;
        let e = resolve(
            serde_json::to_string(&d).unwrap().as_bytes(),
            &Overrides::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("schema version 99"), "{e}");
    }
}
