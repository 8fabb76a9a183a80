//! The state relay of one remote group: every state sample of the run, framed, out to the
//! group's join (Block: never dropped; one thread per group, so a stalled link stalls only its
//! own group's puts).

use crate::relay_error::RelayError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::Arc;
use std::time::Duration;

use fleet_protocol::node::create_node;
use fleet_protocol::services;
use fleet_protocol::wire::StateHeader;
use iceoryx2::port::listener::ListenerWaitError;
use zenoh::Wait;

use super::{BridgeEvent, BridgeGroup, BridgeSetup, GroupFlags};
use crate::frame;
use crate::keys::Keys;

const WAIT: Duration = Duration::from_millis(100);

pub(super) struct StateOut {
    domain: String,
    group_count: usize,
    name: String,
    position: usize,
    key: String,
    session: zenoh::Session,
    flags: Arc<GroupFlags>,
    stop: Arc<AtomicBool>,
    events: Sender<BridgeEvent>,
}

impl StateOut {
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
        Self {
            domain: setup.domain.clone(),
            group_count: setup.group_count,
            name: group.name.clone(),
            position,
            key: keys.state(&group.name),
            session: session.clone(),
            flags: flags.clone(),
            stop: stop.clone(),
            events: events.clone(),
        }
    }

    pub fn run(self) {
        if let Err(reason) = self.relay() {
            let _ = self.events.send(BridgeEvent::Failed {
                group: self.position,
                reason: format!("the state relay of group {:?}: {reason}", self.name),
            });
        }
    }

    fn relay(&self) -> Result<(), RelayError> {
        let node = create_node(&self.domain, &format!("fleet-bridge-s{}", self.position))
            .map_err(RelayError::open)?;
        let state = services::state_service(&node, self.group_count).map_err(RelayError::open)?;
        let subscriber = state
            .subscriber_builder()
            .create()
            .map_err(RelayError::port("fleet/state", "subscribe"))?;
        let listener = services::state_ready_event(&node, self.group_count)
            .map_err(RelayError::open)?
            .listener_builder()
            .create()
            .map_err(RelayError::port("state-ready", "listen"))?;
        let publisher = crate::zconfig::reliable_publisher(&self.session, &self.key)?;
        let mut seq = 0u64;
        let mut newest: Option<Vec<u8>> = None;
        while !self.stop.load(Ordering::Acquire) {
            match listener.timed_wait(|_| {}, WAIT) {
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => return Err(RelayError::step("state-ready", "wait")(e)),
            }
            while let Some(sample) = subscriber
                .receive()
                .map_err(RelayError::step("fleet/state", "receive"))?
            {
                let header: &StateHeader = sample.user_header();
                let bytes = frame::encode(seq, header, sample.payload());
                seq += 1;
                publisher
                    .put(bytes.clone())
                    .wait()
                    .map_err(RelayError::step(&self.key, "put"))?;
                newest = Some(bytes);
            }
            if self.flags.resend_state.swap(false, Ordering::AcqRel) {
                if let Some(bytes) = &newest {
                    publisher
                        .put(bytes.clone())
                        .wait()
                        .map_err(RelayError::step(&self.key, "put"))?;
                }
            }
        }
        Ok(())
    }
}
