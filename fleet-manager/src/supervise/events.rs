//! `events.jsonl`: the run's timeline of supervision events, one JSON object a line.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use fleet_protocol::event_kind::EventKind;
use serde_json::{json, Value};

/// The longest text an event holds, in bytes; a longer one is cut, saying by how much (a
/// message quoting a controller's output can never make the timeline huge).
pub const MAX_EVENT_TEXT_BYTES: usize = 8 << 10;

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
    pub fn log(&mut self, sim_time: f64, event: EventKind, fields: Value) {
        let mut line = json!({
            "wall_s": (self.started.elapsed().as_secs_f64() * 1e3).round() / 1e3,
            "sim_time_s": (sim_time * 1e3).round() / 1e3,
            "event": event.as_str(),
        });
        if let (Some(obj), Value::Object(extra)) = (line.as_object_mut(), fields) {
            obj.extend(extra);
        }
        cap_texts(&mut line);
        let written = writeln!(self.out, "{line}").and_then(|()| self.out.flush());
        if let (Err(e), None) = (written, &self.failed) {
            let why = format!("cannot write {}: {e}", self.path.display());
            tracing::error!("{why}");
            self.failed = Some(why);
        }
    }
}

/// Cuts every string in `value` to [`MAX_EVENT_TEXT_BYTES`] (at a character boundary).
fn cap_texts(value: &mut Value) {
    match value {
        Value::String(text) if text.len() > MAX_EVENT_TEXT_BYTES => {
            let mut at = MAX_EVENT_TEXT_BYTES;
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            let cut = text.len() - at;
            text.truncate(at);
            text.push_str(&format!(" [… {cut} more bytes]"));
        }
        Value::Array(items) => items.iter_mut().for_each(cap_texts),
        Value::Object(fields) => fields.values_mut().for_each(cap_texts),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_events_texts_are_capped_at_any_depth() {
        let huge = "é".repeat(MAX_EVENT_TEXT_BYTES);
        let mut v = json!({ "why": huge, "nested": [{ "log": huge }], "short": "ok", "n": 3 });
        cap_texts(&mut v);
        for text in [&v["why"], &v["nested"][0]["log"]] {
            let text = text.as_str().unwrap();
            assert!(text.len() < MAX_EVENT_TEXT_BYTES + 40, "{}", text.len());
            assert!(text.ends_with(&format!(
                "[… {} more bytes]",
                huge.len() - MAX_EVENT_TEXT_BYTES
            )));
        }
        assert_eq!(
            (v["short"].as_str(), v["n"].as_u64()),
            (Some("ok"), Some(3))
        );
    }
}
