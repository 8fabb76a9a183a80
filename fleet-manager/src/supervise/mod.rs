//! Supervising a run: the sim, the active controller, and at most one standby being brought
//! in (a scripted swap, `fleet swap`, or a restart after a failure).

mod events;
mod sim_watch;
mod swap_server;

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Result};
use fleet_protocol::node::create_node;
use fleet_protocol::ranges;
use fleet_protocol::results::Resources;
use fleet_protocol::scenario::{self, Overrides, ResolvedScenario, RestartPolicy};
use fleet_protocol::services;
use fleet_protocol::shutdown;
use fleet_protocol::wire::{ControlKind, ControlRequest, RunPhase, RunStatus, SCHEMA_VERSION};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections;
use serde_json::json;

use crate::cleanup::{remove_dead_nodes, DEAD_NODE_LIMIT};
use crate::cli::Pin;
use crate::launch::{describe, ChildProcess, Program};
use crate::progress::Progress;
use crate::registry::ChildRecord;
use crate::resources::Monitor;
use events::EventLog;
use sim_watch::SimWatch;
use swap_server::{answer, refuse, PendingReply, SwapServer};

const STOP_GRACE: Duration = Duration::from_secs(10);
const CONTROLLER_EXIT_GRACE: Duration = Duration::from_secs(3);
const POLL: Duration = Duration::from_millis(20);
/// How long the watchdog may hold the fleet while the active controller is alive before the
/// manager takes the controller for hung (realtime; in lockstep the sim's own wait already
/// took lockstep-timeout).
const HUNG_AFTER: Duration = Duration::from_secs(1);
/// A scripted swap's standby is started this many simulated seconds before its time.
const SCRIPTED_LEAD: f64 = 2.0;
/// How often the processes' CPU and memory are sampled.
const SAMPLE_EVERY: Duration = Duration::from_millis(100);
/// A pending activation is repeated this often until the sim has switched.
const RESEND_EVERY: Duration = Duration::from_millis(250);
/// An active controller that exited with 0 is held this long for the sim's word that it was
/// asked to (the end of the run, or a swap that retired it); the sim says so before the state
/// that makes the controller exit, so the word is normally there at the next poll.
const EXIT_ZERO_HOLD: Duration = Duration::from_secs(2);

/// Everything a run is started from.
pub struct RunSetup<'a> {
    /// The run's frozen scenario (`<out>/scenario.toml`): the only scenario file its processes
    /// are given; never the user's file.
    pub frozen_path: &'a Path,
    /// That file's text: swaps are resolved from it in memory.
    pub frozen_text: &'a str,
    /// Its fingerprint, handed to every process with the file (an edited copy is refused).
    pub frozen_sha256: &'a str,
    pub scenario: &'a ResolvedScenario,
    pub domain: &'a str,
    pub out_dir: &'a Path,
    pub record_every: u64,
    /// The sim's MCAP recording (`--record`), its thinning, and the live view's address.
    pub mcap: Option<&'a Path>,
    pub mcap_every: u64,
    pub live: Option<std::net::SocketAddr>,
    pub startup_timeout: Duration,
    pub sim_bin: &'a Program,
    pub controller_bin: &'a Program,
    pub pin: Pin,
}

/// How the supervised part of a run ended.
pub enum Outcome {
    SimFinished,
    SimFailed(String),
    ControllerFailed(String),
    Interrupted(i32),
}

pub struct Report {
    pub outcome: Outcome,
    pub restarts: u32,
    pub resources: Resources,
    /// Why `events.jsonl` is incomplete (a write failed), if it is.
    pub events_failed: Option<String>,
}

/// Why a standby is being brought in.
enum Purpose {
    /// The scenario's `[[events]]` swap number i.
    Scripted(usize),
    /// `fleet swap`, answered when done.
    Cli(Option<PendingReply>),
    /// The active controller failed.
    Restart,
}

struct Standby {
    epoch: u32,
    child: ChildProcess,
    purpose: Purpose,
    since: Instant,
}

struct Supervisor<'a> {
    setup: &'a RunSetup<'a>,
    events: EventLog,
    control: Publisher<services::Ipc, ControlRequest, ()>,
    request_id: u64,
    next_epoch: u32,
    active: Option<(u32, ChildProcess)>,
    standby: Option<Standby>,
    retiring: Vec<ChildProcess>,
    next_script: usize,
    restarts: u32,
    restart_at: Option<Instant>,
    status: RunStatus,
    watchdog_since: Option<Instant>,
    last_request: ControlRequest,
    last_sent: Instant,
    /// The epoch of the controller that failed last (what a restart replaces).
    failed_epoch: u32,
    /// The frozen scenario each controller epoch was started from (a restart gets the file of
    /// the controller it replaces).
    scenario_files: std::collections::HashMap<u32, Frozen>,
    /// Since when the active controller has been seen exited with 0, before the sim said why.
    exit_zero_since: Option<Instant>,
}

pub fn supervise(
    setup: &RunSetup,
    mut registered: impl FnMut(Vec<ChildRecord>, u32) -> Result<()>,
) -> Result<Report> {
    let node = create_node(setup.domain, "fleet-manager")?;
    let status_sub = services::status_service(&node)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("{}: cannot subscribe: {e:?}", services::STATUS_SERVICE))?;
    let control = services::control_service(&node)?
        .publisher_builder()
        .create()
        .map_err(|e| {
            anyhow!(
                "{}: cannot create publisher: {e:?}",
                services::CONTROL_SERVICE
            )
        })?;
    let swaps = SwapServer::open(&node)?;

    let (sim_core, _) = setup.pin.cores();
    let mut sim = ChildProcess::spawn(
        "fleet-sim",
        setup.sim_bin,
        &sim_args(setup),
        &setup.out_dir.join("sim.log"),
        sim_core,
    )?;
    let mut monitor = Monitor::new(setup.domain);
    let mut last_sample = Instant::now();
    let mut sup = Supervisor {
        setup,
        events: EventLog::create(&setup.out_dir.join("events.jsonl"))?,
        control,
        request_id: 0,
        next_epoch: 2,
        active: None,
        standby: None,
        retiring: Vec::new(),
        next_script: 0,
        restarts: 0,
        restart_at: None,
        status: RunStatus::default(),
        watchdog_since: None,
        last_request: ControlRequest::default(),
        last_sent: Instant::now(),
        failed_epoch: 0,
        scenario_files: [(1, Frozen::of_run(setup))].into(),
        exit_zero_since: None,
    };
    let lockstep_timeout = Duration::from_secs_f64(setup.scenario.timing.lockstep_timeout);
    let mut sim_watch = SimWatch::new(setup.startup_timeout, lockstep_timeout);
    let first = sup.spawn_controller(1, false)?;
    sup.events.log(
        0.0,
        "controller-started",
        json!({ "epoch": 1, "pid": first.pid() }),
    );
    sup.active = Some((1, first));
    // The record only helps a later command clean up after a killed manager: a run whose
    // record cannot be updated (a full /tmp) goes on, and says so once.
    let mut record_failed = false;
    let mut update_record = |children, epoch| {
        if let Err(e) = registered(children, epoch) {
            if !std::mem::replace(&mut record_failed, true) {
                eprintln!(
                    "fleet: warning: the run goes on, but its registry record is not up to date \
                     ({}): if fleet is killed, `fleet clean` may not find its processes",
                    crate::escape::escaped(&format!("{e:#}"))
                );
            }
        }
    };
    update_record(sup.children(&sim), 1);

    let mut progress = Progress::new();
    let total = setup.scenario.robots.len();
    let outcome = loop {
        if let Some(signal) = shutdown::requested() {
            break Outcome::Interrupted(signal);
        }
        if let Some(status) = sim.try_exit() {
            break if status.success() {
                Outcome::SimFinished
            } else {
                Outcome::SimFailed(failure(&sim, status))
            };
        }
        let mut newest = None;
        while let Ok(Some(sample)) = status_sub.receive() {
            newest = Some(*sample.payload());
        }
        if let Some(s) = newest.filter(|s| s.robots_total as usize == total) {
            sup.status = s;
            sim_watch.heard(&s);
            progress.update(&s);
        }
        if let Some(why) = sim_watch.check(sim.pid()) {
            break Outcome::SimFailed(why);
        }
        if last_sample.elapsed() >= SAMPLE_EVERY {
            last_sample = Instant::now();
            monitor.sample(sim.pid(), &sup.controller_pids());
        }
        let before = sup.active.as_ref().map(|(e, _)| *e);
        if let Err(why) = sup.watch_controllers() {
            break Outcome::ControllerFailed(why);
        }
        sup.take_swap_requests(&swaps);
        sup.start_scripted_swap();
        // Delivers the newest request to a sim that subscribed after it was sent.
        let _ = sup.control.update_connections();
        if sup.standby.is_some() && sup.last_sent.elapsed() > RESEND_EVERY {
            sup.resend_request();
        }
        let after = sup.active.as_ref().map(|(e, _)| *e);
        if before != after {
            update_record(sup.children(&sim), after.unwrap_or(0));
        }
        std::thread::sleep(POLL);
    };
    progress.finish();
    // The sim's last words (it reports before it exits): whether a restart had taken over.
    while let Ok(Some(sample)) = status_sub.receive() {
        if sample.payload().robots_total as usize == total {
            sup.status = *sample.payload();
        }
    }
    let outcome = match (outcome, sup.unfinished_restart()) {
        (Outcome::SimFinished, Some(why)) => Outcome::ControllerFailed(why),
        (outcome, _) => outcome,
    };
    let sim_time = sup.status.sim_time;
    match &outcome {
        Outcome::SimFinished => {}
        Outcome::SimFailed(why) => sup
            .events
            .log(sim_time, "sim-failed", json!({ "why": why })),
        Outcome::ControllerFailed(why) => {
            sup.events
                .log(sim_time, "controller-failed", json!({ "why": why }))
        }
        Outcome::Interrupted(signal) => {
            sup.events
                .log(sim_time, "interrupted", json!({ "signal": signal }))
        }
    }
    if !matches!(outcome, Outcome::SimFinished) {
        // The sim first: on SIGTERM it ends the run and writes the results so far (a stopped
        // sim is continued first, or the SIGTERM would wait for it).
        sim.signal(libc::SIGCONT);
        sim.stop(STOP_GRACE);
    }
    sup.stop_controllers(matches!(outcome, Outcome::SimFinished));
    let restarts = sup.restarts;
    let events_failed = sup.events.failure();
    // Ports before the node they belong to.
    drop(sup);
    drop(swaps);
    drop(status_sub);
    drop(node);
    Ok(Report {
        outcome,
        restarts,
        resources: monitor.finish(),
        events_failed,
    })
}

impl Supervisor<'_> {
    /// A run that ended while a failed controller was not yet replaced did not complete under
    /// control: why, if so.
    fn unfinished_restart(&self) -> Option<String> {
        let replacing = |s: &&Standby| {
            matches!(s.purpose, Purpose::Restart) && s.epoch != self.status.active_epoch
        };
        if let Some(sb) = self.standby.as_ref().filter(replacing) {
            return Some(format!(
                "the restarted controller (epoch {}) never became ready: the run ended {:.1} s \
                 after it was started, with the fleet stopped",
                sb.epoch,
                sb.since.elapsed().as_secs_f64()
            ));
        }
        self.restart_at.map(|_| {
            format!(
                "the run ended before the failed controller (epoch {}) was restarted",
                self.failed_epoch
            )
        })
    }

    fn controller_pids(&self) -> Vec<u32> {
        let mut v: Vec<u32> = self.active.iter().map(|(_, c)| c.pid()).collect();
        v.extend(self.standby.iter().map(|s| s.child.pid()));
        v.extend(self.retiring.iter().map(ChildProcess::pid));
        v
    }

    fn children(&self, sim: &ChildProcess) -> Vec<ChildRecord> {
        let mut v = vec![sim.record()];
        v.extend(self.active.iter().map(|(_, c)| c.record()));
        v.extend(self.standby.iter().map(|s| s.child.record()));
        v.extend(self.retiring.iter().map(ChildProcess::record));
        v
    }

    /// Starts the controller of `epoch` from its frozen scenario ([`Self::freeze_for`]).
    fn spawn_controller(&self, epoch: u32, rebuild: bool) -> Result<ChildProcess> {
        let file = self
            .scenario_files
            .get(&epoch)
            .cloned()
            .unwrap_or_else(|| Frozen::of_run(self.setup));
        let mut args = common_args(self.setup, &file);
        args.extend(["--epoch".into(), epoch.to_string().into()]);
        if rebuild {
            args.push("--no-handover".into());
        }
        let log = self.setup.out_dir.join(format!("controller-e{epoch}.log"));
        let (_, core) = self.setup.pin.cores();
        ChildProcess::spawn(
            "fleet-controller",
            self.setup.controller_bin,
            &args,
            &log,
            core,
        )
    }

    fn request_activation(&mut self, epoch: u32, not_before_tick: u64) {
        self.request_id += 1;
        self.last_request = ControlRequest {
            schema_version: SCHEMA_VERSION,
            kind: ControlKind::Activate as u32,
            epoch,
            _reserved: 0,
            not_before_tick,
            request_id: self.request_id,
        };
        self.resend_request();
    }

    /// Sends the newest request again (same id: the sim applies it once). A request can be
    /// lost if it goes out before the sim subscribed; while a standby waits, it is repeated.
    fn resend_request(&mut self) {
        let _ = self.control.send_copy(self.last_request);
        self.last_sent = Instant::now();
    }

    /// Whether the sim has said the run is ending (or over): controllers are asked to exit.
    fn run_ending(&self) -> bool {
        [RunPhase::Ending as u32, RunPhase::Finished as u32].contains(&self.status.phase)
    }

    /// A controller of `epoch` failed: in events.jsonl, and a line on the terminal (`which`
    /// says which controller, before its name).
    fn controller_failed(&mut self, epoch: u32, why: &str, which: &str) {
        let sim_time = self.status.sim_time;
        self.events.log(
            sim_time,
            "controller-failed",
            json!({ "epoch": epoch, "why": why }),
        );
        let first_line = why.lines().next().unwrap_or_default();
        notice(&format!(
            "fleet: warning: at t = {sim_time:.2} s {which}{first_line}"
        ));
    }

    /// Schedules a restart after the backoff, if `[supervision]` allows one more; false if not.
    fn schedule_restart(&mut self) -> bool {
        let policy = &self.setup.scenario.supervision;
        if policy.restart == RestartPolicy::Never || self.restarts >= policy.max_restarts {
            return false;
        }
        // Doubled per restart, at most the longest backoff allowed (no overflow).
        let doublings = self.restarts.min(32) as i32;
        let backoff = (policy.backoff * 2f64.powi(doublings)).min(ranges::MAX_BACKOFF_S);
        self.restart_at = Some(Instant::now() + Duration::from_secs_f64(backoff));
        true
    }

    /// Process exits, promotion of a standby the sim switched to, hung and failed controllers.
    fn watch_controllers(&mut self) -> Result<(), String> {
        let sim_time = self.status.sim_time;
        self.retiring.retain_mut(|c| c.try_exit().is_none());

        // The sim switched to the standby: it is the active controller now.
        if let Some(sb) = self
            .standby
            .as_ref()
            .filter(|s| s.epoch == self.status.active_epoch)
        {
            let epoch = sb.epoch;
            let sb = self.standby.take().expect("checked");
            let from = self.active.as_ref().map_or(self.failed_epoch, |(e, _)| *e);
            if let Some((_, old)) = self.active.take() {
                self.retiring.push(old);
            }
            self.events.log(
                sim_time,
                "swap-done",
                json!({ "from_epoch": from, "to_epoch": epoch, "tick": self.status.tick }),
            );
            match sb.purpose {
                Purpose::Cli(Some(reply)) => {
                    answer(reply, true, from, epoch, self.status.tick, "swapped")
                }
                Purpose::Scripted(i) => self.next_script = i + 1,
                Purpose::Cli(None) | Purpose::Restart => {}
            }
            self.active = Some((epoch, sb.child));
            self.watchdog_since = None;
            self.exit_zero_since = None;
        }

        // A standby that died or never came up: the old controller stays in charge.
        if let Some(sb) = self.standby.as_mut() {
            let exited = sb.child.try_exit();
            let too_slow = sb.since.elapsed() > self.setup.startup_timeout;
            if exited.is_some() || too_slow {
                let mut sb = self.standby.take().expect("checked");
                let why = match exited {
                    Some(status) => failure(&sb.child, status),
                    None => {
                        sb.child.signal(libc::SIGKILL);
                        format!(
                            "the new controller did not take over within {:?}",
                            self.setup.startup_timeout
                        )
                    }
                };
                let active = self.active.as_ref().map_or(0, |(e, _)| *e);
                self.request_activation(active, 0); // withdraw the pending switch
                self.events.log(
                    sim_time,
                    "swap-failed",
                    json!({ "epoch": sb.epoch, "why": why }),
                );
                match sb.purpose {
                    Purpose::Cli(Some(reply)) => answer(reply, false, active, sb.epoch, 0, &why),
                    Purpose::Scripted(i) => self.next_script = i + 1,
                    Purpose::Restart if exited.is_none() => {
                        return Err(format!(
                            "the restarted controller (epoch {}) never became ready within the \
                             startup timeout ({:.1} s) and was killed; the fleet stood stopped",
                            sb.epoch,
                            self.setup.startup_timeout.as_secs_f64()
                        ))
                    }
                    Purpose::Restart => {
                        // One more failure: restarted again while [supervision] allows.
                        self.failed_epoch = sb.epoch;
                        self.controller_failed(sb.epoch, &why, "the restarted ");
                        if !self.schedule_restart() {
                            return Err(format!("the restarted controller failed: {why}"));
                        }
                    }
                    Purpose::Cli(None) => {}
                }
            }
        }

        // The active controller: dead, or hung (the sim's watchdog holds the fleet).
        let mut failed = None;
        let run_ending = self.run_ending();
        if let Some((epoch, child)) = self.active.as_mut() {
            if let Some(status) = child.try_exit() {
                if !status.success() {
                    failed = Some(failure(child, status));
                } else if !run_ending {
                    // Exit 0 is asked for only at the end of the run and when a swap retires
                    // the controller: the sim says either before the state that causes it.
                    let since = *self.exit_zero_since.get_or_insert_with(Instant::now);
                    if since.elapsed() > EXIT_ZERO_HOLD {
                        let why = format!(
                            "{} (epoch {epoch}) exited with code 0 at tick {} while the run \
                             went on (nobody asked it to stop)",
                            child.name, self.status.tick
                        );
                        failed = Some(with_log_tail(child, why));
                    }
                }
            } else if self.status.watchdog_active != 0
                && self.status.active_epoch == *epoch
                && self.standby.is_none()
            {
                let since = *self.watchdog_since.get_or_insert_with(Instant::now);
                if since.elapsed() > HUNG_AFTER {
                    child.signal(libc::SIGKILL);
                    failed = Some(format!("fleet-controller (epoch {epoch}) stopped answering: the sim's watchdog stopped the fleet"));
                }
            } else {
                self.watchdog_since = None;
            }
        }
        if let Some(why) = failed {
            let (epoch, mut child) = self.active.take().expect("checked");
            self.failed_epoch = epoch;
            self.exit_zero_since = None;
            child.wait_or_kill(Duration::from_secs(1));
            self.controller_failed(epoch, &why, "");
            // Its iceoryx2 node is dead now: remove its ports and files before a successor comes.
            // Bounded: iceoryx2 can wait forever on a storage the dead process left half-made.
            let cleaned = remove_dead_nodes(self.setup.domain, DEAD_NODE_LIMIT);
            self.events.log(
                sim_time,
                "dead-nodes-cleaned",
                json!({ "epoch": epoch, "nodes": cleaned, "finished": cleaned.is_some() }),
            );
            if !self.schedule_restart() {
                return Err(why);
            }
            if let Some(sb) = self.standby.take() {
                // A swap in flight loses its old controller: the standby cannot get a handover.
                let mut child = sb.child;
                child.signal(libc::SIGKILL);
                if let Purpose::Cli(Some(reply)) = sb.purpose {
                    answer(
                        reply,
                        false,
                        epoch,
                        sb.epoch,
                        0,
                        "the active controller failed during the swap",
                    );
                }
            }
        }
        if self.restart_at.is_some_and(|at| Instant::now() >= at) && self.standby.is_none() {
            self.restart_at = None;
            self.restarts += 1;
            let epoch = self.next_epoch;
            self.next_epoch += 1;
            // The replacement runs the settings of the controller it replaces.
            let replaced = self
                .scenario_files
                .get(&self.failed_epoch)
                .cloned()
                .unwrap_or_else(|| Frozen::of_run(self.setup));
            self.scenario_files.insert(epoch, replaced);
            let child = self
                .spawn_controller(epoch, true)
                .map_err(|e| format!("cannot restart the controller: {e:#}"))?;
            self.events.log(
                sim_time,
                "controller-restarted",
                json!({ "epoch": epoch, "restart": self.restarts, "pid": child.pid() }),
            );
            notice(&format!(
                "fleet: restarting the controller as epoch {epoch} (restart {} of at most {})",
                self.restarts, self.setup.scenario.supervision.max_restarts
            ));
            self.request_activation(epoch, 0);
            self.standby = Some(Standby {
                epoch,
                child,
                purpose: Purpose::Restart,
                since: Instant::now(),
            });
        }
        Ok(())
    }

    /// Brings in the standby of the next scripted swap, shortly before its time.
    fn start_scripted_swap(&mut self) {
        let swaps = &self.setup.scenario.swaps;
        let ending = self.run_ending();
        let running =
            (self.status.phase == RunPhase::Running as u32 || self.status.tick > 0) && !ending;
        if !running
            || self.standby.is_some()
            || self.active.is_none()
            || self.restart_at.is_some()
            || self.next_script >= swaps.len()
        {
            return;
        }
        let i = self.next_script;
        // Not long before its time: a standby in flight holds off `fleet swap` and restarts.
        // (A lockstep sim that gets there first waits for it.)
        if self.status.sim_time < swaps[i].at - SCRIPTED_LEAD {
            return;
        }
        let epoch = self.next_epoch;
        self.next_epoch += 1;
        let hz = self.setup.scenario.timing.control_hz as f64;
        let tick = (swaps[i].at * hz - 1e-9).ceil().max(0.0) as u64;
        let set = swaps[i].set.clone();
        let started = self
            .freeze_for(epoch, &set, None)
            .map_err(anyhow::Error::msg)
            .and_then(|()| self.spawn_controller(epoch, false));
        match started {
            Ok(child) => {
                self.events.log(self.status.sim_time, "swap-requested", json!({ "epoch": epoch, "at": swaps[i].at, "tick": tick, "set": swaps[i].set, "scripted": true }));
                self.request_activation(epoch, tick);
                self.standby = Some(Standby {
                    epoch,
                    child,
                    purpose: Purpose::Scripted(i),
                    since: Instant::now(),
                });
            }
            Err(e) => {
                self.events.log(
                    self.status.sim_time,
                    "swap-failed",
                    json!({ "epoch": epoch, "why": format!("{e:#}") }),
                );
                self.next_script = i + 1;
            }
        }
    }

    /// Takes `fleet swap` requests: checked first (bad settings never start a process).
    fn take_swap_requests(&mut self, server: &SwapServer) {
        let Ok(Some(ask)) = server.next() else { return };
        let active = self.active.as_ref().map_or(0, |(e, _)| *e);
        if self.standby.is_some() || self.active.is_none() || self.restart_at.is_some() {
            answer(
                ask.reply,
                false,
                active,
                0,
                0,
                "another swap or a restart is in progress: try again",
            );
            return;
        }
        let epoch = self.next_epoch;
        let resolved = match self.resolve_swap(&ask.sets, ask.controller.as_deref()) {
            Ok(s) => s,
            Err(why) => {
                self.events
                    .log(self.status.sim_time, "swap-refused", json!({ "why": why }));
                refuse(ask.reply, active, &why);
                return;
            }
        };
        if let Err(why) = self.write_frozen(epoch, &resolved) {
            self.events
                .log(self.status.sim_time, "swap-failed", json!({ "why": why }));
            answer(ask.reply, false, active, 0, 0, &why);
            return;
        }
        self.next_epoch += 1;
        match self.spawn_controller(epoch, false) {
            Ok(child) => {
                self.events.log(self.status.sim_time, "swap-requested", json!({ "epoch": epoch, "set": ask.sets, "controller": ask.controller, "scenario": self.scenario_files.get(&epoch).map(|f| &f.path), "scripted": false }));
                self.request_activation(epoch, 0);
                self.standby = Some(Standby {
                    epoch,
                    child,
                    purpose: Purpose::Cli(Some(ask.reply)),
                    since: Instant::now(),
                });
            }
            Err(e) => answer(ask.reply, false, active, epoch, 0, &format!("{e:#}")),
        }
    }

    /// The settings of a swap to `epoch`: the run's frozen scenario with `sets` and the
    /// `[controller]` table (TOML text, from `fleet swap --scenario`) laid over it. They must
    /// resolve, change only the controller, and give buildable references; then they are
    /// frozen into `<out>/scenario-e<epoch>.toml` for the new controller. Nothing here reads a
    /// user's file: the run's scenario is in memory, the table came over the wire.
    fn freeze_for(
        &mut self,
        epoch: u32,
        sets: &[String],
        controller: Option<&str>,
    ) -> Result<(), String> {
        let s = self.resolve_swap(sets, controller)?;
        self.write_frozen(epoch, &s)
    }

    /// The run's scenario with a swap's settings laid over it, checked (an error here is the
    /// request's fault: bad input).
    fn resolve_swap(
        &self,
        sets: &[String],
        controller: Option<&str>,
    ) -> Result<ResolvedScenario, String> {
        if let Some(bad) = sets
            .iter()
            .find(|s| !s.trim_start().starts_with("controller."))
        {
            return Err(format!(
                "--set {bad}: only controller.* settings can change in a swap"
            ));
        }
        let controller = match controller {
            None => None,
            Some(text) => {
                let mut t: toml::Table = text
                    .parse()
                    .map_err(|e| format!("the swap's [controller] table: {e}"))?;
                match t.remove("controller") {
                    Some(toml::Value::Table(c)) => Some(c),
                    _ => return Err("the swap's settings hold no [controller] table".into()),
                }
            }
        };
        let overrides = Overrides {
            sets: sets.to_vec(),
            controller,
            ..Default::default()
        };
        let origin = self.setup.frozen_path.display().to_string();
        let mut s = scenario::parse(
            self.setup.frozen_text,
            &origin,
            &self.setup.scenario.name,
            &overrides,
        )
        .map_err(|e| e.to_string())?;
        fleet_protocol::reference::check_all(&s).map_err(|e| e.to_string())?;
        s.source = self.setup.scenario.source.clone();
        s.explicit_robots = self.setup.scenario.explicit_robots;
        Ok(s)
    }

    /// Freezes `s` into `<out>/scenario-e<epoch>.toml` for the controller of `epoch`.
    fn write_frozen(&mut self, epoch: u32, s: &ResolvedScenario) -> Result<(), String> {
        let file = self.setup.out_dir.join(format!("scenario-e{epoch}.toml"));
        let text = scenario::freeze::to_toml(s).map_err(|e| e.to_string())?;
        let sha256 = scenario::freeze::write(&file, &text)
            .map_err(|e| format!("cannot write {}: {e}", file.display()))?;
        self.scenario_files
            .insert(epoch, Frozen { path: file, sha256 });
        Ok(())
    }

    fn stop_controllers(&mut self, run_finished: bool) {
        let grace = if run_finished {
            CONTROLLER_EXIT_GRACE
        } else {
            Duration::ZERO
        };
        if let Some((_, c)) = self.active.as_mut() {
            if run_finished {
                c.wait_or_kill(grace);
            } else {
                c.stop(STOP_GRACE);
            }
        }
        if let Some(mut sb) = self.standby.take() {
            sb.child.stop(STOP_GRACE);
            if let Purpose::Cli(Some(reply)) = sb.purpose {
                answer(
                    reply,
                    false,
                    0,
                    sb.epoch,
                    0,
                    "the run ended before the swap",
                );
            }
        }
        for c in &mut self.retiring {
            c.stop(STOP_GRACE);
        }
    }
}

/// A line for the person at the terminal, on its own line even while the progress line is
/// drawn there (it is redrawn after).
fn notice(line: &str) {
    use std::io::IsTerminal;
    let clear = if std::io::stderr().is_terminal() {
        "\r\x1b[2K"
    } else {
        ""
    };
    eprintln!("{clear}{}", crate::escape::escaped(line));
}

fn failure(child: &ChildProcess, status: std::process::ExitStatus) -> String {
    let mut msg = format!("{} {}", child.name, describe(status));
    match status.code().map(|c| c - 128) {
        Some(libc::SIGTERM) => msg.push_str(" (it was sent SIGTERM)"),
        Some(libc::SIGINT) => msg.push_str(" (it was sent SIGINT)"),
        _ => {}
    }
    with_log_tail(child, msg)
}

/// `msg`, then the last lines of the child's log.
fn with_log_tail(child: &ChildProcess, mut msg: String) -> String {
    let tail = child.log_tail(8);
    if !tail.trim().is_empty() {
        msg.push_str(&format!(
            " (last lines of {}):\n{tail}\n",
            child.log.display()
        ));
    }
    msg
}

/// Every process of a run gets a frozen scenario (everything resolved: no --robots, --mode
/// or --set), never the user's file.
/// A frozen scenario file of the run and its fingerprint.
#[derive(Debug, Clone)]
struct Frozen {
    path: PathBuf,
    sha256: String,
}

impl Frozen {
    /// The run's own copy (`<out>/scenario.toml`).
    fn of_run(setup: &RunSetup) -> Self {
        Self {
            path: setup.frozen_path.to_owned(),
            sha256: setup.frozen_sha256.to_owned(),
        }
    }
}

fn common_args(setup: &RunSetup, frozen: &Frozen) -> Vec<OsString> {
    vec![
        "--scenario".into(),
        frozen.path.as_os_str().into(),
        "--scenario-sha256".into(),
        frozen.sha256.as_str().into(),
        "--domain".into(),
        setup.domain.into(),
    ]
}

fn sim_args(setup: &RunSetup) -> Vec<OsString> {
    let mut v = common_args(setup, &Frozen::of_run(setup));
    v.extend(["--out".into(), setup.out_dir.into()]);
    v.extend([
        "--record-every".into(),
        setup.record_every.to_string().into(),
    ]);
    v.extend([
        "--startup-timeout".into(),
        setup.startup_timeout.as_secs_f64().to_string().into(),
    ]);
    if let Some(file) = setup.mcap {
        v.extend(["--mcap".into(), file.into()]);
    }
    if let Some(addr) = setup.live {
        v.extend(["--live".into(), addr.to_string().into()]);
    }
    v.extend(["--mcap-every".into(), setup.mcap_every.to_string().into()]);
    // The manager carries out the scenario's scripted swaps: the sim waits for them.
    v.push("--await-swaps".into());
    v
}
