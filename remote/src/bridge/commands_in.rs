//! The command relay of one remote group: its join's command frames into the run's
//! `fleet/commands/<g>`, then "commands ready". The header's `sent_at_ns` is rewritten with
//! this host's clock (the remote one means nothing here), so the sim's round trip of a remote
//! group measures state out → commands back; `compute_ns`, a duration, is kept.

use crate::relay_error::RelayError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::Arc;
use std::time::Duration;

use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::node::create_node;
use fleet_protocol::services;
use fleet_protocol::wire::CommandHeader;
use zenoh::Wait;

use super::{BridgeEvent, BridgeGroup, BridgeSetup, GroupFlags};
use crate::frame::{self, SeqCheck};
use crate::keys::Keys;

const WAIT: Duration = Duration::from_millis(100);

pub(super) struct CommandsIn {
    domain: String,
    group_count: usize,
    name: String,
    robots: usize,
    position: usize,
    subscriber: Option<
        zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    >,
    key: String,
    flags: Arc<GroupFlags>,
    stop: Arc<AtomicBool>,
    events: Sender<BridgeEvent>,
    start_error: Option<String>,
}

impl CommandsIn {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        setup: &BridgeSetup,
        group: &BridgeGroup,
        position: usize,
        session: &zenoh::Session,
        keys: &Keys,
        flags: &Arc<GroupFlags>,
        stop: &Arc<AtomicBool>,
        events: &Sender<BridgeEvent>,
    ) -> Self {
        let key = keys.commands(&group.name);
        // Subscribed before the bridge answers any hello: no join's first frame is missed.
        let (subscriber, start_error) = match session.declare_subscriber(key.clone()).wait() {
            Ok(s) => (Some(s), None),
            Err(e) => (None, Some(format!("{key}: cannot subscribe: {e}"))),
        };
        Self {
            domain: setup.domain.clone(),
            group_count: setup.group_count,
            name: group.name.clone(),
            robots: group.robots.len(),
            position,
            subscriber,
            key,
            flags: flags.clone(),
            stop: stop.clone(),
            events: events.clone(),
            start_error,
        }
    }

    pub fn run(self) {
        if let Err(reason) = self.relay() {
            let _ = self.events.send(BridgeEvent::Failed {
                group: self.position,
                reason: format!("the command relay of group {:?}: {reason}", self.name),
            });
        }
    }

    fn relay(&self) -> Result<(), RelayError> {
        let Some(inbox) = &self.subscriber else {
            return Err(RelayError::NotStarted(
                self.start_error.clone().unwrap_or_default(),
            ));
        };
        let node = create_node(&self.domain, &format!("fleet-bridge-c{}", self.position))
            .map_err(RelayError::open)?;
        let service = services::command_service_name(&self.name);
        let publisher = services::command_service(&node, &self.name)
            .map_err(RelayError::open)?
            .publisher_builder()
            .initial_max_slice_len(self.robots)
            .create()
            .map_err(RelayError::port(&service, "publish"))?;
        let notifier = services::commands_ready_event(&node, self.group_count)
            .map_err(RelayError::open)?
            .notifier_builder()
            .create()
            .map_err(RelayError::port("commands-ready", "notify"))?;
        let mut check = SeqCheck::default();
        while !self.stop.load(Ordering::Acquire) {
            let Some(sample) = inbox
                .recv_timeout(WAIT)
                .map_err(RelayError::step(&self.key, "receive"))?
            else {
                continue;
            };
            if self.flags.reset_commands.swap(false, Ordering::AcqRel) {
                check = SeqCheck::default();
            }
            let bytes = sample.payload().to_bytes();
            let d = match frame::decode::<CommandHeader>(&bytes) {
                Ok(d) => d,
                Err(e) => {
                    tracing::warn!("{}: a frame refused: {e}", self.key);
                    continue;
                }
            };
            if check.accept(d.seq) == frame::SeqVerdict::Duplicate {
                continue;
            }
            if d.len() != self.robots {
                tracing::warn!(
                    "{}: {} commands for a group of {} robots, dropped",
                    self.key,
                    d.len(),
                    self.robots
                );
                continue;
            }
            let mut header = d.header;
            header.sent_at_ns = monotonic_ns();
            let loan = publisher
                .loan_slice_uninit(d.len())
                .map_err(RelayError::step(&service, "loan"))?;
            let mut out = loan.write_from_fn(|i| d.item(i));
            *out.user_header_mut() = header;
            out.send().map_err(RelayError::step(&service, "send"))?;
            notifier
                .notify()
                .map_err(RelayError::step("commands-ready", "notify"))?;
        }
        Ok(())
    }
}
