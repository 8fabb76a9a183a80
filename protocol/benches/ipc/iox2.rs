//! iceoryx2 with the project's real services, as the sim (bench side) and the controller (peer
//! process) use them: sim/src/exchange.rs and controller/src/node.rs.

use std::process::Child;
use std::time::{Duration, Instant};

use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::node::{create_node, release_domain_if_unused};
use fleet_protocol::services::{self, EventService, Ipc, StateService};
use fleet_protocol::shutdown;
use fleet_protocol::wire::{
    CommandHeader, RobotCommand, RobotState, StateHeader, SCHEMA_VERSION, STATE_FLAG_END_OF_RUN,
};
use iceoryx2::node::Node;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::PortFactory;

use crate::common::{self, Pin, Res, Transport, REPLY_TIMEOUT, START_TIMEOUT};

const DOMAIN_ENV: &str = "FLEET_BENCH_DOMAIN";
/// How often a waiting peer looks up (parent gone, stop requested), like the controller.
const PEER_WAKE: Duration = Duration::from_millis(100);

fn err(what: &'static str) -> impl Fn(&dyn std::fmt::Debug) -> String {
    move |e| format!("{what}: {e:?}")
}

/// An error and its sources, as `anyhow`'s `{:#}` shows them.
fn chain(e: impl std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text += &format!(": {s}");
        source = s.source();
    }
    text
}

/// The bench's ("sim's") ports. Ports first: they drop before the services and the node.
struct SimSide {
    state_pub: Publisher<Ipc, [RobotState], StateHeader>,
    cmd_sub: Subscriber<Ipc, [RobotCommand], CommandHeader>,
    state_ready: Notifier<Ipc>,
    commands_ready: Listener<Ipc>,
    state_service: StateService,
    command_service: services::CommandService,
    state_ready_service: EventService,
    node: Node<Ipc>,
}

pub struct Link {
    sim: Option<SimSide>,
    peer: Option<Child>,
    domain: String,
    n: usize,
}

impl Link {
    pub fn start(domain: &str, n: usize, pin: Pin) -> Res<Self> {
        let node = create_node(domain, "bench-sim").map_err(chain)?;
        let state_service = services::state_service(&node, 1).map_err(chain)?;
        let command_service =
            services::command_service(&node, fleet_protocol::scenario::DEFAULT_GROUP)
                .map_err(chain)?;
        let state_ready_service = services::state_ready_event(&node, 1).map_err(chain)?;
        let sim = SimSide {
            state_pub: state_service
                .publisher_builder()
                .initial_max_slice_len(n)
                .create()
                .map_err(|e| err("state publisher")(&e))?,
            cmd_sub: command_service
                .subscriber_builder()
                .create()
                .map_err(|e| err("command subscriber")(&e))?,
            state_ready: state_ready_service
                .notifier_builder()
                .create()
                .map_err(|e| err("state-ready notifier")(&e))?,
            commands_ready: services::commands_ready_event(&node, 1)
                .map_err(chain)?
                .listener_builder()
                .create()
                .map_err(|e| err("commands-ready listener")(&e))?,
            state_service,
            command_service,
            state_ready_service,
            node,
        };
        let peer = common::spawn_peer("iceoryx2", n, pin, &[(DOMAIN_ENV, domain)])?;
        let mut link = Link {
            sim: Some(sim),
            peer: Some(peer),
            domain: domain.to_owned(),
            n,
        };
        link.wait_for_peer()?;
        Ok(link)
    }

    /// Waits until the peer's ports exist, then until one state of tick 0 has been answered.
    fn wait_for_peer(&mut self) -> Res<()> {
        let deadline = Instant::now() + START_TIMEOUT;
        let sim = self.sim.as_ref().unwrap();
        loop {
            let connected = sim.state_service.dynamic_config().number_of_subscribers() > 0
                && sim.command_service.dynamic_config().number_of_publishers() > 0
                && sim
                    .state_ready_service
                    .dynamic_config()
                    .number_of_listeners()
                    > 0;
            if connected {
                break;
            }
            if let Some(status) = self.peer.as_mut().unwrap().try_wait().ok().flatten() {
                return Err(format!("the iceoryx2 peer exited at start: {status}"));
            }
            if Instant::now() > deadline {
                return Err("the iceoryx2 peer did not connect".into());
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        // The first exchange may race the connection set-up: repeat tick 0 until it is answered.
        let states = vec![RobotState::default(); self.n];
        loop {
            self.send(0, 0, &states)?;
            if self.wait_reply(0, Duration::from_millis(50))?.is_some() {
                break;
            }
            if Instant::now() > deadline {
                return Err("the iceoryx2 peer does not answer".into());
            }
        }
        // Drop any duplicate answers and notifications of the hand-shake.
        std::thread::sleep(Duration::from_millis(20));
        let sim = self.sim.as_ref().unwrap();
        let _ = sim.commands_ready.try_wait(|_| {});
        while let Ok(Some(_)) = sim.cmd_sub.receive() {}
        Ok(())
    }

    /// The sim's `publish_state`: loan, one bulk copy, header, send, notify.
    fn send(&self, tick: u64, flags: u32, states: &[RobotState]) -> Res<()> {
        let sim = self.sim.as_ref().unwrap();
        let loan = sim
            .state_pub
            .loan_slice_uninit(states.len())
            .map_err(|e| err("state loan")(&e))?;
        let mut sample = loan.write_from_slice(states);
        *sample.user_header_mut() =
            StateHeader::new(flags, tick, tick as f64 * 0.01, states.len() as u32, &[1]);
        sample.send().map_err(|e| err("state send")(&e))?;
        sim.state_ready
            .notify()
            .map_err(|e| err("state-ready notify")(&e))?;
        Ok(())
    }

    /// Blocks on the commands-ready event until the commands of `tick` arrive (returns the
    /// received sample and the time it was had), or `timeout` passes (`None`).
    #[allow(clippy::type_complexity)]
    fn wait_reply(
        &self,
        tick: u64,
        timeout: Duration,
    ) -> Res<
        Option<(
            iceoryx2::sample::Sample<Ipc, [RobotCommand], CommandHeader>,
            Instant,
        )>,
    > {
        let sim = self.sim.as_ref().unwrap();
        let deadline = Instant::now() + timeout;
        loop {
            while let Some(sample) = sim
                .cmd_sub
                .receive()
                .map_err(|e| err("command receive")(&e))?
            {
                if sample.user_header().tick == tick {
                    let at = Instant::now();
                    return Ok(Some((sample, at)));
                }
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            if shutdown::requested().is_some() {
                return Err("interrupted".into());
            }
            // A timeout that truncates to 0 µs in SO_RCVTIMEO blocks forever: at least 1 ms.
            match sim
                .commands_ready
                .timed_wait(|_| {}, (deadline - now).max(Duration::from_millis(1)))
            {
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => return Err(err("commands-ready wait")(&e)),
            }
        }
    }
}

impl Transport for Link {
    fn round_trip(&mut self, tick: u64, states: &[RobotState]) -> Res<Duration> {
        let t0 = Instant::now();
        self.send(tick, 0, states)?;
        let Some((sample, t1)) = self.wait_reply(tick, REPLY_TIMEOUT)? else {
            return Err(format!("iceoryx2: no answer for tick {tick}"));
        };
        common::check_commands(tick, self.n, sample.payload())?;
        Ok(t1 - t0)
    }
}

impl Drop for Link {
    /// Tells the peer the run is over, waits for it (kills it if it hangs), drops every port
    /// and the node, and removes the domain's global segment once no node of it remains.
    fn drop(&mut self) {
        if self.sim.is_some() {
            let states = vec![RobotState::default(); self.n];
            let _ = self.send(u64::MAX, STATE_FLAG_END_OF_RUN, &states);
        }
        let killed = self.peer.as_mut().is_some_and(common::reap);
        if let Some(sim) = self.sim.take() {
            if killed {
                // The peer's node died with it: clean up its resources from here.
                let _ = sim.node.try_cleanup_dead_nodes();
            }
            drop(sim);
        }
        release_domain_if_unused(&self.domain);
    }
}

/// The peer process: the controller's loop with a trivial controller.
pub fn run_peer() -> Res<()> {
    let n = common::peer_setup()?;
    let domain = std::env::var(DOMAIN_ENV).map_err(|_| format!("{DOMAIN_ENV} is not set"))?;
    let parent = std::os::unix::process::parent_id();
    {
        let node = create_node(&domain, "bench-controller").map_err(chain)?;
        let state = services::state_service(&node, 1).map_err(chain)?;
        let commands = services::command_service(&node, fleet_protocol::scenario::DEFAULT_GROUP)
            .map_err(chain)?;
        let publisher = commands
            .publisher_builder()
            .initial_max_slice_len(n)
            .create()
            .map_err(|e| err("command publisher")(&e))?;
        let subscriber = state
            .subscriber_builder()
            .create()
            .map_err(|e| err("state subscriber")(&e))?;
        let notifier = services::commands_ready_event(&node, 1)
            .map_err(chain)?
            .notifier_builder()
            .create()
            .map_err(|e| err("commands-ready notifier")(&e))?;
        let listener = services::state_ready_event(&node, 1)
            .map_err(chain)?
            .listener_builder()
            .create()
            .map_err(|e| err("state-ready listener")(&e))?;
        loop {
            match listener.timed_wait(|_| {}, PEER_WAKE) {
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => return Err(err("state-ready wait")(&e)),
            }
            if shutdown::requested().is_some() {
                break;
            }
            // Newest sample only, like the controller.
            let mut newest = None;
            while let Some(sample) = subscriber.receive().map_err(|e| err("state receive")(&e))? {
                newest = Some(sample);
            }
            let Some(sample) = newest else {
                // A timeout: is the bench still there? (Not asked per tick: it is a syscall.)
                if std::os::unix::process::parent_id() != parent {
                    break;
                }
                continue;
            };
            let header = *sample.user_header();
            if header.flags & STATE_FLAG_END_OF_RUN != 0 {
                break;
            }
            // Read in place, answer into the loan.
            let states = sample.payload();
            let loan = publisher
                .loan_slice_uninit(states.len())
                .map_err(|e| err("command loan")(&e))?;
            let mut out = loan.write_from_fn(|i| common::command_for(&states[i]));
            *out.user_header_mut() = CommandHeader {
                schema_version: SCHEMA_VERSION,
                layout_fingerprint: fleet_protocol::wire::LAYOUT_FINGERPRINT,
                epoch: header.active_epoch(0),
                tick: header.tick,
                robot_count: states.len() as u32,
                compute_ns: 0,
                sent_at_ns: monotonic_ns(),
            };
            out.send().map_err(|e| err("command send")(&e))?;
            notifier
                .notify()
                .map_err(|e| err("commands-ready notify")(&e))?;
        }
        // Ports, services and the node drop here, in reverse order of creation.
    }
    release_domain_if_unused(&domain);
    Ok(())
}
