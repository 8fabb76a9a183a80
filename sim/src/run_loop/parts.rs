//! The run's named parts and the steps every mode's tick is made of: the manager's requests
//! and swaps, judging and publishing state k, taking commands, recording and stepping
//! physics, the reports.

use std::time::{Duration, Instant};

use anyhow::Result;
use fleet_protocol::group_set::GroupSet;
use fleet_protocol::results::Summary;
use fleet_protocol::scenario::{Mode, ResolvedScenario};
use fleet_protocol::shutdown;
use fleet_protocol::wire::{
    RobotState, RunPhase, RunStatus, StateHeader, WaitReason, SCHEMA_VERSION, STATE_FLAG_END_OF_RUN,
};
use tracing::{error, info, warn};

use super::apply::Applying;
use super::waits;
use super::SimConfig;
use crate::exchange::SimPorts;
use crate::heartbeat::Heartbeat;
use crate::intake::{Controlled, Counters, Due, Intake};
use crate::judge::Judge;
use crate::late::Late;
use crate::noise::link::Link;
use crate::record::{Applied, TaskTracker, TrajectoryCsv};
use crate::reference::TaskReferences;
use crate::summary::{summarise, Measured};
use crate::timings::{Stamps, Timings};
use crate::view::{Seen, View};
use crate::watchdog::Watchdog;
use crate::world::FleetWorld;

/// Why a run ends, as `summary.json`'s `ended_by` says it.
pub type EndedBy = fleet_protocol::results::EndReason;

pub struct Run<'a> {
    pub cfg: &'a SimConfig,
    pub s: &'a ResolvedScenario,
    pub ports: SimPorts,
    pub beat: Heartbeat,
    /// The rapier world and the robots' wheels.
    pub world: FleetWorld,
    /// The gates of the groups' command services: epochs, swaps, refusals.
    pub intake: Intake<'a>,
    /// The command each robot's wheels follow now (after the guard).
    pub applied: Vec<Applied>,
    pub watchdog: Watchdog,
    /// The referee, and each robot's task as it judged it and as its controller reported it.
    pub judge: Judge,
    pub tracker: TaskTracker,
    /// Every task's reference, published in the state, and the referee's error to it.
    pub references: TaskReferences,
    pub counters: Counters,
    /// Realtime's misses and overruns, located (`late.rs`).
    pub late: Late,
    pub timings: Timings,
    /// The states of the tick, true (the referee's, the CSV's, the summary's).
    pub states: Vec<RobotState>,
    /// With `[noise]`'s measurement noise: the states of the tick as published (what the
    /// controller sees).
    pub seen: Vec<RobotState>,
    /// `[noise]`'s latency and drops (None: the link delivers every command at once).
    pub link: Option<Link>,
    pub csv: Option<TrajectoryCsv>,
    pub view: Option<View>,
    /// Wall-clock start of the loop, and (realtime) of tick 0.
    pub started: Instant,
    pub origin: Instant,
    pub tick: u64,
    /// When state `tick` went out.
    pub published_ns: u64,
    /// The sim's own time on the tick so far (its waits left out).
    busy: Duration,
    /// The next scripted swap to wait for (with a manager carrying them out).
    next_script: usize,
    /// A results file that cannot be written (a full disk) ends the run at the next tick; the
    /// summary is still written if it can be, and the sim then exits 1 with this error.
    pub write_failed: Option<anyhow::Error>,
    /// Why no tick ran: a controller never connected within the startup timeout (the run
    /// ends at tick 0, its summary written, and the sim fails so).
    pub startup_failed: Option<String>,
}

impl<'a> Run<'a> {
    /// Opens the ports (the fleet description goes out first: a controller learns the fleet
    /// from it), the results files and the view, and waits for a controller.
    pub fn start(cfg: &'a SimConfig) -> Result<Self> {
        let s = &cfg.scenario;
        let n = s.robots.len();
        let names: Vec<&str> = s.groups.iter().map(|g| g.name.as_str()).collect();
        let references = TaskReferences::build(s)?;
        let description = fleet_protocol::description::to_json_with(s, references.references());
        let ports = SimPorts::open(&cfg.domain, n, &names, &description)?;
        let intake = Intake::new(s, cfg.active_epoch);
        let csv = match &cfg.out_dir {
            Some(dir) => TrajectoryCsv::create(&dir.join("trajectories.csv"), cfg.record_every)?,
            None => None,
        };
        let view = View::start(&cfg.view, s)?;
        let mut beat = Heartbeat::new(
            RunStatus {
                schema_version: SCHEMA_VERSION,
                phase: RunPhase::WaitingForController as u32,
                duration: s.duration,
                robots_total: n as u32,
                active_epoch: cfg.active_epoch,
                group_count: s.groups.len() as u32,
                active_epochs: intake.active_epochs(),
                ..Default::default()
            },
            s.timing.control_dt(),
        );
        beat.publish(&ports)?;
        let startup_failed =
            waits::for_controller(&ports, &mut beat, &intake, cfg.startup_timeout)?;
        if startup_failed.is_none() {
            info!(
                robots = n,
                mode = s.timing.mode.as_str(),
                pipeline = s.timing.pipeline,
                "controller connected, running"
            );
        }
        if startup_failed.is_none() {
            // Running from here: the manager brings in scripted standbys once it sees this.
            beat.status.phase = RunPhase::Running as u32;
            beat.waiting(&ports, 0, WaitReason::Nothing)?;
        }
        let started = Instant::now();
        Ok(Self {
            cfg,
            s,
            ports,
            beat,
            world: FleetWorld::new(s),
            intake,
            applied: vec![Applied::STOP; n],
            watchdog: Watchdog::new(n, s.groups.iter().map(|g| g.robots.clone()).collect()),
            judge: Judge::new(s),
            tracker: TaskTracker::new(n),
            references,
            counters: Counters::new(s.groups.len()),
            late: Late::new(cfg.out_dir.as_deref())?,
            timings: Timings::new(
                s.total_ticks(),
                s.timing.mode == Mode::Realtime,
                s.groups.len(),
            ),
            states: vec![RobotState::default(); n],
            seen: Vec::new(),
            link: Link::new(s.noise.as_ref(), s.seed, n),
            csv,
            view,
            started,
            origin: started,
            tick: 0,
            published_ns: 0,
            busy: Duration::ZERO,
            next_script: 0,
            write_failed: None,
            startup_failed,
        })
    }

    /// Simulated time of the current tick.
    pub fn t(&self) -> f64 {
        self.tick as f64 * self.s.timing.control_dt()
    }

    /// Takes the manager's requests: an epoch of a group to activate, a group to detach (its
    /// robots stopped at once, and held so until an epoch of it is activated).
    pub fn take_control(&mut self) -> Result<()> {
        let mut detached = GroupSet::EMPTY;
        let intake = &mut self.intake;
        self.ports.drain_control(|req| {
            if let Controlled::Detached(g) = intake.control(req) {
                detached.insert(g);
            }
        })?;
        if !detached.is_empty() {
            self.stop_groups(detached);
            self.report_full(WaitReason::Nothing)?;
        }
        Ok(())
    }

    /// Before state k: the description served to newcomers, the manager's requests, the
    /// scripted swaps due waited for (with a manager), and a swap due carried out. With
    /// `wait_for_standby` (lockstep) the sim waits for the standby to be ready, so the swap
    /// happens at its tick whatever the timing; else it happens at the first tick the
    /// standby is ready.
    pub fn before_state(&mut self, wait_for_standby: bool) -> Result<()> {
        // A controller that started since (a restart, a standby) gets the description.
        self.ports.serve_description();
        self.take_control()?;
        self.await_scripted_swaps()?;
        let tick = self.tick;
        let mut switched = false;
        for g in 0..self.intake.groups.len() {
            let Some((swap, ready)) = self.intake.groups[g].swap_due(tick) else {
                continue;
            };
            // Before the first state there is nothing for a standby to answer (a controller
            // that died before answering tick 0, restarted): switch, and the first-commands
            // wait gives the new one the startup timeout.
            let ready =
                ready || tick == 0 || (wait_for_standby && waits::for_standby(self, g, swap)?);
            if self.intake.groups[g].pending != Some(swap) {
                continue; // withdrawn while the sim waited (its standby died: a Detach)
            }
            if ready {
                self.intake.switch(g, tick);
                switched = true;
            } else if wait_for_standby {
                warn!(
                    group = %self.intake.groups[g].name,
                    epoch = swap.epoch,
                    "the standby controller never answered: keeping the active one"
                );
                self.intake.groups[g].pending = None;
            }
        }
        if switched {
            // Before state k says so: the old controller exits on seeing it, and the manager
            // must know that exit was asked for.
            self.report_full(WaitReason::Nothing)?;
        }
        Ok(())
    }

    /// With a manager: at each scripted swap's tick, waits until it has asked for the switch
    /// of the swap's group (unless that group has already switched as often as it was
    /// scripted to).
    fn await_scripted_swaps(&mut self) -> Result<()> {
        let t = self.t();
        while self.cfg.await_swaps
            && self.next_script < self.s.swaps.len()
            && t >= self.s.swaps[self.next_script].at - 1e-9
        {
            let g = self.s.swaps[self.next_script].group;
            let scripted_before = self.s.swaps[..self.next_script]
                .iter()
                .filter(|e| e.group == g)
                .count();
            let gate = self.intake.groups.get(g);
            if gate.is_some_and(|gate| {
                gate.pending.is_none() && gate.epochs.len() == scripted_before + 1
            }) {
                self.beat.status.waiting_groups = GroupSet::one(g).to_wire();
                self.report_full(WaitReason::SwapRequest)?;
                let deadline = Instant::now() + self.cfg.startup_timeout;
                while self.intake.groups[g].pending.is_none()
                    && Instant::now() < deadline
                    && shutdown::requested().is_none()
                {
                    std::thread::sleep(Duration::from_micros(500));
                    self.take_control()?;
                    self.beat
                        .keep_alive(&self.ports, self.tick, WaitReason::SwapRequest)?;
                }
            }
            self.next_script += 1;
        }
        Ok(())
    }

    /// State k: read from the world, judged by the referee, published (with the end-of-run
    /// flag on the last one). Returns why the run ends, if it does at this tick.
    pub fn publish_state(&mut self) -> Result<Option<EndedBy>> {
        let began = Instant::now();
        let t = self.t();
        self.world.sample_clearances();
        self.world
            .read_states(&mut self.states, self.watchdog.stopped());
        // The referee's verdicts: in the state sample, and what ends the run when all done.
        self.judge.judge(&mut self.states, t, &mut self.tracker);
        // The task's reference at this tick, and the referee's error to it.
        self.references.fill(&mut self.states, self.tick);
        let end = if self.write_failed.is_some() {
            Some(EndedBy::WriteFailed)
        } else if shutdown::requested().is_some() {
            Some(EndedBy::Interrupted)
        } else if t >= self.s.duration - 1e-9 {
            Some(EndedBy::Duration)
        } else if self.s.stop_when_done && self.tracker.all_done() {
            Some(EndedBy::AllDone)
        } else {
            None
        };
        let flags = if end.is_some() {
            STATE_FLAG_END_OF_RUN
        } else {
            0
        };
        let n = self.states.len() as u32;
        let epochs = self.intake.active_epochs();
        let header = StateHeader::new(flags, self.tick, t, n, &epochs[..self.s.groups.len()]);
        if end.is_some() {
            // Before the last state: the controllers exit on it, and the manager must know
            // those exits were asked for.
            self.beat.status.phase = RunPhase::Ending as u32;
            self.report_full(WaitReason::Nothing)?;
        }
        let published = match self.s.noise.as_ref().filter(|n| n.measures()) {
            Some(noise) => {
                let (seed, tick) = (self.s.seed, self.tick);
                crate::noise::measurement::measure(noise, seed, tick, &self.states, &mut self.seen);
                &self.seen
            }
            None => &self.states,
        };
        self.published_ns = self.ports.publish_state(header, published)?;
        self.intake.newest_published = Some(self.tick);
        if end.is_some() {
            // The final pose goes into the recording too.
            self.offer_view(true);
        }
        self.busy += began.elapsed();
        Ok(end)
    }

    /// Takes every waiting command sample: what `due` admits is applied at once.
    pub fn take_commands(&mut self, due: Due, stamps: Stamps) -> Result<()> {
        let Self {
            s,
            ports,
            intake,
            world,
            applied,
            watchdog,
            tracker,
            counters,
            timings,
            link,
            ..
        } = self;
        let mut to = Applying {
            s,
            link: link.as_mut(),
            world,
            applied,
            watchdog,
            tracker,
            counters,
            timings,
        };
        ports.drain_commands(|g, h, payload, origin| {
            if intake.admit(g, h, payload.len(), origin, due, &mut to.counters.ignored) {
                let jump = to.apply(g, h, payload, stamps);
                intake.applied(g, h.tick, jump);
            }
        })
    }

    /// Stops the robots of the groups in `groups`.
    pub fn stop_groups(&mut self, groups: GroupSet) {
        for g in 0..self.s.groups.len() {
            if groups.contains(g) {
                self.watchdog
                    .stop_group(g, &mut self.world, &mut self.applied, &mut self.counters);
            }
        }
    }

    /// The CSV row and the recording of the tick, then physics k → k+1 with the commands
    /// applied now.
    pub fn record_and_step(&mut self) -> Result<()> {
        let began = Instant::now();
        let t = self.t();
        if let Some(rows) = self.csv.as_mut() {
            if let Err(e) = rows.record(self.tick, t, &self.states, &self.applied) {
                error!("{e:#}; ending the run");
                self.write_failed = Some(e);
                self.csv = None;
            }
        }
        self.offer_view(false);
        if let Some(sd) = self
            .s
            .noise
            .map(|n| n.wheel_speed_sd)
            .filter(|sd| *sd > 0.0)
        {
            let (seed, tick) = (self.s.seed, self.tick);
            self.world
                .set_wheel_noise(|i| crate::noise::actuation::wheel_offsets(sd, seed, i, tick));
        }
        for _ in 0..self.s.timing.steps_per_tick() {
            self.world.step();
            self.beat
                .keep_alive(&self.ports, self.tick, WaitReason::Nothing)?;
        }
        // The sim's own time on the tick: this, and the state's read-out and publishing.
        let busy = std::mem::take(&mut self.busy) + began.elapsed();
        self.timings.sim_us.push(busy.as_secs_f64() * 1e6);
        Ok(())
    }

    fn offer_view(&mut self, last: bool) {
        let t = self.t();
        if let Some(view) = self.view.as_mut() {
            let seen = Seen {
                states: &self.states,
                applied: &self.applied,
                tracker: &self.tracker,
                contacts: self.world.contacts(),
            };
            view.offer(self.tick, t, seen, last);
        }
    }

    /// On to the next tick, with a full report if one is due.
    pub fn next_tick(&mut self) -> Result<()> {
        self.tick += 1;
        if self.beat.full_due() {
            self.beat.status.phase = RunPhase::Running as u32;
            self.report_full(WaitReason::Nothing)?;
        }
        Ok(())
    }

    /// Publishes a full report now: the run's counters at this tick, waiting for `reason`.
    pub fn report_full(&mut self, reason: WaitReason) -> Result<()> {
        let sim_time = self.t();
        let status = &mut self.beat.status;
        status.tick = self.tick;
        status.sim_time = sim_time;
        status.robots_done = self.tracker.done_count() as u32;
        status.deadline_misses = self.counters.deadline_misses;
        status.watchdog_stops = self.counters.watchdog_stops;
        status.realtime_factor = sim_time / self.started.elapsed().as_secs_f64().max(1e-9);
        let groups = self.s.groups.len();
        status.group_count = groups as u32;
        status.active_epochs = self.intake.active_epochs();
        status.newest_epochs_seen = self.intake.newest_epochs_seen();
        status.active_epoch = status.active_epochs[0];
        status.newest_epoch_seen = status.newest_epochs_seen.iter().copied().max().unwrap_or(0);
        status.watchdog_active = u32::from(self.watchdog.active());
        status.watchdog_groups = self.watchdog.groups_stopped().to_wire();
        status.detached_groups = self.intake.detached().to_wire();
        for (misses, c) in status
            .group_deadline_misses
            .iter_mut()
            .zip(&self.counters.groups)
        {
            *misses = c.deadline_misses;
        }
        note_refusal(status, &self.intake);
        self.beat.report(&self.ports, self.tick, reason)
    }

    /// The run's summary, once the loop has ended: the CSV closed, the recording finished.
    pub fn summary(&mut self, ended_by: EndedBy) -> Summary {
        let wall = self.started.elapsed().as_secs_f64();
        if let Some(Err(e)) = self.csv.take().map(TrajectoryCsv::finish) {
            error!("{e:#}");
            self.write_failed.get_or_insert(e);
        }
        let mut summary = summarise(Measured {
            scenario: self.s,
            world: &self.world,
            states: &self.states,
            tracker: &self.tracker,
            references: &self.references,
            counters: &self.counters,
            commands_dropped: self.link.as_ref().map(|l| l.dropped),
            swaps: &self.intake.swaps,
            gates: &self.intake.groups,
            timings: &mut self.timings,
            ticks: self.tick,
            wall_s: wall,
            ended_by,
        });
        if let Err(e) = self.late.finish(summary.sim_time_s) {
            error!("{e:#}");
            self.write_failed.get_or_insert(e);
        }
        (summary.first_deadline_miss, summary.last_deadline_miss) = self.late.misses();
        (summary.first_sim_overrun, summary.last_sim_overrun) = self.late.overruns();
        if let Some(view) = self.view.take() {
            view.note(
                format!(
                    "run ended ({ended_by}) at t = {:.2} s: {}/{} robots done",
                    summary.sim_time_s,
                    self.tracker.done_count(),
                    self.states.len()
                ),
                summary.sim_time_s,
            );
            summary.recording = Some(view.finish(summary.sim_time_s));
        }
        summary
    }
}

/// The newest refused epoch and why, in every report.
pub fn note_refusal(status: &mut RunStatus, intake: &Intake) {
    status.refused_epoch = intake.refused.0;
    status.refusal = intake.refused.1 as u32;
}
