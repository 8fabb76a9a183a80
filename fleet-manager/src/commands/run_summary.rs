//! `summary.json` under `fleet run`, one owner per field: the sim writes every field it
//! measured (it runs alone too, `fleet-sim --out`, and its file is complete for what it knows);
//! the manager then adds the fields only it knows — `controller_restarts`, `resources`, each
//! swap's `from_program` / `to_program`, each group's `program` (in charge at the end),
//! `programs` (one per epoch), `restarts` and a remote group's `remote` (joins, links lost,
//! hosts), and the run's `joins_refused` with a remote group — and changes
//! nothing else. The sim's fields go back
//! as they came: the same typed summary, floats read and written exactly (serde_json's
//! `float_roundtrip`), checked by the test below. A summary the manager cannot read is an error
//! naming the file, never a silent "no summary".

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use fleet_protocol::results::{Resources, Summary};
use fleet_protocol::scenario::limits::MAX_SUMMARY_BYTES;
use fleet_protocol::scenario::read::{read_bounded, ReadError};
use fleet_protocol::scenario::ControllerProgram;

use crate::supervise::GroupReport;

/// What only the manager knows of a run.
pub struct ManagerFields<'a> {
    pub restarts: u32,
    pub resources: Resources,
    /// The program of each controller epoch.
    pub programs: &'a BTreeMap<u32, ControllerProgram>,
    /// Per group: its restarts and a remote group's joins (matched to the sim's by name).
    pub groups: &'a [GroupReport],
    /// Joins refused (`None`: the run has no remote group).
    pub joins_refused: Option<u32>,
}

/// The sim's `summary.json` in `dir`: none if there is none (the sim did not get that far);
/// an error naming the file if it cannot be read or is not a summary.
pub fn read(dir: &Path) -> Result<Option<Summary>> {
    let path = dir.join("summary.json");
    let text = match read_bounded(&path, MAX_SUMMARY_BYTES, "a summary") {
        Ok(text) => text,
        Err(ReadError::Io { error, .. }) if error.kind() == std::io::ErrorKind::NotFound => {
            return Ok(None)
        }
        Err(e) => return Err(e.into()),
    };
    Summary::from_json(&text)
        .map(Some)
        .with_context(|| format!("{}: not a summary the sim writes", path.display()))
}

/// Sets the manager's own fields, and only those.
pub fn add_manager_fields(s: &mut Summary, m: &ManagerFields<'_>) {
    s.controller_restarts = Some(m.restarts);
    s.joins_refused = m.joins_refused;
    s.resources = Some(m.resources);
    for swap in &mut s.swaps {
        swap.from_program = m.programs.get(&swap.from_epoch).cloned();
        swap.to_program = m.programs.get(&swap.to_epoch).cloned();
    }
    for group in &mut s.groups {
        // Each epoch's program, as the sim listed the epochs (every one was started here).
        let programs: Option<Vec<_>> = group
            .epochs
            .iter()
            .map(|e| m.programs.get(e).cloned())
            .collect();
        group.program = programs.as_ref().and_then(|p| p.last().cloned());
        group.programs = programs.filter(|p| !p.is_empty());
        if let Some(ours) = m.groups.iter().find(|g| g.name == group.name) {
            group.restarts = Some(ours.restarts);
            group.remote = ours.remote.clone();
        }
    }
}

/// Writes `summary.json` through a temporary file, so that a full disk leaves the sim's as
/// it was.
pub fn write(dir: &Path, s: &Summary) -> Result<()> {
    let path = dir.join("summary.json");
    fleet_protocol::atomic_file::write(&path, s.to_json().as_bytes())
        .with_context(|| format!("cannot write {} (the sim's version stays)", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_protocol::results::SwapRecord;

    fn sim_summary() -> Summary {
        let p = r#"{"p50":12.345678901234567,"p99":0.1,"max":3e-7}"#;
        serde_json::from_str(&format!(
            r#"{{"scenario":"t","robots":1,"mode":"lockstep","physics_hz":200,"control_hz":50,
            "ticks":7,"sim_time_s":0.14,"wall_time_s":0.30000000000000004,
            "realtime_factor":0.4666666666666667,"deadline_misses":0,"sim_overruns":0,
            "watchdog_stops":0,"commands_rejected":0,"commands_clamped":0,
            "samples_ignored":{{"schema":0,"robot_count":0,"tick":0,"epoch":0}},
            "swaps":[{{"at_tick":3,"at_s":0.06,"from_epoch":1,"to_epoch":2,"missed_ticks":0,
            "max_command_jump":{{"v":0.1,"omega":0.2}}}}],
            "round_trip_us":{p},"tick_jitter_us":{p},"sim_us":{p},"controller_us":{p},
            "all_done":true,"ended_by":"all-done","per_robot":[{{"id":0,"task":"park",
            "start":[0,0,0],"goal":[1,0,0],"final":[0.9999999999999999,1e-300,-3.141592653589793],
            "position_error_m":1.1102230246251565e-16,"heading_error_rad":0,"done":true}}]}}"#
        ))
        .unwrap()
    }

    /// The manager's pass changes its own fields and leaves every one of the sim's as the sim
    /// wrote it, to the last bit of every float.
    #[test]
    fn the_manager_adds_its_fields_and_keeps_the_sims_exactly() {
        let dir = std::env::temp_dir().join(format!("fleet-run-summary-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let sim = sim_summary();
        assert_eq!(sim.controller_restarts, None, "the sim does not say");
        std::fs::write(
            dir.join("summary.json"),
            serde_json::to_string_pretty(&sim).unwrap(),
        )
        .unwrap();
        let mut s = read(&dir).unwrap().unwrap();
        let programs = BTreeMap::from([
            (1, ControllerProgram::Builtin),
            (2, ControllerProgram::Command(vec!["x".into()])),
        ]);
        let fields = ManagerFields {
            restarts: 2,
            resources: Resources::default(),
            programs: &programs,
            groups: &[],
            joins_refused: None,
        };
        add_manager_fields(&mut s, &fields);
        write(&dir, &s).unwrap();
        let back = read(&dir).unwrap().unwrap();
        assert_eq!(back.controller_restarts, Some(2));
        assert_eq!(back.swaps[0].to_program, programs.get(&2).cloned());
        let without_manager = Summary {
            controller_restarts: None,
            resources: None,
            swaps: vec![SwapRecord {
                from_program: None,
                to_program: None,
                ..back.swaps[0].clone()
            }],
            ..back
        };
        assert_eq!(
            serde_json::to_string(&without_manager).unwrap(),
            serde_json::to_string(&sim).unwrap()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn each_group_gets_its_program_and_restarts_by_name() {
        let mut s = sim_summary();
        for (name, epoch) in [("a", 1), ("b", 2)] {
            s.groups.push(fleet_protocol::results::GroupResult {
                name: name.into(),
                epochs: vec![epoch],
                ..Default::default()
            });
        }
        let groups = [
            GroupReport {
                name: "b".into(),
                restarts: 1,
                remote: None,
            },
            GroupReport {
                name: "a".into(),
                restarts: 0,
                remote: None,
            },
        ];
        let x = ControllerProgram::Command(vec!["x".into()]);
        let programs = BTreeMap::from([(1, ControllerProgram::Builtin), (2, x.clone())]);
        let fields = ManagerFields {
            restarts: 1,
            resources: Resources::default(),
            programs: &programs,
            groups: &groups,
            joins_refused: None,
        };
        add_manager_fields(&mut s, &fields);
        assert_eq!(s.groups[0].restarts, Some(0));
        assert_eq!(s.groups[0].program, Some(ControllerProgram::Builtin));
        assert_eq!(
            (s.groups[1].restarts, &s.groups[1].program),
            (Some(1), &Some(x))
        );
    }

    #[test]
    fn a_groups_program_is_the_one_in_charge_at_the_end() {
        let mut s = sim_summary();
        s.groups.push(fleet_protocol::results::GroupResult {
            name: "b".into(),
            epochs: vec![2, 3],
            ..Default::default()
        });
        let python = ControllerProgram::Command(vec!["python3".into(), "park.py".into()]);
        let programs = BTreeMap::from([
            (1, ControllerProgram::Builtin),
            (2, ControllerProgram::Builtin),
            (3, python.clone()),
        ]);
        let groups = [GroupReport {
            name: "b".into(),
            restarts: 0,
            remote: None,
        }];
        let fields = ManagerFields {
            restarts: 0,
            resources: Resources::default(),
            programs: &programs,
            groups: &groups,
            joins_refused: None,
        };
        add_manager_fields(&mut s, &fields);
        assert_eq!(
            s.groups[0].program,
            Some(python.clone()),
            "b was swapped to park.py"
        );
        assert_eq!(
            s.groups[0].programs,
            Some(vec![ControllerProgram::Builtin, python]),
            "one per epoch"
        );
    }

    #[test]
    fn a_remote_groups_joins_and_the_runs_refusals_are_written() {
        let mut s = sim_summary();
        s.groups.push(fleet_protocol::results::GroupResult {
            name: "away".into(),
            host: "remote".into(),
            epochs: vec![1, 2],
            ..Default::default()
        });
        let away = fleet_protocol::results::RemoteResult {
            joins: 2,
            links_lost: 1,
            hosts: vec!["a".into(), "b".into()],
        };
        let groups = [GroupReport {
            name: "away".into(),
            restarts: 1,
            remote: Some(away.clone()),
        }];
        let fields = ManagerFields {
            restarts: 1,
            resources: Resources::default(),
            programs: &BTreeMap::new(),
            groups: &groups,
            joins_refused: Some(3),
        };
        add_manager_fields(&mut s, &fields);
        let json = serde_json::to_value(&s).unwrap();
        assert_eq!(json["joins_refused"], 3);
        assert_eq!(json["groups"][0]["remote"]["joins"], 2);
        assert_eq!(json["groups"][0]["remote"]["links_lost"], 1);
        assert_eq!(
            json["groups"][0]["remote"]["hosts"],
            serde_json::json!(["a", "b"])
        );
        let back: Summary = serde_json::from_value(json).unwrap();
        assert_eq!(back.groups[0].remote, Some(away));
        let local = serde_json::to_value(sim_summary()).unwrap();
        assert!(
            local.get("joins_refused").is_none(),
            "absent without a remote group"
        );
    }

    #[test]
    fn no_summary_is_none_and_a_broken_one_is_an_error_naming_the_file() {
        let dir =
            std::env::temp_dir().join(format!("fleet-run-summary-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert!(read(&dir).unwrap().is_none());
        std::fs::write(dir.join("summary.json"), "{\"scenario\":").unwrap();
        let e = format!("{:#}", read(&dir).unwrap_err());
        assert!(
            e.contains("summary.json") && e.contains("not a summary"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// What the sim writes (`Summary::to_json`, as `fleet-sim` does) the manager reads, NaN
    /// and ±inf included (JSON's `null`): a run whose physics went wrong still has its
    /// summary, report and plots.
    #[test]
    fn non_finite_fields_of_the_sims_summary_are_read_back() {
        let dir =
            std::env::temp_dir().join(format!("fleet-run-summary-nan-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut sim = sim_summary();
        sim.realtime_factor = f64::INFINITY;
        sim.round_trip_us.max = f64::NEG_INFINITY;
        sim.swaps[0].max_command_jump.v = f64::NAN;
        sim.per_robot[0].final_pose = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        sim.per_robot[0].position_error_m = f64::NAN;
        sim.per_robot[0].tracking_rms_m = Some(f64::INFINITY);
        fleet_protocol::atomic_file::write(&dir.join("summary.json"), sim.to_json().as_bytes())
            .unwrap();
        let back = read(&dir).unwrap().expect("a summary");
        assert!(back.realtime_factor.is_nan() && back.round_trip_us.max.is_nan());
        assert!(back.swaps[0].max_command_jump.v.is_nan());
        assert!(back.per_robot[0].final_pose.iter().all(|v| v.is_nan()));
        assert!(back.per_robot[0].position_error_m.is_nan());
        assert_eq!(back.per_robot[0].tracking_rms_m, None);
        // And the manager's own write of it reads back too.
        write(&dir, &back).unwrap();
        assert!(read(&dir).unwrap().unwrap().realtime_factor.is_nan());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_summary_that_is_a_fifo_is_refused_without_blocking() {
        let dir =
            std::env::temp_dir().join(format!("fleet-run-summary-fifo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let c = std::ffi::CString::new(dir.join("summary.json").to_str().unwrap()).unwrap();
        // SAFETY: a valid C string and a mode.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = format!("{:#}", read(&dir).unwrap_err());
        assert!(e.contains("a pipe (FIFO)"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
