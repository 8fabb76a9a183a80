//! The error that makes a controller process exit 2: the user's input, not the run, is wrong.

use std::fmt::Display;

/// An error that is the user's input's fault (a setting, a goal it cannot reach): the
/// process exits 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// `error` as a [`BadInput`], for `make` to return.
pub fn bad_input(error: impl Display) -> anyhow::Error {
    anyhow::Error::new(BadInput(error.to_string()))
}
