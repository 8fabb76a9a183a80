//! Realtime's deadline misses and sim overruns, located: each one's tick, time, group (a
//! miss) and how long it waited or took. The first and the last of each kind go into
//! `summary.json`; the first [`LISTED`] of each kind are written as they happen to
//! `<out>/sim-events.jsonl` (one JSON object a line, `sim_time_s` and `event` first, as
//! `events.jsonl`'s lines), which `fleet run`'s manager moves into the run's `events.jsonl`
//! while the run goes on; at the end a line per kind counts the ones not listed.
//!
//! Lockstep has neither kind, so a lockstep run writes no such file and its results stay
//! byte-identical run to run.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use fleet_protocol::event_kind::EventKind;
use fleet_protocol::results::{DeadlineMiss, SimOverrun};
use serde_json::{json, Value};

/// The file's name in the results folder.
pub const FILE: &str = "sim-events.jsonl";
/// Misses and overruns listed one by one, of each kind; the rest are counted.
pub const LISTED: u64 = 100;

/// The first, the last and the count of one kind.
#[derive(Debug, Default)]
struct Kind<T> {
    first: Option<T>,
    last: Option<T>,
    count: u64,
}

impl<T: Clone> Kind<T> {
    /// Notes one more; whether it is among the listed ones.
    fn note(&mut self, what: T) -> bool {
        self.count += 1;
        if self.first.is_none() {
            self.first = Some(what.clone());
        }
        self.last = Some(what);
        self.count <= LISTED
    }
}

/// The run's located misses and overruns.
pub struct Late {
    /// Where the lines go (none: the sim writes no results); the file is made at the first.
    path: Option<PathBuf>,
    file: Option<File>,
    misses: Kind<DeadlineMiss>,
    overruns: Kind<SimOverrun>,
}

impl Late {
    /// Into `dir` (none: kept for the summary only). A file there from an earlier run goes
    /// first, so that whatever the folder holds is this run's.
    pub fn new(dir: Option<&Path>) -> Result<Self> {
        let path = dir.map(|d| d.join(FILE));
        if let Some(p) = &path {
            match std::fs::remove_file(p) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(e).with_context(|| format!("cannot remove {}", p.display())),
            }
        }
        Ok(Self {
            path,
            file: None,
            misses: Kind::default(),
            overruns: Kind::default(),
        })
    }

    /// A deadline miss; an error if its line cannot be written.
    pub fn missed(&mut self, miss: DeadlineMiss) -> Result<()> {
        let (at, line) = (miss.at_s, without_time(serde_json::to_value(&miss)));
        if self.misses.note(miss) {
            self.write(at, EventKind::DeadlineMiss, line)?;
        }
        Ok(())
    }

    /// A sim overrun; an error if its line cannot be written.
    pub fn overran(&mut self, overrun: SimOverrun) -> Result<()> {
        let (at, line) = (overrun.at_s, without_time(serde_json::to_value(&overrun)));
        if self.overruns.note(overrun) {
            self.write(at, EventKind::SimOverrun, line)?;
        }
        Ok(())
    }

    /// The first and last miss, for the summary.
    pub fn misses(&self) -> (Option<DeadlineMiss>, Option<DeadlineMiss>) {
        (self.misses.first.clone(), self.misses.last.clone())
    }

    /// The first and last overrun, for the summary.
    pub fn overruns(&self) -> (Option<SimOverrun>, Option<SimOverrun>) {
        (self.overruns.first.clone(), self.overruns.last.clone())
    }

    /// The run is over at `sim_time`: a line per kind with more than were listed, counting
    /// the rest.
    pub fn finish(&mut self, sim_time: f64) -> Result<()> {
        let rest = [
            (EventKind::DeadlineMissesNotListed, self.misses.count),
            (EventKind::SimOverrunsNotListed, self.overruns.count),
        ];
        for (event, count) in rest {
            if count > LISTED {
                let fields = json!({ "count": count - LISTED, "listed": LISTED, "total": count });
                self.write(sim_time, event, fields)?;
            }
        }
        Ok(())
    }

    /// One line, in one write (the manager reads the file while the sim writes it).
    fn write(&mut self, sim_time: f64, event: EventKind, fields: Value) -> Result<()> {
        let Some(path) = &self.path else {
            return Ok(());
        };
        let mut line = json!({ "sim_time_s": sim_time, "event": event.as_str() });
        if let (Some(obj), Value::Object(extra)) = (line.as_object_mut(), fields) {
            obj.extend(extra);
        }
        let text = format!("{line}\n");
        let file = match &mut self.file {
            Some(f) => f,
            None => self
                .file
                .insert(fleet_protocol::results_file::create_result_file(path)?),
        };
        file.write_all(text.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))
    }
}

/// A record's fields, less its time (the line's `sim_time_s`).
fn without_time(record: serde_json::Result<Value>) -> Value {
    let mut v = record.unwrap_or(Value::Null);
    if let Some(obj) = v.as_object_mut() {
        obj.remove("at_s");
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn miss(tick: u64) -> DeadlineMiss {
        DeadlineMiss {
            tick,
            at_s: tick as f64 * 0.02,
            group: "fleet".into(),
            epoch: 1,
            taking_over: false,
            swapping_to: None,
            waited_us: 19_000.0,
        }
    }

    #[test]
    fn the_first_hundred_are_listed_the_rest_counted_first_and_last_kept() {
        let dir = std::env::temp_dir().join(format!("fleet-late-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(FILE), "a stale line\n").unwrap();
        let mut late = Late::new(Some(&dir)).unwrap();
        assert!(!dir.join(FILE).exists(), "an earlier run's file is gone");
        for tick in 1..=130 {
            late.missed(miss(tick)).unwrap();
        }
        late.overran(SimOverrun {
            tick: 7,
            at_s: 0.14,
            tick_us: 25_000.0,
            late_us: 5_000.0,
        })
        .unwrap();
        late.finish(2.62).unwrap();
        let text = std::fs::read_to_string(dir.join(FILE)).unwrap();
        let lines: Vec<Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        let kinds = |k: &str| lines.iter().filter(|l| l["event"] == k).count();
        assert_eq!(kinds("deadline-miss"), 100);
        assert_eq!(kinds("sim-overrun"), 1);
        let rest = lines
            .iter()
            .find(|l| l["event"] == "deadline-misses-not-listed")
            .unwrap();
        assert_eq!(
            (rest["count"].as_u64(), rest["total"].as_u64()),
            (Some(30), Some(130))
        );
        assert_eq!(lines[0]["tick"], 1);
        assert_eq!(lines[0]["sim_time_s"], 0.02);
        assert_eq!(lines[0]["group"], "fleet");
        assert!(lines[0].get("at_s").is_none(), "the time is the line's");
        assert_eq!(kinds("sim-overruns-not-listed"), 0);
        let (first, last) = late.misses();
        assert_eq!((first.unwrap().tick, last.unwrap().tick), (1, 130));
        assert_eq!(late.overruns().1.unwrap().tick, 7);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn without_a_folder_nothing_is_written_and_the_ends_are_kept() {
        let mut late = Late::new(None).unwrap();
        late.missed(miss(3)).unwrap();
        late.finish(1.0).unwrap();
        assert_eq!(late.misses().0.unwrap().tick, 3);
        assert!(late.overruns().0.is_none());
    }
}
