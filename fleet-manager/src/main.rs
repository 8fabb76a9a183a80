//! `fleet`: the fleet manager's command line; started as `fleet __sim …` or
//! `fleet __controller …`, the sim or the built-in controller of a run instead.

use std::process::ExitCode;

use clap::Parser;
use fleet_manager::cli::Cli;

fn main() -> ExitCode {
    if let Some(code) = fleet_manager::embedded::run_if_child() {
        return code;
    }
    // Zenoh (remote groups) warns of its own configuration choices (gossip off): errors only.
    fleet_protocol::process::start("warn,zenoh=error");
    let cli = Cli::parse();
    ExitCode::from(fleet_manager::commands::execute(cli))
}
