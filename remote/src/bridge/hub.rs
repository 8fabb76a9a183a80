//! The bridge's hub thread: answers joins' hellos (once the sim's fleet description is here),
//! watches their liveliness tokens (a token of a welcomed join = joined; its loss = lost) and
//! reads their reports.

use crate::relay_error::RelayError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::Arc;
use std::time::{Duration, Instant};

use fleet_protocol::node::create_node;
use fleet_protocol::services;
use fleet_protocol::wire::{DescriptionHeader, LAYOUT_FINGERPRINT, SCHEMA_VERSION};
use iceoryx2::port::subscriber::Subscriber;
use zenoh::handlers::FifoChannelHandler;
use zenoh::query::{Query, Queryable};
use zenoh::sample::{Sample, SampleKind};
use zenoh::Wait;

use super::{BridgeError, BridgeEvent, BridgeGroup, BridgeSetup, GroupFlags};
use crate::keys::Keys;
use crate::messages::{JoinHello, JoinWelcome, Report};

const TICK: Duration = Duration::from_millis(20);
/// How long a welcomed join has to declare its liveliness token before its seat is freed.
const WELCOME_LAPSES: Duration = Duration::from_secs(30);

pub(super) struct Hub {
    domain: String,
    run_id: String,
    group_count: usize,
    robot_count: usize,
    groups: Vec<BridgeGroup>,
    keys: Keys,
    queries: Queryable<FifoChannelHandler<Query>>,
    alive: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    reports: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    _token: zenoh::liveliness::LivelinessToken,
    events: Sender<BridgeEvent>,
    flags: Vec<Arc<GroupFlags>>,
    stop: Arc<AtomicBool>,
}

/// A group's join, as far as the hub knows.
#[derive(Default)]
struct Seat {
    /// The hello of the join that was welcomed, until its token comes, and when it was
    /// welcomed: a join that dies between its welcome and its token frees the seat after
    /// [`WELCOME_LAPSES`], or its group could never join again.
    welcomed: Option<JoinHello>,
    welcomed_at: Option<Instant>,
    /// Its token is here: it has joined.
    live: bool,
}

fn start_err(what: &str) -> impl FnOnce(zenoh::Error) -> BridgeError + '_ {
    move |e| BridgeError::Start {
        what: what.to_owned(),
        reason: crate::errors::zenoh_text(&e),
    }
}

impl Hub {
    pub fn new(
        setup: &BridgeSetup,
        session: &zenoh::Session,
        keys: &Keys,
        events: Sender<BridgeEvent>,
        flags: Vec<Arc<GroupFlags>>,
        stop: Arc<AtomicBool>,
    ) -> Result<Self, BridgeError> {
        let queries = session
            .declare_queryable(keys.join_any())
            .wait()
            .map_err(start_err("join queryable"))?;
        let alive = session
            .liveliness()
            .declare_subscriber(keys.alive_any())
            .history(true)
            .wait()
            .map_err(start_err("liveliness subscriber"))?;
        let reports = session
            .declare_subscriber(keys.report("*"))
            .wait()
            .map_err(start_err("report subscriber"))?;
        let token = session
            .liveliness()
            .declare_token(keys.bridge_alive())
            .wait()
            .map_err(start_err("liveliness token"))?;
        Ok(Self {
            domain: setup.domain.clone(),
            run_id: setup.run_id.clone(),
            group_count: setup.group_count,
            robot_count: setup.robot_count,
            groups: setup.groups.clone(),
            keys: keys.clone(),
            queries,
            alive,
            reports,
            _token: token,
            events,
            flags,
            stop,
        })
    }

    pub fn run(self) {
        if let Err(reason) = self.serve() {
            let _ = self.events.send(BridgeEvent::Failed {
                group: usize::MAX,
                reason: reason.to_string(),
            });
        }
    }

    fn serve(&self) -> Result<(), RelayError> {
        let node = create_node(&self.domain, "fleet-bridge-hub").map_err(RelayError::open)?;
        let description = services::description_service(&node)
            .map_err(RelayError::open)?
            .subscriber_builder()
            .create()
            .map_err(RelayError::port("fleet/description", "subscribe"))?;
        let mut text: Option<String> = None;
        let mut waiting: Vec<(Query, JoinHello)> = Vec::new();
        let mut seats: Vec<Seat> = self.groups.iter().map(|_| Seat::default()).collect();
        while !self.stop.load(Ordering::Acquire) {
            if text.is_none() {
                text = read_description(&description)?;
            }
            while let Ok(Some(query)) = self.queries.try_recv() {
                if let Some(hello) = self.check_hello(&query, &seats) {
                    waiting.push((query, hello));
                }
            }
            if let Some(text) = &text {
                for (query, hello) in waiting.drain(..) {
                    self.welcome(query, hello, text, &mut seats);
                }
            }
            while let Ok(Some(sample)) = self.alive.try_recv() {
                self.liveliness(&sample, &mut seats);
            }
            for (seat, group) in seats.iter_mut().zip(&self.groups) {
                if !seat.live
                    && seat
                        .welcomed_at
                        .is_some_and(|t| t.elapsed() > WELCOME_LAPSES)
                {
                    tracing::warn!(
                        "the join welcomed for group {:?} never came up: its seat is free again",
                        group.name
                    );
                    *seat = Seat::default();
                }
            }
            while let Ok(Some(sample)) = self.reports.try_recv() {
                self.report(&sample);
            }
            std::thread::sleep(TICK);
        }
        Ok(())
    }

    fn refuse(&self, query: &Query, reason: String) {
        let _ = query.reply_err(reason.clone()).wait();
        let _ = self.events.send(BridgeEvent::Refused { reason });
    }

    /// Answers "not now" without counting a refusal: the hello of a group whose seat is
    /// taken is, as a rule, its own join asking again (every 250 ms) while the bridge still
    /// holds its old link.
    fn decline(&self, query: &Query, reason: String) {
        tracing::debug!("{reason}");
        let _ = query.reply_err(reason).wait();
    }

    fn group_names(&self) -> String {
        let names: Vec<&str> = self.groups.iter().map(|g| g.name.as_str()).collect();
        names.join(", ")
    }

    /// The hello of a query, if the join may have its group.
    fn check_hello(&self, query: &Query, seats: &[Seat]) -> Option<JoinHello> {
        let payload = query
            .payload()
            .map(|p| p.to_bytes().into_owned())
            .unwrap_or_default();
        let hello: JoinHello = match serde_json::from_slice(&payload) {
            Ok(h) => h,
            Err(e) => {
                self.refuse(query, format!("a join's hello is not readable: {e}"));
                return None;
            }
        };
        let fingerprint = format!("{LAYOUT_FINGERPRINT:#018x}");
        let Some(g) = self.groups.iter().position(|g| g.name == hello.group) else {
            self.refuse(
                query,
                format!(
                    "group {:?} is not a remote group of run {} (its remote groups: {})",
                    hello.group,
                    self.run_id,
                    self.group_names()
                ),
            );
            return None;
        };
        if hello.schema_version != SCHEMA_VERSION || hello.layout_fingerprint != fingerprint {
            self.refuse(
                query,
                format!(
                    "the join of group {:?} speaks wire schema {} (layout {}), the run {SCHEMA_VERSION} \
                     ({fingerprint}): run the same build of fleet on both hosts",
                    hello.group, hello.schema_version, hello.layout_fingerprint
                ),
            );
            return None;
        }
        let seat = &seats[g];
        if seat.live || seat.welcomed.is_some() {
            let from = seat.welcomed.as_ref().map_or("?", |h| h.host_name.as_str());
            self.decline(
                query,
                format!("group {:?} is already joined (from {from})", hello.group),
            );
            return None;
        }
        Some(hello)
    }

    fn welcome(&self, query: Query, hello: JoinHello, text: &str, seats: &mut [Seat]) {
        let Some(g) = self.groups.iter().position(|g| g.name == hello.group) else {
            return;
        };
        if seats[g].live || seats[g].welcomed.is_some() {
            self.decline(&query, format!("group {:?} is already joined", hello.group));
            return;
        }
        let group = &self.groups[g];
        let welcome = JoinWelcome {
            run_id: self.run_id.clone(),
            group_index: group.index,
            robots: group.robots.clone(),
            group_count: self.group_count,
            robot_count: self.robot_count,
            description: text.to_owned(),
        };
        let bytes = serde_json::to_vec(&welcome).expect("a welcome is JSON");
        match query.reply(self.keys.join(&group.name), bytes).wait() {
            Ok(()) => {
                seats[g].welcomed = Some(hello);
                seats[g].welcomed_at = Some(Instant::now());
            }
            Err(e) => tracing::warn!("the welcome of group {:?} was not sent: {e}", group.name),
        }
    }

    fn liveliness(&self, sample: &Sample, seats: &mut [Seat]) {
        let Some(name) = self.keys.group_of_alive(sample.key_expr().as_str()) else {
            return;
        };
        let Some(g) = self.groups.iter().position(|g| g.name == name) else {
            return;
        };
        let seat = &mut seats[g];
        match sample.kind() {
            SampleKind::Put => {
                if let Some(hello) = seat.welcomed.as_ref().filter(|_| !seat.live) {
                    seat.live = true;
                    self.flags[g].reset_commands.store(true, Ordering::Release);
                    let _ = self.events.send(BridgeEvent::Joined {
                        group: g,
                        join_id: hello.join_id.clone(),
                        host: hello.host_name.clone(),
                        program: hello.program.clone(),
                    });
                }
            }
            SampleKind::Delete => {
                let was = seat.live || seat.welcomed.is_some();
                *seat = Seat::default();
                if was {
                    let _ = self.events.send(BridgeEvent::Lost { group: g });
                }
            }
        }
    }

    fn report(&self, sample: &Sample) {
        let key = sample.key_expr().as_str();
        let Some(g) = self
            .groups
            .iter()
            .position(|g| self.keys.report(&g.name) == key)
        else {
            return;
        };
        match serde_json::from_slice::<Report>(&sample.payload().to_bytes()) {
            Ok(Report::Exited {
                epoch,
                status,
                log_tail,
                waiting,
            }) => {
                let _ = self.events.send(BridgeEvent::Exited {
                    group: g,
                    epoch,
                    status,
                    log_tail,
                    waiting,
                });
            }
            Ok(Report::OutOfOrder { count }) => {
                tracing::warn!(
                    "group {:?}: {count} state frames out of order",
                    self.groups[g].name
                )
            }
            Err(e) => tracing::warn!(
                "an unreadable report from group {:?}: {e}",
                self.groups[g].name
            ),
        }
    }
}

type DescriptionSubscriber = Subscriber<services::Ipc, [u8], DescriptionHeader>;

/// The description's text, once the sim has published it.
fn read_description(sub: &DescriptionSubscriber) -> Result<Option<String>, RelayError> {
    let Some(sample) = sub
        .receive()
        .map_err(RelayError::step("fleet/description", "receive"))?
    else {
        return Ok(None);
    };
    let header = sample.user_header();
    fleet_protocol::wire::check_wire(header.schema_version, header.layout_fingerprint)
        .map_err(RelayError::open)?;
    String::from_utf8(sample.payload().to_vec())
        .map(Some)
        .map_err(|_| RelayError::data("the fleet description is not UTF-8"))
}
