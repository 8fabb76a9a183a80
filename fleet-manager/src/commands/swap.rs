//! `fleet swap RUN`: hand a live run's control to a new controller process.

use std::time::Duration;

use anyhow::Result;
use fleet_protocol::scenario::groups::{self, GroupChoice};
use fleet_protocol::scenario::{raw::ControllerSection, settings, ControllerProgram};
use fleet_protocol::swap_verdict::SwapVerdict;
use fleet_protocol::wire::{get_text, put_text, SwapRequest, SCHEMA_VERSION, SWAP_TEXT_LEN};

use super::swap_client::{self, Outcome};
use super::{controller_arg, BadInput, EXIT_FAILED};
use crate::cli::SwapArgs;
use crate::registry;

/// How long `fleet swap` waits for the manager's answer beyond the run's startup timeout (the
/// manager answers once the new controller is in charge or has failed, within that timeout).
const ANSWER_MARGIN: Duration = Duration::from_secs(30);
/// The startup timeout assumed for a run whose record does not say it.
const DEFAULT_STARTUP_TIMEOUT: Duration = Duration::from_secs(30);

pub fn execute(args: &SwapArgs) -> Result<u8> {
    // The input is checked (and the file read) before the run is looked up or asked anything:
    // the manager only ever gets text that fits, never a path to read.
    let mut request = request(args, group_is_remote(args))?;
    let runs = registry::live_runs()?;
    let Some(run) = runs.iter().find(|r| r.id == args.run) else {
        let known: Vec<&str> = runs.iter().map(|r| r.id.as_str()).collect();
        return Err(BadInput(format!(
            "no live run '{}' on this host (live runs: {}; `fleet list` shows them)",
            args.run,
            if known.is_empty() {
                "none".to_owned()
            } else {
                known.join(", ")
            }
        ))
        .into());
    };
    check_group(args, run)?;
    if let Some(name) = &args.group {
        request
            .set_group(name)
            .map_err(|_| BadInput(format!("--group {name}: not a group name (too long)")))?;
    }

    let answer_timeout = run
        .startup_timeout_s
        .and_then(|s| Duration::try_from_secs_f64(s).ok())
        .unwrap_or(DEFAULT_STARTUP_TIMEOUT)
        + ANSWER_MARGIN
        // The answer waits for the old controller to hand over and exit.
        + crate::supervise::RETIRE_LIMIT;
    let reply = match swap_client::ask(run, request, answer_timeout)? {
        Outcome::Answered(reply) => reply,
        Outcome::Interrupted(signal) => {
            eprintln!(
                "fleet swap: interrupted: run {} may still carry out the swap (`fleet list` \
                 shows the epoch in charge)",
                run.id
            );
            return Ok(fleet_protocol::shutdown::exit_code_for(signal));
        }
    };
    let message = get_text(&reply.message, reply.message_len);
    // A value no manager sends reads as a failed swap.
    let verdict = SwapVerdict::from_wire(reply.verdict).unwrap_or(SwapVerdict::Failed);
    if verdict == SwapVerdict::Refused {
        return Err(BadInput(format!(
            "run {} refused the swap, nothing was started: {}",
            run.id,
            crate::escape::escaped_lines(&message)
        ))
        .into());
    }
    if verdict == SwapVerdict::InCharge {
        let group = args
            .group
            .as_ref()
            .map_or(String::new(), |g| format!(" of group {g}"));
        println!(
            "run {}: controller epoch {} is in charge{group} (was {}), from tick {}",
            run.id, reply.to_epoch, reply.from_epoch, reply.at_tick
        );
        if message != "swapped" {
            // In charge, but the handover went wrong (the old one hung or failed).
            eprintln!(
                "fleet swap: warning: {}",
                crate::escape::escaped_lines(&message)
            );
        }
        return Ok(0);
    }
    eprintln!(
        "fleet swap: the swap failed, epoch {} stays in charge: {}",
        reply.from_epoch,
        crate::escape::escaped_lines(&message)
    );
    Ok(EXIT_FAILED)
}

/// `--group` may be left out only when the run has one group, and must name one of the run's
/// (as its registry record lists them; the manager checks again).
fn check_group(args: &SwapArgs, run: &registry::RunRecord) -> Result<(), BadInput> {
    // A record without groups (an older run's) leaves the check to the manager.
    if run.groups.is_empty() {
        return Ok(());
    }
    let names: Vec<&str> = run.groups.iter().map(|g| g.name.as_str()).collect();
    match groups::choose(&names, args.group.as_deref()) {
        Ok(_) => Ok(()),
        Err(GroupChoice::Ambiguous { names }) => Err(BadInput(format!(
            "run {} has groups {}: say which to swap with --group NAME",
            run.id,
            groups::group_names(&names)
        ))),
        Err(GroupChoice::Unknown { name, names }) => Err(BadInput(format!(
            "--group {name}: run {} has no such group (its groups: {})",
            run.id,
            groups::group_names(&names)
        ))),
    }
}

/// Whether the group `fleet swap` names (or the run's only one) is on another host, by the
/// run's record (false when the run or its groups are not found: the lookup after says so).
fn group_is_remote(args: &SwapArgs) -> bool {
    let Ok(runs) = registry::live_runs() else {
        return false;
    };
    let Some(run) = runs.iter().find(|r| r.id == args.run) else {
        return false;
    };
    let names: Vec<&str> = run.groups.iter().map(|g| g.name.as_str()).collect();
    groups::choose(&names, args.group.as_deref())
        .ok()
        .and_then(|g| run.groups.get(g))
        .is_some_and(|g| g.host == "remote")
}

/// The swap request: `--set` lines, the `[controller]` table of `--scenario FILE` (read
/// here, a regular file of bounded size, checked against the schema) and the program
/// (`--controller`, else that table's `command`; checked here to exist), each within the
/// wire's [`SWAP_TEXT_LEN`] bytes: what does not fit is refused, never cut.
fn request(args: &SwapArgs, remote: bool) -> Result<SwapRequest, BadInput> {
    for set in &args.sets {
        if !set.contains('=') {
            return Err(BadInput(format!(
                "--set {set}: expected KEY=VALUE, e.g. controller.parking.k1=0.8"
            )));
        }
        if set.contains(['\n', '\r']) {
            return Err(BadInput(format!("--set {set:?}: must be one line")));
        }
        settings::check_swap_setting(set).map_err(|why| BadInput(format!("--set {set}: {why}")))?;
    }
    // A remote group's `--controller` names a program on its host: its join resolves and
    // checks it there.
    let mut program = match &args.controller {
        Some(text) if remote => Some((controller_arg::words_of_flag(text)?, String::new())),
        Some(text) => Some((controller_arg::from_flag(text)?, "--controller".to_owned())),
        None => None,
    };
    let controller = match &args.scenario {
        Some(path) => {
            let bad = |e: &dyn std::fmt::Display| BadInput(format!("--scenario {e}"));
            let mut table = settings::read_controller_table(path).map_err(|e| bad(&e))?;
            // The file's program, relative to its folder, unless --controller names one; it
            // travels apart from the settings.
            if let Some(value) = table.remove("command") {
                let named = ControllerProgram::from_value(&value)
                    .map_err(|e| bad(&format!("{}: `controller.command`: {e}", path.display())))?;
                let folder = path.parent().unwrap_or(std::path::Path::new("."));
                let folder = std::path::absolute(folder).map_err(|e| bad(&e))?;
                let key = format!("{}: controller.command", path.display());
                program.get_or_insert((named.resolved_in(&folder), key));
            }
            let checked = toml::Value::Table(table.clone()).try_into::<ControllerSection>();
            let at = path.display();
            checked.map_err(|e| bad(&format!("{at}: [controller]: {}", e.message())))?;
            let mut doc = toml::Table::new();
            doc.insert("controller".into(), toml::Value::Table(table));
            Some(toml::to_string(&doc).map_err(|e| bad(&e))?)
        }
        None => None,
    };
    let mut request = SwapRequest {
        schema_version: SCHEMA_VERSION,
        controller_len: 0,
        sets_len: 0,
        command_len: 0,
        controller: [0; SWAP_TEXT_LEN],
        sets: [0; SWAP_TEXT_LEN],
        command: [0; SWAP_TEXT_LEN],
        group_len: 0,
        group: [0; fleet_protocol::wire::GROUP_NAME_LEN],
    };
    if let Some((program, named)) = &program {
        let named = match named.as_str() {
            "" => "--controller",
            _ => {
                controller_arg::check_runnable(program, named)?;
                named
            }
        };
        let json = program.to_json().to_string();
        request.command_len = put_text(&mut request.command, &json).map_err(|e| {
            BadInput(format!(
                "{named}: the command is {} bytes as JSON, over the {SWAP_TEXT_LEN}-byte limit \
                 of a swap request",
                e.len
            ))
        })?;
    }
    if let Some(text) = &controller {
        request.controller_len = put_text(&mut request.controller, text).map_err(|e| {
            BadInput(format!(
                "--scenario: its [controller] table is {} bytes as TOML, over the {SWAP_TEXT_LEN}-byte \
                 limit of a swap request: give fewer settings",
                e.len
            ))
        })?;
    }
    request.sets_len = put_text(&mut request.sets, &args.sets.join("\n")).map_err(|e| {
        BadInput(format!(
            "--set: the settings are {} bytes, over the {SWAP_TEXT_LEN}-byte limit of a swap \
             request (nothing was sent): give fewer or shorter settings",
            e.len
        ))
    })?;
    Ok(request)
}
