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
    /// Hand a live run's control to a new controller process (new settings, a new build, or
    /// another program: --controller), without stopping the simulation.
    Swap(SwapArgs),
    /// List the runs alive on this host: their ids, sizes, the controller epoch in charge and its
    /// program.
    List,
    /// Run a scenario in realtime at growing fleet sizes (a doubling ramp from --start, 1000,
    /// up to --max-robots, 64000, then bisection) and find the largest that holds real time (a
    /// whole run that exited 0 and ended by its duration, zero deadline misses, zero sim
    /// overruns, no controller restart), with the built-in controller or --controller; writes
    /// DIR/stress.json. A scenario that cannot run in realtime is refused up front.
    Stress(StressArgs),
    /// Draw a finished run: RUN_DIR/trajectories.png (arena, paths, goals, failures, robots that
    /// collided) and RUN_DIR/errors.png (error to goal or reference over time). `fleet run` does
    /// this itself at the end unless --no-plot.
    Plot(PlotArgs),
    /// Run a study (studies/*.toml: a scenario over settings and seeds): every cell × seed as
    /// its own lockstep `fleet run` in DIR/runs/, several at once, then DIR/study.csv (a row
    /// per run), cells.csv (mean, sd, min, max per cell), timings.csv, study.json and
    /// study.png. Run again, it skips the runs already done with the same scenario.
    Sweep(SweepArgs),
    /// Compare finished runs: their referee's metrics side by side, each run's difference from
    /// the first and whether it is better, on the terminal and in DIR/compare.csv; their paths
    /// and errors over time overlaid in DIR/compare.png. Given study folders (`fleet sweep`'s,
    /// with study.csv), compares them cell by cell.
    Compare(CompareArgs),
    /// Remove what dead runs and killed joins left in /dev/shm and iceoryx2's folders (runs
    /// clean up after themselves; this is for processes killed with SIGKILL, e.g. started by
    /// hand).
    Clean(CleanArgs),
    /// Run a remote group (`host = "remote"`) of a run on another host: connect to the run's
    /// bridge (Zenoh), mirror its fleet in a local iceoryx2 domain and run the group's
    /// controller here, unchanged; a lost link stops the controller and joins again. Exit 0
    /// when the run ended, 1 when it was refused or the link stayed lost for --give-up, 2 for
    /// bad input (a secret file others may read, a malformed endpoint).
    Join(JoinArgs),
}

/// `fleet join` (commands/join.rs).
#[derive(Debug, Args)]
pub struct JoinArgs {
    /// The run's bridge: the endpoint `fleet run` printed (tcp/HOST:PORT; tls/HOST:PORT only
    /// in a build with Zenoh's transport_tls feature).
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: String,
    /// The remote group to run (a `[[controllers]]` name with host = "remote").
    #[arg(long, value_name = "NAME")]
    pub group: String,
    /// The controller program ("CMD ARGS", or `builtin`, the default): run with the standard
    /// arguments (--domain, --epoch, --group, --scenario, --scenario-sha256).
    #[arg(long, value_name = "CMD ARGS")]
    pub controller: Option<String>,
    /// The run's secret (64 hex digits; only its owner may read it). Without it: the secret of
    /// the run on this host whose bridge listens on --connect.
    #[arg(long, value_name = "FILE", env = "FLEET_SECRET_FILE")]
    pub secret_file: Option<PathBuf>,
    /// A Zenoh config file (JSON5) read first (TLS files, buffers); fleet's keys win: the
    /// endpoint, scouting (off), the link protocol, the lease and the authentication.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Seconds to find the run's secret on this host (without --secret-file), connect and be
    /// welcomed (more than 0, at most 86400).
    #[arg(long, default_value_t = 30.0, value_name = "SECONDS",
          value_parser = fleet_protocol::ranges::timeout_flag)]
    pub timeout: f64,
    /// Seconds to keep trying to join again after the link to the run is lost (its controller
    /// is stopped meanwhile; more than 0, at most 86400); then exit 1.
    #[arg(long, default_value_t = 60.0, value_name = "SECONDS",
          value_parser = fleet_protocol::ranges::timeout_flag)]
    pub give_up: f64,
    /// Folder for the join's files (the frozen scenarios, the controllers' logs); default
    /// runs/join-<group>-<pid>.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// Exit codes: 0 the new controller is in charge; 1 it failed to come up (the old one stays
/// in charge, and the message says why: it exited, the sim refused its samples, or it did not
/// take over within the run's startup timeout); 2 bad input (no such run, malformed --set,
/// settings the run refuses, e.g. a negative gain, a --controller program that does not exist:
/// nothing was started); also 1 when another swap is in progress or every client slot stays
/// taken for 5 s ("busy", try again) and when the run dies before it answers; 130 on Ctrl-C
/// (the run may still carry the swap out).
#[derive(Debug, Args)]
pub struct SwapArgs {
    /// The run's id, as `fleet run` printed it (`fleet list` shows the live runs).
    pub run: String,
    /// Take the new controller's [controller] settings from this file (read here: a regular
    /// file; its [controller] table is sent to the run and must fit 2048 bytes as TOML).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Override one controller setting, e.g. --set controller.parking.k1=0.8 (repeatable; all
    /// of them together must fit 2048 bytes).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Swap to another program: "CMD ARGS" split like a shell would (relative paths against
    /// the current folder, checked here to exist), or `builtin` for the built-in controller.
    /// Without it: the program of the controller in charge (or the `[controller] command` of
    /// --scenario FILE, relative to FILE's folder). For a remote group it names a program on
    /// the group's host, found there by its `fleet join` (against its folder and PATH).
    #[arg(long, value_name = "CMD ARGS")]
    pub controller: Option<String>,
    /// The controller group to swap (a `[[controllers]]` name; `fleet list` shows them). It may
    /// be left out only when the run has one group; the other groups keep driving.
    #[arg(long, value_name = "NAME")]
    pub group: Option<String>,
}

#[derive(Debug, Args)]
#[command(
    after_help = "Exit codes: 0 the sizes ran (whether each held real time is in the \
    table, the last line and stress.json); 1 stress itself failed (e.g. it cannot write \
    stress.json); 2 bad input (a flag out of range, --start above --max-robots, a scenario or \
    controller that fleet run would refuse), nothing run; 130 interrupted by Ctrl-C, 143 by \
    SIGTERM (the sizes so far are reported)."
)]
pub struct StressArgs {
    /// Scenario file (TOML); its fleet is resized with --robots. Default: ./configs/stress.toml
    /// if it is there, else the stress scenario built into fleet.
    pub scenario: Option<PathBuf>,
    /// Fleet sizes to run, instead of the ramp (comma-separated total sizes, as in fleet run,
    /// each 1 to 100000), in the order given.
    #[arg(long, value_delimiter = ',', value_name = "N,N,...",
          conflicts_with_all = ["start", "max_robots"])]
    pub robots: Vec<usize>,
    /// The ramp's first fleet size (1 to 100000, at most --max-robots); the ramp doubles it
    /// until a size does not hold real time or the next would pass --max-robots.
    #[arg(long, default_value_t = RAMP_START, value_name = "N",
          value_parser = fleet_size_flag)]
    pub start: usize,
    /// The ramp's cap: its largest fleet size (1 to 100000). The ramp runs it last when
    /// doubling would pass it, and stops there ("all sizes held … up to --max-robots N").
    #[arg(long, default_value_t = RAMP_CAP, value_name = "N",
          value_parser = fleet_size_flag)]
    pub max_robots: usize,
    /// The controller program to stress, as `fleet run --controller` takes it: "CMD ARGS"
    /// split like a shell would, run without one (relative paths against the current folder),
    /// or `builtin` (the default: the scenario's `[controller] command`, else the built-in
    /// one). Checked before any size runs; every size's `fleet run` gets it.
    #[arg(long, value_name = "CMD ARGS", conflicts_with = "controller_bin")]
    pub controller: Option<String>,
    /// The controller program as one path (an alias of --controller for a program without
    /// arguments).
    #[arg(long, value_name = "PATH")]
    pub controller_bin: Option<PathBuf>,
    /// Simulated (= wall-clock) seconds per size (more than 0, at most 86400).
    #[arg(long, default_value_t = 10.0, value_name = "SECONDS",
          value_parser = fleet_protocol::ranges::duration_flag)]
    pub seconds: f64,
    /// Folder for stress.json and each size's run (default: a new folder under runs/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Core placement of the sim and the controllers (as `fleet run --pin`; `spread`: a core
    /// per controller group).
    #[arg(long, value_enum, default_value_t = Pin::None)]
    pub pin: Pin,
}

/// `fleet stress`'s ramp starts at this fleet size unless `--start` says otherwise.
pub const RAMP_START: usize = 1000;
/// … and stops at this one unless `--max-robots` says otherwise.
pub const RAMP_CAP: usize = 64_000;

/// A clap value parser for a fleet size (`fleet stress --start`, `--max-robots`): a whole
/// number of robots from 1 to the limit of a run.
fn fleet_size_flag(text: &str) -> Result<usize, String> {
    let max = fleet_protocol::scenario::limits::MAX_ROBOTS;
    let n: usize = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number of robots"))?;
    if (1..=max).contains(&n) {
        Ok(n)
    } else {
        Err(format!("must be a fleet size in [1, {max}], got {n}"))
    }
}

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// A run's results folder (with summary.json and trajectories.csv).
    pub run_dir: PathBuf,
}

/// `fleet compare` (commands/compare.rs).
#[derive(Debug, Args)]
#[command(
    after_help = "The table has a row per metric (all_done, done, makespan_s, \
    position_error_mean_m, position_error_max_m, tracking_rms_m, collisions, min_clearance_m), \
    a column per run named by its folder (with its parents where two folders share a name, \
    \"#2\" for a folder given twice), and per run after the first its difference from the \
    first, B − A, to the values' precision, with \"better\", \"worse\" or \"same\" (fewer \
    collisions, a shorter makespan, smaller errors are better; more robots done, all done, a \
    larger clearance are better; a makespan gets no verdict, \"(done differs)\", between runs \
    that did not finish as many robots). A metric that does not apply to a run (no robot done: no \
    makespan; no tracking task: no tracking RMS) is \"—\" on the terminal and empty in \
    compare.csv, and has no difference. compare.csv holds the same rows: metric, a column per \
    run, then per later run \"<B> - <A>\" and \"<B> vs <A>\", values written exactly (the \
    same bits give the same text, the same runs the same bytes). The picture needs every \
    run's trajectories.csv; without one (a run made with --record-every 0) only the table and \
    compare.csv are written, and fleet says so.\n\nStudies: when every folder holds a \
    study.csv (and no summary.json), each is read as a study: a row per run with the columns \
    run, the varied settings, seed, status, why, then the metrics. A cell is a combination \
    of the settings' values; per cell the table gives how many of each study's runs finished \
    and each metric's mean over those runs (all_done's mean: the fraction of runs with every \
    robot done), with the differences from the first study; compare.csv has the settings' \
    columns first, then a runs_finished row and the metric rows per cell. The studies must \
    vary the same settings; a cell only one study has is shown with \"—\" for the others. \
    No picture is drawn for studies.\n\nExit codes: 0 compared; 1 a file could \
    not be written; 2 bad input, nothing written: fewer than two folders, a folder that does \
    not exist, or that is not a finished run (no summary.json, or a summary of a run that \
    ended by interrupted, controller-failed, sim-failed, …: its metrics are of part of a run, \
    so it is refused, naming the folder and why), or a trajectories.csv that cannot be read; \
    for studies, a study.csv that cannot be read or is not a study's (the line and why), \
    studies that vary different settings, or study folders mixed with run folders."
)]
pub struct CompareArgs {
    /// Two or more results folders of finished runs (`fleet run --out DIR`), each with its
    /// summary.json (and trajectories.csv for the picture), or two or more study folders
    /// (with study.csv). The first is the one the others are compared with.
    #[arg(required = true, num_args = 2.., value_name = "DIR")]
    pub runs: Vec<PathBuf>,
    /// Folder for compare.csv and compare.png (created if needed; files of those names in it
    /// are written over, nothing else is touched). Default: runs/compare-<A>-vs-<B>[-vs-…]
    /// from the runs' names, under the current folder.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct CleanArgs {
    /// Also clean this domain (as given to fleet-sim / fleet-controller --domain); refused
    /// while a process of the domain is alive.
    #[arg(long)]
    pub domain: Vec<String>,
}

#[derive(Debug, Args)]
#[command(
    after_help = "Exit codes: 0 the run completed (every task done, or the duration \
    reached); 1 a process failed and the run could not complete: the sim, or a controller that \
    failed for good (its restarts used up or not allowed by [supervision], or the run ended \
    while a group had no controller in charge; the message says when and quotes its log's last \
    lines); 2 bad input (CLI or scenario), nothing started; 130 interrupted by Ctrl-C, 143 by \
    SIGTERM (results so far still written).",
    group(clap::ArgGroup::new("view").args(["record", "live"]).multiple(true))
)]
pub struct RunArgs {
    /// Scenario file (TOML). Without one, the demo: ./configs/demo.toml if it is there, else
    /// the demo built into fleet (fleet says which it ran).
    pub scenario: Option<PathBuf>,
    /// Folder for the results (default: a new folder under runs/). One run at a time: a run
    /// locks it (.fleet.lock, removed when the run ends) while it lives, and a second run
    /// given it exits 2.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Reuse an --out folder that holds a finished run's results: its summary, CSV, plots,
    /// events and logs are removed first (nothing else in the folder is touched).
    #[arg(long)]
    pub overwrite: bool,
    /// The fleet's total size: the scenario's explicit robots stay, [fleet] generates the rest.
    #[arg(long)]
    pub robots: Option<usize>,
    /// Timing mode (default: the scenario's, itself lockstep by default).
    #[arg(long, value_enum)]
    pub mode: Option<ModeArg>,
    /// Write every K-th control tick to trajectories.csv (the CSV only; --mcap-every thins
    /// --record and --live); 0 writes no CSV.
    #[arg(long, default_value_t = 1, value_name = "K")]
    pub record_every: u64,
    /// Also record the run as an MCAP file for Foxglove: the arena, obstacles and robots as a
    /// 3D scene, poses, goals, commands and per-robot status, in simulated time. The file must
    /// not exist yet.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Send every K-th control tick (and the last) to --record and --live (independent of
    /// --record-every).
    #[arg(long, default_value_t = 1, value_name = "K", requires = "view",
          value_parser = clap::value_parser!(u64).range(1..))]
    pub mcap_every: u64,
    /// Serve the same messages live over the Foxglove WebSocket protocol on --live-addr (in
    /// Foxglove: "Open connection" → "Foxglove WebSocket" → ws://127.0.0.1:8765).
    #[arg(long)]
    pub live: bool,
    /// Address of the live view's server (with --live).
    #[arg(
        long,
        default_value = "127.0.0.1:8765",
        value_name = "HOST:PORT",
        requires = "live"
    )]
    pub live_addr: std::net::SocketAddr,
    /// Do not draw trajectories.png and errors.png at the end of the run.
    #[arg(long)]
    pub no_plot: bool,
    /// Seconds to wait for the processes to start and a controller to answer its first tick
    /// (also the time a new controller gets to take over at a swap or restart, and the time a
    /// remote group's `fleet join` gets to come); more than 0, at most 86400 (a day).
    #[arg(long, default_value_t = 30.0, value_name = "SECONDS",
          value_parser = fleet_protocol::ranges::timeout_flag)]
    pub startup_timeout: f64,
    /// The controller program, overriding the scenario's `[controller] command`: "CMD ARGS"
    /// split into words like a shell would, but run without a shell (relative paths against
    /// the current folder, a bare name looked up in PATH), e.g. --controller "python3
    /// examples/python/park.py"; `builtin` for the built-in one (which fleet runs from its
    /// own executable). The manager appends --domain D --epoch E --scenario FILE
    /// --group NAME --scenario-sha256 HEX [--no-handover] and sets FLEET_DOMAIN, FLEET_EPOCH,
    /// FLEET_GROUP, FLEET_SCENARIO, FLEET_SCENARIO_SHA256, FLEET_TAKEOVER,
    /// FLEET_SCHEMA_VERSION. Only without `[[controllers]]` (each group names its own program).
    #[arg(long, value_name = "CMD ARGS", conflicts_with = "controller_bin")]
    pub controller: Option<String>,
    /// The controller program as one path (an alias of --controller for a program without
    /// arguments).
    #[arg(long, value_name = "PATH")]
    pub controller_bin: Option<PathBuf>,
    /// Override one scenario setting for this run, e.g. --set scenario.duration=20 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Pin the sim and the controllers to one core (`same`: core 0; the cheapest handoff for a
    /// lockstep exchange), to two (`split`: sim on core 0, every controller on core 1), or
    /// spread the groups (`spread`: sim on core 0, group i's controller on core (i+1) % ncpu).
    #[arg(long, value_enum, default_value_t = Pin::None)]
    pub pin: Pin,
    // Remote groups (the Zenoh bridge, supervise/remote.rs).
    /// Where the bridge of the remote groups (`host = "remote"`) listens for `fleet join`:
    /// a Zenoh endpoint tcp/HOST:PORT (port 0: a free one, printed; tls/HOST:PORT
    /// only in a build with Zenoh's transport_tls feature). Only with a remote group.
    #[arg(long, value_name = "ENDPOINT", default_value = fleet_remote::zconfig::DEFAULT_LISTEN)]
    pub listen: String,
    /// A Zenoh config file (JSON5) read first for the bridge (TLS, buffers, interfaces); the
    /// endpoint, scouting (off), the link protocol (--listen's), the lease and the
    /// authentication are fleet's.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Pin {
    /// Leave placement to the scheduler.
    None,
    /// Both on core 0.
    Same,
    /// Sim on core 0, controllers on core 1.
    Split,
    /// Sim on core 0, group i's controller on core (i+1) % ncpu (the groups use the other
    /// cores first).
    Spread,
}

impl Pin {
    /// The sim's core.
    pub fn sim_core(self) -> Option<usize> {
        match self {
            Pin::None => None,
            Pin::Same | Pin::Split | Pin::Spread => Some(0),
        }
    }

    /// The core of group `group`'s controller on a machine of `ncpu` cores.
    pub fn controller_core(self, group: usize, ncpu: usize) -> Option<usize> {
        match self {
            Pin::None => None,
            Pin::Same => Some(0),
            Pin::Split => Some(1),
            Pin::Spread => Some((group + 1) % ncpu.max(1)),
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Pin::None => "none",
            Pin::Same => "same",
            Pin::Split => "split",
            Pin::Spread => "spread",
        }
    }
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Resolve with this total fleet size.
    #[arg(long)]
    pub robots: Option<usize>,
    /// Print the fleet description as JSON (pretty-printed), exactly what the sim publishes to
    /// controllers before tick 0 (every robot's start, goal, task and parameters, generated
    /// ones included, the referee's tolerances, the resolved scenario), and nothing else.
    #[arg(long)]
    pub json: bool,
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

#[cfg(test)]
mod tests {
    use super::Pin;

    #[test]
    fn spread_puts_group_i_on_core_i_plus_1_and_split_keeps_every_group_on_core_1() {
        let on =
            |pin: Pin, ncpu| -> Vec<_> { (0..3).map(|g| pin.controller_core(g, ncpu)).collect() };
        assert_eq!(on(Pin::Spread, 2), [Some(1), Some(0), Some(1)]);
        assert_eq!(on(Pin::Spread, 4), [Some(1), Some(2), Some(3)]);
        assert_eq!(on(Pin::Split, 4), [Some(1); 3]);
        assert_eq!(on(Pin::Same, 4), [Some(0); 3]);
        assert_eq!(on(Pin::None, 4), [None; 3]);
        assert_eq!(
            Pin::Spread.controller_core(0, 1),
            Some(0),
            "one core: all on it"
        );
        assert_eq!(Pin::Spread.sim_core(), Some(0));
    }
}

/// `fleet sweep` (commands/sweep.rs; the study file's keys: studies/README.md).
#[derive(Debug, Args)]
#[command(
    after_help = "Exit codes: 0 every run finished (by its tasks or its duration); 1 some run \
    failed or, with --collect, is missing (the tables say which and why, and are written all \
    the same); 2 bad input (the study file, its scenario, a flag), nothing run; 130 \
    interrupted by Ctrl-C, 143 by SIGTERM (the runs that finished stay whole: run the sweep \
    again to finish it)."
)]
pub struct SweepArgs {
    /// The study file (TOML, studies/README.md).
    pub study: PathBuf,
    /// The study's folder (default runs/NAME, NAME the study's): its runs in DIR/runs/, its
    /// tables and picture in DIR. One sweep at a time: a sweep locks it (.fleet.lock) while
    /// it lives.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// How many runs at once (1 to 1024; default the study's `jobs`, else the cores).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub jobs: Option<u16>,
    /// Run nothing: write the study's runs as DIR/plan.txt (one `fleet run` command line per
    /// line, with its --out) and DIR/plan.json, and print the lines, for a cluster's scheduler
    /// (a Slurm array, GNU parallel, Kubernetes Jobs) to run unchanged; then --collect.
    #[arg(long, conflicts_with = "collect")]
    pub plan: bool,
    /// Run nothing: build the tables and the picture from the run folders there are in
    /// DIR/runs/ (runs missing are rows marked missing).
    #[arg(long)]
    pub collect: bool,
    /// Do not draw study.png.
    #[arg(long)]
    pub no_plot: bool,
}
