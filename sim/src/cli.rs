//! `fleet-sim`'s command line: its arguments and what a run of the process does with them.
//! The `fleet-sim` binary and `fleet __sim` (the manager starting the sim from its own
//! executable) both parse [`Args`] and call [`execute`], so the two behave the same.

use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;
use fleet_protocol::scenario::{self, Overrides};
use fleet_protocol::shutdown;
use fleet_protocol::sim_args::SimArgs;

use crate::run_loop::{self, SimConfig};
use crate::view::ViewConfig;

/// Physics process of a fleet run: steps the rapier2d world, publishes the fleet's state over
/// iceoryx2 at every control tick and applies the controllers' commands. Usually started by
/// `fleet run`; start it by hand beside `fleet-controller` with the same --scenario, --robots
/// and --domain: one controller per `[[controllers]]` group (`--group NAME`, under epoch
/// --epoch + g for the g-th group: 1, 2, ... by default).
#[derive(Debug, Parser)]
#[command(name = "fleet-sim", version)]
pub struct Args {
    /// Defined in the protocol crate, where the manager renders it into the sim's argv.
    #[command(flatten)]
    run: SimArgs,
}

/// Runs the sim as the whole process does: the run, then the domain released, the error chain
/// printed; exit 0, 2 for bad input, 1 for a failed run, 128 + signal when stopped by one.
pub fn execute(args: &Args) -> ExitCode {
    let result = run(args);
    fleet_protocol::node::release_domain_if_unused(&args.run.target.domain);
    match result {
        Ok(()) => match shutdown::requested() {
            Some(signal) => ExitCode::from(shutdown::exit_code_for(signal)),
            None => ExitCode::SUCCESS,
        },
        Err(e) => {
            use std::io::Write as _;
            // Not eprintln: stderr is the log file, and on a full disk that would panic.
            let _ = writeln!(std::io::stderr(), "fleet-sim: error: {e:#}");
            // Bad input: the scenario, or a --domain no domain can have.
            let bad_input = e.chain().any(|c| {
                c.is::<scenario::ScenarioError>() || c.is::<fleet_protocol::domain::DomainError>()
            });
            ExitCode::from(if bad_input { 2 } else { 1 })
        }
    }
}

fn run(args: &Args) -> Result<()> {
    let args = &args.run;
    args.target.check_domain().context("--domain")?;
    let overrides = Overrides {
        mode: args.mode,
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
