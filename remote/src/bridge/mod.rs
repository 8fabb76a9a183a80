//! The bridge, inside `fleet run` when a group has `host = "remote"`: one Zenoh session
//! listening for joins, and threads with their own iceoryx2 nodes in the run's domain (iceoryx2
//! ports are single-threaded): per remote group a state relay (every state sample out to its
//! join) and a command relay (its join's command samples into `fleet/commands/<g>`), and a hub
//! (joins' hellos, their liveliness, their reports). The manager reads [`BridgeEvent`]s with
//! [`Bridge::poll`] and answers with [`Bridge::order`]; the supervision (epochs, restarts) is
//! the manager's.

mod commands_in;
mod hub;
mod state_out;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver};
use std::sync::Arc;
use std::thread::JoinHandle;

use thiserror::Error;
use zenoh::Wait;

use crate::keys::Keys;
use crate::messages::Order;
use crate::secret::{Secret, SecretError, SecretFiles};
use crate::zconfig::{self, ConfigError};

/// A remote group as the bridge relays it.
#[derive(Debug, Clone)]
pub struct BridgeGroup {
    pub name: String,
    /// Its index in the description's `groups`.
    pub index: usize,
    /// Its robots (ascending ids).
    pub robots: Vec<usize>,
}

/// What the bridge is started with.
#[derive(Debug, Clone)]
pub struct BridgeSetup {
    /// The run's iceoryx2 domain.
    pub domain: String,
    pub run_id: String,
    /// Groups in the run, local ones included.
    pub group_count: usize,
    pub robot_count: usize,
    /// The remote groups.
    pub groups: Vec<BridgeGroup>,
    /// `--listen` (default [`zconfig::DEFAULT_LISTEN`]).
    pub listen: String,
    /// `--zenoh-config`.
    pub zenoh_config: Option<PathBuf>,
    /// Where the secret's files go (the registry folder, mode 700).
    pub secret_dir: PathBuf,
}

/// What happened on the bridge, for the manager.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BridgeEvent {
    /// A join of remote group `group` (by its position in [`BridgeSetup::groups`]) is
    /// connected and waits for an epoch ([`Order::Start`]).
    Joined {
        group: usize,
        join_id: String,
        host: String,
        program: String,
    },
    /// The join of `group` is gone (its process, or the link).
    Lost { group: usize },
    /// The join of `group` says its controller of `epoch` exited.
    Exited {
        group: usize,
        epoch: u32,
        status: String,
        log_tail: String,
        /// The join waits for an epoch now (false: a standby exited, the controller in
        /// charge goes on).
        waiting: bool,
    },
    /// A join was refused (the reason names it); it got no epoch.
    Refused { reason: String },
    /// A relay thread failed: the group's samples no longer cross.
    Failed { group: usize, reason: String },
}

#[derive(Debug, Error)]
pub enum BridgeError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Secret(#[from] SecretError),
    #[error("the run id {0:?} cannot be a Zenoh key chunk")]
    RunId(String),
    #[error("cannot open the Zenoh session listening on {listen}: {reason}")]
    Open { listen: String, reason: String },
    #[error("the Zenoh session listens on none of {0:?}")]
    NoLocator(Vec<String>),
    #[error("cannot start the bridge's {what}: {reason}")]
    Start { what: String, reason: String },
    #[error("cannot send the order to group {group:?}: {reason}")]
    Order { group: String, reason: String },
}

/// Per remote group, what the manager's thread tells the relay threads.
#[derive(Debug, Default)]
pub(crate) struct GroupFlags {
    /// Put the newest state again (a join just got its epoch and may have missed it).
    pub resend_state: AtomicBool,
    /// A new join: its command frames count from 0 again.
    pub reset_commands: AtomicBool,
}

pub struct Bridge {
    session: zenoh::Session,
    keys: Keys,
    groups: Vec<BridgeGroup>,
    flags: Vec<Arc<GroupFlags>>,
    events: Receiver<BridgeEvent>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    locator: String,
    files: SecretFiles,
    secret: Secret,
}

impl Bridge {
    /// Writes the run's secret, opens the session (listening) and starts the threads.
    pub fn start(setup: BridgeSetup) -> Result<Self, BridgeError> {
        let keys =
            Keys::new(&setup.run_id).ok_or_else(|| BridgeError::RunId(setup.run_id.clone()))?;
        let files = SecretFiles::of(&setup.secret_dir, &setup.run_id);
        let secret = Secret::generate()?;
        files.write(&secret)?;
        match Self::open(setup, keys, files.clone(), secret) {
            Ok(bridge) => Ok(bridge),
            Err(e) => {
                files.remove();
                Err(e)
            }
        }
    }

    fn open(
        setup: BridgeSetup,
        keys: Keys,
        files: SecretFiles,
        secret: Secret,
    ) -> Result<Self, BridgeError> {
        let config =
            zconfig::bridge_config(setup.zenoh_config.as_deref(), &setup.listen, &files.users)?;
        let session = zenoh::open(config).wait().map_err(|e| BridgeError::Open {
            listen: setup.listen.clone(),
            reason: crate::errors::zenoh_text(&e),
        })?;
        let locators: Vec<String> = session
            .info()
            .locators()
            .wait()
            .iter()
            .map(|l| l.to_string())
            .collect();
        let Some(locator) = pick_locator(&setup.listen, &locators) else {
            let _ = session.close().wait();
            return Err(BridgeError::NoLocator(locators));
        };
        if let Err(e) = files.write_listen(&locator) {
            let _ = session.close().wait();
            return Err(e.into());
        }
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, events) = mpsc::channel();
        watch_refusals(tx.clone());
        let flags: Vec<Arc<GroupFlags>> = setup.groups.iter().map(|_| Arc::default()).collect();
        let mut bridge = Self {
            session: session.clone(),
            keys: keys.clone(),
            groups: setup.groups.clone(),
            flags: flags.clone(),
            events,
            stop: stop.clone(),
            threads: Vec::new(),
            locator,
            files,
            secret,
        };
        let spawn = |name: String, f: Box<dyn FnOnce() + Send>| {
            std::thread::Builder::new()
                .name(name.clone())
                .spawn(f)
                .map_err(|e| BridgeError::Start {
                    what: name,
                    reason: crate::errors::zenoh_text(&e),
                })
        };
        let hub = hub::Hub::new(
            &setup,
            &session,
            &keys,
            tx.clone(),
            flags.clone(),
            stop.clone(),
        )?;
        bridge.threads.push(spawn(
            "fleet-bridge-hub".into(),
            Box::new(move || hub.run()),
        )?);
        for (i, group) in setup.groups.iter().enumerate() {
            let relay =
                state_out::StateOut::new(&setup, group, i, &session, &keys, &flags[i], &stop, &tx);
            bridge.threads.push(spawn(
                format!("fleet-bridge-s{i}"),
                Box::new(move || relay.run()),
            )?);
            let relay = commands_in::CommandsIn::new(
                &setup, group, i, &session, &keys, &flags[i], &stop, &tx,
            );
            bridge.threads.push(spawn(
                format!("fleet-bridge-c{i}"),
                Box::new(move || relay.run()),
            )?);
        }
        Ok(bridge)
    }

    /// Where joins connect (`tcp/127.0.0.1:41233`).
    pub fn locator(&self) -> &str {
        &self.locator
    }

    /// The run's secret file (what a join on this host reads by itself).
    pub fn secret_file(&self) -> &std::path::Path {
        &self.files.secret
    }

    pub fn secret(&self) -> &Secret {
        &self.secret
    }

    pub fn groups(&self) -> &[BridgeGroup] {
        &self.groups
    }

    /// Everything that happened since the last call.
    pub fn poll(&self) -> Vec<BridgeEvent> {
        self.events.try_iter().collect()
    }

    /// Sends `order` to the join of remote group `group`.
    pub fn order(&self, group: usize, order: &Order) -> Result<(), BridgeError> {
        let g = &self.groups[group];
        let text = serde_json::to_vec(order).expect("an order is JSON");
        self.session
            .put(self.keys.order(&g.name), text)
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .wait()
            .map_err(|e| BridgeError::Order {
                group: g.name.clone(),
                reason: crate::errors::zenoh_text(&e),
            })?;
        if matches!(order, Order::Start { .. }) {
            self.flags[group]
                .resend_state
                .store(true, Ordering::Release);
        }
        Ok(())
    }

    /// Tells every join to stop, stops the threads, closes the session, removes the secret.
    pub fn stop(mut self, reason: &str) {
        for i in 0..self.groups.len() {
            let _ = self.order(
                i,
                &Order::Stop {
                    reason: reason.to_owned(),
                },
            );
        }
        self.shut();
    }

    fn shut(&mut self) {
        self.stop.store(true, Ordering::Release);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        let _ = self.session.close().wait();
        self.files.remove();
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        if !self.threads.is_empty() {
            self.shut();
        }
        self.files.remove();
    }
}

/// Zenoh refuses a join without the run's secret before any session exists, and says so only
/// in its log (`zenoh_transport::unicast::establishment`, debug): each such line is a refusal.
fn watch_refusals(events: mpsc::Sender<BridgeEvent>) {
    let events = std::sync::Mutex::new(events);
    fleet_protocol::process::log_watch::on_event(move |_target, message| {
        let Some(at) = message.find(REFUSAL_TEXT) else {
            return;
        };
        // Only the verdicts on a joiner's credentials: a handshake cut short (a join killed
        // mid-way) is no refusal.
        if REFUSAL_VERDICTS.iter().any(|v| message[at..].contains(v)) {
            let reason = format!(
                "Zenoh's authentication refused a connection (wrong or no secret): {}",
                // Without Zenoh's source location.
                message[at..]
                    .split(" at /")
                    .next()
                    .unwrap_or_default()
                    .trim()
            );
            if let Ok(tx) = events.lock() {
                let _ = tx.send(BridgeEvent::Refused { reason });
            }
        }
    });
}

/// What Zenoh's usrpwd authentication puts in the log line of a refused link (pinned by the
/// e2e test with a wrong secret: a Zenoh upgrade that rewords it fails that test).
pub const REFUSAL_TEXT: &str = "UsrPwd extension";

/// The verdicts of usrpwd's accepting side that refuse a joiner (zenoh-transport 1.10's
/// `ext/auth/usrpwd.rs`): a wrong user, a wrong secret, no credentials at all.
pub const REFUSAL_VERDICTS: [&str; 3] = ["Invalid user", "Invalid password", "Expected extension"];

/// The locator to print: the one of the listen endpoint's host, else the first.
fn pick_locator(listen: &str, locators: &[String]) -> Option<String> {
    let host = listen.rsplit_once(':').map(|(h, _)| h).unwrap_or(listen);
    locators
        .iter()
        .find(|l| l.starts_with(host) && !l.ends_with(":0"))
        .or_else(|| locators.first())
        .cloned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_locator_of_the_listen_host_is_picked() {
        let ls = vec![
            "tcp/10.0.0.2:5".to_owned(),
            "tcp/127.0.0.1:41233".to_owned(),
        ];
        assert_eq!(
            pick_locator("tcp/127.0.0.1:0", &ls).as_deref(),
            Some("tcp/127.0.0.1:41233")
        );
        assert_eq!(
            pick_locator("tcp/0.0.0.0:0", &ls).as_deref(),
            Some("tcp/10.0.0.2:5")
        );
        assert_eq!(pick_locator("tcp/h:0", &[]), None);
    }
}
