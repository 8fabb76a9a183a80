//! `fleet-controller`'s command line: the standard arguments of a controller process. The
//! `fleet-controller` binary and `fleet __controller` (the manager starting its built-in
//! controller from its own executable) both parse [`Args`] and call [`execute`], which runs
//! the built-in controller through the same runtime as [`fleet_api::run`].

use std::process::ExitCode;

use clap::Parser;

use crate::builtin::Builtin;
use fleet_api::StandardArgs;

/// The built-in controller of the fleet: drives every robot's task — parking (the Lyapunov
/// parking law), trajectories (flatness tracking) and paths (flatness or pure pursuit), each
/// parked at its end — and answers every control tick with one command sample. It takes the
/// fleet from the description the sim publishes and its settings from --scenario's
/// [controller] table when given. With [[controllers]] it drives one controller group's
/// robots (--group NAME), reading every robot's state. `fleet run` starts it; by hand, start
/// it beside `fleet-sim --scenario FILE --domain D` with the same --domain (--scenario is
/// optional).
#[derive(Debug, Parser)]
#[command(name = "fleet-controller", version)]
pub struct Args {
    #[command(flatten)]
    pub standard: StandardArgs,
}

/// Runs the built-in controller as the whole process does: exit 0, 2 for bad input
/// (arguments, settings, a reference), 1 for a failed run, 128 + the signal (130, 143) when
/// SIGINT or SIGTERM ended it.
pub fn execute(args: &Args) -> ExitCode {
    fleet_api::execute("fleet-controller", &args.standard, Builtin::make)
}
