//! The controller process's loop: wait for a state sample, run every robot's task on it where
//! it lies in shared memory, answer with one loaned command sample.
//!
//! It blocks on the state-ready event (no spinning) with a short timeout, so that it also
//! notices a stop request or a sim that went away.

use std::time::Duration;

use anyhow::{bail, Result};
use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::node::create_node;
use fleet_protocol::scenario::ResolvedScenario;
use fleet_protocol::services::{self, COMMAND_SERVICE, STATE_SERVICE};
use fleet_protocol::shutdown;
use fleet_protocol::wire::{CommandHeader, SCHEMA_VERSION, STATE_FLAG_END_OF_RUN};
use iceoryx2::port::listener::ListenerWaitError;
use iceoryx2::prelude::PortFactory;
use tracing::{debug, info};

use crate::task::RobotTask;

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
}

pub struct ControllerConfig {
    pub scenario: ResolvedScenario,
    pub domain: String,
    pub epoch: u32,
}

pub fn run(cfg: &ControllerConfig) -> Result<Stop> {
    let n = cfg.scenario.robots.len();
    let mut tasks: Vec<RobotTask> = cfg
        .scenario
        .robots
        .iter()
        .map(|r| RobotTask::new(r, &cfg.scenario.parking))
        .collect();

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
    info!(robots = n, epoch = cfg.epoch, domain = %cfg.domain, "controller ready");

    let mut seen_sim = false;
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
        let loan = publisher
            .loan_slice_uninit(n)
            .map_err(|e| anyhow::anyhow!("{COMMAND_SERVICE}: loan failed: {e:?}"))?;
        let mut out = loan.write_from_fn(|i| tasks[i].update(&states[i]));
        *out.user_header_mut() = CommandHeader {
            schema_version: SCHEMA_VERSION,
            epoch: cfg.epoch,
            tick: header.tick,
            robot_count: n as u32,
            _reserved: 0,
            sent_at_ns: monotonic_ns(),
        };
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

/// Number of robots whose task is done (for logs).
pub fn done_count(tasks: &[RobotTask]) -> usize {
    tasks.iter().filter(|t| t.is_done()).count()
}
