//! Supervising a run: the sim and, per controller group, the controller in charge and at
//! most one standby being brought in (a scripted swap, `fleet swap`, or a restart after a
//! failure). Groups are supervised apart: one failing never ends the others, unless it has
//! exhausted its restarts.

mod bring_in;
pub(crate) mod controller_launch;
pub(crate) mod core;
mod ending;
mod epoch_scenario;
mod errors;
mod events;
mod group;
mod host;
mod join_host;
mod local_host;
mod perform;
mod remote;
mod remote_link;
mod retiring;
mod run_loop;
mod sim_events;
mod sim_watch;
mod start;
mod status;
mod stray_watch;
mod swap_server;
pub mod timing;
mod watch;

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Result;
use fleet_protocol::cli::RunTarget;
use fleet_protocol::event_kind::EventKind;
use fleet_protocol::node::create_node;

use fleet_protocol::results::{EndReason, RemoteResult, Resources};
use fleet_protocol::scenario::groups::list_ids;
use fleet_protocol::scenario::{ControllerProgram, ResolvedScenario};
use fleet_protocol::services;
use fleet_protocol::sim_args::SimArgs;
use fleet_protocol::wire::{
    ControlKind, ControlRequest, Refusal, RunPhase, RunStatus, SCHEMA_VERSION,
};
use iceoryx2::port::publisher::Publisher;
use serde_json::json;

use crate::cli::Pin;
use crate::launch::{describe, ChildProcess, Program};
use crate::registry::{ChildRecord, GroupRecord};
use controller_launch::{EpochLaunch, Takeover};
use events::EventLog;
pub use group::RETIRE_LIMIT;
use group::{GroupStatus, GroupSup, Purpose, Standby};
use run_loop::Polling;
use status::StatusFeed;
use swap_server::{answer, SwapServer};
use timing::STOP_GRACE;

pub use remote::start_bridge;
pub use remote_link::{RemoteEvent, RemoteLink, RemoteOrder};
const CONTROLLER_EXIT_GRACE: Duration = Duration::from_secs(3);
/// A scripted swap's standby is started this many simulated seconds before its time.
const SCRIPTED_LEAD: f64 = 2.0;
/// A pending activation is repeated this often until the sim has switched.
const RESEND_EVERY: Duration = Duration::from_millis(250);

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
    pub pin: Pin,
}

/// How the supervised part of a run ended.
pub enum Outcome {
    SimFinished,
    SimFailed(String),
    ControllerFailed(String),
    Interrupted(i32),
}

/// What the manager knows of one group at the end of the run.
pub struct GroupReport {
    pub name: String,
    /// How often its controller was restarted.
    pub restarts: u32,
    /// A remote group's joins and lost links (`None` for a local group).
    pub remote: Option<RemoteResult>,
}

pub struct Report {
    pub outcome: Outcome,
    /// Restarts over every group.
    pub restarts: u32,
    /// Per group, in the scenario's order.
    pub groups: Vec<GroupReport>,
    pub resources: Resources,
    /// Why `events.jsonl` is incomplete (a write failed), if it is.
    pub events_failed: Option<String>,
    /// The program of each controller epoch that was started.
    pub programs: BTreeMap<u32, ControllerProgram>,
    /// Joins refused (`None` without a remote group).
    pub joins_refused: Option<u32>,
}

struct Supervisor<'a> {
    setup: &'a RunSetup<'a>,
    events: EventLog,
    control: Publisher<services::Ipc, ControlRequest, ()>,
    /// One counter for the run's requests (the sim applies each id once, in order).
    request_id: u64,
    /// One counter for the run's epochs, so that an epoch names its group: group g's first is
    /// g + 1, and every swap or restart of any group takes the next.
    next_epoch: u32,
    groups: Vec<GroupSup>,
    /// The sim's newest report, and where they come from (status.rs).
    status: RunStatus,
    feed: StatusFeed,
    /// What each controller epoch was started from: its group, frozen scenario and program (a
    /// restart gets those of the controller it replaces).
    launches: BTreeMap<u32, EpochLaunch>,
    /// Cores of this machine (for `--pin spread`).
    ncpu: usize,
    /// Joins the bridge refused (no group: supervise/remote_link.rs).
    joins_refused: u32,
    /// Whether the sim has said it runs (its controllers all connected).
    sim_ran: bool,
}

/// Supervises the run of `setup`: its sim, its local groups' controllers, and through `remote`
/// (the bridge, supervise/remote.rs; required when a group is remote) its remote groups.
/// `registered` is told the run's processes and groups whenever they change.
pub fn supervise(
    setup: &RunSetup,
    mut remote: Option<Box<dyn RemoteLink>>,
    mut registered: impl FnMut(Vec<ChildRecord>, Vec<GroupRecord>) -> Result<()>,
) -> Result<Report> {
    if let (None, Some(g)) = (
        &remote,
        setup.scenario.groups.iter().find(|g| !g.host.is_local()),
    ) {
        anyhow::bail!(
            "group {:?} is remote: remote groups need the bridge",
            g.name
        );
    }
    crate::strays::become_subreaper();
    let node = create_node(setup.domain, "fleet-manager")?;
    let swaps = SwapServer::open(&node)?;
    let mut sup = Supervisor::open(setup, &node)?;
    let mut sim = ChildProcess::spawn(
        "fleet-sim",
        setup.sim_bin,
        &sim_args(setup),
        &[],
        &setup.out_dir.join("sim.log"),
        setup.pin.sim_core(),
    )?;
    sup.start_first_controllers()?;
    // The record only helps a later command clean up after a killed manager: a run whose
    // record cannot be updated (a full /tmp) goes on, and says so once.
    let mut record_failed = false;
    let mut update_record = |children, groups| {
        if let Err(e) = registered(children, groups) {
            if !std::mem::replace(&mut record_failed, true) {
                eprintln!(
                    "fleet: warning: the run goes on, but its registry record is not up to date \
                     ({}): if fleet is killed, `fleet clean` may not find its processes",
                    crate::escape::escaped(&format!("{e:#}"))
                );
            }
        }
    };
    update_record(sup.children(&sim), sup.group_records());
    let mut polling = Polling::new(setup);
    let io = run_loop::Io {
        sim: &mut sim,
        swaps: &swaps,
        remote: remote.as_deref_mut(),
        update_record: &mut update_record,
    };
    let outcome = polling.run(&mut sup, io);
    let outcome = sup.settle(outcome);
    sup.stop_all(&mut sim, &outcome, &mut polling);
    if let Some(link) = remote.take() {
        link.stop(match &outcome {
            Outcome::SimFinished => "the run is over",
            _ => "the run could not complete",
        });
    }
    let report = sup.report(outcome, polling);
    // Ports before the node they belong to.
    drop(sup);
    drop(swaps);
    drop(node);
    Ok(report)
}

/// Whether the run has a group on another host.
fn remote_groups(setup: &RunSetup) -> bool {
    setup.scenario.groups.iter().any(|g| !g.host.is_local())
}

impl Supervisor<'_> {
    /// Whether the run has several groups (messages then name the group).
    fn several(&self) -> bool {
        self.groups.len() > 1
    }

    /// Appends an event about group `g` (its name in `"group"`).
    fn event(&mut self, g: usize, event: EventKind, fields: serde_json::Value) {
        self.event_at(g, self.status.sim_time, event, fields);
    }

    /// [`Self::event`] at simulated time `sim_time`.
    fn event_at(
        &mut self,
        g: usize,
        sim_time: f64,
        event: EventKind,
        mut fields: serde_json::Value,
    ) {
        if let Some(obj) = fields.as_object_mut() {
            obj.insert("group".into(), self.groups[g].name.clone().into());
        }
        self.events.log(sim_time, event, fields);
    }

    /// `swap-done` of group `g`: the sim switched from `from` to `to` at `tick` (`more`: the
    /// host's own fields).
    fn swap_done(&mut self, g: usize, from: u32, to: u32, tick: u64, more: serde_json::Value) {
        let mut fields = json!({
            "from_epoch": from,
            "to_epoch": to,
            "tick": tick,
            "from_program": self.program_of(from).to_json(),
            "to_program": self.program_of(to).to_json(),
        });
        if let (Some(obj), serde_json::Value::Object(more)) = (fields.as_object_mut(), more) {
            obj.extend(more);
        }
        self.event(g, EventKind::SwapDone, fields);
    }

    /// What the sim's status says of group `g`.
    fn seen(&self, g: usize) -> GroupStatus<'_> {
        GroupStatus(&self.status, g)
    }

    /// The epoch in charge of each group, by the manager's account.
    fn active_epochs(&self) -> Vec<u32> {
        self.groups.iter().map(GroupSup::active_epoch).collect()
    }

    /// A run that ended while a group had no controller in charge did not complete under
    /// control: a failed controller not yet replaced, or the one in charge already ended with
    /// a failure that the manager had not seen yet (the sim's end came first). Why, if so.
    fn unfinished_restart(&mut self) -> Option<String> {
        let several = self.several();
        for g in &mut self.groups {
            let which = g.named(several);
            if let Some((_, child)) = g.active.as_mut() {
                if let Some(status) = child.try_exit().filter(|s| !s.success()) {
                    let why = format!(
                        "{which}{} {} before the run ended",
                        child.label,
                        describe(status)
                    );
                    return Some(with_log_tail(child, why));
                }
            }
        }
        self.groups.iter().find_map(|g| {
            let which = g.named(self.several());
            let replacing = |s: &&Standby| {
                matches!(s.purpose, Purpose::Restart)
                    && s.epoch != self.seen(g.index).active_epoch()
            };
            if let Some(sb) = g.standby.as_ref().filter(replacing) {
                return Some(format!(
                    "{which}the restarted controller (epoch {}) never became ready: the run \
                     ended {:.1} s after it was started, with its robots stopped",
                    sb.epoch,
                    g.core
                        .standby
                        .map_or(0.0, |s| s.since.elapsed().as_secs_f64())
                ));
            }
            let host_restarts = g.host.waits_for_restart(&g.core);
            (g.core.restart_at.is_some() || host_restarts).then(|| {
                format!(
                    "{which}the run ended before the failed controller (epoch {}) was restarted",
                    g.core.failed_epoch
                )
            })
        })
    }

    fn controller_pids(&self) -> Vec<u32> {
        self.groups
            .iter()
            .flat_map(GroupSup::children)
            .map(ChildProcess::pid)
            .collect()
    }

    fn children(&self, sim: &ChildProcess) -> Vec<ChildRecord> {
        let mut v = vec![sim.record()];
        v.extend(
            self.groups
                .iter()
                .flat_map(GroupSup::children)
                .map(ChildProcess::record),
        );
        v
    }

    /// What `fleet list` shows of each group now.
    fn group_records(&self) -> Vec<GroupRecord> {
        self.groups
            .iter()
            .zip(&self.setup.scenario.groups)
            .map(|(g, spec)| {
                let epoch = g.active_epoch();
                GroupRecord {
                    name: g.name.clone(),
                    robots: list_ids(&spec.robots),
                    program: self.program_of(epoch).to_string(),
                    epoch,
                    host: g.host_kind.as_str().to_owned(),
                }
            })
            .collect()
    }

    /// What `epoch` is (or would be) started from: its own launch, else the run's.
    fn launch_of(&self, epoch: u32) -> EpochLaunch {
        self.launches
            .get(&epoch)
            .cloned()
            .unwrap_or_else(|| EpochLaunch::of_run(self.setup, 0))
    }

    /// The program of `epoch`.
    fn program_of(&self, epoch: u32) -> ControllerProgram {
        self.launch_of(epoch).program
    }

    /// Starts the controller of `epoch` from its launch (group, frozen scenario and program)
    /// as a process here: only a local group's host does (`local_host.rs`).
    fn spawn_controller(&self, epoch: u32, takeover: Takeover) -> Result<ChildProcess> {
        let launch = self.launch_of(epoch);
        controller_launch::spawn(self.setup, epoch, &launch, takeover, self.ncpu)
    }

    /// The refusal of `epoch`'s samples by the sim, if the sim refused them and never took
    /// one (a controller of another schema or layout, or one that answers unpublished ticks),
    /// or if it answers stale ticks (which only the epoch's own publisher can be refused
    /// for): named at once rather than waited for. An impostor of an epoch that answered
    /// already cannot make it fail.
    fn refusal_of(&self, epoch: u32) -> Option<Refusal> {
        let s = &self.status;
        let g = self.launch_of(epoch).group;
        if s.refused_epoch != epoch {
            return None;
        }
        let refusal = Refusal::from_wire(s.refusal).filter(|r| *r != Refusal::None)?;
        let answered = self.seen(g).newest_epoch_seen() >= epoch;
        (refusal == Refusal::StaleTick || !answered).then_some(refusal)
    }

    /// "epoch 2 (python3 park.py) was refused by the sim: its samples carry …".
    fn refused_message(&self, epoch: u32, refusal: Refusal) -> String {
        format!(
            "{} was refused by the sim: {}",
            controller_launch::named(epoch, &self.program_of(epoch)),
            refusal.as_str()
        )
    }

    /// Asks the sim to apply `epoch`'s commands to group `g` from `not_before_tick` (it
    /// attaches the group again if it was detached).
    fn request_activation(&mut self, g: usize, epoch: u32, not_before_tick: u64) {
        self.send_request(g, ControlKind::Activate, epoch, not_before_tick);
    }

    /// Asks the sim not to wait for group `g`, whose controller (`epoch`) is down until its
    /// restart: lockstep goes on with the other groups, this one's robots held stopped.
    fn request_detach(&mut self, g: usize, epoch: u32) {
        self.send_request(g, ControlKind::Detach, epoch, 0);
    }

    fn send_request(&mut self, g: usize, kind: ControlKind, epoch: u32, not_before_tick: u64) {
        self.request_id += 1;
        self.groups[g].last_request = Some(ControlRequest {
            schema_version: SCHEMA_VERSION,
            kind: kind as u32,
            epoch,
            group: g as u32,
            not_before_tick,
            request_id: self.request_id,
        });
        self.resend_request(g);
    }

    /// Sends group `g`'s newest request again (same id: the sim applies it once). A request
    /// can be lost if it goes out before the sim subscribed; while a standby waits or a
    /// restart's backoff runs, it is repeated.
    fn resend_request(&mut self, g: usize) {
        if let Some(request) = self.groups[g].last_request {
            let _ = self.control.send_copy(request);
        }
        self.groups[g].last_sent = Instant::now();
    }

    /// Repeats the requests of the groups that wait for the sim.
    fn resend_requests(&mut self) {
        for g in 0..self.groups.len() {
            let group = &self.groups[g];
            let waiting = group.core.standby.is_some() || group.core.restart_at.is_some();
            if waiting && group.last_sent.elapsed() > RESEND_EVERY {
                self.resend_request(g);
            }
        }
    }

    /// Why the run could not start, if the sim ended before its first tick with a local
    /// group's controller alive but never heard from (stuck in its set-up, say): that
    /// controller is named, with its log's last lines, rather than the sim that waited for it.
    fn never_connected(&mut self) -> Option<String> {
        self.take_status();
        if self.status.tick > 0 {
            return None;
        }
        // Only when that is why the sim gave up (it says so in its summary).
        let said = crate::commands::run_summary::read(self.setup.out_dir);
        if !matches!(said, Ok(Some(s)) if s.ended_by == EndReason::NoController) {
            return None;
        }
        let timeout = self.setup.startup_timeout.as_secs_f64();
        let mut why = Vec::new();
        for g in 0..self.groups.len() {
            let seen = self.seen(g).newest_epoch_seen();
            let named = self.groups[g].named(self.several());
            let Some((epoch, child)) = self.groups[g].active.as_mut() else {
                continue;
            };
            if seen == 0 && child.try_exit().is_none() {
                let msg = if self.sim_ran {
                    format!(
                        "{named}{} (epoch {epoch}) never answered the first state within the \
                         startup timeout ({timeout:.1} s): it is running, but stuck in its \
                         first step?",
                        child.label
                    )
                } else {
                    format!(
                        "{named}{} (epoch {epoch}) never connected to the sim within the startup \
                         timeout ({timeout:.1} s): it is running, but has not opened its ports \
                         (stuck in its set-up?)",
                        child.label
                    )
                };
                why.push(with_log_tail(child, msg));
            }
        }
        (!why.is_empty()).then(|| why.join("\n"))
    }

    /// Whether the sim has said the run is ending (or over): controllers are asked to exit.
    fn run_ending(&self) -> bool {
        matches!(
            RunPhase::from_wire(self.status.phase),
            Some(RunPhase::Ending | RunPhase::Finished)
        )
    }

    /// A controller of group `g` (`epoch`) failed: in events.jsonl, and on the terminal
    /// (`which` says which controller, before its name), with the lines of its log that `why`
    /// quotes, at the simulated time it failed.
    fn controller_failed(&mut self, g: usize, epoch: u32, why: &str, which: &str) {
        let sim_time = self.sim_time_now();
        let program = self.program_of(epoch).to_json();
        self.event_at(
            g,
            sim_time,
            EventKind::ControllerFailed,
            json!({ "epoch": epoch, "program": program, "why": why }),
        );
        let mut lines = why.lines();
        let first_line = lines.next().unwrap_or_default();
        let group = self.groups[g].named(self.several());
        notice(&format!(
            "fleet: warning: at t = {sim_time:.2} s {group}{which}{first_line}"
        ));
        for line in lines {
            // Indented: a quoted line never reads as one of fleet's own.
            eprintln!("    {}", crate::escape::escaped(line));
        }
    }

    fn stop_controllers(&mut self, run_finished: bool) {
        let grace = if run_finished {
            CONTROLLER_EXIT_GRACE
        } else {
            Duration::ZERO
        };
        for g in &mut self.groups {
            if let Some((_, c)) = g.active.as_mut() {
                if run_finished {
                    c.wait_or_kill(grace);
                } else {
                    c.stop(STOP_GRACE);
                }
            }
            let local = g.standby.take().map(|mut sb| {
                sb.child.stop(STOP_GRACE);
                sb.purpose
            });
            let remote = g.remote_standby.take().map(|sb| sb.purpose);
            // A swap in flight when the run ended is answered as failed.
            let cut = g.core.run_over();
            if let (Some((epoch, in_charge)), Some(Purpose::Cli(Some(reply)))) =
                (cut, local.or(remote))
            {
                let why = "the run ended before the swap";
                answer(reply, false, in_charge, epoch, 0, why);
            }
            for mut r in g.retiring.drain(..) {
                r.child.stop(STOP_GRACE);
                if let Some(reply) = r.reply.take() {
                    let said = r.outcome.as_deref().unwrap_or("swapped");
                    answer(reply, true, r.epoch, r.successor, r.at_tick, said);
                }
            }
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
    let mut msg = format!("{} {}", child.label, describe(status));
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

/// The sim's arguments: the run's frozen scenario (everything resolved: no --robots, --mode or
/// --set), never the user's file; the manager carries out the scripted swaps, so the sim waits
/// for them.
fn sim_args(setup: &RunSetup) -> Vec<OsString> {
    SimArgs {
        target: RunTarget {
            scenario: setup.frozen_path.to_owned(),
            domain: setup.domain.to_owned(),
            robots: None,
            sets: Vec::new(),
            scenario_sha256: Some(setup.frozen_sha256.to_owned()),
        },
        mode: None,
        out: Some(setup.out_dir.to_owned()),
        record_every: setup.record_every,
        mcap: setup.mcap.map(Path::to_owned),
        mcap_every: setup.mcap_every,
        live: setup.live,
        startup_timeout: setup.startup_timeout.as_secs_f64(),
        epoch: 1,
        await_swaps: true,
    }
    .to_args()
}
