//! The sim's located events (realtime's deadline misses and sim overruns, `sim/src/late.rs`)
//! into the run's `events.jsonl`: the sim writes them to `<out>/sim-events.jsonl` as they
//! happen, and the manager, which owns `events.jsonl`, reads what is new at every poll and
//! logs each line there with its own wall time, among its own events. So the timeline has one
//! writer and is in the order the manager learned things (within a poll, 20 ms), and a
//! swap's miss sits beside the swap. Once the sim has ended and its last lines are in, the
//! file goes.

use fleet_protocol::event_kind::EventKind;
use std::io::{Read, Seek, SeekFrom};
use std::path::PathBuf;

use fleet_protocol::scenario::read::open_regular;
use serde_json::Value;

use super::events::EventLog;

/// Bytes taken from the file at one poll at most (the rest at the next).
const MAX_READ_PER_POLL: u64 = 1 << 20;
/// The longest line kept waiting for its end.
const MAX_LINE_BYTES: usize = 1 << 20;

pub struct SimEvents {
    path: PathBuf,
    /// Bytes of the file taken so far.
    offset: u64,
    /// The start of a line the sim has not finished writing.
    partial: Vec<u8>,
}

impl SimEvents {
    pub fn new(out_dir: &std::path::Path) -> Self {
        Self {
            path: out_dir.join("sim-events.jsonl"),
            offset: 0,
            partial: Vec::new(),
        }
    }

    /// Logs every line the sim finished since the last call.
    pub fn take(&mut self, log: &mut EventLog) {
        // A regular file only (never blocking): none yet is no miss, no overrun.
        let Ok(mut file) = open_regular(&self.path) else {
            return;
        };
        let mut new = Vec::new();
        if file.seek(SeekFrom::Start(self.offset)).is_err()
            || file.take(MAX_READ_PER_POLL).read_to_end(&mut new).is_err()
        {
            return;
        }
        self.offset += new.len() as u64;
        self.partial.extend_from_slice(&new);
        if self.partial.len() > MAX_LINE_BYTES && !self.partial.contains(&b'\n') {
            // Not a line the sim writes (each is a few hundred bytes): dropped, not kept.
            self.partial.clear();
            log.log(
                0.0,
                EventKind::SimEvent,
                serde_json::json!({"dropped": "a line over 1 MiB"}),
            );
            return;
        }
        let Some(end) = self.partial.iter().rposition(|&b| b == b'\n') else {
            return;
        };
        let lines: Vec<u8> = self.partial.drain(..=end).collect();
        for line in lines.split(|&b| b == b'\n').filter(|l| !l.is_empty()) {
            log_line(log, line);
        }
    }

    /// The sim has ended: its last lines, then the file, whose lines are all in the timeline
    /// now (kept if the timeline could not be written).
    pub fn finish(mut self, log: &mut EventLog) {
        self.take(log);
        if log.failure().is_none() {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// One of the sim's lines: `{"sim_time_s", "event", …fields}`; one that does not read so is
/// logged as it is, named.
fn log_line(log: &mut EventLog, line: &[u8]) {
    match serde_json::from_slice::<Value>(line) {
        Ok(Value::Object(mut fields)) => {
            let sim_time = fields
                .remove("sim_time_s")
                .and_then(|t| t.as_f64())
                .unwrap_or(0.0);
            // The sim writes only kinds of [`EventKind`]; another word is kept, as `word`.
            let event = match fields.remove("event") {
                Some(Value::String(word)) => EventKind::parse(&word).unwrap_or_else(|| {
                    fields.insert("word".into(), word.into());
                    EventKind::SimEvent
                }),
                _ => EventKind::SimEvent,
            };
            log.log(sim_time, event, Value::Object(fields));
        }
        _ => log.log(
            0.0,
            EventKind::SimEventUnreadable,
            serde_json::json!({ "line": String::from_utf8_lossy(line) }),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_taken_once_a_half_written_one_when_it_ends() {
        let dir = std::env::temp_dir().join(format!("fleet-sim-events-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let events = dir.join("events.jsonl");
        let mut log = EventLog::create(&events).unwrap();
        let mut sim = SimEvents::new(&dir);
        sim.take(&mut log); // no file yet
        let first = r#"{"sim_time_s":1.5,"event":"deadline-miss","tick":75,"group":"a"}"#;
        std::fs::write(&sim.path, format!("{first}\n{{\"sim_time_s\":2")).unwrap();
        sim.take(&mut log);
        sim.take(&mut log); // nothing new
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(&sim.path)
            .unwrap();
        std::io::Write::write_all(&mut f, b",\"event\":\"sim-overrun\",\"tick\":100}\n").unwrap();
        let path = sim.path.clone();
        sim.finish(&mut log);
        assert!(!path.exists(), "its lines are in the timeline");
        let lines: Vec<Value> = std::fs::read_to_string(&events)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert_eq!(lines[0]["event"], "deadline-miss");
        assert_eq!(lines[0]["sim_time_s"], 1.5);
        assert_eq!(lines[0]["group"], "a");
        assert!(lines[0]["wall_s"].is_number());
        assert_eq!(lines[1]["event"], "sim-overrun");
        assert_eq!(lines[1]["tick"], 100);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
