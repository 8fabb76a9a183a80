//! The bridge of a run's remote groups (`host = "remote"`), as the manager's [`RemoteLink`]:
//! fleet-remote's [`Bridge`] runs in this process (one Zenoh session, relay threads with their
//! own iceoryx2 nodes); its events become [`RemoteEvent`]s, the manager's [`RemoteOrder`]s
//! become orders to the joins. The supervision itself is `remote_link.rs`'s.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Result;
use fleet_remote::bridge::{Bridge, BridgeError, BridgeEvent, BridgeGroup, BridgeSetup};
use fleet_remote::messages::Order;

use super::errors::OrderError;
use super::remote_link::{RemoteEvent, RemoteLink, RemoteOrder};
use super::RunSetup;

/// The bridge, with what the manager's groups are to it.
pub struct RemoteGroups {
    bridge: Bridge,
    /// Per remote group (the bridge's order): its index among the run's groups.
    index: Vec<usize>,
    /// Per remote group: whether a join ever came.
    joined: Vec<bool>,
    /// Per remote group: the program and host of the join connected now (`None`: no join
    /// now).
    live: Vec<Option<(String, String)>>,
    started: Instant,
    startup_timeout: Duration,
    /// The startup timeout's failure was reported.
    timed_out: bool,
}

/// Starts the bridge when the run has a remote group (`None` otherwise) and prints where
/// joins connect.
pub fn start_bridge(
    setup: &RunSetup,
    listen: &str,
    zenoh_config: Option<&Path>,
) -> Result<Option<Box<dyn RemoteLink>>> {
    let s = setup.scenario;
    let index: Vec<usize> = (0..s.groups.len())
        .filter(|&g| !s.groups[g].host.is_local())
        .collect();
    if index.is_empty() {
        return Ok(None);
    }
    let bridge = Bridge::start(BridgeSetup {
        domain: setup.domain.to_owned(),
        run_id: setup.domain.to_owned(),
        group_count: s.groups.len(),
        robot_count: s.robots.len(),
        groups: index
            .iter()
            .map(|&g| BridgeGroup {
                name: s.groups[g].name.clone(),
                index: g,
                robots: s.groups[g].robots.clone(),
            })
            .collect(),
        listen: listen.to_owned(),
        zenoh_config: zenoh_config.map(Path::to_owned),
        secret_dir: crate::registry::private_dir()?,
    })
    .map_err(bridge_error)?;
    let names: Vec<&str> = index.iter().map(|&g| s.groups[g].name.as_str()).collect();
    println!(
        "fleet: remote groups ({}) listen on {}: on their host, fleet join --connect {} --group NAME",
        names.join(", "),
        bridge.locator(),
        bridge.locator()
    );
    let n = index.len();
    Ok(Some(Box::new(RemoteGroups {
        bridge,
        index,
        joined: vec![false; n],
        live: vec![None; n],
        started: Instant::now(),
        startup_timeout: setup.startup_timeout,
        timed_out: false,
    })))
}

impl RemoteGroups {
    fn position(&self, g: usize) -> Option<usize> {
        self.index.iter().position(|&i| i == g)
    }

    fn name(&self, r: usize) -> &str {
        &self.bridge.groups()[r].name
    }
}

impl RemoteLink for RemoteGroups {
    fn poll(&mut self) -> Vec<RemoteEvent> {
        let mut out = Vec::new();
        for event in self.bridge.poll() {
            match event {
                BridgeEvent::Joined {
                    group,
                    program,
                    host,
                    ..
                } => {
                    self.joined[group] = true;
                    self.live[group] = Some((program.clone(), host.clone()));
                    out.push(RemoteEvent::Joined {
                        group: self.index[group],
                        program,
                        host,
                        connected: true,
                    });
                }
                BridgeEvent::Lost { group } => {
                    self.live[group] = None;
                    out.push(RemoteEvent::Lost {
                        group: self.index[group],
                        why: "its join was lost (the process or the link)".into(),
                    });
                }
                BridgeEvent::Exited {
                    group,
                    epoch,
                    status,
                    log_tail,
                    waiting,
                } => {
                    out.push(RemoteEvent::Exited {
                        group: self.index[group],
                        epoch,
                        why: if log_tail.trim().is_empty() {
                            status
                        } else {
                            format!("{status} (last lines of its log):\n{log_tail}")
                        },
                    });
                    // The join is still there, without a controller: it waits for an epoch
                    // again, as a join that just came does.
                    if let Some((program, host)) = self.live[group].clone().filter(|_| waiting) {
                        out.push(RemoteEvent::Joined {
                            group: self.index[group],
                            program,
                            host,
                            connected: false,
                        });
                    }
                }
                BridgeEvent::Refused { reason } => out.push(RemoteEvent::Refused { reason }),
                BridgeEvent::Failed { group, reason } => out.push(RemoteEvent::Failed {
                    group: self.index.get(group).copied().unwrap_or(self.index[0]),
                    reason,
                }),
            }
        }
        // Tick 0 waits for every remote group: one that never joined is named.
        if !self.timed_out && self.started.elapsed() > self.startup_timeout {
            if let Some(r) = (0..self.index.len()).find(|&r| !self.joined[r]) {
                self.timed_out = true;
                out.push(RemoteEvent::Failed {
                    group: self.index[r],
                    reason: format!(
                        "no join within the startup timeout ({:.0} s): start `fleet join \
                         --connect {} --group {}` on its host",
                        self.startup_timeout.as_secs_f64(),
                        self.bridge.locator(),
                        self.name(r)
                    ),
                });
            }
        }
        out
    }

    fn order(&mut self, group: usize, order: RemoteOrder) -> Result<(), OrderError> {
        let r = self.position(group).ok_or(OrderError::NotRemote(group))?;
        let order = match order {
            RemoteOrder::Start {
                epoch,
                launch,
                takeover,
            } => {
                let scenario = read_frozen(&launch.path)?;
                Order::Start {
                    epoch,
                    takeover,
                    scenario,
                    sha256: launch.sha256,
                }
            }
            RemoteOrder::Standby {
                epoch,
                launch,
                program,
            } => Order::Standby {
                epoch,
                scenario: read_frozen(&launch.path)?,
                sha256: launch.sha256,
                program: program.map(|p| p.to_json().to_string()),
            },
            RemoteOrder::Kill { epoch } => Order::Kill { epoch },
        };
        Ok(self.bridge.order(r, &order)?)
    }

    fn stop(self: Box<Self>, reason: &str) {
        self.bridge.stop(reason);
    }
}

/// An epoch's frozen scenario, as any scenario file is read (a regular file, bounded).
fn read_frozen(path: &std::path::Path) -> Result<String, OrderError> {
    Ok(fleet_protocol::scenario::read::read_user_file(path)?)
}

/// A bridge that cannot start: the user's input (exit 2) when it is a bad `--zenoh-config`, or
/// a `--listen` address in use or not this host's; a failure of the run otherwise.
fn bridge_error(e: BridgeError) -> anyhow::Error {
    let taken = |reason: &str| reason.contains("(os error 98)") || reason.contains("(os error 99)");
    match e {
        BridgeError::Config(c) => crate::commands::BadInput(c.to_string()).into(),
        BridgeError::Open { listen, reason } if taken(&reason) => crate::commands::BadInput(
            format!("--listen {listen}: the address is in use or not this host's: {reason}"),
        )
        .into(),
        e => anyhow::Error::from(e).context("cannot start the bridge of the remote groups"),
    }
}
