//! `fleet-sim`: the physics process of a fleet run (the CLI lives in `fleet_sim::cli`, shared
//! with `fleet __sim`).

use std::process::ExitCode;

use clap::Parser;
use fleet_sim::cli::{execute, Args};

fn main() -> ExitCode {
    fleet_protocol::process::start("info");
    execute(&Args::parse())
}
