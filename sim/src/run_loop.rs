//! The sim's loop: publish state k, take commands, step physics, in lockstep or paced to the
//! wall clock; then the run's results.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::results::{Percentiles, RobotResult, Summary};
use fleet_protocol::scenario::{Mode, ResolvedScenario, Task};
use fleet_protocol::shutdown;
use fleet_protocol::wire::{
    CommandHeader, RobotCommand, RobotState, RunPhase, RunStatus, StateHeader, SCHEMA_VERSION,
    STATE_FLAG_END_OF_RUN,
};
use tracing::{debug, info, warn};

use crate::exchange::SimPorts;
use crate::guard::{self, Verdict};
use crate::record::{Applied, TaskTracker, TrajectoryCsv};
use crate::world::FleetWorld;

/// How often the sim tells the manager how far it is.
const STATUS_INTERVAL: Duration = Duration::from_millis(100);
/// Longest single wait, so that a stop request is seen promptly.
const MAX_WAIT: Duration = Duration::from_millis(50);

pub struct SimConfig {
    pub scenario: ResolvedScenario,
    pub domain: String,
    /// Where `trajectories.csv` and `summary.json` go (none: nothing is written).
    pub out_dir: Option<PathBuf>,
    /// Record every K-th control tick in the CSV (0: no CSV).
    pub record_every: u64,
    /// How long to wait for a controller to connect and answer the first tick.
    pub startup_timeout: Duration,
    /// The controller epoch whose commands are applied.
    pub active_epoch: u32,
}

/// Counters of the run.
#[derive(Debug, Default, Clone)]
pub struct Counters {
    pub deadline_misses: u64,
    pub sim_overruns: u64,
    pub watchdog_stops: u64,
    pub commands_rejected: u64,
    pub commands_clamped: u64,
    /// Command samples not applied: wrong schema, robot count, epoch or tick.
    pub samples_ignored: u64,
}

/// Everything the loop mutates when a command sample comes in.
struct Intake<'a> {
    scenario: &'a ResolvedScenario,
    world: &'a mut FleetWorld,
    applied: Vec<Applied>,
    watchdog: Vec<bool>,
    tracker: TaskTracker,
    counters: Counters,
    active_epoch: u32,
    last_tick: Option<u64>,
    last_fresh: Instant,
    rtt_us: Vec<f64>,
}

impl Intake<'_> {
    /// Applies `payload` if it is the answer the sim is waiting for: right schema, robot
    /// count and epoch, and a tick not older than `oldest` nor already applied.
    fn take(&mut self, h: &CommandHeader, payload: &[RobotCommand], oldest: u64, published_ns: u64, wait_started_ns: u64) {
        let n = self.scenario.robots.len();
        let fresh = self.last_tick.is_none_or(|last| h.tick > last);
        if h.schema_version != SCHEMA_VERSION
            || h.robot_count as usize != n
            || payload.len() != n
            || h.epoch != self.active_epoch
            || h.tick < oldest
            || !fresh
        {
            self.counters.samples_ignored += 1;
            return;
        }
        let dt = self.scenario.timing.control_dt();
        for (i, (cmd, spec)) in payload.iter().zip(&self.scenario.robots).enumerate() {
            let ((v, omega), verdict) = guard::check(cmd, &spec.params);
            match verdict {
                Verdict::Applied => {}
                Verdict::Rejected => self.counters.commands_rejected += 1,
                Verdict::Clamped => self.counters.commands_clamped += 1,
            }
            self.world.set_command(i, v, omega);
            self.applied[i] = Applied {
                v,
                omega,
                ref_x: cmd.ref_x,
                ref_y: cmd.ref_y,
            };
            self.watchdog[i] = false;
            self.tracker.report_command(i, cmd, &self.applied[i], h.tick as f64 * dt);
        }
        // Held since it was sent if it arrived while the sim was busy; since now if the sim
        // was already waiting (then the wake-up is part of the round trip).
        let now = monotonic_ns();
        let held = if h.sent_at_ns >= wait_started_ns { now } else { h.sent_at_ns.max(published_ns) };
        self.rtt_us.push(held.saturating_sub(published_ns) as f64 / 1e3);
        self.last_tick = Some(h.tick);
        self.last_fresh = Instant::now();
    }

    fn stop_all(&mut self) {
        for i in 0..self.applied.len() {
            if !self.watchdog[i] {
                self.counters.watchdog_stops += 1;
                self.watchdog[i] = true;
            }
            self.world.set_command(i, 0.0, 0.0);
            self.applied[i] = Applied::STOP;
        }
    }
}

/// Runs the whole simulation and returns (and, with an out dir, writes) its summary.
pub fn run(cfg: &SimConfig) -> Result<(Summary, Counters)> {
    let s = &cfg.scenario;
    let n = s.robots.len();
    let mut world = FleetWorld::new(s);
    let ports = SimPorts::open(&cfg.domain, n)?;
    let mut csv = match &cfg.out_dir {
        Some(dir) => TrajectoryCsv::create(&dir.join("trajectories.csv"), cfg.record_every)?,
        None => None,
    };
    let dt = s.timing.control_dt();
    let mut status = RunStatus {
        schema_version: SCHEMA_VERSION,
        phase: RunPhase::WaitingForController as u32,
        duration: s.duration,
        robots_total: n as u32,
        ..Default::default()
    };
    ports.publish_status(status)?;
    wait_for_controller(&ports, cfg.startup_timeout)?;
    info!(robots = n, mode = s.timing.mode.as_str(), "controller connected, running");

    let mut intake = Intake {
        scenario: s,
        world: &mut world,
        applied: vec![Applied::STOP; n],
        watchdog: vec![false; n],
        tracker: TaskTracker::new(n),
        counters: Counters::default(),
        active_epoch: cfg.active_epoch,
        last_tick: None,
        last_fresh: Instant::now(),
        rtt_us: Vec::with_capacity(s.total_ticks() as usize + 1),
    };
    let mut states = vec![RobotState::default(); n];
    let started = Instant::now();
    let mut origin = started; // realtime: wall-clock start of tick 0
    let mut last_status = started;
    let mut tick = 0u64;
    let mut last_published = 0u64;
    let ended_by = loop {
        let t = tick as f64 * dt;
        let realtime = s.timing.mode == Mode::Realtime && tick > 0;
        if realtime {
            // Tick k−1's answer is due by the start of tick k (it was taken while the sim
            // waited); take what arrived at the very boundary, before state k goes out.
            ports.drain_commands(|h, p| intake.take(h, p, tick - 1, last_published, u64::MAX))?;
            if intake.last_tick != Some(tick - 1) {
                intake.counters.deadline_misses += 1;
                debug!(tick, last = ?intake.last_tick, "deadline miss");
            }
            if intake.last_fresh.elapsed().as_secs_f64() > s.timing.command_timeout {
                intake.stop_all();
            }
        }
        intake.world.read_states(&mut states, &intake.watchdog);
        let end = if shutdown::requested().is_some() {
            Some("interrupted")
        } else if t >= s.duration - 1e-9 {
            Some("duration")
        } else if s.stop_when_done && intake.tracker.all_done() {
            Some("all-done")
        } else {
            None
        };
        let header = StateHeader {
            schema_version: SCHEMA_VERSION,
            flags: if end.is_some() { STATE_FLAG_END_OF_RUN } else { 0 },
            tick,
            sim_time: t,
            robot_count: n as u32,
            active_epoch: cfg.active_epoch,
        };
        let published = ports.publish_state(header, &states)?;
        last_published = published;
        if let Some(why) = end {
            break why;
        }

        if !realtime {
            let timeout = if tick == 0 {
                cfg.startup_timeout
            } else {
                Duration::from_secs_f64(s.timing.lockstep_timeout)
            };
            let deadline = Instant::now() + timeout;
            let got = wait_until(&ports, deadline, |ports| {
                ports.drain_commands(|h, p| intake.take(h, p, tick, published, published))?;
                Ok(intake.last_tick == Some(tick))
            })?;
            if !got && shutdown::requested().is_none() {
                if tick == 0 {
                    bail!("the controller connected but did not answer the first state within {:?}", cfg.startup_timeout);
                }
                warn!(tick, "no commands within lockstep-timeout: stopping every robot");
                intake.stop_all();
            }
            origin = Instant::now() - Duration::from_secs_f64(tick as f64 * dt);
        }

        if let Some(csv) = csv.as_mut() {
            csv.record(tick, t, &states, &intake.applied)?;
        }
        for _ in 0..s.timing.steps_per_tick() {
            intake.world.step();
        }

        if s.timing.mode == Mode::Realtime {
            let next = origin + Duration::from_secs_f64((tick + 1) as f64 * dt);
            if Instant::now() > next {
                intake.counters.sim_overruns += 1;
            }
            let physics_done = monotonic_ns();
            wait_until(&ports, next, |ports| {
                ports.drain_commands(|h, p| intake.take(h, p, tick, published, physics_done))?;
                Ok(false)
            })?;
        }

        tick += 1;
        if last_status.elapsed() >= STATUS_INTERVAL {
            last_status = Instant::now();
            status.phase = RunPhase::Running as u32;
            fill_status(&mut status, tick, tick as f64 * dt, &intake, started);
            ports.publish_status(status)?;
        }
    };
    let wall = started.elapsed().as_secs_f64();
    if let Some(csv) = csv {
        csv.finish()?;
    }
    let summary = summarise(s, &states, &mut intake, tick, wall, ended_by);
    if let Some(dir) = &cfg.out_dir {
        let path = dir.join("summary.json");
        let json = serde_json::to_string_pretty(&summary)?;
        std::fs::write(&path, json + "\n").with_context(|| format!("cannot write {}", path.display()))?;
    }
    status.phase = RunPhase::Finished as u32;
    fill_status(&mut status, tick, tick as f64 * dt, &intake, started);
    ports.publish_status(status)?;
    Ok((summary, intake.counters))
}

fn fill_status(status: &mut RunStatus, tick: u64, sim_time: f64, intake: &Intake, started: Instant) {
    status.tick = tick;
    status.sim_time = sim_time;
    status.robots_done = intake.tracker.done_count() as u32;
    status.deadline_misses = intake.counters.deadline_misses;
    status.watchdog_stops = intake.counters.watchdog_stops;
    status.realtime_factor = sim_time / started.elapsed().as_secs_f64().max(1e-9);
}

/// Calls `ready` until it says yes, blocking on the commands-ready event in between, until
/// `deadline` or a stop request. Returns whether `ready` said yes.
fn wait_until(
    ports: &SimPorts,
    deadline: Instant,
    mut ready: impl FnMut(&SimPorts) -> Result<bool>,
) -> Result<bool> {
    loop {
        if ready(ports)? {
            return Ok(true);
        }
        let now = Instant::now();
        if now >= deadline || shutdown::requested().is_some() {
            return Ok(false);
        }
        ports.wait_for_commands((deadline - now).min(MAX_WAIT))?;
    }
}

fn wait_for_controller(ports: &SimPorts, timeout: Duration) -> Result<()> {
    let deadline = Instant::now() + timeout;
    while !ports.controller_connected() {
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

fn summarise(
    s: &ResolvedScenario,
    states: &[RobotState],
    intake: &mut Intake,
    ticks: u64,
    wall: f64,
    ended_by: &str,
) -> Summary {
    let sim_time = ticks as f64 * s.timing.control_dt();
    let per_robot: Vec<RobotResult> = s
        .robots
        .iter()
        .zip(states)
        .map(|(spec, st)| {
            let goal = spec.task.final_goal();
            let d = st.theta - goal.theta;
            let done_at_s = intake.tracker.done_at(spec.id);
            let tracks = !matches!(spec.task, Task::Park { .. });
            let stats = intake.tracker.tracking(spec.id);
            let only_tracking = |x: f64| tracks.then_some(x);
            let heading_error = if spec.task.ends_parked() { d.sin().atan2(d.cos()).abs() } else { 0.0 };
            RobotResult {
                id: spec.id,
                task: spec.task.kind().to_owned(),
                start: spec.start.to_array(),
                goal: goal.to_array(),
                final_pose: [st.x, st.y, st.theta],
                position_error_m: (st.x - goal.x).hypot(st.y - goal.y),
                heading_error_rad: heading_error,
                done: done_at_s.is_some(),
                done_at_s,
                tracking_rms_m: only_tracking(stats.rms()),
                tracking_max_m: only_tracking(stats.max),
                reference_duration_s: only_tracking(stats.reference_duration),
                max_cmd_v: only_tracking(stats.max_cmd_v),
                max_cmd_omega: only_tracking(stats.max_cmd_omega),
            }
        })
        .collect();
    let c = &intake.counters;
    Summary {
        scenario: s.name.clone(),
        robots: s.robots.len(),
        mode: s.timing.mode.as_str().to_owned(),
        physics_hz: s.timing.physics_hz,
        control_hz: s.timing.control_hz,
        ticks,
        sim_time_s: sim_time,
        wall_time_s: wall,
        realtime_factor: if wall > 0.0 { sim_time / wall } else { 0.0 },
        deadline_misses: c.deadline_misses,
        sim_overruns: c.sim_overruns,
        watchdog_stops: c.watchdog_stops,
        round_trip_us: Percentiles::of(&mut intake.rtt_us),
        all_done: per_robot.iter().all(|r| r.done),
        ended_by: ended_by.to_owned(),
        per_robot,
    }
}
