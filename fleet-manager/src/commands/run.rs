//! `fleet run`: one supervised run of a scenario.

use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result};
use fleet_protocol::results::EndReason;
use fleet_protocol::scenario::{self, Overrides, ResolvedScenario};
use fleet_protocol::shutdown;
use tracing::warn;

use super::run_summary::{self, ManagerFields};
use super::{controller_arg, BadInput, EXIT_FAILED};
use crate::cleanup::{clean_domain, leftovers};
use crate::cli::RunArgs;
use crate::escape::{escaped_lines, shown};
use crate::launch::Program;
use crate::out_dir;
use crate::plot::plot_run;
use crate::registry::{self, process_start_time, RunRecord};
use crate::report;
use crate::supervise::{supervise, Outcome, RunSetup};

pub fn execute(args: &RunArgs) -> Result<u8> {
    // Everything that can be wrong with the input is checked before anything starts (the
    // flags' ranges by clap: --startup-timeout).
    let overrides = Overrides {
        robots: args.robots,
        mode: args.mode.map(Into::into),
        sets: args.sets.clone(),
        ..Default::default()
    };
    // Resolved once, here: the processes get the frozen copy written below, never this file.
    let chosen = super::scenario_arg::choose(args.scenario.as_deref(), &overrides)?;
    if chosen.defaulted {
        println!("fleet: no scenario given: running {}", chosen.from);
    }
    let mut scenario = chosen.scenario;
    choose_program(args, &mut scenario)?;
    check_hosts(&scenario, args)?;
    fleet_protocol::reference::check_all(&scenario)
        .map_err(|e| BadInput(format!("{}: {e}", chosen.from)))?;
    check_view_args(args)?;
    let sim_bin = Program::sim()?;

    for reaped in registry::reap_dead_runs()? {
        eprintln!("fleet: {}", reaped.describe());
    }
    let id = run_id();
    let domain = id.clone();
    let out_dir = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(format!("{}-{id}", file_safe(&scenario.name)))
    });
    // Held until the run ends: a second run on this folder is refused.
    let _out_lock = out_dir::claim(&out_dir, &id, args.overwrite)?;
    let mut record = RunRecord {
        id: id.clone(),
        domain: domain.clone(),
        pid: std::process::id(),
        start_time: process_start_time(std::process::id()).unwrap_or(0),
        exe: crate::process_info::own_executable(),
        scenario: chosen.from.clone(),
        robots: scenario.robots.len(),
        mode: scenario.timing.mode.as_str().to_owned(),
        out_dir: out_dir.display().to_string(),
        started_unix: now_unix(),
        active_epoch: 1,
        active_program: Some(scenario.controller_program.to_string()),
        children: Vec::new(),
        startup_timeout_s: Some(args.startup_timeout),
        groups: Vec::new(),
    };
    let registration = registry::register(&record)?;
    println!(
        "fleet: run {id}: {} robots, {} mode, results in {}",
        scenario.robots.len(),
        scenario.timing.mode.as_str(),
        shown(&out_dir)
    );
    if let Some(file) = &args.record {
        println!("fleet: recording to {} (open it in Foxglove)", shown(file));
    }
    if args.live {
        println!(
            "fleet: live view on ws://{} (Foxglove: Open connection → Foxglove WebSocket)",
            args.live_addr
        );
    }

    // What was validated is what runs: every process gets this frozen copy (and `fleet run` on
    // it runs the run again).
    let frozen_path = out_dir.join("scenario.toml");
    let frozen_text = scenario::freeze::to_toml(&scenario)?;
    let frozen_sha256 = scenario::freeze::write(&frozen_path, &frozen_text)
        .with_context(|| format!("cannot write {}", frozen_path.display()))?;
    let setup = RunSetup {
        frozen_path: &frozen_path,
        frozen_text: &frozen_text,
        frozen_sha256: &frozen_sha256,
        scenario: &scenario,
        domain: &domain,
        out_dir: &out_dir,
        record_every: args.record_every,
        mcap: args.record.as_deref(),
        mcap_every: args.mcap_every,
        live: args.live.then_some(args.live_addr),
        startup_timeout: Duration::from_secs_f64(args.startup_timeout),
        sim_bin: &sim_bin,
        pin: args.pin,
    };
    let remote =
        crate::supervise::start_bridge(&setup, &args.listen, args.zenoh_config.as_deref())?;
    let report = supervise(&setup, remote, |children, groups| {
        record.children = children;
        // The first group's, as before groups (an older `fleet list` reads these).
        if let Some(first) = groups.first() {
            record.active_epoch = first.epoch;
            record.active_program = Some(first.program.clone());
        }
        record.groups = groups;
        registration.update(&record)
    });
    // Every child has ended here; the domain's files can go.
    clean_domain(&domain);
    let left = leftovers(&domain);
    if !left.is_empty() {
        warn!(?left, "files of the run remain after cleanup");
    }
    drop(registration);

    let report = report?;
    let mut write_failed = false;
    if let Some(why) = &report.events_failed {
        eprintln!("fleet: error: {}", escaped_lines(why));
        write_failed = true;
    }
    // The sim's summary, with the manager's own fields added (run_summary.rs says who owns
    // what); one that cannot be read is named and fails the run.
    let summary = run_summary::read(&out_dir).unwrap_or_else(|e| {
        eprintln!("fleet: error: {}", escaped_lines(&format!("{e:#}")));
        write_failed = true;
        None
    });
    let summary = summary.map(|mut s| {
        // The sim, stopped by the manager, says "interrupted": a failure is not a Ctrl-C.
        if s.ended_by == EndReason::Interrupted {
            match &report.outcome {
                Outcome::ControllerFailed(_) => s.ended_by = EndReason::ControllerFailed,
                Outcome::SimFailed(_) => s.ended_by = EndReason::SimFailed,
                _ => {}
            }
        }
        let fields = ManagerFields {
            restarts: report.restarts,
            resources: report.resources,
            programs: &report.programs,
            groups: &report.groups,
            joins_refused: report.joins_refused,
        };
        run_summary::add_manager_fields(&mut s, &fields);
        if let Err(e) = run_summary::write(&out_dir, &s) {
            eprintln!("fleet: error: {}", escaped_lines(&format!("{e:#}")));
            write_failed = true;
        }
        if let Some(e) = s.recording.as_ref().and_then(|r| r.error.as_ref()) {
            eprintln!("fleet: error: the recording failed: {}", escaped_lines(e));
            write_failed = true;
        }
        s
    });
    if let Some(s) = &summary {
        print!("{}", report::render(s));
        if !args.no_plot {
            draw_plots(&out_dir, args.record_every);
        }
        println!("  results: {}", shown(&out_dir));
    }
    let code = match report.outcome {
        Outcome::SimFinished if write_failed => EXIT_FAILED,
        Outcome::SimFinished => match &summary {
            Some(s) if s.ended_by != EndReason::Interrupted => 0,
            _ => {
                eprintln!("fleet: error: the sim ended without a complete summary");
                EXIT_FAILED
            }
        },
        Outcome::SimFailed(why) | Outcome::ControllerFailed(why) => {
            eprintln!(
                "fleet: error: {}; the run could not complete",
                escaped_lines(&why)
            );
            EXIT_FAILED
        }
        Outcome::Interrupted(signal) => shutdown::exit_code_for(signal),
    };
    if code == EXIT_FAILED {
        if let Some(note) = out_dir::space_note(&out_dir) {
            eprintln!("fleet: {note}");
        }
    }
    Ok(code)
}

/// The recording's file must be new and its folder exist; the live view's address must be
/// free. Checked before anything starts, so that a mistake costs nothing.
fn check_view_args(args: &RunArgs) -> Result<()> {
    if let Some(file) = &args.record {
        if file.exists() {
            return Err(BadInput(format!(
                "--record {}: the file exists; remove it or choose another name",
                file.display()
            ))
            .into());
        }
        // Make it and take it away again: the folder exists and can be written to.
        std::fs::File::create_new(file)
            .and_then(|_| std::fs::remove_file(file))
            .map_err(|e| {
                BadInput(format!(
                    "--record {}: cannot create it: {e}",
                    file.display()
                ))
            })?;
    }
    if args.live {
        if args.live_addr.port() == 0 {
            return Err(BadInput("--live-addr needs a port (not 0)".into()).into());
        }
        std::net::TcpListener::bind(args.live_addr).map_err(|e| {
            BadInput(format!(
                "--live-addr {}: cannot listen there: {e}",
                args.live_addr
            ))
        })?;
    }
    Ok(())
}

/// The run's plots; a run that cannot be plotted is still a good run, so this only says why.
fn draw_plots(out_dir: &Path, record_every: u64) {
    if record_every == 0 {
        println!("  plots: none (--record-every 0 wrote no trajectories.csv)");
        return;
    }
    match plot_run(out_dir) {
        Ok(files) => println!(
            "  plots: {}, {}",
            shown(&files.trajectories),
            shown(&files.errors)
        ),
        Err(e) => eprintln!(
            "fleet: warning: no plots: {}",
            escaped_lines(&format!("{e:#}"))
        ),
    }
}

fn now_unix() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// `YYYYMMDD-HHMMSS-xxxx` (UTC), unique on the host: sortable by start time, with four hex
/// digits from the pid and the clock against two runs in one second.
fn run_id() -> String {
    let now = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default();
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

/// The scenario's name as the start of a folder name: ASCII letters, digits, '-' and '_' only,
/// at most 64 of them (a file name holds 255 bytes, and the run id follows).
fn file_safe(name: &str) -> String {
    name.chars()
        .take(64)
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The run's first program: `--controller` (or `--controller-bin`) over the scenario's
/// `[controller] command` (with `[[controllers]]` each group's `command`, and the flags are
/// refused); it, every group's and every scripted swap's must be a program that can be
/// started (checked before anything starts: exit 2 naming it).
fn choose_program(args: &RunArgs, scenario: &mut ResolvedScenario) -> Result<(), BadInput> {
    choose_program_from(
        args.controller.as_deref(),
        args.controller_bin.as_deref(),
        scenario,
    )
}

/// [`choose_program`] from the two flags' values (`fleet stress` takes the same flags and
/// passes them on to every size's `fleet run`).
pub(crate) fn choose_program_from(
    controller: Option<&str>,
    controller_bin: Option<&Path>,
    scenario: &mut ResolvedScenario,
) -> Result<(), BadInput> {
    let from_flag = match (controller, controller_bin) {
        (Some(text), _) => Some(("--controller", controller_arg::from_flag(text)?)),
        (None, Some(path)) => Some(("--controller-bin", controller_arg::from_bin(path)?)),
        (None, None) => None,
    };
    if scenario.explicit_groups {
        if let Some((flag, _)) = from_flag {
            return Err(BadInput(format!(
                "{flag}: the scenario has [[controllers]] (groups {}): each group names its \
                 own program (`command` in its [[controllers]] entry)",
                group_names(scenario)
            )));
        }
        for (i, g) in scenario.groups.iter().enumerate() {
            let key = format!("controllers[{i}] ({:?}).command", g.name);
            controller_arg::check_runnable(&g.program, &key)?;
        }
    } else {
        match from_flag {
            Some((flag, program)) => {
                controller_arg::check_runnable(&program, flag)?;
                scenario.controller_program = program;
            }
            None => {
                controller_arg::check_runnable(&scenario.controller_program, "controller.command")?
            }
        }
        // The one group's program is the run's.
        for g in &mut scenario.groups {
            g.program = scenario.controller_program.clone();
        }
    }
    for (i, swap) in scenario.swaps.iter().enumerate() {
        if let Some(program) = &swap.command {
            let key = format!("events[{i}].swap-controller.command");
            controller_arg::check_runnable(program, &key)?;
        }
    }
    Ok(())
}

/// `a, b`: the scenario's group names, for messages.
fn group_names(scenario: &ResolvedScenario) -> String {
    let names: Vec<&str> = scenario.groups.iter().map(|g| g.name.as_str()).collect();
    names.join(", ")
}

/// `--listen` and `--zenoh-config` belong to a run with a remote group (`host = "remote"`),
/// whose bridge they configure; the endpoint and the file (read bounded, never blocking, and
/// parsed) are checked before anything starts.
fn check_hosts(scenario: &ResolvedScenario, args: &RunArgs) -> Result<(), BadInput> {
    let remote = scenario.groups.iter().any(|g| !g.host.is_local());
    let default_listen = args.listen == fleet_remote::zconfig::DEFAULT_LISTEN;
    if !remote && (!default_listen || args.zenoh_config.is_some()) {
        return Err(BadInput(
            "--listen and --zenoh-config are for a run with a remote group (host = \"remote\"); \
             this scenario has none"
                .into(),
        ));
    }
    if let Some(file) = &args.zenoh_config {
        fleet_remote::zconfig::check_user_file(file).map_err(|e| BadInput(e.to_string()))?;
    }
    fleet_remote::zconfig::check_endpoint(&args.listen)
        .map_err(|e| BadInput(format!("--listen: {e}")))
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
    fn folder_names_are_short_and_plain() {
        assert_eq!(file_safe("park/../\x1b]0;x"), "park______0_x");
        assert_eq!(file_safe(&"é".repeat(300)).len(), 64);
    }

    #[test]
    fn run_ids_are_valid_domains() {
        let id = run_id();
        assert_eq!(id.len(), "20261212-184812-3f2a".len(), "{id}");
        fleet_protocol::domain::validate_domain(&id).unwrap();
    }
}
