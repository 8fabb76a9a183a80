//! Opening the join's Zenoh session: one link attempt at a time (Zenoh's own retries off),
//! tried again while nobody listens yet, and given up at once when the run's authentication
//! refused it. Zenoh's own retries each met the run's authentication again, so one join with a
//! wrong secret was counted as refused once per retry (`joins_refused`); now one join is one
//! attempt, one refusal.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Once;
use std::time::{Duration, Instant};

use zenoh::Wait;

use super::{JoinError, JoinSetup};
use crate::zconfig;

/// What Zenoh's opening side logs when the run closes the link in answer to its OpenSyn (the
/// message that carries the credentials): the run refused this join.
pub const CLOSED_AT_OPEN: &str = "in response to an OpenSyn";

/// The first pause between two attempts, doubled up to [`MAX_PAUSE`] (Zenoh's own rhythm).
const FIRST_PAUSE: Duration = Duration::from_millis(250);
const MAX_PAUSE: Duration = Duration::from_secs(2);

/// Links this process's Zenoh closed at the open because the other side refused them.
static CLOSED: AtomicU64 = AtomicU64::new(0);

fn watch_closes() {
    static WATCH: Once = Once::new();
    WATCH.call_once(|| {
        fleet_protocol::process::log_watch::on_event(|_target, message| {
            if message.contains(CLOSED_AT_OPEN) {
                CLOSED.fetch_add(1, Ordering::SeqCst);
            }
        });
    });
}

/// The join's session, within `setup.timeout`.
pub fn session(setup: &JoinSetup) -> Result<zenoh::Session, JoinError> {
    watch_closes();
    let config = zconfig::join_config(
        setup.zenoh_config.as_deref(),
        &setup.connect,
        setup.secret.hex(),
        0, // one attempt per open
    )?;
    let until = Instant::now() + setup.timeout;
    let mut pause = FIRST_PAUSE;
    loop {
        let closed = CLOSED.load(Ordering::SeqCst);
        let error = match zenoh::open(config.clone()).wait() {
            Ok(session) => return Ok(session),
            Err(e) => crate::errors::zenoh_text(&e),
        };
        let refused = CLOSED.load(Ordering::SeqCst) != closed;
        let left = until.saturating_duration_since(Instant::now());
        if refused || left.is_zero() || fleet_protocol::shutdown::requested().is_some() {
            return Err(JoinError::Open {
                connect: setup.connect.clone(),
                reason: if refused {
                    format!("the run closed the link at its authentication: {error}")
                } else {
                    error
                },
            });
        }
        std::thread::sleep(pause.min(left));
        pause = (pause * 2).min(MAX_PAUSE);
    }
}
