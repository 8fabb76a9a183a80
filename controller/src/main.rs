//! `fleet-controller`: runs every robot's control law against the sim's state, over iceoryx2.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;
use fleet_controller::node::{self, ControllerConfig, Stop};
use fleet_protocol::scenario::{self, Overrides};
use fleet_protocol::shutdown;

/// Controller process of a fleet run: subscribes to the sim's state, runs the parking law for
/// every robot, and publishes one command sample per control tick. Usually started by `fleet
/// run`; start it by hand beside `fleet-sim` with the same --scenario, --robots and --domain.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// Scenario file (TOML) — the same one the sim runs.
    #[arg(long)]
    scenario: PathBuf,
    /// iceoryx2 domain of the run (the sim's --domain).
    #[arg(long)]
    domain: String,
    /// Fleet size, as given to the sim.
    #[arg(long)]
    robots: Option<usize>,
    /// Epoch this controller publishes under; the sim applies only the active epoch.
    #[arg(long, default_value_t = 1)]
    epoch: u32,
}

fn main() -> ExitCode {
    shutdown::install();
    fleet_protocol::node::quiet_iceoryx2_logs();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("FLEET_LOG")
                .unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .with_target(false)
        .init();
    let args = Args::parse();
    match run(&args) {
        Ok(stop) => {
            tracing::info!(?stop, "controller stopped");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("fleet-controller: error: {e:#}");
            ExitCode::from(if e.is::<scenario::ScenarioError>() { 2 } else { 1 })
        }
    }
}

fn run(args: &Args) -> Result<Stop> {
    fleet_protocol::domain::validate_domain(&args.domain).context("--domain")?;
    let overrides = Overrides {
        robots: args.robots,
        mode: None,
        ..Default::default()
    };
    let scenario = scenario::load(&args.scenario, &overrides)?;
    node::run(&ControllerConfig {
        scenario,
        domain: args.domain.clone(),
        epoch: args.epoch,
    })
}
