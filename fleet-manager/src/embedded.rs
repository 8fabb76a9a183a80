//! The sim and the built-in controller run from `fleet`'s own executable: `fleet run` starts
//! `fleet __sim ARGS…` and `fleet __controller ARGS…` as its child processes, so an installed
//! `fleet` needs nothing beside it. The subcommands are hidden (not in `fleet --help`) and take
//! exactly the arguments of `fleet-sim` and `fleet-controller`, which stay for running by hand.

use std::ffi::{CString, OsString};
use std::process::ExitCode;

use clap::Parser;

/// The hidden subcommand that runs the sim.
pub const SIM: &str = "__sim";
/// The hidden subcommand that runs the built-in controller.
pub const CONTROLLER: &str = "__controller";

/// If this process was started as the sim or the controller (`fleet __sim …`), runs it and
/// returns its exit code; otherwise `None` and `fleet` goes on as the manager.
pub fn run_if_child() -> Option<ExitCode> {
    let mut args = std::env::args_os();
    let _exe = args.next();
    let subcommand = args.next()?;
    let rest: Vec<OsString> = args.collect();
    if subcommand == SIM {
        Some(run_as("fleet-sim", rest, |argv| {
            fleet_sim::cli::execute(&fleet_sim::cli::Args::parse_from(argv))
        }))
    } else if subcommand == CONTROLLER {
        Some(run_as("fleet-controller", rest, |argv| {
            fleet_controller::cli::execute(&fleet_controller::cli::Args::parse_from(argv))
        }))
    } else {
        None
    }
}

/// Becomes the process `name` (its name in `ps`, `top` and /proc/PID/comm, its log level),
/// then parses `rest` as that program's arguments and runs it.
fn run_as(
    name: &str,
    rest: Vec<OsString>,
    run: impl FnOnce(Vec<OsString>) -> ExitCode,
) -> ExitCode {
    set_process_name(name);
    fleet_protocol::process::start("info");
    let argv = std::iter::once(OsString::from(name)).chain(rest).collect();
    run(argv)
}

/// Sets the calling thread's name, which for the main thread is the process's name (the
/// kernel keeps 15 bytes). Threads started later inherit it unless they name themselves.
fn set_process_name(name: &str) {
    let Ok(name) = CString::new(name) else {
        return;
    };
    // SAFETY: PR_SET_NAME reads a NUL-terminated string that outlives the call.
    unsafe { libc::prctl(libc::PR_SET_NAME, name.as_ptr(), 0, 0, 0) };
}
