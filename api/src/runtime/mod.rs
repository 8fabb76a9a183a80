//! What a controller process does around its [`Controller`]: this epoch's settings
//! ([`settings`]) over the standard arguments ([`crate::args`]), the node, the fleet from the
//! wire ([`description`]), the ports ([`ports`], [`handover`]), the state/command loop
//! ([`exchange`]), signals, cleanup and the exit code ([`execute`]).

mod description;
mod exchange;
mod handover;
mod ports;
mod settings;
mod takeover;

use std::io::Write as _;
use std::process::ExitCode;

use anyhow::{Context, Result};
use fleet_protocol::domain::validate_domain;
use fleet_protocol::node::create_node;
use fleet_protocol::ScenarioError;
use tracing::info;

use crate::args::StandardArgs;
use crate::{BadInput, Controller, GroupInfo, Setup};

/// Why a controller stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The sim said the run is over.
    EndOfRun,
    /// The sim's state publisher went away.
    SimGone,
    /// SIGINT or SIGTERM.
    Signal(i32),
    /// Another epoch took over; this controller handed its state over.
    Deactivated,
}

/// Runs the controller process: the run, then the domain released if nothing else uses it,
/// the error chain printed; exit 0, 2 for bad input, 1 for a failed run, 128 + the signal
/// (130, 143) when SIGINT or SIGTERM ended it.
pub fn execute<C: Controller>(
    name: &str,
    args: &StandardArgs,
    make: impl FnOnce(&Setup) -> Result<C>,
) -> ExitCode {
    let result = run(name, args, make);
    fleet_protocol::node::release_domain_if_unused(&args.domain);
    match result {
        Ok(stop) => {
            info!(?stop, "controller stopped");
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
            // Not eprintln: stderr is the log file, and on a full disk that would panic.
            let _ = writeln!(std::io::stderr(), "{name}: error: {e:#}");
            ExitCode::from(if is_bad_input(&e) { 2 } else { 1 })
        }
    }
}

/// Settings, scenario files, a `--domain` no domain can have, and `make`'s [`BadInput`].
fn is_bad_input(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.is::<ScenarioError>()
            || c.is::<BadInput>()
            || c.is::<fleet_protocol::domain::DomainError>()
    })
}

fn run<C: Controller>(
    name: &str,
    args: &StandardArgs,
    make: impl FnOnce(&Setup) -> Result<C>,
) -> Result<Stop> {
    validate_domain(&args.domain).context("--domain")?;
    args.check_schema()?;
    let takeover = args.takeover()?;
    let overrides = settings::overrides(args)?;
    let node = create_node(&args.domain, &format!("{name}-e{}", args.epoch))?;
    let mut fleet = match description::receive(&node, &overrides)? {
        Ok(fleet) => fleet,
        Err(signal) => return Ok(Stop::Signal(signal)),
    };
    let own = args.group_index(&fleet)?;
    description::own_group_avoidance(&mut fleet, own);
    let group = GroupInfo::of(&fleet, own);
    let setup = Setup {
        fleet,
        epoch: args.epoch,
        domain: args.domain.clone(),
        group,
    };
    let mut controller = make(&setup)?;
    let groups = setup.fleet.groups.len();
    let (name, robots) = (&setup.group.name, setup.group.robots.len());
    let mut ports = ports::Ports::open(&node, name, groups, robots)?;
    let handover = handover::Handover::open(&node, name, robots, &controller)?;
    info!(
        group = %name,
        robots,
        fleet = setup.fleet.robots.len(),
        epoch = args.epoch,
        domain = %args.domain,
        "controller ready"
    );
    exchange::run(&mut controller, &setup, &mut ports, &handover, takeover)
    // The ports drop here, before the node.
}
