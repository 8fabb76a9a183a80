//! Creating a file in a results folder without writing through a link: what a run writes
//! (`summary.json`, `trajectories.csv`, logs, recordings, plots, scenario copies) goes only
//! into the file the run names, as `tar` and `rsync` do (`O_NOFOLLOW`).
//!
//! A symbolic link at the name is refused (its target is neither truncated nor created); so
//! is anything but a regular file (a FIFO would block the open, a device would be written),
//! and a regular file with other hard links (its other names would change with it). An
//! existing regular file of one link is truncated and written over, as a new run of the same
//! folder expects (`--overwrite`, a restarted controller's log).

use std::fs::{File, OpenOptions};
use std::io;
use std::os::fd::AsRawFd;
use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
use std::path::Path;

/// Opens `path` for writing, created (mode 0666 less the umask) or truncated, never through
/// a symbolic link; see the module's documentation for what is refused. The error names the
/// path and why.
pub fn create_result_file(path: &Path) -> io::Result<File> {
    open(path, false)
}

/// As [`create_result_file`], for a file that must not exist yet (`O_EXCL`: whatever is at
/// the name, a link included, is an error).
pub fn create_new_result_file(path: &Path) -> io::Result<File> {
    open(path, true)
}

fn open(path: &Path, new: bool) -> io::Result<File> {
    let mut options = OpenOptions::new();
    options
        .write(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK | libc::O_NOCTTY | libc::O_CLOEXEC);
    if new {
        options.create_new(true);
    } else {
        options.create(true);
    }
    let file = options.open(path).map_err(|e| explain(path, e))?;
    let meta = file.metadata()?;
    let refuse = |why: &str| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "{} {why}: a run writes only regular files of its own",
                path.display()
            ),
        )
    };
    if !meta.is_file() {
        return Err(refuse("is not a regular file"));
    }
    if meta.nlink() > 1 {
        return Err(refuse("has other hard links"));
    }
    // Blocking writes from here on (a regular file never blocks, but the flag is not ours to
    // leave to whoever writes it), and the old content gone.
    // SAFETY: fcntl on a descriptor we own, with plain flags.
    unsafe {
        let flags = libc::fcntl(file.as_raw_fd(), libc::F_GETFL);
        if flags >= 0 {
            libc::fcntl(file.as_raw_fd(), libc::F_SETFL, flags & !libc::O_NONBLOCK);
        }
    }
    file.set_len(0)?;
    Ok(file)
}

/// `ELOOP` from `O_NOFOLLOW` (or `EEXIST` from `O_EXCL`) with a link at the name: say so.
fn explain(path: &Path, e: io::Error) -> io::Error {
    let link = || std::fs::symlink_metadata(path).is_ok_and(|m| m.is_symlink());
    if e.raw_os_error() == Some(libc::ELOOP) || (e.kind() == io::ErrorKind::AlreadyExists && link())
    {
        return io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "{} is a symbolic link: a run does not write through links (remove it)",
                path.display()
            ),
        );
    }
    if e.kind() == io::ErrorKind::AlreadyExists {
        return io::Error::new(
            e.kind(),
            format!(
                "{} exists already (a new file was expected)",
                path.display()
            ),
        );
    }
    io::Error::new(e.kind(), format!("cannot create {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use std::path::PathBuf;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("fleet-results-file-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_new_or_old_regular_file_is_written_from_empty() {
        let dir = scratch("regular");
        let path = dir.join("summary.json");
        create_result_file(&path)
            .unwrap()
            .write_all(b"long old text")
            .unwrap();
        create_result_file(&path)
            .unwrap()
            .write_all(b"new")
            .unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        let e = create_new_result_file(&path).unwrap_err().to_string();
        assert!(e.contains("exists already"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn links_are_refused_and_their_targets_left_alone() {
        let dir = scratch("links");
        let target = dir.join("precious");
        std::fs::write(&target, "keep me").unwrap();
        let link = dir.join("sim.log");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let dangling_target = dir.join("nowhere");
        let dangling = dir.join("events.jsonl");
        std::os::unix::fs::symlink(&dangling_target, &dangling).unwrap();
        for f in [create_result_file, create_new_result_file] {
            let e = f(&link).unwrap_err().to_string();
            assert!(e.contains("sim.log is a symbolic link"), "{e}");
            assert!(f(&dangling).is_err());
        }
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep me");
        assert!(
            !dangling_target.exists(),
            "nothing made where a dangling link points"
        );
        // A hard link: its other name would change too.
        let hard = dir.join("trajectories.csv");
        std::fs::hard_link(&target, &hard).unwrap();
        let e = create_result_file(&hard).unwrap_err().to_string();
        assert!(e.contains("other hard links"), "{e}");
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep me");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = scratch("fifo");
        let path = dir.join("sim.log");
        let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
        // SAFETY: a valid C string and a mode.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        // No reader: a blocking open would wait; O_NONBLOCK makes it ENXIO, an error.
        assert!(create_result_file(&path).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
