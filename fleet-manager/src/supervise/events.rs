//! `events.jsonl`: the run's timeline of supervision events, one JSON object a line.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use serde_json::{json, Value};

pub struct EventLog {
    out: BufWriter<File>,
    path: PathBuf,
    started: Instant,
    /// The first write that failed (a full disk): the run goes on, and then fails saying so.
    failed: Option<String>,
}

impl EventLog {
    pub fn create(path: &Path) -> Result<Self> {
        let file = fleet_protocol::results_file::create_result_file(path)?;
        Ok(Self {
            out: BufWriter::new(file),
            path: path.to_owned(),
            started: Instant::now(),
            failed: None,
        })
    }

    /// Why the timeline is incomplete, if a write failed.
    pub fn failure(&self) -> Option<String> {
        self.failed.clone()
    }

    /// Appends `{"wall_s", "sim_time_s", "event", …fields}` and flushes (the file is read while
    /// the run goes on, and must survive a crash of the manager).
    pub fn log(&mut self, sim_time: f64, event: &str, fields: Value) {
        let mut line = json!({
            "wall_s": (self.started.elapsed().as_secs_f64() * 1e3).round() / 1e3,
            "sim_time_s": (sim_time * 1e3).round() / 1e3,
            "event": event,
        });
        if let (Some(obj), Value::Object(extra)) = (line.as_object_mut(), fields) {
            obj.extend(extra);
        }
        let written = writeln!(self.out, "{line}").and_then(|()| self.out.flush());
        if let (Err(e), None) = (written, &self.failed) {
            let why = format!("cannot write {}: {e}", self.path.display());
            tracing::error!("{why}");
            self.failed = Some(why);
        }
    }
}
