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
//! * `robots[i].reference` (trajectory and path tasks only): what a controller needs to plan
//!   ahead offline ([`ReferenceDescription`]): the time-scaled duration, the time origin (the
//!   reference's t = 0 is tick 0: t = tick / control-hz), the grid step, the length, and the
//!   geometry before time scaling: a trajectory's cubic coefficients, a path's spline (knots,
//!   chord-length parameters, moments) and cruise speed. The reference itself, at every tick,
//!   is in each state sample (`ref_*`, `path_*`);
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
use crate::reference::{self, Geometry, Reference};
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
    /// Trajectory and path tasks: the task's reference (absent for a park task).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<ReferenceDescription>,
}

/// A tracking task's reference, for planning ahead (`docs/PROTOCOL.md`, "The task's
/// reference", says how to rebuild it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceDescription {
    /// The reference's duration after time scaling (s).
    pub duration_s: f64,
    /// Simulated time of the reference's t = 0 (s): 0, tick 0.
    pub time_origin_s: f64,
    /// Step of the reference's uniform time grid after scaling (s, ≤ 0.02).
    pub grid_dt_s: f64,
    /// Length of the polyline through the grid's positions (m).
    pub length_m: f64,
    /// Trajectories: x(t) = Σ cx[i] tⁱ, y(t) = Σ cy[i] tⁱ on [0, duration_s] before time
    /// scaling.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cubic: Option<CubicDescription>,
    /// Paths: the C² spline through the start and the waypoints, driven at `speed`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spline: Option<SplineDescription>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CubicDescription {
    pub cx: [f64; 4],
    pub cy: [f64; 4],
    /// The task's own duration (s), before time scaling.
    pub duration_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SplineDescription {
    /// The knots `[x, y]`: the robot's start, then the waypoints.
    pub knots: Vec<[f64; 2]>,
    /// The chord-length parameter u_i of each knot (u_0 = 0).
    pub u: Vec<f64>,
    /// The second derivatives `[x'', y'']` of P(u) at each knot.
    pub moments: Vec<[f64; 2]>,
    /// The cruise speed before time scaling (m/s).
    pub speed: f64,
}

fn reference_of(spec: &RobotSpec, built: Option<&Reference>) -> Option<ReferenceDescription> {
    let built = built?;
    let geometry = reference::geometry(spec).ok().flatten()?;
    let (cubic, spline) = match geometry {
        Geometry::Cubic(c) => (
            Some(CubicDescription {
                cx: c.cx,
                cy: c.cy,
                duration_s: c.duration,
            }),
            None,
        ),
        Geometry::Spline { spline, speed } => (
            None,
            Some(SplineDescription {
                knots: spline.knots().iter().map(|p| [p.x, p.y]).collect(),
                u: spline.knot_parameters().to_vec(),
                moments: spline.moments().iter().map(|m| [m.x, m.y]).collect(),
                speed,
            }),
        ),
    };
    Some(ReferenceDescription {
        duration_s: built.duration(),
        time_origin_s: 0.0,
        grid_dt_s: built.dt(),
        length_m: built.length(),
        cubic,
        spline,
    })
}

fn robot(spec: &RobotSpec, built: Option<&Reference>) -> RobotDescription {
    let goal = Goal::of(spec);
    RobotDescription {
        id: spec.id,
        start: spec.start.to_array(),
        goal: goal.pose.to_array(),
        task: spec.task.kind().to_owned(),
        heading_counts: goal.heading_counts,
        not_before_s: goal.not_before,
        params: spec.params,
        reference: reference_of(spec, built),
    }
}

/// The description of a resolved scenario, building each task's reference (a reference that
/// cannot be built is left out: the manager refuses such a scenario before anything starts).
pub fn describe(s: &ResolvedScenario) -> FleetDescription {
    let built: Vec<Option<Reference>> = s
        .robots
        .iter()
        .map(|spec| reference::build(spec, s).ok().flatten())
        .collect();
    describe_with(s, built.iter().map(Option::as_ref))
}

/// The description of a resolved scenario whose references are already built (in id order).
pub fn describe_with<'a>(
    s: &ResolvedScenario,
    references: impl IntoIterator<Item = Option<&'a Reference>>,
) -> FleetDescription {
    FleetDescription {
        schema_version: SCHEMA_VERSION,
        layout_fingerprint: format!("{LAYOUT_FINGERPRINT:#018x}"),
        scenario: freeze::to_raw(s),
        robots: s
            .robots
            .iter()
            .zip(references)
            .map(|(spec, built)| robot(spec, built))
            .collect(),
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

/// As [`to_json`], with the references already built (in id order).
pub fn to_json_with<'a>(
    s: &ResolvedScenario,
    references: impl IntoIterator<Item = Option<&'a Reference>>,
) -> String {
    serde_json::to_string(&describe_with(s, references)).expect("a description always serialises")
}

/// What a description says is the run's rather than any epoch's: the referee's tolerances and
/// the groups as the sim resolved them. A controller whose own settings differ from the
/// description's reads these as described (the other fields are skipped unread), rather than
/// resolving the whole scenario a second time.
#[derive(Debug, Deserialize)]
pub struct RunFacts {
    pub referee: Referee,
    pub groups: Vec<GroupDescription>,
}

/// The [`RunFacts`] of a description (the text [`resolve`] has checked).
pub fn run_facts(json: &[u8]) -> Result<RunFacts, DescriptionError> {
    Ok(serde_json::from_slice(json)?)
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
