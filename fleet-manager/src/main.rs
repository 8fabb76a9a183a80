//! `fleet`: the fleet manager's command line.

use std::process::ExitCode;

use clap::Parser;
use fleet_manager::cli::Cli;

fn main() -> ExitCode {
    fleet_protocol::process::start("warn");
    let cli = Cli::parse();
    ExitCode::from(fleet_manager::commands::execute(cli))
}
