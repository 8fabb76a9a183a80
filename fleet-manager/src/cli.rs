//! The command line of `fleet`: one clap struct per subcommand.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};
use fleet_protocol::scenario::Mode;

/// Multi-robot fleet simulator: rapier2d physics and per-robot controllers in separate
/// processes, exchanging state and commands over iceoryx2 shared memory.
#[derive(Debug, Parser)]
#[command(name = "fleet", version, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario: start the sim and the controller, supervise them, write the results.
    Run(RunArgs),
    /// Validate a scenario and print what it resolves to, without running anything.
    Check(CheckArgs),
    /// Remove what dead runs left in /dev/shm and iceoryx2's folders (runs clean up after
    /// themselves; this is for processes killed with SIGKILL, e.g. started by hand).
    Clean(CleanArgs),
}

#[derive(Debug, Args)]
pub struct CleanArgs {
    /// Also clean this domain (as given to fleet-sim / fleet-controller --domain); refused
    /// while a process of the domain is alive.
    #[arg(long)]
    pub domain: Vec<String>,
}

#[derive(Debug, Args)]
#[command(after_help = "Exit codes: 0 the run completed (every task done, or the duration \
    reached); 1 a process failed and the run could not complete; 2 bad input (CLI or scenario), \
    nothing started; 130 interrupted by Ctrl-C, 143 by SIGTERM (results so far still written).")]
pub struct RunArgs {
    /// Scenario file (TOML).
    #[arg(default_value = "configs/demo.toml")]
    pub scenario: PathBuf,
    /// Folder for the results (default: a new folder under runs/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The fleet's total size: the scenario's explicit robots stay, [fleet] generates the rest.
    #[arg(long)]
    pub robots: Option<usize>,
    /// Timing mode (default: the scenario's, itself lockstep by default).
    #[arg(long, value_enum)]
    pub mode: Option<ModeArg>,
    /// Record every K-th control tick in trajectories.csv; 0 turns it off.
    #[arg(long, default_value_t = 1, value_name = "K")]
    pub record_every: u64,
    /// Seconds to wait for the processes to start and the controller to answer its first tick.
    #[arg(long, default_value_t = 30.0, value_name = "SECONDS")]
    pub startup_timeout: f64,
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Resolve with this total fleet size.
    #[arg(long)]
    pub robots: Option<usize>,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ModeArg {
    /// The sim waits for each tick's commands: deterministic.
    Lockstep,
    /// Paced to the wall clock: late commands are deadline misses.
    Realtime,
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Self {
        match m {
            ModeArg::Lockstep => Mode::Lockstep,
            ModeArg::Realtime => Mode::Realtime,
        }
    }
}
