//! The join's command relay: the group's command samples from the controller in the join's
//! domain, framed, out to the bridge (Block: never dropped).

use crate::relay_error::RelayError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Barrier};
use std::time::Duration;

use fleet_protocol::node::create_node;
use fleet_protocol::services;
use iceoryx2::port::listener::ListenerWaitError;
use zenoh::Wait;

use super::LinkState;
use crate::frame;

const WAIT: Duration = Duration::from_millis(100);

pub(super) struct CommandsOut {
    pub domain: String,
    pub group: String,
    pub group_count: usize,
    pub key: String,
    pub session: zenoh::Session,
    pub stop: Arc<AtomicBool>,
    pub state: Arc<LinkState>,
}

impl CommandsOut {
    pub fn run(self, ready: Arc<Barrier>) {
        let mut ready = Some(ready);
        if let Err(reason) = self.relay(&mut ready) {
            self.state.fail(format!("the command relay: {reason}"));
        }
        if let Some(r) = ready {
            r.wait();
        }
    }

    fn relay(&self, ready: &mut Option<Arc<Barrier>>) -> Result<(), RelayError> {
        let node = create_node(&self.domain, "fleet-join-commands").map_err(RelayError::open)?;
        let service = services::command_service_name(&self.group);
        let subscriber = services::command_service(&node, &self.group)
            .map_err(RelayError::open)?
            .subscriber_builder()
            .create()
            .map_err(RelayError::port(&service, "subscribe"))?;
        let listener = services::commands_ready_event(&node, self.group_count)
            .map_err(RelayError::open)?
            .listener_builder()
            .create()
            .map_err(RelayError::port("commands-ready", "listen"))?;
        let publisher = crate::zconfig::reliable_publisher(&self.session, &self.key)?;
        if let Some(r) = ready.take() {
            r.wait();
        }
        let mut seq = 0u64;
        while !self.stop.load(Ordering::Acquire) {
            match listener.timed_wait(|_| {}, WAIT) {
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => return Err(RelayError::step("commands-ready", "wait")(e)),
            }
            while let Some(sample) = subscriber
                .receive()
                .map_err(RelayError::step(&service, "receive"))?
            {
                let bytes = frame::encode(seq, sample.user_header(), sample.payload());
                seq += 1;
                publisher
                    .put(bytes)
                    .wait()
                    .map_err(RelayError::step(&self.key, "put"))?;
                self.state.commands_relayed.fetch_add(1, Ordering::AcqRel);
            }
        }
        Ok(())
    }
}
