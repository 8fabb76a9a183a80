//! Write your own fleet controller: depend on `fleet-api` alone, implement [`Controller`],
//! hand it to [`run`].
//!
//! ```ignore
//! use fleet_api::{Controller, RobotCommand, Setup, Tick};
//!
//! struct Stop;
//!
//! impl Controller for Stop {
//!     fn step(&mut self, tick: &Tick, commands: &mut [RobotCommand]) {
//!         // commands[j] drives robot tick.group.robots[j]; each is preset to a stop.
//!     }
//! }
//!
//! fn main() -> std::process::ExitCode {
//!     fleet_api::run("stop-controller", |_setup: &Setup| Ok(Stop))
//! }
//! ```
//!
//! [`run`] is the whole controller process: the standard arguments ([`StandardArgs`]:
//! `--domain`, `--epoch`, `--group`, `--scenario`, `--scenario-sha256`, `--no-handover`,
//! `--set`, each with its `FLEET_*` environment variable), the iceoryx2 node and ports, the
//! fleet description from the wire, this epoch's settings, the state/command loop (epochs,
//! standby, handover, end of run), signals, cleanup and the exit code. A controller only
//! computes commands:
//!
//! * [`Controller::step`] gets each tick (its number, the simulated time, the [`Fleet`], its
//!   [`GroupInfo`] and the measured states where they lie in shared memory) and fills the
//!   loaned command sample, one command per robot of its group, every element preset to a
//!   stop command (`v = ω = 0`, no reference, task active, phase parking). It is called only
//!   while this controller is in charge of its group.
//! * [`Controller::state_format`], [`freeze`](Controller::freeze) and
//!   [`thaw`](Controller::thaw): its own state as bytes, handed to its successor at a live swap
//!   (only to one of the same format name and version), so that the swap is bumpless.
//! * [`Controller::rebuild`]: taking over mid-run with no state handed over (a crash, another
//!   format): rebuild it from the measured state.
//!
//! Controller groups: a scenario's `[[controllers]]` split the fleet into groups, each driven
//! by its own controller process (`--group NAME`, `FLEET_GROUP`; without it, the
//! description's only group). A controller reads every robot's state (`tick.states`, the
//! whole fleet, by robot id) but commands only its group's robots: `commands[j]` drives
//! robot `tick.group.robots[j]`. Index through `tick.group.robots`
//! ([`Tick::group_states`]). Without `[[controllers]]` there is one group with every robot
//! (`robots = 0..n`), so a controller that indexes `0..n` is right there unchanged.
//!
//! # What this crate exports, and why it still depends on `fleet-protocol`
//!
//! A small surface, each item documented where it is defined:
//! * the controller's side: [`Controller`], [`StateFormat`], [`Tick`], [`Setup`],
//!   [`GroupInfo`], [`run`] (and [`execute`] for a program that parses its own command line
//!   around [`StandardArgs`]), [`BadInput`] / [`bad_input`];
//! * the fleet it sees: [`Fleet`] — robots, tasks, limits, world, timing, the referee's
//!   tolerances, the groups and this epoch's settings; not the manager's supervision, scripted
//!   swaps, programs, hosts or remote settings — with the types of its fields ([`fleet`]);
//! * the wire a controller speaks ([`wire`]: the state and command elements, their headers,
//!   the handover's) and the services it opens ([`services`]: names, settings, openers), for
//!   a controller that runs its own loop;
//! * its standard arguments as one type ([`StandardArgs`]: the parse, and `to_args` /
//!   `to_env`, which the manager starts every controller with).
//!
//! These are re-exports of `fleet-protocol`'s definitions, not copies: the wire layout, the
//! services' iceoryx2 settings and the description's resolution with this epoch's settings
//! (the scenario's checks, shared with the sim and the manager) must be the very ones the sim
//! uses, and moving them beneath this crate would make a cycle with the scenario's resolution.
//! Nothing of the manager (supervision, swaps, events, status, control) is exported.

pub mod args;
mod bad_input;
mod controller;
pub mod fleet;
mod runtime;
pub mod services;
mod tick;
pub mod wire;

use std::process::ExitCode;

pub use args::{StandardArgs, Takeover};
pub use bad_input::{bad_input, BadInput};
pub use controller::{Controller, StateFormat};
pub use fleet::{Fleet, FleetGroup, Pose, RobotParams, RobotSpec, Task};
pub use tick::{GroupInfo, Setup, Tick};
pub use wire::{RobotCommand, RobotState, TaskPhase, TaskStatus};

/// Runs `make`'s controller as a fleet controller process named `name` (its `--help`, its
/// node, its messages), with the standard arguments; returns the exit code for `main`: 0,
/// 1 for a failed run, 2 for bad input (arguments, settings, an [`bad_input`] error of
/// `make`), 128 + the signal when SIGINT or SIGTERM ended it.
pub fn run<C: Controller>(name: &str, make: impl FnOnce(&Setup) -> anyhow::Result<C>) -> ExitCode {
    fleet_protocol::process::start("info");
    let args = args::parse(name, &format!("{name}: a fleet controller"));
    execute(name, &args, make)
}

/// [`run`] with the standard arguments already parsed: for a program whose own command line
/// flattens [`StandardArgs`] (as `fleet-controller`'s does), after its own process setup
/// (logging). Exit codes as [`run`]'s.
pub fn execute<C: Controller>(
    name: &str,
    args: &StandardArgs,
    make: impl FnOnce(&Setup) -> anyhow::Result<C>,
) -> ExitCode {
    runtime::execute(name, args, make)
}
