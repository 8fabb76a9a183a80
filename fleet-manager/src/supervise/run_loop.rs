//! The loop that feeds the supervision, every [`POLL`]: it polls the I/O (the sim's process
//! and status, the controllers' processes, the remote link, `fleet swap` requests), hands
//! what happened to the groups' cores, and performs what they decide; the sim's progress and
//! the processes' resources are watched beside.

use std::time::{Duration, Instant};

use iceoryx2::port::update_connections::UpdateConnections;

use super::remote_link::RemoteLink;
use super::sim_events::SimEvents;
use super::sim_watch::SimWatch;
use super::swap_server::SwapServer;
use super::{failure, Outcome, RunSetup, Supervisor};
use crate::launch::ChildProcess;
use crate::progress::Progress;
use crate::registry::{ChildRecord, GroupRecord};
use crate::resources::Monitor;

const POLL: Duration = Duration::from_millis(20);
/// How often the processes' CPU and memory are sampled.
const SAMPLE_EVERY: Duration = Duration::from_millis(100);

/// Tells the run's registry record its processes and groups.
pub(super) type UpdateRecord<'r> = dyn FnMut(Vec<ChildRecord>, Vec<GroupRecord>) + 'r;

/// The I/O the loop polls beside the supervisor's own ports.
pub(super) struct Io<'a, 'r> {
    pub sim: &'a mut ChildProcess,
    pub swaps: &'a SwapServer,
    pub remote: Option<&'a mut (dyn RemoteLink + 'static)>,
    pub update_record: &'a mut UpdateRecord<'r>,
}

/// What the loop keeps beside the supervisor: the sim's watch, the resource monitor, the
/// progress line, the sim's located events and the stray sweep.
pub(super) struct Polling {
    pub monitor: Monitor,
    last_sample: Instant,
    sim_watch: SimWatch,
    progress: Progress,
    pub sim_events: SimEvents,
    pub last_stray_sweep: Instant,
}

impl Polling {
    pub fn new(setup: &RunSetup) -> Self {
        let lockstep_timeout = Duration::from_secs_f64(setup.scenario.timing.lockstep_timeout);
        let names = setup.scenario.groups.iter().map(|g| g.name.clone());
        Self {
            monitor: Monitor::new(setup.domain),
            last_sample: Instant::now(),
            sim_watch: SimWatch::new(setup.startup_timeout, lockstep_timeout, names.collect()),
            progress: Progress::new(),
            sim_events: SimEvents::new(setup.out_dir),
            last_stray_sweep: Instant::now(),
        }
    }

    /// Polls until the run ends (how, in the outcome).
    pub fn run(&mut self, sup: &mut Supervisor, mut io: Io) -> Outcome {
        let outcome = loop {
            if let Some(outcome) = self.step(sup, &mut io) {
                break outcome;
            }
            std::thread::sleep(POLL);
        };
        self.progress.finish();
        outcome
    }

    /// One poll; how the run ended, if it did.
    fn step(&mut self, sup: &mut Supervisor, io: &mut Io) -> Option<Outcome> {
        if let Some(outcome) = self.watch_sim(sup, io.sim) {
            return Some(outcome);
        }
        let before = sup.active_epochs();
        // The link's reports first (joins, lost links, exits: for every remote group at
        // once), then each group by its host.
        if let Some(link) = io.remote.as_deref_mut() {
            if let Err(why) = sup.take_link_events(link) {
                return Some(Outcome::ControllerFailed(why));
            }
        }
        if let Err(why) = sup.watch_groups(io.remote.as_deref_mut()) {
            return Some(Outcome::ControllerFailed(why));
        }
        sup.take_swap_requests(io.swaps, io.remote.as_deref_mut());
        sup.start_scripted_swaps(io.remote.as_deref_mut());
        // Delivers the newest request to a sim that subscribed after it was sent.
        let _ = sup.control.update_connections();
        sup.resend_requests();
        if before != sup.active_epochs() {
            (io.update_record)(sup.children(io.sim), sup.group_records());
        }
        sup.stop_strays(Some(io.sim.pid()), &mut self.last_stray_sweep, false);
        None
    }

    /// A signal, the sim's exit or its status, its located events, and the resources; how
    /// the run ended, if it did.
    fn watch_sim(&mut self, sup: &mut Supervisor, sim: &mut ChildProcess) -> Option<Outcome> {
        if let Some(signal) = fleet_protocol::shutdown::requested() {
            return Some(Outcome::Interrupted(signal));
        }
        if let Some(status) = sim.try_exit() {
            return Some(if status.success() {
                Outcome::SimFinished
            } else if let Some(why) = sup.never_connected() {
                Outcome::ControllerFailed(why)
            } else {
                Outcome::SimFailed(failure(sim, status))
            });
        }
        if let Some(s) = sup.take_status() {
            self.sim_watch.heard(&s);
            self.progress.update(&s);
        }
        if let Some(why) = self.sim_watch.check(sim.pid()) {
            return Some(Outcome::SimFailed(why));
        }
        self.sim_events.take(&mut sup.events);
        if self.last_sample.elapsed() >= SAMPLE_EVERY {
            self.last_sample = Instant::now();
            self.monitor.sample(sim.pid(), &sup.controller_pids());
        }
        None
    }
}
