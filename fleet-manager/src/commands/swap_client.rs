//! `fleet swap`'s talk with a run's manager over `fleet/swap`: a client slot (waited for a
//! short while when other `fleet swap`s hold every one), the request, and the wait for the
//! answer, which ends at once on Ctrl-C or when the run is gone.

use std::time::{Duration, Instant};

use anyhow::{anyhow, Context, Result};
use fleet_protocol::node::create_node;
use fleet_protocol::services::{self, Ipc, ServiceError, SwapEnd, SwapService};
use fleet_protocol::shutdown;
use fleet_protocol::wire::{SwapReply, SwapRequest};
use iceoryx2::port::client::Client;
use iceoryx2::service::builder::request_response::RequestResponseOpenError;
use iceoryx2::service::port_factory::client::ClientCreateError;

use crate::registry::RunRecord;

/// How long `fleet swap` waits for a free client slot (or for a run that is starting to serve
/// swaps) before it gives up: other swaps hold a slot only until the manager answers them.
pub const SLOT_WAIT: Duration = Duration::from_secs(5);
/// How often a wait looks at the run, the signal flag and the service.
const POLL: Duration = Duration::from_millis(10);
/// How often a wait checks that the run's manager is alive.
const ALIVE_EVERY: Duration = Duration::from_millis(200);

/// How the talk ended, when it did not fail.
pub enum Outcome {
    /// The manager's answer (boxed: a reply carries its message text).
    Answered(Box<SwapReply>),
    /// A signal stopped `fleet swap` (the run may still carry out the swap).
    Interrupted(i32),
}

/// Why one try for a client slot failed.
enum SlotTry {
    /// Every slot is held (or the service has all the nodes it admits): try again.
    Busy,
    /// The run has no `fleet/swap` service (gone, or not serving yet): try again while it lives.
    NoService,
    /// Anything else: give up.
    Failed(anyhow::Error),
}

/// Sends `request` to the manager of `run` and waits up to `timeout` for its answer.
pub fn ask(run: &RunRecord, request: SwapRequest, timeout: Duration) -> Result<Outcome> {
    let node = create_node(&run.domain, &format!("fleet-swap-{}", std::process::id()))?;
    let mut alive = AliveCheck::new(run);
    let until = Instant::now() + SLOT_WAIT;
    let (_service, client) = loop {
        if let Some(signal) = shutdown::requested() {
            return Ok(Outcome::Interrupted(signal));
        }
        alive.check()?;
        let why = match open_client(&node) {
            Ok(opened) => break opened,
            Err(SlotTry::Failed(e)) => return Err(e),
            Err(why) => why,
        };
        if Instant::now() >= until {
            return Err(match why {
                SlotTry::NoService => anyhow!(
                    "run {} does not answer swaps: it has no {} service (waited {SLOT_WAIT:?})",
                    run.id,
                    services::SWAP_SERVICE
                ),
                _ => anyhow!(
                    "busy: other fleet swaps are talking to run {} (all {} slots taken for \
                     {SLOT_WAIT:?}): try again",
                    run.id,
                    services::MAX_SWAP_CLIENTS
                ),
            });
        }
        std::thread::sleep(POLL);
    };
    let pending = client
        .send_copy(request)
        .with_context(|| format!("cannot send the swap request to run {}", run.id))?;
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(reply) = pending
            .receive()
            .context("waiting for the manager's answer")?
        {
            return Ok(Outcome::Answered(Box::new(*reply)));
        }
        if let Some(signal) = shutdown::requested() {
            return Ok(Outcome::Interrupted(signal));
        }
        alive.check()?;
        if Instant::now() > deadline {
            return Err(anyhow!("no answer from run {} within {timeout:?}", run.id));
        }
        std::thread::sleep(POLL);
    }
}

type SwapClient = Client<Ipc, SwapRequest, (), SwapReply, ()>;

fn open_client(node: &iceoryx2::node::Node<Ipc>) -> Result<(SwapService, SwapClient), SlotTry> {
    let service =
        services::swap_service(node, SwapEnd::Client).map_err(|e| match open_error(&e) {
            Some(RequestResponseOpenError::ExceedsMaxNumberOfNodes) => SlotTry::Busy,
            Some(RequestResponseOpenError::DoesNotExist) => SlotTry::NoService,
            _ => SlotTry::Failed(e.into()),
        })?;
    match service.client_builder().create() {
        Ok(client) => Ok((service, client)),
        Err(ClientCreateError::ExceedsMaxSupportedClients) => Err(SlotTry::Busy),
        Err(e) => Err(SlotTry::Failed(
            anyhow::Error::new(e)
                .context(format!("{}: cannot create client", services::SWAP_SERVICE)),
        )),
    }
}

fn open_error(e: &ServiceError) -> Option<&RequestResponseOpenError> {
    let ServiceError::Open { source, .. } = e;
    source.downcast_ref()
}

/// Whether the run's manager still lives, looked at now and then (a run killed while
/// `fleet swap` waits ends the wait at once).
struct AliveCheck<'a> {
    run: &'a RunRecord,
    next: Instant,
}

impl<'a> AliveCheck<'a> {
    fn new(run: &'a RunRecord) -> Self {
        Self {
            run,
            next: Instant::now(),
        }
    }

    fn check(&mut self) -> Result<()> {
        if Instant::now() < self.next {
            return Ok(());
        }
        self.next = Instant::now() + ALIVE_EVERY;
        if self.run.manager_alive() {
            return Ok(());
        }
        Err(anyhow!(
            "run {} is gone: its manager (pid {}) ended before it answered the swap",
            self.run.id,
            self.run.pid
        ))
    }
}
