//! Writing a file whole or not at all: into a hidden temporary file beside it, renamed over it.
//! A full disk then leaves the old file (or none), never a half-written one. The temporary
//! file is made new (`O_EXCL`, `O_NOFOLLOW`: never written through a link planted at its
//! name); the rename replaces whatever is at the name, a link included, never its target.

use std::ffi::OsString;
use std::io::{self, Write};
use std::path::Path;

/// Writes `bytes` to `path` through `.NAME.tmp` in the same folder (removed if it fails).
pub fn write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut name = OsString::from(".");
    name.push(path.file_name().unwrap_or_default());
    name.push(".tmp");
    let tmp = path.with_file_name(name);
    // A temporary file left by a killed writer (or a link put there) goes first: it is ours
    // to replace, and removing a link removes the link, not its target.
    let _ = std::fs::remove_file(&tmp);
    let written = crate::results_file::create_new_result_file(&tmp)
        .and_then(|mut file| file.write_all(bytes))
        .and_then(|()| std::fs::rename(&tmp, path));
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
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        // A folder that does not exist: an error, and nothing made.
        assert!(super::write(&dir.join("none").join("x"), b"x").is_err());
        // A link planted at the temporary name: replaced, its target untouched.
        let target = dir.join("target");
        std::fs::write(&target, b"keep").unwrap();
        std::os::unix::fs::symlink(&target, dir.join(".summary.json.tmp")).unwrap();
        super::write(&path, b"newer").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"keep");
        assert_eq!(std::fs::read(&path).unwrap(), b"newer");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
