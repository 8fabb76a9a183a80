//! A child process's log: its stdout and stderr go into a pipe, and a thread of the manager
//! copies them into the log file, which it keeps bounded. Past [`LOG_LIMIT_BYTES`] the file
//! is renamed to `NAME.1` (replacing an older one) and a new one begun with a note saying so:
//! a chatty process holds at most twice the limit on disk, and its newest output (what a
//! failure's message quotes) is always there. The tail a message quotes is read by bytes
//! ([`tail`]): one huge line, or bytes that are not UTF-8, cost no more than any other.

use std::fs::{self, File};
use std::io::{Read, Seek, SeekFrom, Write};
use std::os::fd::{FromRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use anyhow::{Context, Result};
use fleet_protocol::results_file::create_result_file;
use fleet_protocol::scenario::read::open_regular;

/// The most one log file holds before it is rotated (16 MiB).
pub const LOG_LIMIT_BYTES: u64 = 16 << 20;

/// How many bytes at the end of a log [`tail`] reads.
const TAIL_BYTES: u64 = 64 << 10;

/// The longest line a tail quotes, in characters; the rest of a longer line is cut, saying
/// how much was.
const TAIL_LINE_CHARS: usize = 300;

/// The name of a log's rotated file: `controller-e1.log` → `controller-e1.log.1`.
pub fn rotated(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".1");
    PathBuf::from(name)
}

/// A pipe for a child's output: (the manager's read end, the child's write end).
pub fn pipe() -> std::io::Result<(File, OwnedFd)> {
    let mut fds = [0; 2];
    // SAFETY: pipe2 fills the two descriptors of the array we pass.
    if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: both descriptors were just made for us and are owned by nothing else.
    unsafe { Ok((File::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1]))) }
}

/// The copy of one child's output into its log; [`LogCopy::drained`] waits until everything
/// the child wrote is in the file.
pub struct LogCopy {
    done: Arc<(Mutex<bool>, Condvar)>,
}

impl LogCopy {
    /// Starts copying `from` (a pipe's read end) into `log` (already created), rotating at
    /// `limit` bytes. The copy ends when every writer of the pipe has closed it.
    pub fn start(from: File, log: File, path: &Path, limit: u64) -> Result<Self> {
        let done = Arc::new((Mutex::new(false), Condvar::new()));
        let copy = Self { done: done.clone() };
        let path = path.to_owned();
        fleet_protocol::shutdown::with_stop_signals_blocked(|| {
            std::thread::Builder::new()
                .name("child-log".into())
                .spawn(move || {
                    copy_bounded(from, log, &path, limit);
                    let (lock, cvar) = &*done;
                    *lock.lock().unwrap_or_else(|e| e.into_inner()) = true;
                    cvar.notify_all();
                })
        })
        .context("cannot start the thread that copies a child's log")?;
        Ok(copy)
    }

    /// Waits up to `limit` for the copy to have reached the end of the child's output (the
    /// child ended and nothing else holds its pipe); whether it did.
    pub fn drained(&self, limit: Duration) -> bool {
        let (lock, cvar) = &*self.done;
        let done = lock.lock().unwrap_or_else(|e| e.into_inner());
        let (done, _) = cvar
            .wait_timeout_while(done, limit, |d| !*d)
            .unwrap_or_else(|e| e.into_inner());
        *done
    }
}

/// Copies until the pipe's end, rotating the log at `limit`. A write that fails (a full disk)
/// drops the output from then on, but the pipe is still read: the child never blocks on it.
fn copy_bounded(mut from: File, mut log: File, path: &Path, limit: u64) {
    let mut buf = vec![0u8; 64 << 10];
    let mut written = 0u64;
    let mut writable = true;
    loop {
        let n = match from.read(&mut buf) {
            Ok(0) => return,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(_) => return,
        };
        let mut chunk = &buf[..n];
        while writable && !chunk.is_empty() {
            if written >= limit {
                match rotate(path, limit) {
                    Ok((file, note)) => (log, written) = (file, note),
                    Err(_) => writable = false,
                }
                continue;
            }
            let room = (limit - written).min(chunk.len() as u64) as usize;
            if log.write_all(&chunk[..room]).is_err() {
                writable = false;
            }
            written += room as u64;
            chunk = &chunk[room..];
        }
    }
}

/// Moves the full log aside to its [`rotated`] name and begins a new one with a note; the
/// new file and how many bytes the note took.
fn rotate(path: &Path, limit: u64) -> std::io::Result<(File, u64)> {
    let old = rotated(path);
    // A link at the rotated name is removed, never written through (rename replaces it).
    fs::rename(path, &old)?;
    let mut file = create_result_file(path)?;
    let note = format!(
        "[fleet: this log reached its limit of {} MiB: the {} MiB before this line are in {}; \
         anything older was dropped]\n",
        limit >> 20,
        limit >> 20,
        old.file_name().unwrap_or_default().to_string_lossy()
    );
    file.write_all(note.as_bytes())?;
    Ok((file, note.len() as u64))
}

/// The last `lines` lines of the log at `path`, read from at most its last 64 KiB (with the
/// end of its [`rotated`] part when the log was just rotated): bytes that are not UTF-8 are
/// replaced, a line longer than [`TAIL_LINE_CHARS`] is cut, saying by how much. Empty if the
/// file cannot be read.
pub fn tail(path: &Path, lines: usize) -> String {
    let Some((mut bytes, mut start)) = last_bytes(path, TAIL_BYTES) else {
        return String::new();
    };
    let short = TAIL_BYTES - bytes.len() as u64;
    if start == 0 && short > 0 {
        if let Some((mut before, at)) = last_bytes(&rotated(path), short) {
            before.extend_from_slice(&bytes);
            (bytes, start) = (before, at);
        }
    }
    let text = String::from_utf8_lossy(&bytes);
    let all: Vec<&str> = text.lines().collect();
    let from = all.len().saturating_sub(lines);
    all.iter()
        .enumerate()
        .skip(from)
        .map(|(i, line)| match (i, start > 0) {
            (0, true) => format!("[…] {}", cut(line)), // begun mid-line
            _ => cut(line),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The last `limit` bytes of the regular file at `path`, and where they begin.
fn last_bytes(path: &Path, limit: u64) -> Option<(Vec<u8>, u64)> {
    let mut file = open_regular(path).ok()?;
    let start = file.metadata().ok()?.len().saturating_sub(limit);
    let mut bytes = Vec::new();
    file.seek(SeekFrom::Start(start)).ok()?;
    file.take(limit).read_to_end(&mut bytes).ok()?;
    Some((bytes, start))
}

/// A line cut to [`TAIL_LINE_CHARS`] characters, saying how many bytes were left out.
fn cut(line: &str) -> String {
    match line.char_indices().nth(TAIL_LINE_CHARS) {
        None => line.to_owned(),
        Some((at, _)) => format!("{} [… {} more bytes]", &line[..at], line.len() - at),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("fleet-child-log-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn copy_through_pipe(path: &Path, limit: u64, output: &[u8]) {
        let (read, write) = pipe().unwrap();
        let log = create_result_file(path).unwrap();
        let copy = LogCopy::start(read, log, path, limit).unwrap();
        let mut write = File::from(write);
        write.write_all(output).unwrap();
        drop(write);
        assert!(
            copy.drained(Duration::from_secs(10)),
            "the copy reached the end"
        );
    }

    #[test]
    fn a_log_over_its_limit_is_rotated_and_holds_the_newest_output() {
        let dir = scratch("rotate");
        let path = dir.join("controller-e1.log");
        let output: Vec<u8> = (0..10_000)
            .flat_map(|i| format!("line {i:05}\n").into_bytes())
            .collect();
        copy_through_pipe(&path, 4096, &output);
        let new = fs::read_to_string(&path).unwrap();
        let old = fs::read_to_string(rotated(&path)).unwrap();
        assert!(
            new.starts_with("[fleet: this log reached its limit"),
            "{new:.200}"
        );
        assert!(
            new.len() <= 4096 && old.len() <= 4096,
            "bounded: {} {}",
            new.len(),
            old.len()
        );
        assert!(new.ends_with("line 09999\n"), "the newest output is there");
        assert!(tail(&path, 1) == "line 09999");
        // Just after a rotation the tail reaches into the part before.
        fs::write(&path, "[fleet: this log reached its limit …]\nnewest\n").unwrap();
        let t = tail(&path, 3);
        assert!(t.starts_with("line 0") && t.ends_with("…]\nnewest"), "{t}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_small_log_is_copied_whole() {
        let dir = scratch("whole");
        let path = dir.join("sim.log");
        copy_through_pipe(&path, LOG_LIMIT_BYTES, b"one\ntwo\nthree\n");
        assert_eq!(fs::read_to_string(&path).unwrap(), "one\ntwo\nthree\n");
        assert!(!rotated(&path).exists());
        assert_eq!(tail(&path, 2), "two\nthree");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_tail_is_bounded_and_survives_a_huge_line_and_bad_utf8() {
        let dir = scratch("tail");
        let path = dir.join("controller-e1.log");
        let mut bytes = b"first\n".to_vec();
        bytes.extend(std::iter::repeat_n(b'x', 1 << 20));
        bytes.extend(b"\nbad \xff\xfe bytes\nlast\n");
        fs::write(&path, &bytes).unwrap();
        let t = tail(&path, 8);
        assert!(t.len() < 1000, "bounded: {} bytes", t.len());
        assert!(
            t.contains("more bytes]"),
            "the long line is cut, saying so: {t:.400}"
        );
        assert!(t.contains("bad \u{fffd}\u{fffd} bytes"), "{t:.400}");
        assert!(t.ends_with("\nlast"), "{t:.400}");
        assert!(!t.contains("first"), "read from the last 64 KiB only");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_link_at_a_logs_path_is_refused() {
        let dir = scratch("link");
        let target = dir.join("target");
        fs::write(&target, "mine").unwrap();
        std::os::unix::fs::symlink(&target, dir.join("sim.log")).unwrap();
        assert!(create_result_file(&dir.join("sim.log")).is_err());
        assert_eq!(fs::read_to_string(&target).unwrap(), "mine");
        fs::remove_dir_all(&dir).unwrap();
    }
}
