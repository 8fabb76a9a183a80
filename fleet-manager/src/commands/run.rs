//! `fleet run`: one supervised run of a scenario.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result};
use fleet_protocol::node::create_node;
use fleet_protocol::results::Summary;
use fleet_protocol::scenario::{self, Overrides, ResolvedScenario};
use fleet_protocol::services;
use fleet_protocol::shutdown;
use fleet_protocol::wire::RunStatus;
use tracing::warn;

use super::{BadInput, EXIT_FAILED};
use crate::cleanup::{clean_domain, leftovers};
use crate::cli::RunArgs;
use crate::launch::{describe, sibling_binary, ChildProcess};
use crate::progress::Progress;
use crate::registry::{self, process_start_time, RunRecord};
use crate::report;

/// How long a child gets to stop after SIGTERM before it is killed.
const STOP_GRACE: Duration = Duration::from_secs(10);
/// How long the controller gets to notice the end of the run by itself.
const CONTROLLER_EXIT_GRACE: Duration = Duration::from_secs(3);
const POLL: Duration = Duration::from_millis(50);

/// How the supervised part of a run ended.
enum Outcome {
    SimFinished,
    SimFailed(String),
    ControllerFailed(String),
    Interrupted(i32),
}

pub fn execute(args: &RunArgs) -> Result<u8> {
    // Everything that can be wrong with the input is checked before anything starts.
    if !(args.startup_timeout.is_finite() && args.startup_timeout > 0.0) {
        return Err(BadInput("--startup-timeout must be a positive number of seconds".into()).into());
    }
    let overrides = Overrides {
        robots: args.robots,
        mode: args.mode.map(Into::into),
        ..Default::default()
    };
    let scenario = scenario::load(&args.scenario, &overrides)?;
    fleet_controller::task::build_tasks(&scenario).map_err(|e| BadInput(format!("{}: {e}", args.scenario.display())))?;
    let sim_bin = sibling_binary("fleet-sim")?;
    let controller_bin = sibling_binary("fleet-controller")?;

    for (record, cleaned) in registry::reap_dead_runs() {
        eprintln!(
            "fleet: cleaned up after dead run {} ({} dead nodes, {} files)",
            record.id, cleaned.dead_nodes, cleaned.swept
        );
    }
    let id = run_id();
    let domain = id.clone();
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-{id}", file_safe(&scenario.name))));
    std::fs::create_dir_all(&out_dir)
        .map_err(|e| BadInput(format!("cannot create the output folder {}: {e}", out_dir.display())))?;
    let mut record = RunRecord {
        id: id.clone(),
        domain: domain.clone(),
        pid: std::process::id(),
        start_time: process_start_time(std::process::id()).unwrap_or(0),
        scenario: args.scenario.display().to_string(),
        robots: scenario.robots.len(),
        mode: scenario.timing.mode.as_str().to_owned(),
        out_dir: out_dir.display().to_string(),
        started_unix: now_unix(),
        active_epoch: 1,
        children: Vec::new(),
    };
    let registration = registry::register(&record)?;
    println!(
        "fleet: run {id}: {} robots, {} mode, results in {}",
        scenario.robots.len(),
        scenario.timing.mode.as_str(),
        out_dir.display()
    );

    let outcome = supervise(args, &scenario, &domain, &out_dir, &sim_bin, &controller_bin, |children| {
        record.children = children;
        registration.update(&record)
    });
    // Every child has ended here; the domain's files can go.
    clean_domain(&domain);
    let left = leftovers(&domain);
    if !left.is_empty() {
        warn!(?left, "files of the run remain after cleanup");
    }
    drop(registration);

    let summary = read_summary(&out_dir);
    if let Some(s) = &summary {
        print!("{}", report::render(s));
        println!("  results: {}", out_dir.display());
    }
    Ok(match outcome? {
        Outcome::SimFinished => match &summary {
            Some(s) if s.ended_by != "interrupted" => 0,
            _ => {
                eprintln!("fleet: error: the sim ended without a complete summary");
                EXIT_FAILED
            }
        },
        Outcome::SimFailed(why) | Outcome::ControllerFailed(why) => {
            eprintln!("fleet: error: {why}; the run could not complete");
            EXIT_FAILED
        }
        Outcome::Interrupted(signal) => shutdown::exit_code_for(signal),
    })
}

/// Starts both children and watches them until the run ends one way or another. Returns
/// only when neither child is running.
fn supervise(
    args: &RunArgs,
    scenario: &ResolvedScenario,
    domain: &str,
    out_dir: &Path,
    sim_bin: &Path,
    controller_bin: &Path,
    mut registered: impl FnMut(Vec<registry::ChildRecord>) -> Result<()>,
) -> Result<Outcome> {
    let common = common_args(args, domain);
    let mut sim_args = common.clone();
    sim_args.extend(["--out".into(), out_dir.into()]);
    sim_args.extend(["--record-every".into(), args.record_every.to_string().into()]);
    sim_args.extend(["--startup-timeout".into(), args.startup_timeout.to_string().into()]);
    if let Some(mode) = args.mode {
        let mode: fleet_protocol::scenario::Mode = mode.into();
        sim_args.extend(["--mode".into(), mode.as_str().into()]);
    }
    let mut controller_args = common;
    controller_args.extend(["--epoch".into(), "1".into()]);

    // The manager's own node reads the sim's progress.
    let node = create_node(domain, "fleet-manager")?;
    let status_sub = services::status_service(&node)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("{}: cannot subscribe: {e:?}", services::STATUS_SERVICE))?;

    let mut sim = ChildProcess::spawn("fleet-sim", sim_bin, &sim_args, &out_dir.join("sim.log"))?;
    let mut controller = ChildProcess::spawn(
        "fleet-controller",
        controller_bin,
        &controller_args,
        &out_dir.join("controller.log"),
    )?;
    registered(vec![sim.record(), controller.record()])?;

    let mut progress = Progress::new();
    let total = scenario.robots.len();
    let outcome = loop {
        if let Some(signal) = shutdown::requested() {
            break Outcome::Interrupted(signal);
        }
        if let Some(status) = sim.try_exit() {
            break if status.success() {
                Outcome::SimFinished
            } else {
                Outcome::SimFailed(failure(&sim, status))
            };
        }
        if let Some(status) = controller.try_exit() {
            if !status.success() {
                break Outcome::ControllerFailed(failure(&controller, status));
            }
        }
        let mut newest: Option<RunStatus> = None;
        while let Ok(Some(sample)) = status_sub.receive() {
            newest = Some(*sample.payload());
        }
        if let Some(s) = newest {
            if s.robots_total as usize == total {
                progress.update(&s);
            }
        }
        std::thread::sleep(POLL);
    };
    progress.finish();
    match &outcome {
        Outcome::SimFinished => {
            controller.wait_or_kill(CONTROLLER_EXIT_GRACE);
        }
        Outcome::SimFailed(_) => {
            controller.stop(STOP_GRACE);
        }
        Outcome::ControllerFailed(_) | Outcome::Interrupted(_) => {
            // The sim first: on SIGTERM it ends the run and writes the results so far.
            sim.stop(STOP_GRACE);
            controller.stop(STOP_GRACE);
        }
    }
    drop(status_sub);
    drop(node);
    Ok(outcome)
}

fn failure(child: &ChildProcess, status: std::process::ExitStatus) -> String {
    let tail = child.log_tail(8);
    let mut msg = format!("{} {}", child.name, describe(status));
    if !tail.trim().is_empty() {
        msg.push_str(&format!(" (last lines of {}):\n{tail}\n", child.log.display()));
    }
    msg
}

fn common_args(args: &RunArgs, domain: &str) -> Vec<OsString> {
    let mut v: Vec<OsString> = vec![
        "--scenario".into(),
        args.scenario.clone().into(),
        "--domain".into(),
        domain.into(),
    ];
    if let Some(n) = args.robots {
        v.extend(["--robots".into(), n.to_string().into()]);
    }
    v
}

fn read_summary(dir: &Path) -> Option<Summary> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    serde_json::from_str(&text).context("summary.json").ok()
}

fn now_unix() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs())
}

/// `YYYYMMDD-HHMMSS-xxxx` (UTC), unique on the host: sortable by start time, with four hex
/// digits from the pid and the clock against two runs in one second.
fn run_id() -> String {
    let now = SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default();
    let secs = now.as_secs();
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    let salt = (std::process::id() as u64 ^ now.subsec_nanos() as u64) & 0xffff;
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}-{salt:04x}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// Gregorian date of a day count since 1970-01-01 (Howard Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates_are_right() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(20_434), (2025, 12, 12));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
    }

    #[test]
    fn run_ids_are_valid_domains() {
        let id = run_id();
        assert_eq!(id.len(), "20261212-184812-3f2a".len(), "{id}");
        fleet_protocol::domain::validate_domain(&id).unwrap();
    }
}
