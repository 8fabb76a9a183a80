//! What a run's folder says of the run: finished (its summary, ended by its tasks or its
//! duration), failed (and why, from the folder alone, so that a study collected elsewhere says
//! the same), or not there.

use std::path::Path;

use fleet_protocol::results::{EndReason, Summary};
use fleet_protocol::scenario::limits::MAX_SUMMARY_BYTES;
use fleet_protocol::scenario::read::read_bounded;

/// A run's state, read from its folder.
#[derive(Debug, Clone, PartialEq)]
pub enum RunState {
    /// It ran to its end (every task done, or its duration out).
    Finished(Box<Summary>),
    /// It ran, or began to, and did not finish: why.
    Failed(String),
    /// No folder: it has not run.
    Missing,
}

impl RunState {
    /// The word of `study.csv`'s `status` column.
    pub fn status(&self) -> &'static str {
        match self {
            Self::Finished(_) => "finished",
            Self::Failed(_) => "failed",
            Self::Missing => "missing",
        }
    }

    pub fn summary(&self) -> Option<&Summary> {
        match self {
            Self::Finished(s) => Some(s),
            _ => None,
        }
    }
}

/// Reads `dir`'s `summary.json`.
pub fn read(dir: &Path) -> RunState {
    if !dir.is_dir() {
        return RunState::Missing;
    }
    let text = match read_bounded(&dir.join("summary.json"), MAX_SUMMARY_BYTES, "a summary") {
        Ok(text) => text,
        Err(fleet_protocol::scenario::read::ReadError::Io { error, .. })
            if error.kind() == std::io::ErrorKind::NotFound =>
        {
            return RunState::Failed("no summary.json: the run did not finish".into());
        }
        // The reason without the path: a study collected in another folder says the same.
        Err(fleet_protocol::scenario::read::ReadError::Io { error, .. }) => {
            return RunState::Failed(format!("summary.json cannot be read: {error}"));
        }
        Err(_) => {
            return RunState::Failed("summary.json is not a regular file of a run's size".into())
        }
    };
    match Summary::from_json(&text) {
        Ok(s) if matches!(s.ended_by, EndReason::AllDone | EndReason::Duration) => {
            RunState::Finished(Box::new(s))
        }
        Ok(s) => RunState::Failed(format!("ended by {}", s.ended_by)),
        Err(e) => RunState::Failed(format!("summary.json is not a run summary: {e}")),
    }
}
