//! A results folder belongs to one run at a time: the run holds an exclusive lock on
//! `.fleet.lock` in it for as long as it lives, a second run given the same folder is refused
//! naming the holder, and a folder that holds a finished run's results is not written over
//! unless the user says so (`--overwrite`, which first removes the files a run writes).

use std::fs::{self, File};
use std::io::{Read, Seek, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::commands::BadInput;
use crate::escape::escaped;

/// The lock file's name in the results folder.
pub const LOCK_FILE: &str = ".fleet.lock";

/// Files that say a run finished in the folder.
const RESULTS: &[&str] = &["summary.json", "trajectories.csv"];

/// What a run writes into its folder that a later run might not write again, removed by
/// `--overwrite` (and nothing else: the folder may be one the user keeps other things in),
/// besides the controllers' logs (`controller-e<epoch>.log`).
const RUN_FILES: &[&str] = &[
    "summary.json",
    "trajectories.csv",
    "trajectories.png",
    "errors.png",
    "events.jsonl",
    "sim-events.jsonl",
    "sim.log",
    "scenario.toml",
];

/// The claim on a results folder; the lock is released when it is dropped (or the process
/// ends, however it ends).
#[derive(Debug)]
pub struct OutDirLock {
    _file: File,
}

/// Creates `dir` if needed and claims it for run `run_id`: exit 2 if another live run holds
/// it, or if it holds a finished run's results and `overwrite` is not set.
pub fn claim(dir: &Path, run_id: &str, overwrite: bool) -> Result<OutDirLock> {
    let shown = || escaped(&dir.display().to_string()).into_owned();
    fs::create_dir_all(dir)
        .map_err(|e| BadInput(format!("cannot create the output folder {}: {e}", shown())))?;
    let path = dir.join(LOCK_FILE);
    let mut file = File::options()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
        .open(&path)
        .map_err(|e| BadInput(format!("cannot use the output folder {}: {e}", shown())))?;
    // SAFETY: flock takes a descriptor we own and plain flags.
    if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
        let mut holder = String::new();
        let _ = (&file).take(256).read_to_string(&mut holder);
        let holder = holder.trim();
        return Err(BadInput(format!(
            "the output folder {} is in use by another run ({}); wait for it or choose another \
             --out",
            shown(),
            if holder.is_empty() {
                "run id unknown".to_owned()
            } else {
                escaped(holder).into_owned()
            }
        ))
        .into());
    }
    if let Some(found) = RESULTS.iter().find(|f| dir.join(f).exists()) {
        if !overwrite {
            return Err(BadInput(format!(
                "the output folder {} holds a finished run's results ({found}); choose another \
                 --out, or pass --overwrite to replace them",
                shown()
            ))
            .into());
        }
        remove_run_files(dir)?;
    }
    let holder = format!("run {run_id}, pid {}\n", std::process::id());
    file.set_len(0)
        .and_then(|()| file.rewind())
        .and_then(|()| file.write_all(holder.as_bytes()))
        .with_context(|| format!("cannot write to the output folder {}", shown()))?;
    Ok(OutDirLock { _file: file })
}

/// Below this much free space, a failed run's message says the disk is full.
const LOW_SPACE_BYTES: u64 = 1 << 20;

/// A note for a failed run whose results folder is (nearly) out of space: the likely cause,
/// which the children may not have been able to write into their own logs.
pub fn space_note(dir: &Path) -> Option<String> {
    let path = std::ffi::CString::new(dir.as_os_str().as_encoded_bytes()).ok()?;
    // SAFETY: statvfs fills the zeroed struct we pass; the path is NUL-terminated.
    let mut fs: libc::statvfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statvfs(path.as_ptr(), &mut fs) } != 0 {
        return None;
    }
    let free = fs.f_bavail as u64 * fs.f_frsize as u64;
    (free < LOW_SPACE_BYTES).then(|| {
        format!(
            "the results folder {} is out of space ({} KiB free on its file system): the \
             processes could not write their results (or their logs); what could be written is \
             there",
            escaped(&dir.display().to_string()),
            free / 1024
        )
    })
}

/// Removes a previous run's files (`--overwrite`), so that nothing of it mixes with the new
/// run's (a run without trajectories.csv would otherwise leave the old one beside its summary).
fn remove_run_files(dir: &Path) -> Result<()> {
    let per_epoch_files = fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| {
            (n.starts_with("controller-e") && n.ends_with(".log"))
                || (n.starts_with("scenario-e") && n.ends_with(".toml"))
        });
    let names: Vec<String> = RUN_FILES
        .iter()
        .map(|n| n.to_string())
        .chain(per_epoch_files)
        .collect();
    for name in names {
        let path: PathBuf = dir.join(name);
        match fs::remove_file(&path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                return Err(e)
                    .with_context(|| format!("--overwrite: cannot remove {}", path.display()))
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("fleet-out-dir-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn a_held_folder_is_refused_naming_the_holder_and_free_again_after() {
        let dir = scratch("held");
        let first = claim(&dir, "run-a", false).unwrap();
        let err = claim(&dir, "run-b", false).unwrap_err().to_string();
        assert!(
            err.contains("in use by another run (run run-a, pid"),
            "{err}"
        );
        drop(first);
        claim(&dir, "run-b", false).unwrap();
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn finished_results_need_overwrite_which_removes_only_run_files() {
        let dir = scratch("finished");
        fs::create_dir_all(&dir).unwrap();
        fs::write(dir.join("summary.json"), "{}").unwrap();
        fs::write(dir.join("notes.txt"), "mine").unwrap();
        fs::write(dir.join("controller-e2.log"), "old").unwrap();
        let err = claim(&dir, "run-a", false).unwrap_err().to_string();
        assert!(
            err.contains("finished run's results (summary.json)"),
            "{err}"
        );
        let lock = claim(&dir, "run-a", true).unwrap();
        assert!(!dir.join("summary.json").exists());
        assert!(!dir.join("controller-e2.log").exists());
        assert!(dir.join("notes.txt").exists());
        drop(lock);
        fs::remove_dir_all(&dir).unwrap();
    }
}
