//! Why a relay between a run's shared memory and its Zenoh link stopped, as one type: where
//! (a service, a port or a Zenoh key), what it was doing, and the cause as a user reads it (no
//! build paths: [`crate::errors::zenoh_text`]). The relays report it as the group's failure
//! (`BridgeEvent::Failed`, the join's failure text), so its text is what a user sees.

use std::fmt::Display;

use crate::errors::zenoh_text;

#[derive(Debug, thiserror::Error)]
pub enum RelayError {
    /// The iceoryx2 node, or a service on it, could not be opened.
    #[error("{0}")]
    Open(String),
    /// A port at `at` could not be made: `cannot {what}` (subscribe, publish, listen, notify).
    #[error("{at}: cannot {what}: {cause}")]
    Port {
        at: String,
        what: &'static str,
        cause: String,
    },
    /// A step of the relay failed at `at` (receive, loan, send, put, wait, notify).
    #[error("{at}: {step} failed: {cause}")]
    Step {
        at: String,
        step: &'static str,
        cause: String,
    },
    /// What arrived cannot be relayed (another wire, the wrong size, not UTF-8).
    #[error("{0}")]
    Data(String),
    /// The relay could not start (its Zenoh subscriber was refused when it was made).
    #[error("{0}")]
    NotStarted(String),
}

impl RelayError {
    /// For `map_err`: a node (its whole chain) or a service that could not be opened.
    pub fn open(e: impl Display) -> Self {
        Self::Open(zenoh_text(&format!("{e:#}")))
    }

    /// For `map_err`: the port `what` at `at` could not be made.
    pub fn port<E: Display>(at: impl Into<String>, what: &'static str) -> impl FnOnce(E) -> Self {
        let at = at.into();
        move |e| Self::Port {
            at,
            what,
            cause: zenoh_text(&e),
        }
    }

    /// For `map_err`: `step` failed at `at`.
    pub fn step<E: Display>(at: impl Into<String>, step: &'static str) -> impl FnOnce(E) -> Self {
        let at = at.into();
        move |e| Self::Step {
            at,
            step,
            cause: zenoh_text(&e),
        }
    }

    /// For `map_err`: what arrived is wrong.
    pub fn data(e: impl Display) -> Self {
        Self::Data(zenoh_text(&e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The texts a user reads in a group's failure: where, what, why, without build paths.
    #[test]
    fn each_kind_names_where_what_and_why() {
        let cause = "no memory at /root/.cargo/registry/src/i/iceoryx2-0.10.0/src/a.rs:12.";
        assert_eq!(
            RelayError::port("fleet/state", "subscribe")(cause).to_string(),
            "fleet/state: cannot subscribe: no memory"
        );
        assert_eq!(
            RelayError::step("fleet/run/k", "put")(cause).to_string(),
            "fleet/run/k: put failed: no memory"
        );
        assert_eq!(RelayError::open(cause).to_string(), "no memory");
        assert_eq!(
            RelayError::data("a state of 3 robots in a fleet of 4").to_string(),
            "a state of 3 robots in a fleet of 4"
        );
    }
}
