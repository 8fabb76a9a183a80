//! The sim's side of the run's services: describe the fleet, publish state, take commands,
//! report progress.

use std::time::Duration;

use anyhow::{Context, Result};
use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::group_set::GroupSet;
use fleet_protocol::node::create_node;
use fleet_protocol::services::{
    self, CommandService, Ipc, StateService, CONTROL_SERVICE, DESCRIPTION_SERVICE, STATE_SERVICE,
    STATUS_SERVICE,
};
use fleet_protocol::wire::{
    CommandHeader, ControlRequest, DescriptionHeader, RobotCommand, RobotState, RunStatus,
    StateHeader, LAYOUT_FINGERPRINT, SCHEMA_VERSION,
};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::node::Node;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::PortFactory;

/// The shortest wait handed to iceoryx2 (see [`SimPorts::wait_for_commands`]).
const MIN_WAIT: Duration = Duration::from_millis(1);

pub struct SimPorts {
    // Ports first: they drop before the services and the node they belong to.
    state_pub: Publisher<Ipc, [RobotState], StateHeader>,
    /// One per controller group, by group index.
    cmd_subs: Vec<Subscriber<Ipc, [RobotCommand], CommandHeader>>,
    state_ready: Notifier<Ipc>,
    commands_ready: Listener<Ipc>,
    status_pub: Publisher<Ipc, RunStatus, ()>,
    control_sub: Subscriber<Ipc, ControlRequest, ()>,
    /// Kept for the whole run: its one sample (history 1) reaches every controller, whenever
    /// it starts (a restart, a standby).
    description_pub: Publisher<Ipc, [u8], DescriptionHeader>,
    state_service: StateService,
    command_services: Vec<CommandService>,
    /// `fleet/commands/<group>`, by group index (for errors).
    command_names: Vec<String>,
    _node: Node<Ipc>,
}

impl SimPorts {
    /// Opens every port of the sim and publishes the fleet description (`description`: the
    /// JSON text of [`fleet_protocol::description::to_json`]), before anything else, so that
    /// a controller can learn the fleet before tick 0. `groups`: the controller groups' names,
    /// in order; each has its own command service.
    pub fn open(domain: &str, robots: usize, groups: &[&str], description: &str) -> Result<Self> {
        let node = create_node(domain, "fleet-sim")?;
        let description_pub = publish_description(&node, robots, description)?;
        let g = groups.len();
        let state_service = services::state_service(&node, g)?;
        let state_pub = state_service
            .publisher_builder()
            .initial_max_slice_len(robots)
            .create()
            .with_context(|| {
                format!("{STATE_SERVICE}: cannot create the publisher; is another sim running in this domain?")
            })?;
        let mut command_services = Vec::with_capacity(g);
        let mut cmd_subs = Vec::with_capacity(g);
        let command_names: Vec<String> = groups
            .iter()
            .map(|name| services::command_service_name(name))
            .collect();
        for (group, service_name) in groups.iter().zip(&command_names) {
            let service = services::command_service(&node, group)?;
            cmd_subs.push(
                service
                    .subscriber_builder()
                    .create()
                    .with_context(|| format!("{service_name}: cannot create a subscriber"))?,
            );
            command_services.push(service);
        }
        let state_ready = services::state_ready_event(&node, g)?
            .notifier_builder()
            .create()
            .context("state-ready event: cannot create a notifier")?;
        let commands_ready = services::commands_ready_event(&node, g)?
            .listener_builder()
            .create()
            .context("commands-ready event: cannot create a listener")?;
        let status_pub = services::status_service(&node)?
            .publisher_builder()
            .create()
            .with_context(|| format!("{STATUS_SERVICE}: cannot create a publisher"))?;
        let control_sub = services::control_service(&node)?
            .subscriber_builder()
            .create()
            .with_context(|| format!("{CONTROL_SERVICE}: cannot create a subscriber"))?;
        Ok(Self {
            control_sub,
            description_pub,
            state_pub,
            cmd_subs,
            state_ready,
            commands_ready,
            status_pub,
            state_service,
            command_services,
            command_names,
            _node: node,
        })
    }

    /// The groups whose controller is not there yet (none subscribes to state, or none
    /// publishes on the group's command service); empty when every group's is.
    pub fn controllers_missing(&self) -> GroupSet {
        let nobody_reads = self.state_service.dynamic_config().number_of_subscribers() == 0;
        self.command_services
            .iter()
            .enumerate()
            .filter(|(_, c)| nobody_reads || c.dynamic_config().number_of_publishers() == 0)
            .map(|(g, _)| g)
            .collect()
    }

    /// Delivers the description (history) to controllers that subscribed since the last call.
    pub fn serve_description(&self) {
        let _ = self.description_pub.update_connections();
    }

    /// Publishes one state sample: the states are computed into a private buffer and copied
    /// into the loan in one go (measured faster than writing element by element into the
    /// cold loaned chunk: notes/iceoryx2-0.10.md). Returns the monotonic time of publishing.
    pub fn publish_state(&self, header: StateHeader, states: &[RobotState]) -> Result<u64> {
        let loan = self
            .state_pub
            .loan_slice_uninit(states.len())
            .with_context(|| format!("{STATE_SERVICE}: loan failed"))?;
        let mut sample = loan.write_from_slice(states);
        *sample.user_header_mut() = header;
        let at = monotonic_ns();
        sample
            .send()
            .with_context(|| format!("{STATE_SERVICE}: send failed"))?;
        self.state_ready
            .notify()
            .context("state-ready event: notify failed")?;
        Ok(at)
    }

    /// Blocks until a controller says commands are waiting, or `timeout` passes, or a signal
    /// arrives.
    pub fn wait_for_commands(&self, timeout: Duration) -> Result<()> {
        // iceoryx2 waits with the socket's SO_RCVTIMEO, and a timeout that truncates to zero
        // microseconds there means "block forever": a wait of a few hundred nanoseconds before
        // a deadline hung the sim. Never ask for less than a millisecond.
        let timeout = timeout.max(MIN_WAIT);
        // A controller that subscribed since the last publish gets the newest state (history)
        // now, not at the next publish, which may be waiting for its answer.
        let _ = self.state_pub.update_connections();
        self.serve_description();
        match self.commands_ready.timed_wait(|_| {}, timeout) {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
            Err(e) => Err(anyhow::Error::new(e).context("waiting on the commands-ready event")),
        }
    }

    /// Hands every waiting command sample to `take`, group by group in group order, each
    /// group's oldest first, with its group's index and the publisher it came from (which
    /// iceoryx2 vouches for: a process cannot fake it).
    pub fn drain_commands(
        &self,
        mut take: impl FnMut(usize, &CommandHeader, &[RobotCommand], UniquePublisherId),
    ) -> Result<()> {
        for (g, sub) in self.cmd_subs.iter().enumerate() {
            while let Some(sample) = sub
                .receive()
                .with_context(|| format!("{}: receive failed", self.command_names[g]))?
            {
                take(g, sample.user_header(), sample.payload(), sample.origin());
            }
        }
        Ok(())
    }

    /// Hands every waiting manager request to `take`.
    pub fn drain_control(&self, mut take: impl FnMut(&ControlRequest)) -> Result<()> {
        while let Some(sample) = self
            .control_sub
            .receive()
            .with_context(|| format!("{CONTROL_SERVICE}: receive failed"))?
        {
            take(sample.payload());
        }
        Ok(())
    }

    pub fn publish_status(&self, status: RunStatus) -> Result<()> {
        self.status_pub
            .send_copy(status)
            .with_context(|| format!("{STATUS_SERVICE}: send failed"))?;
        Ok(())
    }
}

/// Creates the description's publisher and sends its one sample.
fn publish_description(
    node: &Node<Ipc>,
    robots: usize,
    description: &str,
) -> Result<Publisher<Ipc, [u8], DescriptionHeader>> {
    let text = description.as_bytes();
    let publisher = services::description_service(node)?
        .publisher_builder()
        .initial_max_slice_len(text.len())
        .create()
        .with_context(|| {
            format!("{DESCRIPTION_SERVICE}: cannot create the publisher; is another sim running in this domain?")
        })?;
    let loan = publisher
        .loan_slice_uninit(text.len())
        .with_context(|| format!("{DESCRIPTION_SERVICE}: loan failed"))?;
    let mut sample = loan.write_from_slice(text);
    *sample.user_header_mut() = DescriptionHeader {
        schema_version: SCHEMA_VERSION,
        robot_count: robots as u32,
        layout_fingerprint: LAYOUT_FINGERPRINT,
        text_len: text.len() as u64,
    };
    sample
        .send()
        .with_context(|| format!("{DESCRIPTION_SERVICE}: send failed"))?;
    Ok(publisher)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each group's command service is its own: the sim drains them in group order and says
    /// which group each sample came on; a group whose controller is not there is named.
    #[test]
    fn each_group_has_its_own_command_service_drained_in_group_order() {
        let domain = format!("sim-groups-test-{}", std::process::id());
        {
            let ports = SimPorts::open(&domain, 3, &["left", "right"], "{}").unwrap();
            assert_eq!(ports.controllers_missing().to_wire(), 0b11);
            let node = create_node(&domain, "controllers").unwrap();
            let state_sub = services::state_service(&node, 2)
                .unwrap()
                .subscriber_builder()
                .create()
                .unwrap();
            let publisher = |group: &str, robots: usize| {
                services::command_service(&node, group)
                    .unwrap()
                    .publisher_builder()
                    .initial_max_slice_len(robots)
                    .create()
                    .unwrap()
            };
            // Right's controller first: left's is still missing.
            let right = publisher("right", 1);
            assert_eq!(ports.controllers_missing().to_wire(), 0b01);
            let left = publisher("left", 2);
            assert!(ports.controllers_missing().is_empty());
            let send = |p: &Publisher<Ipc, [RobotCommand], CommandHeader>, epoch: u32, n: usize| {
                let loan = p.loan_slice_uninit(n).unwrap();
                let mut sample = loan.write_from_fn(|_| RobotCommand::default());
                sample.user_header_mut().epoch = epoch;
                sample.send().unwrap();
            };
            send(&right, 2, 1);
            send(&left, 1, 2);
            let mut seen = Vec::new();
            ports
                .drain_commands(|g, h, payload, _| seen.push((g, h.epoch, payload.len())))
                .unwrap();
            assert_eq!(seen, [(0, 1, 2), (1, 2, 1)]);
            drop((state_sub, left, right, node, ports));
        }
        fleet_protocol::node::release_domain_if_unused(&domain);
    }

    /// A wait of less than a microsecond once blocked forever (SO_RCVTIMEO of zero): every
    /// wait must end, whatever its length.
    #[test]
    fn a_tiny_wait_returns() {
        let domain = format!("sim-wait-test-{}", std::process::id());
        let (done_tx, done_rx) = std::sync::mpsc::channel();
        let d = domain.clone();
        std::thread::spawn(move || {
            let ports = SimPorts::open(&d, 1, &["fleet"], "{}").unwrap();
            for nanos in [0, 1, 500, 999_999] {
                ports
                    .wait_for_commands(Duration::from_nanos(nanos))
                    .unwrap();
            }
            drop(ports);
            done_tx.send(()).unwrap();
        });
        assert!(
            done_rx.recv_timeout(Duration::from_secs(10)).is_ok(),
            "a sub-millisecond wait did not return"
        );
        fleet_protocol::node::release_domain_if_unused(&domain);
    }
}
