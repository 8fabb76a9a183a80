//! The join's state relay: publishes the fleet description (history 1, for every controller
//! the join starts) in the join's domain, then republishes each state frame from the bridge
//! there and notifies "state ready" — the join's domain looks to the controller like a run's.

use crate::relay_error::RelayError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Barrier};
use std::time::Duration;

use fleet_protocol::node::create_node;
use fleet_protocol::services;
use fleet_protocol::wire::{
    check_wire, DescriptionHeader, StateHeader, LAYOUT_FINGERPRINT, SCHEMA_VERSION,
    STATE_FLAG_END_OF_RUN,
};
use iceoryx2::port::update_connections::UpdateConnections;
use zenoh::handlers::FifoChannelHandler;
use zenoh::sample::Sample;
use zenoh::Wait;

use super::LinkState;
use crate::frame::{self, SeqCheck, SeqVerdict};
use crate::messages::{JoinWelcome, Report};

const WAIT: Duration = Duration::from_millis(100);

pub(super) struct StateIn {
    pub domain: String,
    pub welcome: JoinWelcome,
    pub inbox: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    pub stop: Arc<AtomicBool>,
    pub state: Arc<LinkState>,
    pub report_key: String,
    pub session: zenoh::Session,
}

impl StateIn {
    pub fn run(self, ready: Arc<Barrier>) {
        let mut ready = Some(ready);
        if let Err(reason) = self.relay(&mut ready) {
            self.state.fail(format!("the state relay: {reason}"));
        }
        if let Some(r) = ready {
            r.wait();
        }
    }

    fn relay(&self, ready: &mut Option<Arc<Barrier>>) -> Result<(), RelayError> {
        let w = &self.welcome;
        let node = create_node(&self.domain, "fleet-join-state").map_err(RelayError::open)?;
        let text = w.description.as_bytes();
        let description = services::description_service(&node)
            .map_err(RelayError::open)?
            .publisher_builder()
            .initial_max_slice_len(text.len())
            .create()
            .map_err(RelayError::port("fleet/description", "publish"))?;
        let loan = description
            .loan_slice_uninit(text.len())
            .map_err(RelayError::step("fleet/description", "loan"))?;
        let mut sample = loan.write_from_slice(text);
        *sample.user_header_mut() = DescriptionHeader {
            schema_version: SCHEMA_VERSION,
            robot_count: w.robot_count as u32,
            layout_fingerprint: LAYOUT_FINGERPRINT,
            text_len: text.len() as u64,
        };
        sample
            .send()
            .map_err(RelayError::step("fleet/description", "send"))?;
        let publisher = services::state_service(&node, w.group_count)
            .map_err(RelayError::open)?
            .publisher_builder()
            .initial_max_slice_len(w.robot_count)
            .create()
            .map_err(RelayError::port("fleet/state", "publish"))?;
        let notifier = services::state_ready_event(&node, w.group_count)
            .map_err(RelayError::open)?
            .notifier_builder()
            .create()
            .map_err(RelayError::port("state-ready", "notify"))?;
        if let Some(r) = ready.take() {
            r.wait();
        }
        let mut check = SeqCheck::default();
        while !self.stop.load(Ordering::Acquire) {
            // A controller that subscribes later (a restart) gets the description and the
            // newest state from history: delivered when the publisher updates its connections.
            let _ = description.update_connections();
            let _ = publisher.update_connections();
            let Some(sample) = self
                .inbox
                .recv_timeout(WAIT)
                .map_err(RelayError::step("the state link", "receive"))?
            else {
                continue;
            };
            let bytes = sample.payload().to_bytes();
            let d = frame::decode::<StateHeader>(&bytes).map_err(RelayError::open)?;
            match check.accept(d.seq) {
                SeqVerdict::Duplicate => continue,
                SeqVerdict::Gap => {
                    self.state
                        .out_of_order
                        .store(check.out_of_order, Ordering::Release);
                    let report = Report::OutOfOrder {
                        count: check.out_of_order,
                    };
                    let _ = self
                        .session
                        .put(
                            self.report_key.clone(),
                            serde_json::to_vec(&report).expect("JSON"),
                        )
                        .wait();
                }
                SeqVerdict::Next => {}
            }
            check_wire(d.header.schema_version, d.header.layout_fingerprint)
                .map_err(RelayError::open)?;
            if d.len() != w.robot_count {
                return Err(RelayError::data(format!(
                    "a state of {} robots in a fleet of {}",
                    d.len(),
                    w.robot_count
                )));
            }
            let loan = publisher
                .loan_slice_uninit(d.len())
                .map_err(RelayError::step("fleet/state", "loan"))?;
            let mut out = loan.write_from_fn(|i| d.item(i));
            *out.user_header_mut() = d.header;
            out.send()
                .map_err(RelayError::step("fleet/state", "send"))?;
            notifier
                .notify()
                .map_err(RelayError::step("state-ready", "notify"))?;
            self.state.states_relayed.fetch_add(1, Ordering::AcqRel);
            if d.header.flags & STATE_FLAG_END_OF_RUN != 0 {
                self.state.end_seen.store(true, Ordering::Release);
            }
        }
        Ok(())
    }
}
