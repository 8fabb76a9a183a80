//! `fleet-sim`'s command line: its arguments and what a run of the process does with them.
//! The `fleet-sim` binary and `fleet __sim` (the manager starting the sim from its own
//! executable) both parse [`Args`] and call [`execute`], so the two behave the same.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Parser, ValueEnum};
use fleet_protocol::cli::RunTarget;
use fleet_protocol::scenario::{self, Mode, Overrides};
use fleet_protocol::shutdown;

use crate::run_loop::{self, SimConfig};
use crate::view::ViewConfig;

/// Physics process of a fleet run: steps the rapier2d world, publishes the fleet's state over
/// iceoryx2 at every control tick and applies the controller's commands. Usually started by
/// `fleet run`; start it by hand beside `fleet-controller` with the same --scenario, --robots
/// and --domain.
#[derive(Debug, Parser)]
#[command(name = "fleet-sim", version)]
pub struct Args {
    #[command(flatten)]
    target: RunTarget,
    /// Timing mode (default: the scenario's).
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
    /// Folder for trajectories.csv and summary.json (created if missing).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Record every K-th control tick in trajectories.csv; 0 turns it off.
    #[arg(long, default_value_t = 1)]
    record_every: u64,
    /// Record the run as an MCAP file for Foxglove (refused if the file exists).
    #[arg(long, value_name = "FILE.mcap")]
    mcap: Option<PathBuf>,
    /// Record every K-th control tick in the MCAP file and the live view.
    #[arg(long, default_value_t = 1, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    mcap_every: u64,
    /// Serve the run live over the Foxglove WebSocket protocol on this address.
    #[arg(long, value_name = "HOST:PORT")]
    live: Option<std::net::SocketAddr>,
    /// Seconds to wait for a controller to connect and answer the first tick (more than 0, at
    /// most 86400).
    #[arg(long, default_value_t = 60.0, value_name = "SECONDS",
          value_parser = fleet_protocol::ranges::timeout_flag)]
    startup_timeout: f64,
    /// Controller epoch whose commands are applied (1 or more; 0 means "none" on the wire).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    epoch: u32,
    /// Wait at each scripted swap of the scenario ([[events]]) until a manager brings in the
    /// new controller (`fleet run` passes this; without it the sim ignores [[events]]).
    #[arg(long)]
    await_swaps: bool,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ModeArg {
    Lockstep,
    Realtime,
}

/// Runs the sim as the whole process does: the run, then the domain released, the error chain
/// printed; exit 0, 2 for bad input, 1 for a failed run, 128 + signal when stopped by one.
pub fn execute(args: &Args) -> ExitCode {
    let result = run(args);
    fleet_protocol::node::release_domain_if_unused(&args.target.domain);
    match result {
        Ok(()) => match shutdown::requested() {
            Some(signal) => ExitCode::from(shutdown::exit_code_for(signal)),
            None => ExitCode::SUCCESS,
        },
        Err(e) => {
            use std::io::Write as _;
            // Not eprintln: stderr is the log file, and on a full disk that would panic.
            let _ = writeln!(std::io::stderr(), "fleet-sim: error: {e:#}");
            ExitCode::from(if e.is::<scenario::ScenarioError>() {
                2
            } else {
                1
            })
        }
    }
}

fn run(args: &Args) -> Result<()> {
    args.target.check_domain().context("--domain")?;
    let overrides = Overrides {
        mode: args.mode.map(|m| match m {
            ModeArg::Lockstep => Mode::Lockstep,
            ModeArg::Realtime => Mode::Realtime,
        }),
        ..args.target.overrides()
    };
    let scenario = args.target.load(&overrides)?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let (summary, counters) = run_loop::run(&SimConfig {
        scenario,
        domain: args.target.domain.clone(),
        out_dir: args.out.clone(),
        record_every: args.record_every,
        view: ViewConfig {
            mcap: args.mcap.clone(),
            every: args.mcap_every,
            live: args.live,
        },
        startup_timeout: Duration::from_secs_f64(args.startup_timeout),
        active_epoch: args.epoch,
        await_swaps: args.await_swaps,
    })?;
    tracing::info!(
        ticks = summary.ticks,
        sim_time_s = summary.sim_time_s,
        realtime_factor = format!("{:.2}", summary.realtime_factor),
        all_done = summary.all_done,
        ended_by = %summary.ended_by,
        ignored = ?counters.ignored,
        "sim finished"
    );
    Ok(())
}
