//! The sim's loop: publish state k, take commands, step physics — one tick function per mode
//! (`ticks.rs`) over the run's named parts (`parts.rs`: the world, the command intake, the
//! watchdog, the task judge, the counters, the timings; a sample applied in `apply.rs`), with
//! the waits in `waits.rs`; then the run's results.

mod apply;
mod parts;
mod ticks;
mod waits;

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use fleet_protocol::results::Summary;
use fleet_protocol::scenario::ResolvedScenario;
use fleet_protocol::wire::RunPhase;
use tracing::error;

use crate::intake::Counters;
use crate::view::ViewConfig;
use parts::Run;
use ticks::Cadence;

pub struct SimConfig {
    pub scenario: ResolvedScenario,
    pub domain: String,
    /// Where `trajectories.csv` and `summary.json` go (none: nothing is written).
    pub out_dir: Option<PathBuf>,
    /// Record every K-th control tick in the CSV (0: no CSV).
    pub record_every: u64,
    /// The MCAP recording and the live view.
    pub view: ViewConfig,
    /// How long to wait for a controller to connect and answer the first tick, and for a
    /// standby controller to be ready at a lockstep swap.
    pub startup_timeout: Duration,
    /// The controller epoch whose commands are applied first.
    pub active_epoch: u32,
    /// A manager carries out the scenario's scripted swaps: at each one's tick, wait until it
    /// has asked for the switch (it brings the standby in; over IPC the request can arrive
    /// after a fast lockstep sim got there).
    pub await_swaps: bool,
}

/// Runs the whole simulation and returns (and, with an out dir, writes) its summary.
pub fn run(cfg: &SimConfig) -> Result<(Summary, Counters)> {
    let mut run = Run::start(cfg)?;
    if let Some(why) = run.startup_failed.take() {
        return no_tick_ran(run, anyhow::anyhow!(why));
    }
    let cadence = Cadence::of(&cfg.scenario.timing);
    let ended_by = loop {
        match run.tick(cadence) {
            Ok(Some(why)) => break why,
            Ok(None) => {}
            Err(e) if e.is::<waits::NoFirstAnswer>() => return no_tick_ran(run, e),
            Err(e) => return Err(e),
        }
    };
    finish(run, ended_by)
}

/// A run that ended before its first tick (a controller never connected, or never answered
/// it): its results all the same, as every failed run has, then the failure.
fn no_tick_ran(run: Run<'_>, why: anyhow::Error) -> Result<(Summary, Counters)> {
    finish(run, parts::EndedBy::NoController)?;
    Err(why)
}

/// The run's results: the CSV closed, the summary made and written, the last report.
fn finish(mut run: Run<'_>, ended_by: parts::EndedBy) -> Result<(Summary, Counters)> {
    let cfg = run.cfg;
    let summary = run.summary(ended_by);
    if let Some(dir) = &cfg.out_dir {
        if let Err(e) = write_summary(dir, &summary) {
            error!("{e:#}");
            run.write_failed.get_or_insert(e);
        }
    }
    run.beat.status.phase = RunPhase::Finished as u32;
    run.report_full(fleet_protocol::wire::WaitReason::Nothing)?;
    match run.write_failed.take() {
        Some(e) => Err(e),
        None => Ok((summary, run.counters.clone())),
    }
}

/// `summary.json`, through a temporary file: a full disk leaves no half-written summary.
fn write_summary(dir: &std::path::Path, summary: &Summary) -> Result<()> {
    let path = dir.join("summary.json");
    fleet_protocol::atomic_file::write(&path, summary.to_json().as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}
