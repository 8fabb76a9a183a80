//! The sim's loop: publish state k, take commands, step physics, in lockstep or paced to the
//! wall clock; then the run's results.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::results::{Percentiles, Summary};
use fleet_protocol::scenario::{Mode, ResolvedScenario};
use fleet_protocol::shutdown;
use fleet_protocol::wire::{
    ControlKind, Refusal, RobotState, RunPhase, RunStatus, StateHeader, WaitReason, SCHEMA_VERSION,
    STATE_FLAG_END_OF_RUN,
};
use tracing::{debug, error, info, warn};

use crate::exchange::SimPorts;
use crate::heartbeat::Heartbeat;
use crate::intake::{Counters, Intake, PendingSwap};
use crate::judge::Judge;
use crate::record::TrajectoryCsv;
use crate::summary::summarise;
use crate::view::{View, ViewConfig};

/// Per-tick series (jitter) reserve at most this many entries up front, whatever the duration.
const RESERVE_TICKS: u64 = 1 << 20;
/// Longest single wait, so that a stop request is seen promptly.
const MAX_WAIT: Duration = Duration::from_millis(50);
/// Realtime: the last part of the wait for the next tick is slept precisely (nanosleep), in
/// steps of FINE_STEP, instead of on the event's socket timeout, which the kernel rounds up
/// to its own tick.
const FINE_APPROACH: Duration = Duration::from_millis(10);
const FINE_STEP: Duration = Duration::from_millis(1);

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
    let s = &cfg.scenario;
    let n = s.robots.len();
    // The fleet description goes out first: a controller learns the fleet from it.
    let ports = SimPorts::open(&cfg.domain, n, &fleet_protocol::description::to_json(s))?;
    let judge = Judge::new(s);
    let mut csv = match &cfg.out_dir {
        Some(dir) => TrajectoryCsv::create(&dir.join("trajectories.csv"), cfg.record_every)?,
        None => None,
    };
    let mut view = View::start(&cfg.view, s)?;
    let dt = s.timing.control_dt();
    let lockstep = s.timing.mode == Mode::Lockstep;
    let mut beat = Heartbeat::new(
        RunStatus {
            schema_version: SCHEMA_VERSION,
            phase: RunPhase::WaitingForController as u32,
            duration: s.duration,
            robots_total: n as u32,
            active_epoch: cfg.active_epoch,
            ..Default::default()
        },
        dt,
    );
    beat.publish(&ports)?;
    wait_for_controller(&ports, &mut beat, cfg.startup_timeout)?;
    info!(
        robots = n,
        mode = s.timing.mode.as_str(),
        "controller connected, running"
    );

    let mut intake = Intake::new(s, cfg.active_epoch);
    // Running from here: the manager brings in scripted standbys once it sees this.
    beat.status.phase = RunPhase::Running as u32;
    beat.waiting(&ports, 0, WaitReason::Nothing)?;
    let mut states = vec![RobotState::default(); n];
    let started = Instant::now();
    let mut origin = started; // realtime: wall-clock start of tick 0
    let mut tick = 0u64;
    let mut last_published = 0u64;
    let mut last_request = 0u64;
    let mut next_script = 0usize;
    let reserve = if lockstep {
        0
    } else {
        s.total_ticks().min(RESERVE_TICKS) as usize + 1
    };
    let mut jitter_us: Vec<f64> = Vec::with_capacity(reserve);
    // A results file that cannot be written (a full disk) ends the run at the next tick; the
    // summary is still written if it can be, and the sim then exits 1 with this error.
    let mut write_failed: Option<anyhow::Error> = None;
    let ended_by = loop {
        let t = tick as f64 * dt;
        let realtime = !lockstep && tick > 0;
        // A controller that started since (a restart, a standby) gets the description.
        ports.serve_description();
        if realtime {
            // How late this tick starts against its wall-clock slot.
            let slot = origin + Duration::from_secs_f64(t);
            jitter_us.push(Instant::now().saturating_duration_since(slot).as_secs_f64() * 1e6);
            // Tick k−1's answer is due by the start of tick k (it was taken while the sim
            // waited); take what arrived at the very boundary, before state k goes out.
            ports.drain_commands(|h, p, o| {
                intake.take(h, p, o, tick - 1, None, (last_published, u64::MAX))
            })?;
            if intake.last_tick != Some(tick - 1) {
                intake.counters.deadline_misses += 1;
                debug!(tick, last = ?intake.last_tick, "deadline miss");
            }
            if intake.last_fresh.elapsed().as_secs_f64() > s.timing.command_timeout {
                intake.stop_all();
            }
        }
        take_control(&ports, &mut intake, &mut last_request)?;
        while cfg.await_swaps && next_script < s.swaps.len() && t >= s.swaps[next_script].at - 1e-9
        {
            if intake.pending.is_none() && intake.swaps.len() == next_script {
                report_full(
                    &mut beat,
                    &ports,
                    tick,
                    &intake,
                    started,
                    WaitReason::SwapRequest,
                )?;
                let deadline = Instant::now() + cfg.startup_timeout;
                while intake.pending.is_none()
                    && Instant::now() < deadline
                    && shutdown::requested().is_none()
                {
                    std::thread::sleep(Duration::from_micros(500));
                    take_control(&ports, &mut intake, &mut last_request)?;
                    beat.keep_alive(&ports, tick, WaitReason::SwapRequest)?;
                }
            }
            next_script += 1;
        }
        if let Some((swap, ready)) = intake.swap_due(tick) {
            // Before the first state there is nothing for a standby to answer (a controller
            // that died before answering tick 0, restarted): switch, and the first-commands
            // wait below gives the new one the startup timeout.
            let ready = ready
                || tick == 0
                || (lockstep
                    && wait_for_standby(
                        &ports,
                        &mut beat,
                        &mut intake,
                        swap,
                        cfg.startup_timeout,
                    )?);
            if ready {
                intake.switch(tick);
                // Before state k says so: the old controller exits on seeing it, and the
                // manager must know that exit was asked for.
                report_full(
                    &mut beat,
                    &ports,
                    tick,
                    &intake,
                    started,
                    WaitReason::Nothing,
                )?;
            } else if lockstep {
                warn!(
                    epoch = swap.epoch,
                    "the standby controller never answered: keeping the active one"
                );
                intake.pending = None;
            }
        }

        intake.world.read_states(&mut states, &intake.watchdog);
        // The referee's verdicts: in the state sample, and what ends the run when all done.
        judge.judge(&mut states, t, &mut intake.tracker);
        let end = if write_failed.is_some() {
            Some("write-failed")
        } else if shutdown::requested().is_some() {
            Some("interrupted")
        } else if t >= s.duration - 1e-9 {
            Some("duration")
        } else if s.stop_when_done && intake.tracker.all_done() {
            Some("all-done")
        } else {
            None
        };
        let flags = if end.is_some() {
            STATE_FLAG_END_OF_RUN
        } else {
            0
        };
        let header = StateHeader::new(flags, tick, t, n as u32, intake.active_epoch);
        if end.is_some() {
            // Before the last state: the controllers exit on it, and the manager must know
            // those exits were asked for.
            beat.status.phase = RunPhase::Ending as u32;
            report_full(
                &mut beat,
                &ports,
                tick,
                &intake,
                started,
                WaitReason::Nothing,
            )?;
        }
        let published = ports.publish_state(header, &states)?;
        last_published = published;
        intake.newest_published = Some(tick);
        if let Some(why) = end {
            // The final pose goes into the recording too.
            if let Some(view) = view.as_mut() {
                view.offer(tick, t, &states, &intake, true);
            }
            break why;
        }

        if !realtime {
            let timeout = if tick == 0 {
                cfg.startup_timeout
            } else {
                Duration::from_secs_f64(s.timing.lockstep_timeout)
            };
            let deadline = Instant::now() + timeout;
            let reason = if tick == 0 {
                WaitReason::FirstCommands
            } else {
                WaitReason::Commands
            };
            let epoch_before = intake.active_epoch;
            let waiting = (&mut beat, tick, reason);
            let got = wait_until(&ports, deadline, waiting, &mut intake, |ports, intake| {
                // A restarted controller can take over while the sim waits for a dead one.
                take_control(ports, intake, &mut last_request)?;
                ports.drain_commands(|h, p, o| {
                    intake.take(h, p, o, tick, Some(tick), (published, published))
                })?;
                Ok(intake.last_tick == Some(tick))
            })?;
            if !got && shutdown::requested().is_none() {
                if tick == 0 {
                    let (epoch, why) = intake.refused;
                    if why != Refusal::None && epoch == intake.active_epoch {
                        bail!(
                            "the controller of epoch {epoch} was refused: {}",
                            why.as_str()
                        );
                    }
                    bail!(
                        "the controller connected but did not answer the first state within {:?}",
                        cfg.startup_timeout
                    );
                }
                warn!(
                    tick,
                    "no commands within lockstep-timeout: stopping every robot"
                );
                intake.stop_all();
            }
            if intake.active_epoch != epoch_before {
                // Switched mid-wait: said before the next state retires the old controller.
                report_full(
                    &mut beat,
                    &ports,
                    tick,
                    &intake,
                    started,
                    WaitReason::Nothing,
                )?;
            }
            origin = Instant::now() - Duration::from_secs_f64(tick as f64 * dt);
        }

        if let Some(rows) = csv.as_mut() {
            if let Err(e) = rows.record(tick, t, &states, &intake.applied) {
                error!("{e:#}; ending the run");
                write_failed = Some(e);
                csv = None;
            }
        }
        if let Some(view) = view.as_mut() {
            view.offer(tick, t, &states, &intake, false);
        }
        for _ in 0..s.timing.steps_per_tick() {
            intake.world.step();
            beat.keep_alive(&ports, tick, WaitReason::Nothing)?;
        }

        if !lockstep {
            let next = origin + Duration::from_secs_f64((tick + 1) as f64 * dt);
            if Instant::now() > next {
                intake.counters.sim_overruns += 1;
            }
            let physics_done = monotonic_ns();
            // Block on the commands-ready event while the next tick is far; a socket timeout is
            // rounded up to the kernel's tick (4 ms here, so up to 8 ms late), so the last
            // FINE_APPROACH is slept with nanosleep, looking at the commands every FINE_STEP.
            loop {
                ports.drain_commands(|h, p, o| {
                    intake.take(h, p, o, tick, None, (published, physics_done))
                })?;
                let now = Instant::now();
                if now >= next || shutdown::requested().is_some() {
                    break;
                }
                let remaining = next - now;
                if remaining > FINE_APPROACH {
                    ports.wait_for_commands((remaining - FINE_APPROACH).min(MAX_WAIT))?;
                    beat.keep_alive(&ports, tick, WaitReason::Nothing)?;
                } else {
                    std::thread::sleep(remaining.min(FINE_STEP));
                }
            }
        }

        tick += 1;
        if beat.full_due() {
            beat.status.phase = RunPhase::Running as u32;
            report_full(
                &mut beat,
                &ports,
                tick,
                &intake,
                started,
                WaitReason::Nothing,
            )?;
        }
    };
    let wall = started.elapsed().as_secs_f64();
    if let Some(Err(e)) = csv.map(TrajectoryCsv::finish) {
        error!("{e:#}");
        write_failed.get_or_insert(e);
    }
    let mut summary = summarise(s, &states, &mut intake, tick, wall, ended_by);
    summary.tick_jitter_us = Percentiles::of(&mut jitter_us);
    if let Some(view) = view {
        view.note(
            format!(
                "run ended ({ended_by}) at t = {:.2} s: {}/{n} robots done",
                summary.sim_time_s,
                intake.tracker.done_count()
            ),
            summary.sim_time_s,
        );
        summary.recording = Some(view.finish(summary.sim_time_s));
    }
    if let Some(dir) = &cfg.out_dir {
        if let Err(e) = write_summary(dir, &summary) {
            error!("{e:#}");
            write_failed.get_or_insert(e);
        }
    }
    beat.status.phase = RunPhase::Finished as u32;
    report_full(
        &mut beat,
        &ports,
        tick,
        &intake,
        started,
        WaitReason::Nothing,
    )?;
    match write_failed {
        Some(e) => Err(e),
        None => Ok((summary, intake.counters)),
    }
}

/// `summary.json`, through a temporary file: a full disk leaves no half-written summary.
fn write_summary(dir: &std::path::Path, summary: &Summary) -> Result<()> {
    let path = dir.join("summary.json");
    let json = serde_json::to_string_pretty(summary)? + "\n";
    fleet_protocol::atomic_file::write(&path, json.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Takes the manager's requests: a new epoch to activate.
fn take_control(ports: &SimPorts, intake: &mut Intake, last_request: &mut u64) -> Result<()> {
    ports.drain_control(|req| {
        if req.schema_version != SCHEMA_VERSION || req.request_id <= *last_request {
            return;
        }
        *last_request = req.request_id;
        if ControlKind::from_wire(req.kind) == Some(ControlKind::Activate) {
            // Activating the epoch already active withdraws a pending switch.
            intake.pending = (req.epoch != intake.active_epoch).then_some(PendingSwap {
                epoch: req.epoch,
                not_before_tick: req.not_before_tick,
            });
        }
    })
}

/// Lockstep: waits until the standby of `swap` has published (it answers every state it
/// sees). Returns whether it did within `timeout`.
fn wait_for_standby(
    ports: &SimPorts,
    beat: &mut Heartbeat,
    intake: &mut Intake,
    swap: PendingSwap,
    timeout: Duration,
) -> Result<bool> {
    let tick = intake.last_tick.unwrap_or(0);
    let waiting = (beat, tick + 1, WaitReason::Standby);
    wait_until(
        ports,
        Instant::now() + timeout,
        waiting,
        intake,
        |ports, intake| {
            ports.drain_commands(|h, p, o| intake.take(h, p, o, tick + 1, None, (0, 0)))?;
            Ok(intake.newest_epoch_seen >= swap.epoch)
        },
    )
}

/// Publishes a full report now: the run's counters at `tick`, waiting for `reason`.
fn report_full(
    beat: &mut Heartbeat,
    ports: &SimPorts,
    tick: u64,
    intake: &Intake,
    started: Instant,
    reason: WaitReason,
) -> Result<()> {
    fill_status(&mut beat.status, tick, intake, started);
    beat.report(ports, tick, reason)
}

fn fill_status(status: &mut RunStatus, tick: u64, intake: &Intake, started: Instant) {
    let sim_time = tick as f64 * intake.scenario.timing.control_dt();
    status.tick = tick;
    status.sim_time = sim_time;
    status.robots_done = intake.tracker.done_count() as u32;
    status.deadline_misses = intake.counters.deadline_misses;
    status.watchdog_stops = intake.counters.watchdog_stops;
    status.realtime_factor = sim_time / started.elapsed().as_secs_f64().max(1e-9);
    status.active_epoch = intake.active_epoch;
    status.newest_epoch_seen = intake.newest_epoch_seen;
    status.watchdog_active = u32::from(intake.watchdog_active());
    note_refusal(status, intake);
}

/// The newest refused epoch and why, in every report.
fn note_refusal(status: &mut RunStatus, intake: &Intake) {
    status.refused_epoch = intake.refused.0;
    status.refusal = intake.refused.1 as u32;
}

/// Calls `ready` until it says yes, blocking on the commands-ready event in between, until
/// `deadline` or a stop request; the heartbeat says meanwhile that the sim waits at that tick
/// for that reason, and names the newest refusal (a controller refused as it comes up is told
/// apart from one that is slow). Returns whether `ready` said yes.
fn wait_until(
    ports: &SimPorts,
    deadline: Instant,
    (beat, tick, reason): (&mut Heartbeat, u64, WaitReason),
    intake: &mut Intake,
    mut ready: impl FnMut(&SimPorts, &mut Intake) -> Result<bool>,
) -> Result<bool> {
    loop {
        if ready(ports, intake)? {
            return Ok(true);
        }
        note_refusal(&mut beat.status, intake);
        let now = Instant::now();
        if now >= deadline || shutdown::requested().is_some() {
            return Ok(false);
        }
        beat.keep_alive(ports, tick, reason)?;
        ports.wait_for_commands((deadline - now).min(MAX_WAIT))?;
    }
}

fn wait_for_controller(ports: &SimPorts, beat: &mut Heartbeat, timeout: Duration) -> Result<()> {
    let deadline = Instant::now() + timeout;
    beat.waiting(ports, 0, WaitReason::ControllerConnect)?;
    while !ports.controller_connected() {
        ports.serve_description();
        beat.keep_alive(ports, 0, WaitReason::ControllerConnect)?;
        if shutdown::requested().is_some() {
            return Ok(()); // the loop's first tick ends the run as interrupted
        }
        if Instant::now() >= deadline {
            bail!("no controller connected within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}
