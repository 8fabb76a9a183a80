//! The host's run registry: one small JSON file per live run (id, domain, pid, scenario, the
//! children's pids), so later commands can find live runs and a new run can clean what a
//! killed one left behind (each run has its own iceoryx2 prefix, which iceoryx2's own
//! dead-node cleanup in another domain cannot see).

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use crate::cleanup::{clean_domain, Cleaned};

/// A child process of a run: name, pid, and its start time (to tell a reused pid apart).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChildRecord {
    pub name: String,
    pub pid: u32,
    pub start_time: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub id: String,
    pub domain: String,
    pub pid: u32,
    pub start_time: u64,
    pub scenario: String,
    pub robots: usize,
    pub mode: String,
    pub out_dir: String,
    pub started_unix: u64,
    pub active_epoch: u32,
    pub children: Vec<ChildRecord>,
}

/// The registry folder: `$FLEET_REGISTRY`, else /tmp/fleet-registry.
pub fn registry_dir() -> PathBuf {
    std::env::var_os("FLEET_REGISTRY")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/tmp/fleet-registry"))
}

/// A run's entry; removed from the registry when dropped.
pub struct Registration {
    path: PathBuf,
}

impl Registration {
    pub fn update(&self, record: &RunRecord) -> Result<()> {
        write_atomically(&self.path, record)
    }
}

impl Drop for Registration {
    fn drop(&mut self) {
        let _ = fs::remove_file(&self.path);
    }
}

pub fn register(record: &RunRecord) -> Result<Registration> {
    let dir = registry_dir();
    fs::create_dir_all(&dir)
        .with_context(|| format!("cannot create the run registry {}", dir.display()))?;
    let path = dir.join(format!("{}.json", record.id));
    write_atomically(&path, record)?;
    Ok(Registration { path })
}

fn write_atomically(path: &Path, record: &RunRecord) -> Result<()> {
    let tmp = path.with_extension("json.tmp");
    fs::write(&tmp, serde_json::to_vec_pretty(record)?)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}

/// Every record in the registry, alive or not.
pub fn all_records() -> Vec<(PathBuf, RunRecord)> {
    let Ok(entries) = fs::read_dir(registry_dir()) else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
        .filter_map(|e| {
            let text = fs::read_to_string(e.path()).ok()?;
            Some((e.path(), serde_json::from_str(&text).ok()?))
        })
        .collect()
}

/// The runs whose manager is still alive.
pub fn live_runs() -> Vec<RunRecord> {
    all_records()
        .into_iter()
        .map(|(_, r)| r)
        .filter(|r| is_alive(r.pid, r.start_time))
        .collect()
}

/// Cleans up after every registered run whose manager died: kills its children if any are
/// still there, removes its domain's files, and drops its entry.
pub fn reap_dead_runs() -> Vec<(RunRecord, Cleaned)> {
    let mut reaped = Vec::new();
    for (path, record) in all_records() {
        if is_alive(record.pid, record.start_time) {
            continue;
        }
        for child in &record.children {
            if is_alive(child.pid, child.start_time) {
                // SAFETY: kill takes plain integers.
                unsafe { libc::kill(child.pid as i32, libc::SIGKILL) };
                wait_gone(child.pid, child.start_time);
            }
        }
        let cleaned = clean_domain(&record.domain);
        let _ = fs::remove_file(&path);
        reaped.push((record, cleaned));
    }
    reaped
}

fn wait_gone(pid: u32, start_time: u64) {
    for _ in 0..200 {
        if !is_alive(pid, start_time) {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// Start time of a process (clock ticks since boot, /proc/PID/stat field 22).
pub fn process_start_time(pid: u32) -> Option<u64> {
    let stat = fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may contain spaces.
    let after = &stat[stat.rfind(')')? + 2..];
    after.split_whitespace().nth(19)?.parse().ok()
}

/// True while the process `pid` that started at `start_time` is alive (not a zombie, and not
/// another process that reused the pid).
pub fn is_alive(pid: u32, start_time: u64) -> bool {
    let Ok(stat) = fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return false;
    };
    let Some(close) = stat.rfind(')') else {
        return false;
    };
    let mut fields = stat[close + 2..].split_whitespace();
    let state = fields.next().unwrap_or("X");
    if state == "Z" || state == "X" {
        return false;
    }
    process_start_time(pid) == Some(start_time)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_is_alive_and_a_wrong_start_time_is_not() {
        let pid = std::process::id();
        let start = process_start_time(pid).expect("own start time");
        assert!(is_alive(pid, start));
        assert!(!is_alive(pid, start + 1));
        assert!(!is_alive(u32::MAX - 1, 0));
    }
}
