//! Writing a file whole or not at all: into a hidden temporary file beside it, renamed over it.
//! A full disk then leaves the old file (or none), never a half-written one.

use std::ffi::OsString;
use std::io;
use std::path::Path;

/// Writes `bytes` to `path` through `.NAME.tmp` in the same folder (removed if it fails).
pub fn write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut name = OsString::from(".");
    name.push(path.file_name().unwrap_or_default());
    name.push(".tmp");
    let tmp = path.with_file_name(name);
    let written = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_file_is_replaced_whole_and_no_temporary_file_stays() {
        let dir = std::env::temp_dir().join(format!("fleet-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("summary.json");
        super::write(&path, b"old").unwrap();
        super::write(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "no .tmp left");
        // A folder that does not exist: an error, and nothing made.
        assert!(super::write(&dir.join("none").join("x"), b"x").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
