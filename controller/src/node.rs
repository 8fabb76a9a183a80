//! The controller process's loop: wait for a state sample, run every robot's task on it where
//! it lies in shared memory, answer with one loaned command sample.
//!
//! It blocks on the state-ready event (no spinning) with a short timeout, so that it also
//! notices a stop request or a sim that went away.

use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::node::create_node;
use fleet_protocol::scenario::ResolvedScenario;
use fleet_protocol::services::{self, Ipc, COMMAND_SERVICE, HANDOVER_SERVICE, STATE_SERVICE};
use fleet_protocol::shutdown;
use fleet_protocol::wire::{
    CommandHeader, HandoverHeader, LAYOUT_FINGERPRINT, SCHEMA_VERSION, STATE_FLAG_END_OF_RUN,
};
use iceoryx2::node::Node;
use iceoryx2::port::listener::ListenerWaitError;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::PortFactory;
use tracing::{debug, info};

use crate::task::{build_tasks, snapshot, RobotTask, TaskSnapshot};

/// How often a waiting controller looks up from its wait.
const WAKE_INTERVAL: Duration = Duration::from_millis(100);

/// Why the controller stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The sim said the run is over.
    EndOfRun,
    /// The sim's state publisher went away.
    SimGone,
    /// SIGINT or SIGTERM.
    Signal(i32),
    /// Another epoch took over; this controller handed its state over.
    Deactivated,
}

/// How a controller that becomes active mid-run gets its predecessor's task state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Takeover {
    /// Wait for the old controller's frozen state (a planned swap); rebuild if it never comes.
    Handover,
    /// The predecessor died: rebuild from the measured state at once.
    Rebuild,
}

pub struct ControllerConfig {
    pub scenario: ResolvedScenario,
    pub domain: String,
    pub epoch: u32,
    pub takeover: Takeover,
}

/// How long a new controller waits for its predecessor's frozen state.
const HANDOVER_TIMEOUT: Duration = Duration::from_secs(2);

pub fn run(cfg: &ControllerConfig) -> Result<Stop> {
    let n = cfg.scenario.robots.len();
    let mut tasks = build_tasks(&cfg.scenario)?;

    let node = create_node(&cfg.domain, &format!("fleet-controller-e{}", cfg.epoch))?;
    let commands = services::command_service(&node)?;
    let state = services::state_service(&node)?;
    let publisher = commands
        .publisher_builder()
        .initial_max_slice_len(n)
        .create()
        .map_err(|e| anyhow::anyhow!("{COMMAND_SERVICE}: cannot create publisher: {e:?}"))?;
    let subscriber = state
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("{STATE_SERVICE}: cannot create subscriber: {e:?}"))?;
    let listener = services::state_ready_event(&node)?
        .listener_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("state-ready listener: {e:?}"))?;
    let notifier = services::commands_ready_event(&node)?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("commands-ready notifier: {e:?}"))?;
    let handover = Handover::open(&node, n)?;
    info!(robots = n, epoch = cfg.epoch, domain = %cfg.domain, "controller ready");

    let mut seen_sim = false;
    let mut was_active = false;
    let mut last_tick: Option<u64> = None;
    loop {
        if let Some(signal) = shutdown::requested() {
            return Ok(Stop::Signal(signal));
        }
        match listener.timed_wait(|_| {}, WAKE_INTERVAL) {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
            Err(e) => bail!("waiting on the state-ready event: {e:?}"),
        }
        // Newest sample only: in realtime a slow controller skips, never falls behind.
        let mut newest = None;
        while let Some(sample) = subscriber
            .receive()
            .map_err(|e| anyhow::anyhow!("{STATE_SERVICE}: receive failed: {e:?}"))?
        {
            newest = Some(sample);
        }
        let publishers = state.dynamic_config().number_of_publishers();
        seen_sim |= publishers > 0;
        let Some(sample) = newest else {
            if seen_sim && publishers == 0 {
                return Ok(Stop::SimGone);
            }
            continue;
        };
        let header = *sample.user_header();
        if header.schema_version != SCHEMA_VERSION {
            bail!(
                "the sim speaks schema version {}, this controller {}",
                header.schema_version,
                SCHEMA_VERSION
            );
        }
        let states = sample.payload();
        if header.robot_count as usize != n || states.len() != n {
            bail!(
                "the sim publishes {} robots but this controller's scenario has {n}: \
                 start both with the same --scenario and --robots",
                states.len()
            );
        }
        let active = header.active_epoch == cfg.epoch;
        if was_active && !active {
            // Deactivated: hand over the state as of the last tick processed, and go.
            handover.freeze(&tasks, cfg.epoch, last_tick.unwrap_or(0))?;
            info!(epoch = cfg.epoch, to = header.active_epoch, "handed over");
            return Ok(Stop::Deactivated);
        }
        if active && !was_active && header.tick > 0 {
            // Taking over mid-run.
            let thawed = cfg.takeover == Takeover::Handover
                && handover.thaw(&mut tasks, header.tick - 1, HANDOVER_TIMEOUT)?;
            if !thawed {
                info!(
                    tick = header.tick,
                    "no handover: rebuilding the task state from the measured state"
                );
                for (task, state) in tasks.iter_mut().zip(states) {
                    task.rebuild(state, header.tick);
                }
            }
        }
        was_active |= active;
        if last_tick.is_some_and(|t| header.tick <= t) && !active {
            continue; // a standby does not answer the same tick twice
        }
        last_tick = Some(header.tick);
        let loan = publisher
            .loan_slice_uninit(n)
            .map_err(|e| anyhow::anyhow!("{COMMAND_SERVICE}: loan failed: {e:?}"))?;
        let tick = header.tick;
        let mut out = loan.write_from_fn(|i| tasks[i].update(&states[i], tick));
        *out.user_header_mut() =
            CommandHeader::new(cfg.epoch, header.tick, n as u32, monotonic_ns());
        out.send()
            .map_err(|e| anyhow::anyhow!("{COMMAND_SERVICE}: send failed: {e:?}"))?;
        notifier
            .notify()
            .map_err(|e| anyhow::anyhow!("commands-ready notify failed: {e:?}"))?;
        debug!(tick = header.tick, "answered");
        if header.flags & STATE_FLAG_END_OF_RUN != 0 {
            return Ok(Stop::EndOfRun);
        }
    }
}

/// The handover service of a live swap: the old controller freezes, the new one thaws.
struct Handover {
    publisher: Publisher<Ipc, [u8], HandoverHeader>,
    subscriber: Subscriber<Ipc, [u8], HandoverHeader>,
    robots: usize,
}

impl Handover {
    fn open(node: &Node<Ipc>, robots: usize) -> Result<Self> {
        let service = services::handover_service(node)?;
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(robots * snapshot::LEN)
            .create()
            .map_err(|e| anyhow::anyhow!("{HANDOVER_SERVICE}: cannot create publisher: {e:?}"))?;
        let subscriber = service
            .subscriber_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("{HANDOVER_SERVICE}: cannot create subscriber: {e:?}"))?;
        Ok(Self {
            publisher,
            subscriber,
            robots,
        })
    }

    fn freeze(&self, tasks: &[RobotTask], epoch: u32, tick: u64) -> Result<()> {
        let mut bytes = Vec::with_capacity(self.robots * snapshot::LEN);
        for task in tasks {
            task.freeze().write(&mut bytes);
        }
        let loan = self
            .publisher
            .loan_slice_uninit(bytes.len())
            .map_err(|e| anyhow::anyhow!("{HANDOVER_SERVICE}: loan failed: {e:?}"))?;
        let mut sample = loan.write_from_slice(&bytes);
        *sample.user_header_mut() = HandoverHeader {
            schema_version: SCHEMA_VERSION,
            from_epoch: epoch,
            layout_fingerprint: LAYOUT_FINGERPRINT,
            tick,
            robot_count: self.robots as u32,
            state_version: snapshot::VERSION,
            state_len: bytes.len() as u64,
            state_format: HandoverHeader::format_field(snapshot::FORMAT).expect("fits"),
        };
        sample
            .send()
            .map_err(|e| anyhow::anyhow!("{HANDOVER_SERVICE}: send failed: {e:?}"))?;
        Ok(())
    }

    /// Waits up to `timeout` for a frozen state of `tick` and takes it over. Returns whether
    /// it came.
    fn thaw(&self, tasks: &mut [RobotTask], tick: u64, timeout: Duration) -> Result<bool> {
        let deadline = Instant::now() + timeout;
        loop {
            while let Some(sample) = self
                .subscriber
                .receive()
                .map_err(|e| anyhow::anyhow!("{HANDOVER_SERVICE}: receive failed: {e:?}"))?
            {
                let h = sample.user_header();
                let bytes = sample.payload();
                if h.schema_version == SCHEMA_VERSION
                    && h.layout_fingerprint == LAYOUT_FINGERPRINT
                    && h.tick == tick
                    && h.robot_count as usize == self.robots
                    && h.state_format() == snapshot::FORMAT
                    && h.state_version == snapshot::VERSION
                    && bytes.len() == self.robots * snapshot::LEN
                {
                    for (task, chunk) in tasks.iter_mut().zip(bytes.chunks_exact(snapshot::LEN)) {
                        task.thaw(&TaskSnapshot::read(chunk).expect("a whole chunk"));
                    }
                    info!(tick, from = h.from_epoch, "took over the handed-over state");
                    return Ok(true);
                }
            }
            if Instant::now() >= deadline || shutdown::requested().is_some() {
                return Ok(false);
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}
