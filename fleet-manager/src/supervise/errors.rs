//! Why a step of supervision could not be taken, typed where it crosses a function: each
//! reads as the message it always was (events.jsonl's `why`, a `fleet swap` answer, the
//! run's failure), and says which step failed.

use std::path::PathBuf;

use fleet_protocol::reference::ReferenceError;
use fleet_protocol::scenario::read::ReadError;
use fleet_protocol::ScenarioError;
use fleet_remote::bridge::BridgeError;
use thiserror::Error;

/// An epoch's own frozen scenario cannot be made (epoch_scenario.rs): a swap's settings are
/// bad (the request's fault), or the file cannot be written.
#[derive(Debug, Error)]
pub enum EpochScenarioError {
    #[error("--set {set}: {why}")]
    Setting { set: String, why: String },
    #[error("the swap's [controller] table: {0}")]
    Table(#[from] toml::de::Error),
    #[error("the swap's settings hold no [controller] table")]
    NoTable,
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    #[error("{0}")]
    References(#[from] ReferenceError),
    #[error("{0}")]
    Serialize(#[from] toml::ser::Error),
    #[error("cannot write {}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// A controller epoch could not be started (a standby or a restart).
#[derive(Debug, Error)]
#[error("cannot start {program}: {reason}")]
pub struct StartError {
    /// The program, as the user wrote it.
    pub program: String,
    /// Why, with its causes (`{:#}` of the launch's error).
    pub reason: String,
}

/// An order could not be carried to a remote group's join.
#[derive(Debug, Error)]
pub enum OrderError {
    #[error("group {0} is not remote")]
    NotRemote(usize),
    #[error("the run has no bridge")]
    NoBridge,
    /// The epoch's frozen scenario, which the order carries, cannot be read.
    #[error("{0}")]
    Scenario(#[from] ReadError),
    #[error("{0}")]
    Bridge(#[from] BridgeError),
}

/// A swap could not be brought in: its settings, its start, or its order to a join.
#[derive(Debug, Error)]
pub enum SwapError {
    #[error(transparent)]
    Settings(#[from] EpochScenarioError),
    #[error(transparent)]
    Start(#[from] StartError),
    #[error("cannot order the standby from the join: {0}")]
    Order(#[from] OrderError),
}
