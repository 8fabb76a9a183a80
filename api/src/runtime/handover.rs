//! The handover of a live swap: the old controller freezes its own state as opaque bytes
//! with its state format's name and version; the new one thaws them if, and only if, they are
//! of its own format and version and of the tick before its first.

use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use fleet_protocol::services::{self, HandoverService, Ipc};
use fleet_protocol::shutdown;
use fleet_protocol::wire::{check_wire, HandoverHeader, LAYOUT_FINGERPRINT, SCHEMA_VERSION};
use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::PortFactory;
use tracing::{info, warn};

use crate::{Controller, StateFormat};

/// The handover publisher holds at least this many bytes of frozen state.
const MIN_CAPACITY: usize = 4096;

pub struct Handover {
    publisher: Publisher<Ipc, [u8], HandoverHeader>,
    subscriber: Subscriber<Ipc, [u8], HandoverHeader>,
    robots: usize,
    capacity: usize,
    /// After the ports (they drop first): how many handover publishers there are.
    service: HandoverService,
    /// `fleet/handover/<group>`, for errors.
    name: String,
}

/// What came from the predecessor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Received {
    /// Its state, thawed.
    Thawed,
    /// Nothing usable: another format or version, bytes the controller refused, or the
    /// predecessor gone without handing over.
    Nothing,
    /// Nothing yet within the timeout, the predecessor still there: it may still come.
    Pending,
}

impl Handover {
    /// Opens the handover ports, sized for twice `controller`'s frozen state now. The size is
    /// fixed: a successor maps its predecessor's data segment when it connects, and a segment
    /// grown at freezing time (iceoryx2's dynamic allocation) reached it too late, after the
    /// predecessor had gone: the handover was lost.
    /// `group` is the controller's group (its own handover service), `robots` its size.
    pub fn open(
        node: &Node<Ipc>,
        group: &str,
        robots: usize,
        controller: &impl Controller,
    ) -> Result<Self> {
        let frozen = match controller.state_format() {
            Some(_) => controller.freeze().len(),
            None => 0,
        };
        let capacity = (2 * frozen).max(MIN_CAPACITY);
        let name = services::handover_service_name(group);
        let service = services::handover_service(node, group)?;
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(capacity)
            .create()
            .with_context(|| format!("{name}: cannot create a publisher"))?;
        let subscriber = service
            .subscriber_builder()
            .create()
            .with_context(|| format!("{name}: cannot create a subscriber"))?;
        Ok(Self {
            publisher,
            subscriber,
            robots,
            capacity,
            service,
            name,
        })
    }

    /// Connects the publisher to subscribers that came since the last call (a standby's), so
    /// that the connection exists long before a freeze: a sample sent over a connection made
    /// only at that send is lost if the sender exits before the receiver opened it. Called
    /// every tick (≈0.1 µs when nothing changed).
    pub fn keep_connected(&self) {
        let _ = self.publisher.update_connections();
    }

    /// Publishes `controller`'s frozen state as of `tick`. A controller without a state
    /// format (or whose state outgrew the handover's memory) publishes an empty one, so that
    /// its successor rebuilds at once instead of waiting for a state that will not come.
    pub fn freeze(&self, controller: &impl Controller, epoch: u32, tick: u64) -> Result<()> {
        let none = (
            StateFormat {
                name: "",
                version: 0,
            },
            Vec::new(),
        );
        let (format, bytes) = match controller.state_format() {
            Some(format) => match controller.freeze() {
                bytes if bytes.len() <= self.capacity => (format, bytes),
                bytes => {
                    warn!(
                        bytes = bytes.len(),
                        capacity = self.capacity,
                        "the frozen state outgrew the handover (twice its size at start): \
                         the successor rebuilds"
                    );
                    none
                }
            },
            None => none,
        };
        let state_format = HandoverHeader::format_field(format.name).with_context(|| {
            format!(
                "state format name {:?}: at most {} bytes, no NUL",
                format.name,
                fleet_protocol::wire::STATE_FORMAT_LEN
            )
        })?;
        let loan = self
            .publisher
            .loan_slice_uninit(bytes.len())
            .with_context(|| format!("{}: loan failed", self.name))?;
        let mut sample = loan.write_from_slice(&bytes);
        *sample.user_header_mut() = HandoverHeader {
            schema_version: SCHEMA_VERSION,
            from_epoch: epoch,
            layout_fingerprint: LAYOUT_FINGERPRINT,
            tick,
            robot_count: self.robots as u32,
            state_version: format.version,
            state_len: bytes.len() as u64,
            state_format,
        };
        sample
            .send()
            .with_context(|| format!("{}: send failed", self.name))?;
        Ok(())
    }

    /// Waits up to `timeout` for the predecessor's state of `tick` and, if it is of
    /// `controller`'s format and version, thaws it. Stops waiting at once when this
    /// controller's own publisher is the only handover publisher left: the predecessor is
    /// gone (crashed, or stopped), and its unread samples went with it. [`Received::Pending`]
    /// if the timeout passed with the predecessor still there.
    pub fn thaw(
        &self,
        controller: &mut impl Controller,
        tick: u64,
        timeout: Duration,
    ) -> Result<Received> {
        let deadline = Instant::now() + timeout;
        loop {
            // Counted before receiving: a state sent just before the predecessor went is
            // still taken below.
            let alone = self.service.dynamic_config().number_of_publishers() <= 1;
            while let Some(sample) = self
                .subscriber
                .receive()
                .with_context(|| format!("{}: receive failed", self.name))?
            {
                let h = sample.user_header();
                if check_wire(h.schema_version, h.layout_fingerprint).is_err()
                    || h.tick != tick
                    || h.robot_count as usize != self.robots
                {
                    continue; // not for this takeover
                }
                let ours = controller.state_format();
                let theirs = (h.state_format(), h.state_version);
                let same = ours.is_some_and(|f| f.name == theirs.0 && f.version == theirs.1);
                let bytes = sample.payload();
                let bytes = &bytes[..(h.state_len as usize).min(bytes.len())];
                if same && controller.thaw(bytes) {
                    info!(tick, from = h.from_epoch, "took over the handed-over state");
                    return Ok(Received::Thawed);
                }
                info!(
                    tick,
                    from = h.from_epoch,
                    format = %theirs.0,
                    version = theirs.1,
                    "the handed-over state is not this controller's to thaw"
                );
                return Ok(Received::Nothing);
            }
            if alone {
                info!(
                    tick,
                    "no predecessor's handover publisher left: nothing to take over"
                );
                return Ok(Received::Nothing);
            }
            if Instant::now() >= deadline || shutdown::requested().is_some() {
                return Ok(Received::Pending);
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::mpsc;

    use fleet_protocol::node::{create_node, release_domain_if_unused};
    use fleet_protocol::wire::RobotCommand;

    use super::*;
    use crate::Tick;

    /// A controller whose state is one byte.
    struct Counter(u8);

    impl Controller for Counter {
        fn step(&mut self, _tick: &Tick, _commands: &mut [RobotCommand]) {}
        fn state_format(&self) -> Option<StateFormat> {
            Some(StateFormat {
                name: "counter",
                version: 1,
            })
        }
        fn freeze(&self) -> Vec<u8> {
            vec![self.0]
        }
        fn thaw(&mut self, bytes: &[u8]) -> bool {
            self.0 = bytes[0];
            true
        }
    }

    /// Runs `test` in a thread of its own domain; fails if it does not end within 20 s.
    fn within_20_s(name: &str, test: impl FnOnce(String) + Send + 'static) {
        let domain = format!("handover-{name}-{}", std::process::id());
        let (done, finished) = mpsc::channel();
        let d = domain.clone();
        std::thread::spawn(move || {
            test(d);
            let _ = done.send(());
        });
        let ended = finished.recv_timeout(Duration::from_secs(20));
        release_domain_if_unused(&domain);
        assert!(ended.is_ok(), "{name}: did not end within 20 s");
    }

    /// With no predecessor's publisher (gone, its samples with it), a successor does not wait
    /// out its handover timeout (here a minute) for a state that cannot come.
    #[test]
    fn a_successor_alone_on_the_handover_service_stops_waiting() {
        within_20_s("alone", |domain| {
            let node = create_node(&domain, "successor").unwrap();
            let mut successor = Counter(0);
            let handover = Handover::open(&node, "fleet", 1, &successor).unwrap();
            let got = handover
                .thaw(&mut successor, 4, Duration::from_secs(60))
                .unwrap();
            assert_eq!(got, Received::Nothing);
            drop(handover);
        });
    }

    /// A live predecessor's state of the tick before the takeover is thawed; one of another
    /// tick is skipped, and the wait ends at its timeout, still pending.
    #[test]
    fn a_live_predecessors_state_of_the_right_tick_is_thawed_another_tick_skipped() {
        within_20_s("live", |domain| {
            let node_a = create_node(&domain, "predecessor").unwrap();
            let node_b = create_node(&domain, "successor").unwrap();
            let predecessor = Counter(42);
            let old = Handover::open(&node_a, "fleet", 1, &predecessor).unwrap();
            let mut successor = Counter(0);
            let new = Handover::open(&node_b, "fleet", 1, &successor).unwrap();
            old.keep_connected();
            old.freeze(&predecessor, 1, 6).unwrap();
            let other_tick = new
                .thaw(&mut successor, 9, Duration::from_millis(300))
                .unwrap();
            assert_eq!((other_tick, successor.0), (Received::Pending, 0));
            old.freeze(&predecessor, 1, 9).unwrap();
            let right_tick = new
                .thaw(&mut successor, 9, Duration::from_secs(60))
                .unwrap();
            assert_eq!((right_tick, successor.0), (Received::Thawed, 42));
            drop((old, new));
        });
    }

    /// Each group hands over on its own service: a successor of group "right" never thaws
    /// group "left"'s state, even of the right tick.
    #[test]
    fn a_successor_thaws_only_its_own_groups_handover() {
        within_20_s("groups", |domain| {
            let node_a = create_node(&domain, "left-predecessor").unwrap();
            let node_b = create_node(&domain, "right-successor").unwrap();
            let predecessor = Counter(42);
            let left = Handover::open(&node_a, "left", 1, &predecessor).unwrap();
            let mut successor = Counter(0);
            let right = Handover::open(&node_b, "right", 1, &successor).unwrap();
            left.keep_connected();
            left.freeze(&predecessor, 1, 9).unwrap();
            let got = right
                .thaw(&mut successor, 9, Duration::from_millis(300))
                .unwrap();
            assert_eq!((got, successor.0), (Received::Nothing, 0));
            drop((left, right));
        });
    }
}
