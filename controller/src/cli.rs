//! `fleet-controller`'s command line: its arguments and what a run of the process does with
//! them. The `fleet-controller` binary and `fleet __controller` (the manager starting its
//! built-in controller from its own executable) both parse [`Args`] and call [`execute`].

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;
use fleet_protocol::cli::RunTarget;
use fleet_protocol::scenario::{self, Overrides};

use crate::node::{self, ControllerConfig, Stop, Takeover};

/// Controller process of a fleet run: subscribes to the sim's state, runs the parking law for
/// every robot, and publishes one command sample per control tick. Usually started by `fleet
/// run`; start it by hand beside `fleet-sim` with the same --scenario, --robots and --domain.
#[derive(Debug, Parser)]
#[command(name = "fleet-controller", version)]
pub struct Args {
    #[command(flatten)]
    target: RunTarget,
    /// Epoch this controller publishes under (1 or more); the sim applies only the active epoch.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    epoch: u32,
    /// Take the [controller] settings from this file instead of the scenario's.
    #[arg(long, value_name = "FILE")]
    controller_settings: Option<PathBuf>,
    /// Taking over from a controller that died: rebuild the task state from the measured state
    /// instead of waiting for a handover.
    #[arg(long)]
    no_handover: bool,
}

/// Runs the controller as the whole process does: the run, then the domain released, the error
/// chain printed; exit 0, 2 for bad input (scenario, reference), 1 for a failed run, 128 +
/// the signal (130, 143) when SIGINT or SIGTERM ended it.
pub fn execute(args: &Args) -> ExitCode {
    let result = run(args);
    fleet_protocol::node::release_domain_if_unused(&args.target.domain);
    match result {
        Ok(stop) => {
            tracing::info!(?stop, "controller stopped");
            match stop {
                // Ended by a signal: 130/143, as fleet-sim, so that it is not taken for a
                // controller that was asked to stop.
                Stop::Signal(signal) => {
                    ExitCode::from(fleet_protocol::shutdown::exit_code_for(signal))
                }
                _ => ExitCode::SUCCESS,
            }
        }
        Err(e) => {
            use std::io::Write as _;
            // Not eprintln: stderr is the log file, and on a full disk that would panic.
            let _ = writeln!(std::io::stderr(), "fleet-controller: error: {e:#}");
            let bad_input =
                e.is::<scenario::ScenarioError>() || e.is::<crate::task::ReferenceError>();
            ExitCode::from(if bad_input { 2 } else { 1 })
        }
    }
}

fn run(args: &Args) -> Result<Stop> {
    args.target.check_domain().context("--domain")?;
    let overrides = Overrides {
        controller_from: args.controller_settings.clone(),
        ..args.target.overrides()
    };
    let scenario = args.target.load(&overrides)?;
    node::run(&ControllerConfig {
        scenario,
        domain: args.target.domain.clone(),
        epoch: args.epoch,
        takeover: if args.no_handover {
            Takeover::Rebuild
        } else {
            Takeover::Handover
        },
    })
}
