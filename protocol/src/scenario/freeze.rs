//! The frozen form of a resolved scenario: the ordinary schema with everything written out, so
//! that resolving it again gives the same [`ResolvedScenario`] (robot for robot, bit for bit).
//!
//! `fleet run` resolves the user's file once, writes this into the results folder
//! (`scenario.toml`) and hands only such files to the processes it starts: an edit of the
//! user's file mid-run changes nothing, and `fleet run <out>/scenario.toml` runs the run again.
//! Every robot is a `[[robots]]` entry (generated ones too: no `[fleet]`), every default is
//! written out, and the command line's `--robots`, `--mode` and `--set` are already in it.
//! Floats are written by the toml crate in their shortest round-trip form (tested).
//!
//! The serde form ([`RawScenario`]) is also what a JSON view of a resolved scenario uses.

use super::raw::{
    ControllerSection, RawEvent, RawPath, RawScenario, RawSwap, RawTrajectory, RobotEntry,
    RobotSection, ScenarioSection, WorldSection,
};
use super::{settings, ControllerProgram, ResolvedScenario, RobotParams, RobotSpec, Task};

/// How a frozen file begins: a scenario file that does is read with the larger bound of a
/// frozen one ([`super::limits::MAX_FROZEN_FILE_BYTES`]).
pub const HEADER: &str = "# The resolved scenario, frozen by `fleet`";

/// The fingerprint of a frozen scenario's text (SHA-256, lowercase hex). The manager hands it
/// to every process with the file (`--scenario-sha256`): a copy edited after the run started is
/// refused rather than run (a restart would otherwise drive to goals nobody validated).
pub fn fingerprint(text: &str) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Writes a frozen scenario read-only (mode 444: it is the run's record, not an input to edit)
/// and returns its [`fingerprint`].
pub fn write(path: &std::path::Path, text: &str) -> std::io::Result<String> {
    use std::os::unix::fs::PermissionsExt;
    // A read-only copy already there (a run that ended before writing results) is replaced.
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
        _ => {}
    }
    // New, never through a link (whatever was at the name is gone above).
    std::io::Write::write_all(
        &mut crate::results_file::create_new_result_file(path)?,
        text.as_bytes(),
    )?;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o444))?;
    Ok(fingerprint(text))
}

/// The scenario in the ordinary schema, everything explicit.
pub fn to_raw(s: &ResolvedScenario) -> RawScenario {
    // The robots' common parameters go into [robot]: those of the last robot, which for a
    // generated fleet are the defaults every generated robot has. Others write what differs.
    let defaults = s.robots.last().map_or_else(default_params, |r| r.params);
    RawScenario {
        scenario: ScenarioSection {
            name: Some(s.name.clone()),
            seed: s.seed,
            duration: s.duration,
            stop_when_done: s.stop_when_done,
        },
        // The sections that are their own resolved form are written as they are.
        timing: s.timing.clone(),
        world: WorldSection::frozen(&s.world),
        robot: section(&defaults),
        // Absent for the built-in one: a frozen copy of a run that names no program reads as
        // before. A command's paths are absolute here (resolved against its file).
        controller: ControllerSection::frozen(
            match &s.controller_program {
                ControllerProgram::Builtin => None,
                program => Some(program.to_value()),
            },
            &(s.parking, s.tracking, s.avoidance),
        ),
        // The starts before `[noise]`'s jitter: resolving the frozen form jitters them again,
        // the same draws, once.
        robots: s
            .robots
            .iter()
            .enumerate()
            .map(|(i, r)| robot(r, s.nominal_starts.get(i).copied(), &defaults))
            .collect(),
        fleet: None,
        supervision: s.supervision,
        noise: s.noise,
        sensors: s.sensors,
        events: s
            .swaps
            .iter()
            .map(|e| RawEvent {
                at: e.at,
                swap_controller: Some(RawSwap {
                    set: e
                        .set
                        .iter()
                        .filter_map(|kv| kv.split_once('='))
                        .map(|(k, v)| (k.to_owned(), settings::parse_value(v)))
                        .collect(),
                    command: e.command.as_ref().map(ControllerProgram::to_value),
                    group: s.explicit_groups.then(|| s.groups[e.group].name.clone()),
                }),
            })
            .collect(),
        controllers: if s.explicit_groups {
            s.groups.iter().map(group).collect()
        } else {
            Vec::new()
        },
    }
}

fn group(g: &super::Group) -> super::raw::RawGroup {
    super::raw::RawGroup {
        name: g.name.clone(),
        robots: super::groups::frozen_robot_set(&g.robots),
        command: match &g.program {
            ControllerProgram::Builtin => None,
            program => Some(program.to_value()),
        },
        settings: g
            .settings
            .iter()
            .filter_map(|kv| kv.split_once('='))
            .map(|(k, v)| (k.to_owned(), settings::parse_value(v)))
            .collect(),
        host: g.host,
    }
}

/// The frozen file's text: a comment saying where it came from, then the scenario.
pub fn to_toml(s: &ResolvedScenario) -> Result<String, toml::ser::Error> {
    let from = s
        .source
        .as_ref()
        .map_or_else(|| "scenario text".to_owned(), |p| p.display().to_string());
    let generated = s.robots.len() - s.explicit_robots;
    let mut text = format!(
        "{HEADER} from {}\n\
         # (robots: {} listed there, {generated} generated by [fleet]): every default written out,\n\
         # every robot listed, command-line settings applied. `fleet run` on this file runs it\n\
         # again exactly.\n",
        from.escape_debug(),
        s.explicit_robots,
    );
    text.push_str(&toml::to_string(&to_raw(s))?);
    Ok(text)
}

fn default_params() -> RobotParams {
    super::validate::unchecked_params(&RobotSection::default())
}

fn section(p: &RobotParams) -> RobotSection {
    RobotSection {
        mass: p.mass,
        footprint: p.footprint,
        wheel_radius: p.wheel_radius,
        wheel_separation: p.wheel_separation,
        max_wheel_torque: p.max_wheel_torque,
        v_max: p.v_max,
        omega_max: p.omega_max,
    }
}

fn robot(r: &RobotSpec, nominal_start: Option<super::Pose>, defaults: &RobotParams) -> RobotEntry {
    // A value the same as [robot]'s (bit for bit) is left to the default.
    fn differs<T: PartialEq + Copy>(mine: T, default: T) -> Option<T> {
        (mine != default).then_some(mine)
    }
    let (p, d) = (&r.params, defaults);
    let mut entry = RobotEntry {
        start: nominal_start.unwrap_or(r.start).to_array(),
        park: None,
        trajectory: None,
        path: None,
        mass: differs(p.mass.to_bits(), d.mass.to_bits()).map(f64::from_bits),
        footprint: differs(p.footprint.map(f64::to_bits), d.footprint.map(f64::to_bits))
            .map(|f| f.map(f64::from_bits)),
        wheel_radius: differs(p.wheel_radius.to_bits(), d.wheel_radius.to_bits())
            .map(f64::from_bits),
        wheel_separation: differs(p.wheel_separation.to_bits(), d.wheel_separation.to_bits())
            .map(f64::from_bits),
        max_wheel_torque: differs(p.max_wheel_torque.to_bits(), d.max_wheel_torque.to_bits())
            .map(f64::from_bits),
        v_max: differs(p.v_max.to_bits(), d.v_max.to_bits()).map(f64::from_bits),
        omega_max: differs(p.omega_max.to_bits(), d.omega_max.to_bits()).map(f64::from_bits),
    };
    match &r.task {
        Task::Park { goal } => entry.park = Some(goal.to_array()),
        Task::Trajectory {
            goal,
            duration,
            start_speed,
            goal_speed,
        } => {
            entry.trajectory = Some(RawTrajectory {
                goal: goal.to_array(),
                duration: *duration,
                start_speed: Some(*start_speed),
                goal_speed: Some(*goal_speed),
            })
        }
        Task::Path {
            waypoints,
            speed,
            tracker,
            park,
        } => {
            entry.path = Some(RawPath {
                waypoints: waypoints.clone(),
                speed: Some(*speed),
                tracker: *tracker,
                park: park.map(|p| p.to_array()),
            })
        }
    }
    entry
}

#[cfg(test)]
mod tests;
