//! One file per subcommand; each returns the process's exit code.

mod check;
mod clean;
mod compare;
mod controller_arg;
mod join;
mod list;
pub mod plot;
pub(crate) mod run;
pub(crate) mod run_summary;
mod scenario_arg;
mod stress;
mod swap;
mod swap_client;
mod sweep;

use fleet_protocol::ScenarioError;

use crate::cli::{Cli, Command};
use crate::escape::escaped_lines;

/// Exit code for bad input (CLI or scenario): nothing was started.
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code when a process failed and the run could not complete.
pub const EXIT_FAILED: u8 = 1;

/// An error that is the user's input, not a failure of the fleet (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

pub fn execute(cli: Cli) -> u8 {
    let result = match cli.command {
        Command::Run(args) => run::execute(&args),
        Command::Check(args) => check::execute(&args),
        Command::Clean(args) => clean::execute(&args),
        Command::Swap(args) => swap::execute(&args),
        Command::List => list::execute(),
        Command::Stress(args) => stress::execute(&args),
        Command::Plot(args) => plot::execute(&args),
        Command::Compare(args) => compare::execute(&args),
        Command::Join(args) => join::execute(&args),
        Command::Sweep(args) => sweep::execute(&args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            // The message may quote input (a path, a name, a log): no raw control characters.
            let message = format!("{e:#}");
            eprintln!("fleet: error: {}", escaped_lines(&message));
            if e.is::<ScenarioError>() || e.is::<BadInput>() {
                EXIT_BAD_INPUT
            } else {
                EXIT_FAILED
            }
        }
    }
}
