//! The host's run registry: one small JSON file per live run (id, domain, pid, scenario, the
//! children's pids), so later commands can find live runs and a new run can clean what a
//! killed one left behind (each run has its own iceoryx2 prefix, which iceoryx2's own
//! dead-node cleanup in another domain cannot see).
//!
//! A record makes `fleet run` and `fleet clean` signal processes and remove files, so it is
//! trusted only as far as it can be checked: the folder must be the user's own and writable by
//! nobody else (else every command refuses it), records not owned by the user are ignored, and
//! before a pid is signalled or a domain swept, the process and the domain are checked against
//! what the record claims (see [`reap_dead_runs`]).

use std::fs;
use std::io::Read;
use std::os::unix::fs::{DirBuilderExt, MetadataExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use fleet_protocol::domain::validate_domain;
use fleet_protocol::registry::{current_uid, registry_dir, REGISTRY_ENV};
use serde::{Deserialize, Serialize};

use crate::cleanup::{clean_domain, domain_in_use, Cleaned};
use crate::commands::BadInput;
use crate::escape::escaped;
use crate::process_info::{executable, names_domain, signal_if};
pub use crate::process_info::{is_alive, process_start_time};

/// A record larger than this is not one of ours.
const MAX_RECORD_BYTES: u64 = 1 << 20;

/// A child process of a run: name, pid, its start time (to tell a reused pid apart) and its
/// executable (to tell another program apart).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChildRecord {
    pub name: String,
    pub pid: u32,
    pub start_time: u64,
    #[serde(default)]
    pub exe: Option<String>,
}

impl ChildRecord {
    /// The record of the live process `pid`, read from `/proc` now.
    pub fn of(name: &str, pid: u32) -> Self {
        Self {
            name: name.to_owned(),
            pid,
            start_time: process_start_time(pid).unwrap_or(0),
            exe: executable(pid),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub id: String,
    pub domain: String,
    pub pid: u32,
    pub start_time: u64,
    /// The manager's executable.
    #[serde(default)]
    pub exe: Option<String>,
    pub scenario: String,
    pub robots: usize,
    pub mode: String,
    pub out_dir: String,
    pub started_unix: u64,
    pub active_epoch: u32,
    /// The program of the active epoch, as `fleet list` shows it (`builtin`, or its words).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub active_program: Option<String>,
    pub children: Vec<ChildRecord>,
    /// The run's `--startup-timeout` (s): the longest a swap's new controller may take, so
    /// `fleet swap` waits that long for the answer (plus a margin).
    #[serde(default)]
    pub startup_timeout_s: Option<f64>,
    /// The run's controller groups, updated when an epoch takes charge of one (empty in the
    /// record of an older `fleet`).
    #[serde(default)]
    pub groups: Vec<GroupRecord>,
}

/// A controller group as `fleet list` shows it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct GroupRecord {
    pub name: String,
    /// Its robots as ranges (`0-9,12`).
    pub robots: String,
    /// The program of the epoch in charge (`builtin`, or its words).
    pub program: String,
    /// The epoch in charge (0: none, between a failure and its restart).
    pub epoch: u32,
    /// `local` or `remote`.
    pub host: String,
}

impl RunRecord {
    /// True while the run's manager is alive: the same process (pid and start time) running
    /// the same executable.
    pub fn manager_alive(&self) -> bool {
        is_alive(self.pid, self.start_time) && same_executable(self.pid, self.exe.as_deref())
    }
}

fn same_executable(pid: u32, recorded: Option<&str>) -> bool {
    recorded.is_some_and(|exe| executable(pid).as_deref() == Some(exe))
}

/// The registry folder, made (mode 0700) if it is missing, after checking that only this user
/// can write it: a real folder (not a link), owned by us, not writable by group or others.
pub fn private_dir() -> Result<PathBuf> {
    let dir = registry_dir();
    let shown = || escaped(&dir.display().to_string()).into_owned();
    if !dir.is_absolute() {
        return Err(BadInput(format!(
            "{REGISTRY_ENV}={} must be an absolute path (a relative one would be another \
             registry in every folder fleet is started from)",
            shown()
        ))
        .into());
    }
    check_ancestors(&dir)?;
    fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(&dir)
        .map_err(|e| {
            BadInput(format!(
                "cannot create the run registry {}: {e} (set {REGISTRY_ENV} to a folder of your \
                 own)",
                shown()
            ))
        })?;
    check_private(&dir)?;
    Ok(dir)
}

/// No folder above the registry may be one anyone can write without the sticky bit (as
/// OpenSSH refuses for `~/.ssh`): anyone could then rename the registry away and put their
/// own in its place. `/tmp` (sticky) is fine.
fn check_ancestors(dir: &Path) -> Result<()> {
    for parent in dir.ancestors().skip(1) {
        let Ok(meta) = fs::metadata(parent) else {
            continue; // made below, by us
        };
        let mode = meta.mode() & 0o7777;
        if mode & 0o002 != 0 && mode & 0o1000 == 0 {
            return Err(BadInput(format!(
                "the run registry {} is under {}, which anyone can write (mode {mode:03o}, no \
                 sticky bit): another user could replace the registry; set {REGISTRY_ENV} to a \
                 folder of your own",
                escaped(&dir.display().to_string()),
                escaped(&parent.display().to_string())
            ))
            .into());
        }
    }
    Ok(())
}

fn check_private(dir: &Path) -> Result<()> {
    let refuse = |why: String| -> anyhow::Error {
        BadInput(format!(
            "the run registry {} {why}; records there could make fleet signal processes and \
             remove files, so it is not used: remove it, or set {REGISTRY_ENV} to a folder of \
             your own (mode 700)",
            escaped(&dir.display().to_string())
        ))
        .into()
    };
    let meta = fs::symlink_metadata(dir)
        .with_context(|| format!("cannot read the run registry {}", dir.display()))?;
    if !meta.is_dir() {
        return Err(refuse("is not a folder (a symbolic link or a file)".into()));
    }
    let uid = current_uid();
    if meta.uid() != uid {
        return Err(refuse(format!(
            "is owned by uid {}, not by you (uid {uid})",
            meta.uid()
        )));
    }
    let mode = meta.mode() & 0o777;
    if mode & 0o022 != 0 {
        return Err(refuse(format!(
            "can be written by others (mode {mode:03o})"
        )));
    }
    Ok(())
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
    let path = private_dir()?.join(format!("{}.json", record.id));
    write_atomically(&path, record)?;
    Ok(Registration { path })
}

fn write_atomically(path: &Path, record: &RunRecord) -> Result<()> {
    fleet_protocol::atomic_file::write(path, &serde_json::to_vec_pretty(record)?)
        .with_context(|| format!("cannot write the run record {}", path.display()))
}

/// Every record in the registry, alive or not: regular files of ours only (a link, a file of
/// another user or anything that does not parse is ignored).
pub fn all_records() -> Result<Vec<(PathBuf, RunRecord)>> {
    let dir = private_dir()?;
    let entries = fs::read_dir(&dir)
        .with_context(|| format!("cannot read the run registry {}", dir.display()))?;
    Ok(entries
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
        .filter_map(|e| Some((e.path(), read_record(&e.path())?)))
        .collect())
}

fn read_record(path: &Path) -> Option<RunRecord> {
    let mut file = fs::File::options()
        .read(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
        .open(path)
        .ok()?;
    let meta = file.metadata().ok()?;
    if !meta.is_file() || meta.uid() != current_uid() || meta.len() > MAX_RECORD_BYTES {
        return None;
    }
    let mut text = String::new();
    file.by_ref()
        .take(MAX_RECORD_BYTES)
        .read_to_string(&mut text)
        .ok()?;
    serde_json::from_str(&text).ok()
}

/// The runs whose manager is still alive.
pub fn live_runs() -> Result<Vec<RunRecord>> {
    Ok(all_records()?
        .into_iter()
        .map(|(_, r)| r)
        .filter(RunRecord::manager_alive)
        .collect())
}

/// What reaping a dead run did.
pub struct Reaped {
    pub record: RunRecord,
    /// Children of the run that were still alive and were killed.
    pub killed: usize,
    /// Pids the record names that are alive but are not the run's processes (left alone).
    pub spared: Vec<u32>,
    /// The domain's cleanup, or `None` when the domain is still in use (left alone, and the
    /// record kept so that a later command cleans it).
    pub cleaned: Option<Cleaned>,
}

impl Reaped {
    /// One line for the terminal, without the "fleet: " of the caller.
    pub fn describe(&self) -> String {
        let id = escaped(&self.record.id);
        let mut text = match self.cleaned {
            Some(c) => format!(
                "cleaned up after dead run {id} ({} processes stopped, {} dead nodes, {} files)",
                self.killed, c.dead_nodes, c.swept
            ),
            None => format!(
                "warning: dead run {id}: its domain {} is still in use by live processes; \
                 left it alone",
                escaped(&self.record.domain)
            ),
        };
        if !self.spared.is_empty() {
            text += &format!(
                " (the record names pids {:?}, which are not processes of the run: left alone)",
                self.spared
            );
        }
        text
    }
}

/// Cleans up after every registered run whose manager died. Each child the record lists is
/// killed only if it is still that very process (pid, start time and executable as recorded,
/// and its command line names the run's domain); the domain's files are removed only if no
/// process of the domain is alive (iceoryx2 sees no live node, and no process names it), and
/// the record is dropped only then.
pub fn reap_dead_runs() -> Result<Vec<Reaped>> {
    let mut reaped = Vec::new();
    for (path, record) in all_records()? {
        if record.manager_alive() || validate_domain(&record.domain).is_err() {
            continue;
        }
        let mut killed = 0;
        let mut spared = Vec::new();
        for child in &record.children {
            if !is_alive(child.pid, child.start_time) {
                continue;
            }
            let ours = || is_run_process(child, &record.domain);
            if signal_if(child.pid, libc::SIGKILL, ours) {
                wait_gone(child.pid, child.start_time);
                killed += 1;
            } else {
                spared.push(child.pid);
            }
        }
        let cleaned = if domain_in_use(&record.domain) {
            None
        } else {
            let cleaned = clean_domain(&record.domain);
            // A remote group's secret files go with the run (its bridge died with it).
            fleet_remote::secret::SecretFiles::of(&registry_dir(), &record.domain).remove();
            let _ = fs::remove_file(&path);
            Some(cleaned)
        };
        reaped.push(Reaped {
            record,
            killed,
            spared,
            cleaned,
        });
    }
    Ok(reaped)
}

/// True if `child` is still the process the record describes: alive with the recorded start
/// time, running the recorded executable, started for `domain`, and not this process.
fn is_run_process(child: &ChildRecord, domain: &str) -> bool {
    child.pid != std::process::id()
        && is_alive(child.pid, child.start_time)
        && same_executable(child.pid, child.exe.as_deref())
        && names_domain(child.pid, domain)
}

fn wait_gone(pid: u32, start_time: u64) {
    for _ in 0..200 {
        if !is_alive(pid, start_time) {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_others_can_write_is_refused() {
        let dir = std::env::temp_dir().join(format!("fleet-registry-test-{}", std::process::id()));
        fs::DirBuilder::new().mode(0o700).create(&dir).unwrap();
        check_private(&dir).unwrap();
        use std::os::unix::fs::PermissionsExt;
        fs::set_permissions(&dir, fs::Permissions::from_mode(0o777)).unwrap();
        let err = check_private(&dir).unwrap_err().to_string();
        assert!(err.contains("written by others (mode 777)"), "{err}");
        fs::remove_dir(&dir).unwrap();
    }

    #[test]
    fn a_registry_under_a_folder_anyone_can_write_is_refused_unless_sticky() {
        use std::os::unix::fs::PermissionsExt;
        let open = std::env::temp_dir().join(format!("fleet-registry-open-{}", std::process::id()));
        fs::create_dir_all(&open).unwrap();
        let registry = open.join("deeper").join("registry");
        fs::set_permissions(&open, fs::Permissions::from_mode(0o777)).unwrap();
        let err = check_ancestors(&registry).unwrap_err().to_string();
        assert!(
            err.contains("which anyone can write (mode 777, no sticky bit)"),
            "{err}"
        );
        fs::set_permissions(&open, fs::Permissions::from_mode(0o1777)).unwrap();
        check_ancestors(&registry).unwrap();
        fs::remove_dir(&open).unwrap();
    }

    #[test]
    fn a_child_record_without_an_executable_is_not_trusted() {
        let me = ChildRecord::of("me", std::process::id());
        assert!(same_executable(me.pid, me.exe.as_deref()));
        assert!(!same_executable(me.pid, None));
        assert!(!same_executable(me.pid, Some("/bin/false")));
    }
}
