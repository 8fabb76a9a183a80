//! `fleet-controller`: runs every robot's control law against the sim's state, over iceoryx2
//! (the CLI lives in `fleet_controller::cli`, shared with `fleet __controller`).

use std::process::ExitCode;

use clap::Parser;
use fleet_controller::cli::{execute, Args};

fn main() -> ExitCode {
    fleet_protocol::process::start("info");
    execute(&Args::parse())
}
