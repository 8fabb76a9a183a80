//! Reading a file a user names: regular files only, bounded, never blocking.
//!
//! A FIFO, a device or a socket given as a scenario would block the open or the read forever
//! (ignoring SIGTERM: the process is in the kernel), or stream without end (`/dev/zero`).
//! So the file is opened with `O_NONBLOCK` (a FIFO's open returns at once), `fstat`ed through
//! the open descriptor (what was opened is what is checked), refused unless it is a regular
//! file, and read at most `limit + 1` bytes (one more tells a file over the limit).

use std::fs::{File, OpenOptions};
use std::io::Read;
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

use thiserror::Error;

use super::limits;

/// Why a file could not be read.
#[derive(Debug, Error)]
pub enum ReadError {
    /// The reason is in the message, not a `source`: error chains would print it twice.
    #[error("cannot read {}: {error}", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error(
        "{} is {kind}, not a regular file: give a file on disk (a pipe, a device or a socket \
         is refused, e.g. `fleet run <(…)`; write it to a file first)",
        path.display()
    )]
    NotAFile { path: PathBuf, kind: &'static str },
    #[error("{} is larger than the {} limit for {what}", path.display(), limits::bytes(*limit))]
    TooLarge {
        path: PathBuf,
        limit: u64,
        what: &'static str,
    },
    #[error("{} is not UTF-8 text (at byte {at})", path.display())]
    NotText { path: PathBuf, at: usize },
}

/// Reads a scenario file (or a swap's settings file) of at most
/// [`limits::MAX_USER_FILE_BYTES`] — or, if it begins with the header of a frozen scenario
/// ([`super::freeze::HEADER`]: the copy `fleet run` writes for its processes and that
/// re-runs a run), of at most [`limits::MAX_FROZEN_FILE_BYTES`].
pub fn read_user_file(path: &Path) -> Result<String, ReadError> {
    read_with(path, limits::MAX_USER_FILE_BYTES, "a scenario file", true)
}

/// Reads a regular file of at most `limit` bytes, never blocking; `what` names the kind of file
/// in the size error.
pub fn read_bounded(path: &Path, limit: u64, what: &'static str) -> Result<String, ReadError> {
    read_with(path, limit, what, false)
}

/// Reads a regular file of at most `limit` bytes as bytes, never blocking (a CSV, a JSON file
/// whose text is checked by its parser).
pub fn read_bounded_bytes(
    path: &Path,
    limit: u64,
    what: &'static str,
) -> Result<Vec<u8>, ReadError> {
    let mut file = open_regular(path)?;
    read_at_most(&mut file, path, limit, what)
}

/// Opens a regular file for reading, never blocking: a FIFO, a device, a socket or a folder is
/// refused by kind. For a file read as a stream (each read of it then ends: a regular file
/// has an end).
pub fn open_regular(path: &Path) -> Result<File, ReadError> {
    let io = |error| ReadError::Io {
        path: path.to_owned(),
        error,
    };
    let file: File = OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)
        .map_err(io)?;
    let kind = file.metadata().map_err(io)?.file_type();
    if !kind.is_file() {
        return Err(ReadError::NotAFile {
            path: path.to_owned(),
            kind: describe(kind),
        });
    }
    Ok(file)
}

/// At most `limit` bytes of `file`, or [`ReadError::TooLarge`].
fn read_at_most(
    file: &mut File,
    path: &Path,
    limit: u64,
    what: &'static str,
) -> Result<Vec<u8>, ReadError> {
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|error| ReadError::Io {
            path: path.to_owned(),
            error,
        })?;
    if bytes.len() as u64 > limit {
        return Err(ReadError::TooLarge {
            path: path.to_owned(),
            limit,
            what,
        });
    }
    Ok(bytes)
}

fn read_with(
    path: &Path,
    limit: u64,
    what: &'static str,
    frozen_allowed: bool,
) -> Result<String, ReadError> {
    let io = |error| ReadError::Io {
        path: path.to_owned(),
        error,
    };
    let mut file = open_regular(path)?;
    let mut bytes = Vec::new();
    (&mut file)
        .take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    let (mut limit, mut what) = (limit, what);
    let frozen = super::freeze::HEADER.as_bytes();
    if bytes.len() as u64 > limit && frozen_allowed && bytes.starts_with(frozen) {
        (limit, what) = (limits::MAX_FROZEN_FILE_BYTES, "a frozen scenario");
        let rest = limit + 1 - bytes.len() as u64;
        file.take(rest).read_to_end(&mut bytes).map_err(io)?;
    }
    if bytes.len() as u64 > limit {
        return Err(ReadError::TooLarge {
            path: path.to_owned(),
            limit,
            what,
        });
    }
    String::from_utf8(bytes).map_err(|e| ReadError::NotText {
        path: path.to_owned(),
        at: e.utf8_error().valid_up_to(),
    })
}

fn describe(kind: std::fs::FileType) -> &'static str {
    if kind.is_fifo() {
        "a pipe (FIFO)"
    } else if kind.is_char_device() {
        "a character device"
    } else if kind.is_block_device() {
        "a block device"
    } else if kind.is_socket() {
        "a socket"
    } else if kind.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("fleet-read-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_regular_file_is_read_whole() {
        let dir = scratch("regular");
        let path = dir.join("s.toml");
        std::fs::write(&path, "[scenario]\n").unwrap();
        assert_eq!(read_user_file(&path).unwrap(), "[scenario]\n");
    }

    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = scratch("fifo");
        let path = dir.join("fifo");
        let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
        // SAFETY: a valid C string and a mode.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = read_user_file(&path).unwrap_err().to_string();
        assert!(e.contains("a pipe (FIFO)"), "{e}");
    }

    #[test]
    fn devices_and_folders_are_refused_by_kind() {
        let e = read_user_file(Path::new("/dev/zero"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/dev/zero is a character device"), "{e}");
        let e = read_user_file(Path::new("/tmp")).unwrap_err().to_string();
        assert!(e.contains("a directory"), "{e}");
    }

    #[test]
    fn a_file_over_the_limit_is_refused_naming_it() {
        let dir = scratch("large");
        let path = dir.join("big.toml");
        std::fs::write(&path, vec![b'#'; 101]).unwrap();
        let e = read_bounded(&path, 100, "a test file")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("larger than the 100 bytes limit for a test file"),
            "{e}"
        );
        std::fs::write(&path, vec![b'#'; 100]).unwrap();
        assert_eq!(read_bounded(&path, 100, "a test file").unwrap().len(), 100);
    }

    #[test]
    fn a_frozen_scenario_may_be_larger() {
        let dir = scratch("frozen");
        let path = dir.join("scenario.toml");
        let over = limits::MAX_USER_FILE_BYTES as usize + 10;
        let mut text = format!("{}\n", super::super::freeze::HEADER);
        text.push_str(&"#".repeat(over));
        std::fs::write(&path, &text).unwrap();
        assert_eq!(read_user_file(&path).unwrap().len(), text.len());
        // Without the header, the limit of a user's file.
        std::fs::write(&path, &text[1..]).unwrap();
        let e = read_user_file(&path).unwrap_err().to_string();
        assert!(e.contains("the 4 MiB limit for a scenario file"), "{e}");
    }

    #[test]
    fn bytes_and_streams_get_the_same_checks() {
        let dir = scratch("bytes");
        let path = dir.join("t.csv");
        std::fs::write(&path, [b'a', 0xff]).unwrap();
        assert_eq!(read_bounded_bytes(&path, 2, "a CSV").unwrap(), [b'a', 0xff]);
        let e = read_bounded_bytes(&path, 1, "a CSV")
            .unwrap_err()
            .to_string();
        assert!(e.contains("limit for a CSV"), "{e}");
        let e = read_bounded_bytes(Path::new("/dev/zero"), 1, "a CSV")
            .unwrap_err()
            .to_string();
        assert!(e.contains("a character device"), "{e}");
        assert!(open_regular(&path).is_ok());
        assert!(open_regular(&dir).is_err());
    }

    #[test]
    fn binary_is_refused() {
        let dir = scratch("binary");
        let path = dir.join("bin.toml");
        std::fs::write(&path, [b'a', 0xff, 0xfe]).unwrap();
        let e = read_user_file(&path).unwrap_err().to_string();
        assert!(e.contains("not UTF-8 text (at byte 1)"), "{e}");
    }
}
