//! The link of `fleet join`: a Zenoh client session to the run's bridge, the hello and its
//! welcome, and two relay threads in the join's own iceoryx2 domain (each with its node):
//! states (and, first, the fleet description) in, the group's command samples out. Running
//! the controller is `fleet join`'s (the manager's launch code); this only carries samples and
//! the bridge's orders.

mod commands_out;
mod open;
mod state_in;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use thiserror::Error;
use zenoh::handlers::FifoChannelHandler;
use zenoh::sample::{Sample, SampleKind};
use zenoh::Wait;

use crate::keys::Keys;
use crate::messages::{JoinHello, JoinWelcome, Order, Report};
use crate::secret::Secret;
use crate::zconfig::ConfigError;

#[derive(Debug, Clone)]
pub struct JoinSetup {
    pub connect: String,
    pub group: String,
    pub secret: Secret,
    pub zenoh_config: Option<PathBuf>,
    /// How long to try to connect and be welcomed.
    pub timeout: Duration,
    /// The controller the join runs, for the run's results.
    pub program: String,
    pub host_name: String,
}

#[derive(Debug, Error)]
pub enum JoinError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("the run refused this join or nobody listens at {connect} (wrong secret?): {reason}")]
    Open { connect: String, reason: String },
    #[error("the run at {connect} refused this join: {reason}")]
    Refused { connect: String, reason: String },
    #[error("no run answered at {connect} for group {group:?} within {secs} s")]
    NoAnswer {
        connect: String,
        group: String,
        secs: u64,
    },
    #[error("the run's welcome is not readable: {0}")]
    Welcome(String),
    #[error("cannot start the join's {what}: {reason}")]
    Start { what: String, reason: String },
}

/// What [`JoinLink::next`] saw.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkEvent {
    Order(Order),
    /// The bridge's token went away (the run ended or the link is lost).
    BridgeGone,
    /// It is back.
    BridgeBack,
}

/// What the relay threads share with the join.
#[derive(Debug, Default)]
pub struct LinkState {
    /// The last state (end-of-run flag) went through.
    pub end_seen: AtomicBool,
    pub states_relayed: AtomicU64,
    /// Command samples of the join's controllers sent to the bridge.
    pub commands_relayed: AtomicU64,
    pub out_of_order: AtomicU64,
    /// A relay thread failed (its text in [`LinkState::failure`]).
    pub failed: AtomicBool,
    pub failure: std::sync::Mutex<String>,
}

impl LinkState {
    fn fail(&self, reason: String) {
        *self.failure.lock().unwrap_or_else(|e| e.into_inner()) = reason;
        self.failed.store(true, Ordering::Release);
    }
}

pub struct JoinLink {
    session: zenoh::Session,
    keys: Keys,
    group: String,
    welcome: JoinWelcome,
    states: Option<zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>>,
    orders: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    bridge: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    token: Option<zenoh::liveliness::LivelinessToken>,
    threads: Vec<JoinHandle<()>>,
    stop: Arc<AtomicBool>,
    pub state: Arc<LinkState>,
}

fn start_err(what: &str) -> impl FnOnce(zenoh::Error) -> JoinError + '_ {
    move |e| JoinError::Start {
        what: what.to_owned(),
        reason: crate::errors::zenoh_text(&e),
    }
}

impl JoinLink {
    /// Connects, says hello and waits for the welcome (a group still held by a join that is
    /// going away is asked again until `timeout`).
    pub fn connect(setup: &JoinSetup) -> Result<Self, JoinError> {
        let session = open::session(setup)?;
        let hello = JoinHello {
            fleet_version: env!("CARGO_PKG_VERSION").to_owned(),
            schema_version: fleet_protocol::wire::SCHEMA_VERSION,
            layout_fingerprint: format!("{:#018x}", fleet_protocol::wire::LAYOUT_FINGERPRINT),
            group: setup.group.clone(),
            join_id: Secret::generate()
                .map(|s| s.hex()[..32].to_owned())
                .unwrap_or_default(),
            host_name: setup.host_name.clone(),
            program: setup.program.clone(),
        };
        let welcome = match ask(&session, setup, &hello) {
            Ok(w) => w,
            Err(e) => {
                let _ = session.close().wait();
                return Err(e);
            }
        };
        let keys = Keys::new(&welcome.run_id)
            .ok_or_else(|| JoinError::Welcome(format!("run id {:?}", welcome.run_id)))?;
        let states = session
            .declare_subscriber(keys.state(&setup.group))
            .wait()
            .map_err(start_err("state subscriber"))?;
        let orders = session
            .declare_subscriber(keys.order(&setup.group))
            .wait()
            .map_err(start_err("order subscriber"))?;
        let bridge = session
            .liveliness()
            .declare_subscriber(keys.bridge_alive())
            .history(true)
            .wait()
            .map_err(start_err("bridge liveliness subscriber"))?;
        Ok(Self {
            session,
            keys,
            group: setup.group.clone(),
            welcome,
            states: Some(states),
            orders,
            bridge,
            token: None,
            threads: Vec::new(),
            stop: Arc::new(AtomicBool::new(false)),
            state: Arc::default(),
        })
    }

    pub fn welcome(&self) -> &JoinWelcome {
        &self.welcome
    }

    pub fn run_id(&self) -> &str {
        self.keys.run()
    }

    /// Starts the relays into `domain` (the description first), then shows the join's
    /// token: the bridge counts it as joined and the manager grants an epoch.
    pub fn start(&mut self, domain: &str) -> Result<(), JoinError> {
        let states = self.states.take().expect("started once");
        let relay = state_in::StateIn {
            domain: domain.to_owned(),
            welcome: self.welcome.clone(),
            inbox: states,
            stop: self.stop.clone(),
            state: self.state.clone(),
            report_key: self.keys.report(&self.group),
            session: self.session.clone(),
        };
        let ready = Arc::new(std::sync::Barrier::new(3));
        let r = ready.clone();
        self.threads
            .push(spawn("fleet-join-state", move || relay.run(r))?);
        let relay = commands_out::CommandsOut {
            domain: domain.to_owned(),
            group: self.group.clone(),
            group_count: self.welcome.group_count,
            key: self.keys.commands(&self.group),
            session: self.session.clone(),
            stop: self.stop.clone(),
            state: self.state.clone(),
        };
        let r = ready.clone();
        self.threads
            .push(spawn("fleet-join-commands", move || relay.run(r))?);
        ready.wait();
        if self.state.failed.load(Ordering::Acquire) {
            return Err(JoinError::Start {
                what: "relays".into(),
                reason: self
                    .state
                    .failure
                    .lock()
                    .map(|s| s.clone())
                    .unwrap_or_default(),
            });
        }
        let token = self
            .session
            .liveliness()
            .declare_token(self.keys.alive(&self.group))
            .wait()
            .map_err(start_err("liveliness token"))?;
        self.token = Some(token);
        Ok(())
    }

    /// The next order or change of the bridge's presence, waiting up to `timeout` (orders
    /// first: a stop sent before the bridge went is read before its going).
    pub fn next(&self, timeout: Duration) -> Option<LinkEvent> {
        let until = Instant::now() + timeout;
        loop {
            while let Ok(Some(sample)) = self.orders.try_recv() {
                match serde_json::from_slice::<Order>(&sample.payload().to_bytes()) {
                    Ok(order) => return Some(LinkEvent::Order(order)),
                    Err(e) => tracing::warn!("an unreadable order: {e}"),
                }
            }
            if let Ok(Some(sample)) = self.bridge.try_recv() {
                return Some(match sample.kind() {
                    SampleKind::Put => LinkEvent::BridgeBack,
                    SampleKind::Delete => LinkEvent::BridgeGone,
                });
            }
            if Instant::now() >= until {
                return None;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Tells the bridge something (best effort: a lost link loses it, and the bridge sees
    /// the link go).
    pub fn report(&self, report: &Report) {
        let bytes = serde_json::to_vec(report).expect("a report is JSON");
        let _ = self
            .session
            .put(self.keys.report(&self.group), bytes)
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .wait();
    }

    /// Stops the relays and closes the session.
    pub fn close(mut self) {
        self.shut();
    }

    fn shut(&mut self) {
        self.stop.store(true, Ordering::Release);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        self.token = None;
        let _ = self.session.close().wait();
    }
}

impl Drop for JoinLink {
    fn drop(&mut self) {
        if !self.threads.is_empty() {
            self.shut();
        }
    }
}

fn spawn(name: &str, f: impl FnOnce() + Send + 'static) -> Result<JoinHandle<()>, JoinError> {
    std::thread::Builder::new()
        .name(name.to_owned())
        .spawn(f)
        .map_err(|e| JoinError::Start {
            what: name.to_owned(),
            reason: crate::errors::zenoh_text(&e),
        })
}

/// The hello's query (`fleet/*/join/<g>`: the join learns the run id from the welcome),
/// repeated while the group is "already joined" by a join that is going away.
fn ask(
    session: &zenoh::Session,
    setup: &JoinSetup,
    hello: &JoinHello,
) -> Result<JoinWelcome, JoinError> {
    let until = Instant::now() + setup.timeout;
    let bytes = serde_json::to_vec(hello).expect("a hello is JSON");
    let mut last_refusal = None;
    while Instant::now() < until {
        let left = until
            .saturating_duration_since(Instant::now())
            .max(Duration::from_millis(100));
        let replies = session
            .get(format!("fleet/*/join/{}", setup.group))
            .payload(bytes.clone())
            .timeout(left)
            .wait()
            .map_err(start_err("hello query"))?;
        let reply = match replies.recv() {
            Ok(reply) => reply,
            Err(_) => break, // no reply within the timeout
        };
        match reply.result() {
            Ok(sample) => {
                return serde_json::from_slice(&sample.payload().to_bytes())
                    .map_err(|e| JoinError::Welcome(e.to_string()));
            }
            Err(err) => {
                let reason = String::from_utf8_lossy(&err.payload().to_bytes()).into_owned();
                if !reason.contains("already joined") {
                    return Err(JoinError::Refused {
                        connect: setup.connect.clone(),
                        reason,
                    });
                }
                last_refusal = Some(reason);
                std::thread::sleep(Duration::from_millis(250));
            }
        }
    }
    Err(match last_refusal {
        Some(reason) => JoinError::Refused {
            connect: setup.connect.clone(),
            reason,
        },
        None => JoinError::NoAnswer {
            connect: setup.connect.clone(),
            group: setup.group.clone(),
            secs: setup.timeout.as_secs(),
        },
    })
}
