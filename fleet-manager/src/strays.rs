//! Processes the run's children leave behind, stopped and named: nothing a controller (or the
//! sim) starts outlives the run, as nothing a service forks outlives its unit under systemd.
//!
//! Each child runs in a process group of its own, and is stopped as a group (SIGTERM to the
//! group, SIGKILL to what is left). When a child ends, whatever is still in its group is
//! killed while the child is not yet reaped ([`stop_group_leftovers`]: the group's id cannot
//! have been reused). A process that left the group (`setsid`, a double fork) is not reached
//! that way, but the manager is a subreaper ([`become_subreaper`]): once the process that
//! started it ends, it becomes the manager's child, and [`stop_adopted`] stops it. Every
//! process stopped so is recorded, and [`take`] hands the records to the supervisor, which
//! puts them in `events.jsonl` and on the terminal.

use std::sync::Mutex;

use crate::process_info::stat_fields;

/// A process stopped because it outlived the child that started it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Stray {
    pub pid: u32,
    /// Its command line (or command name), as `/proc` gave it.
    pub command: String,
    /// What it did: stayed in the group of the child named here after that child ended, or
    /// left its group.
    pub how: String,
}

impl Stray {
    /// How the terminal is told.
    pub fn message(&self) -> String {
        format!(
            "fleet: warning: stopped process {} (`{}`): it {}",
            self.pid, self.command, self.how
        )
    }
}

/// Stops the adopted processes other than `known` (see [`stop_adopted`]) and says on stderr
/// which processes were stopped since the last [`take`] (for `fleet join`, which has no
/// events file).
pub fn stop_and_tell(known: &[u32]) {
    stop_adopted(known);
    for stray in take() {
        eprintln!("{}", crate::escape::escaped(&stray.message()));
    }
}

static STRAYS: Mutex<Vec<Stray>> = Mutex::new(Vec::new());

fn record(stray: Stray) {
    STRAYS.lock().unwrap_or_else(|e| e.into_inner()).push(stray);
}

/// The strays stopped since the last call.
pub fn take() -> Vec<Stray> {
    std::mem::take(&mut *STRAYS.lock().unwrap_or_else(|e| e.into_inner()))
}

/// Makes this process the subreaper of its descendants: a process whose parent ends becomes
/// this one's child, not init's.
pub fn become_subreaper() {
    // SAFETY: prctl with an integer option and argument touches no memory of ours.
    unsafe { libc::prctl(libc::PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) };
}

/// The processes /proc lists, with the fields of their stat line (see
/// [`stat_fields`]: index 1 is the parent, 2 the process group).
fn processes() -> impl Iterator<Item = (u32, Vec<String>)> {
    std::fs::read_dir("/proc")
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
        .filter_map(|pid| Some((pid, stat_fields(pid)?)))
}

fn field(fields: &[String], i: usize) -> Option<u32> {
    fields.get(i)?.parse().ok()
}

/// A process's command line, its arguments joined by spaces (its command name if it has
/// none), at most 200 characters.
fn command_of(pid: u32) -> String {
    let words = std::fs::read(format!("/proc/{pid}/cmdline"))
        .map(|b| {
            b.split(|c| *c == 0)
                .filter(|w| !w.is_empty())
                .map(|w| String::from_utf8_lossy(w).into_owned())
                .collect::<Vec<_>>()
                .join(" ")
        })
        .unwrap_or_default();
    let text = if words.is_empty() {
        std::fs::read_to_string(format!("/proc/{pid}/comm"))
            .unwrap_or_default()
            .trim()
            .to_owned()
    } else {
        words
    };
    text.chars().take(200).collect()
}

/// Kills what is left in the process group `leader` leads, which has ended but is not yet
/// reaped (so the group's id is still its own); `owner` names the leader in the records.
pub fn stop_group_leftovers(leader: u32, owner: &str) {
    let members: Vec<u32> = processes()
        .filter(|(pid, f)| *pid != leader && field(f, 2) == Some(leader) && !zombie(f))
        .map(|(pid, _)| pid)
        .collect();
    if members.is_empty() {
        return;
    }
    let commands: Vec<String> = members.iter().map(|p| command_of(*p)).collect();
    // SAFETY: kill takes plain integers; the group is our unreaped child's.
    unsafe { libc::kill(-(leader as i32), libc::SIGKILL) };
    for (pid, command) in members.into_iter().zip(commands) {
        record(Stray {
            pid,
            command,
            how: format!("was still running in the process group of {owner} when it ended"),
        });
    }
}

fn zombie(fields: &[String]) -> bool {
    fields.first().is_some_and(|s| s == "Z")
}

/// Stops (SIGKILL) and reaps the processes that became this process's children when their
/// parent ended, other than the children in `known` (the run's own); reaps the ones that
/// already ended on their own.
pub fn stop_adopted(known: &[u32]) {
    let me = std::process::id();
    let adopted: Vec<(u32, bool)> = processes()
        .filter(|(pid, f)| field(f, 1) == Some(me) && !known.contains(pid))
        .map(|(pid, f)| (pid, zombie(&f)))
        .collect();
    for (pid, ended) in adopted {
        if !ended {
            let command = command_of(pid);
            // SAFETY: kill takes plain integers; the process is our unreaped child.
            unsafe { libc::kill(pid as i32, libc::SIGKILL) };
            record(Stray {
                pid,
                command,
                how: "left its process group and outlived the process that started it".into(),
            });
        }
        // SAFETY: waitpid on our own child, with a status we do not read.
        unsafe { libc::waitpid(pid as i32, std::ptr::null_mut(), 0) };
    }
}
