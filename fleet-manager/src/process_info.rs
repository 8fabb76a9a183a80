//! What `/proc` says about a process, and signalling one only while it is still the process we
//! verified: a pid read from a file is a claim, not a process.

use std::fs;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::path::PathBuf;

/// The fields of `/proc/PID/stat` from field 3 (the state) on: index `i` is field `i + 3`.
/// The command name (field 2) is in parentheses and may contain spaces, so it is skipped.
pub fn stat_fields(pid: u32) -> Option<Vec<String>> {
    let stat = fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let after = stat.get(stat.rfind(')')? + 2..)?;
    Some(after.split_whitespace().map(str::to_owned).collect())
}

/// The state letter of a process (/proc/PID/stat field 3: R, S, T for stopped, Z, …).
pub fn process_state(pid: u32) -> Option<char> {
    stat_fields(pid)?.first()?.chars().next()
}

/// Start time of a process (clock ticks since boot, /proc/PID/stat field 22).
pub fn process_start_time(pid: u32) -> Option<u64> {
    stat_fields(pid)?.get(19)?.parse().ok()
}

/// True while the process `pid` that started at `start_time` is alive (not a zombie, and not
/// another process that reused the pid).
pub fn is_alive(pid: u32, start_time: u64) -> bool {
    if pid == 0 {
        return false;
    }
    let Some(fields) = stat_fields(pid) else {
        return false;
    };
    let state = fields.first().map_or("X", String::as_str);
    state != "Z" && state != "X" && fields.get(19).and_then(|s| s.parse().ok()) == Some(start_time)
}

/// The executable a process runs (`/proc/PID/exe`), without the " (deleted)" the kernel adds
/// once the file was replaced (a rebuild while the run goes on).
pub fn executable(pid: u32) -> Option<String> {
    let path = fs::read_link(format!("/proc/{pid}/exe")).ok()?;
    let text = path.to_string_lossy();
    Some(text.strip_suffix(" (deleted)").unwrap_or(&text).to_owned())
}

/// This process's executable, as [`executable`] gives it.
pub fn own_executable() -> Option<String> {
    executable(std::process::id())
}

/// True if the command line of `pid` has `--domain DOMAIN` (every process of a run, the sim
/// and each controller, is started that way).
pub fn names_domain(pid: u32, domain: &str) -> bool {
    let Ok(cmdline) = fs::read(format!("/proc/{pid}/cmdline")) else {
        return false;
    };
    let args: Vec<&[u8]> = cmdline.split(|b| *b == 0).collect();
    let equals = format!("--domain={domain}");
    args.windows(2)
        .any(|w| w[0] == b"--domain" && w[1] == domain.as_bytes())
        || args.contains(&equals.as_bytes())
}

/// The live processes (not zombies) whose command line names `domain`.
pub fn processes_of_domain(domain: &str) -> Vec<u32> {
    let ancestors = self_and_ancestors();
    let mut pids = Vec::new();
    for entry in fs::read_dir("/proc").into_iter().flatten().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        // `fleet clean --domain D` names the domain on its own command line, and so may the
        // programs waiting for it (`timeout 20 fleet clean --domain D`, sudo): not users of it.
        if !ancestors.contains(&pid)
            && names_domain(pid, domain)
            && process_start_time(pid).is_some_and(|s| is_alive(pid, s))
        {
            pids.push(pid);
        }
    }
    pids
}

/// This process and every process above it up to init (each waits for the one below).
fn self_and_ancestors() -> Vec<u32> {
    let mut chain = vec![std::process::id()];
    while let Some(parent) = parent_of(*chain.last().expect("not empty")) {
        if parent <= 1 || chain.contains(&parent) {
            break;
        }
        chain.push(parent);
    }
    chain
}

/// The parent pid of `pid` (/proc/PID/stat field 4).
fn parent_of(pid: u32) -> Option<u32> {
    stat_fields(pid)?.get(1)?.parse().ok()
}

/// Sends `signal` to `pid` only if `still_ours` holds with the process pinned: the check runs
/// after a pidfd is opened on it, so a pid reused between the check and the signal gets
/// nothing. Returns whether the signal was sent.
pub fn signal_if(pid: u32, signal: i32, still_ours: impl FnOnce() -> bool) -> bool {
    if pid == 0 || pid == std::process::id() || pid > i32::MAX as u32 {
        return false;
    }
    // SAFETY: pidfd_open takes a pid and flags and returns a new descriptor or -1.
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid as libc::pid_t, 0) };
    if fd < 0 {
        return false;
    }
    // SAFETY: the descriptor was just returned to us and is owned by nothing else.
    let fd = unsafe { OwnedFd::from_raw_fd(fd as i32) };
    if !still_ours() {
        return false;
    }
    // SAFETY: pidfd_send_signal takes the descriptor, a signal number, no siginfo, no flags.
    let sent = unsafe {
        libc::syscall(
            libc::SYS_pidfd_send_signal,
            fd.as_raw_fd(),
            signal,
            std::ptr::null::<libc::siginfo_t>(),
            0,
        )
    };
    sent == 0
}

/// A process as messages name it: pid, command name, executable.
pub fn describe(pid: u32) -> String {
    let comm = fs::read_to_string(format!("/proc/{pid}/comm")).unwrap_or_default();
    let exe = executable(pid).map(PathBuf::from);
    match (comm.trim(), exe) {
        ("", _) => format!("pid {pid}"),
        (comm, Some(exe)) => format!("pid {pid} ({comm}, {})", exe.display()),
        (comm, None) => format!("pid {pid} ({comm})"),
    }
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
        assert!(own_executable().is_some_and(|e| !e.ends_with(" (deleted)")));
    }

    #[test]
    fn no_signal_to_ourselves_or_when_the_check_fails() {
        assert!(!signal_if(std::process::id(), 0, || true));
        let mut child = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .unwrap();
        assert!(!signal_if(child.id(), libc::SIGKILL, || false));
        assert!(
            child.try_wait().unwrap().is_none(),
            "a failed check sent nothing"
        );
        assert!(signal_if(child.id(), libc::SIGKILL, || true));
        child.wait().unwrap();
    }
}
