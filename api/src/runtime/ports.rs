//! The ports of the state/command exchange: the state subscriber and its ready event, the
//! command publisher of the controller's group and the commands-ready event (settings from
//! `fleet_protocol::services`).

use std::time::Duration;

use anyhow::{Context, Result};
use fleet_protocol::services::{self, Ipc, StateService, STATE_SERVICE};
use fleet_protocol::wire::{CommandHeader, RobotCommand, RobotState, StateHeader};
use iceoryx2::node::Node;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::PortFactory;
use iceoryx2::sample::Sample;

pub type StateSample = Sample<Ipc, [RobotState], StateHeader>;

pub struct Ports {
    state: StateService,
    subscriber: Subscriber<Ipc, [RobotState], StateHeader>,
    listener: Listener<Ipc>,
    publisher: Publisher<Ipc, [RobotCommand], CommandHeader>,
    notifier: Notifier<Ipc>,
    robots: usize,
    /// `fleet/commands/<group>`, for errors.
    command_service: String,
    seen_sim: bool,
}

impl Ports {
    /// The ports of a controller of group `group` (of `robots` robots) in a run of `groups`
    /// groups: its group's command service, the run's state service and events.
    pub fn open(node: &Node<Ipc>, group: &str, groups: usize, robots: usize) -> Result<Self> {
        let command_service = services::command_service_name(group);
        let commands = services::command_service(node, group)?;
        let state = services::state_service(node, groups)?;
        let publisher = commands
            .publisher_builder()
            .initial_max_slice_len(robots)
            .create()
            .with_context(|| format!("{command_service}: cannot create a publisher"))?;
        let subscriber = state
            .subscriber_builder()
            .create()
            .with_context(|| format!("{STATE_SERVICE}: cannot create a subscriber"))?;
        let listener = services::state_ready_event(node, groups)?
            .listener_builder()
            .create()
            .context("state-ready event: cannot create a listener")?;
        let notifier = services::commands_ready_event(node, groups)?
            .notifier_builder()
            .create()
            .context("commands-ready event: cannot create a notifier")?;
        Ok(Self {
            state,
            subscriber,
            listener,
            publisher,
            notifier,
            robots,
            command_service,
            seen_sim: false,
        })
    }

    /// Waits up to `timeout` for the state-ready event (a signal ends the wait early).
    pub fn wait(&self, timeout: Duration) -> Result<()> {
        match self.listener.timed_wait(|_| {}, timeout) {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
            Err(e) => Err(anyhow::Error::new(e).context("waiting on the state-ready event")),
        }
    }

    /// The newest state sample, if one came (in realtime a slow controller skips, never falls
    /// behind); `Err` inside `Ok` once the sim's state publisher has gone.
    pub fn newest_state(&mut self) -> Result<Result<Option<StateSample>, SimGone>> {
        let mut newest = None;
        while let Some(sample) = self
            .subscriber
            .receive()
            .with_context(|| format!("{STATE_SERVICE}: receive failed"))?
        {
            newest = Some(sample);
        }
        let publishers = self.state.dynamic_config().number_of_publishers();
        self.seen_sim |= publishers > 0;
        if newest.is_none() && self.seen_sim && publishers == 0 {
            return Ok(Err(SimGone));
        }
        Ok(Ok(newest))
    }

    /// Loans one command sample, presets every command to `stop`, lets `fill` write them,
    /// and sends it with `header`; then notifies commands-ready.
    pub fn answer(
        &self,
        stop: RobotCommand,
        header: impl FnOnce() -> CommandHeader,
        fill: impl FnOnce(&mut [RobotCommand]),
    ) -> Result<()> {
        let loan = self
            .publisher
            .loan_slice_uninit(self.robots)
            .with_context(|| format!("{}: loan failed", self.command_service))?;
        let mut out = loan.write_from_fn(|_| stop);
        fill(out.payload_mut());
        *out.user_header_mut() = header();
        out.send()
            .with_context(|| format!("{}: send failed", self.command_service))?;
        self.notifier
            .notify()
            .context("commands-ready event: notify failed")?;
        Ok(())
    }
}

/// The sim's state publisher went away.
#[derive(Debug, Clone, Copy)]
pub struct SimGone;
