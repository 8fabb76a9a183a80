//! A results folder belongs to one run at a time: the run holds an exclusive lock on
//! `.fleet.lock` in it for as long as it lives, a second run given the same folder is refused
//! naming the holder, and a folder that holds a finished run's results is not written over
//! unless the user says so (`--overwrite`, which first removes the files a run writes).
//!
//! The run removes the lock file when it ends, however it ends short of SIGKILL (a finished
//! run's folder holds its results, not a lock). The holder unlinks it while it still holds
//! the lock, and a claimer that got the lock checks that the file it locked is still the one
//! at the path (same device and inode) and tries again if not: a claimer that opened the file
//! just before the holder removed it locks a file no one else can find, and must not count
//! that as the folder's lock. A file left by a killed run is locked by no one and claimed as
//! before.

use std::fs::{self, File};
use std::io::{Read, Seek, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::{DirBuilderExt, MetadataExt, OpenOptionsExt};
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
/// besides the controllers' logs (`controller-e<epoch>.log`, and `.log.1` where a log was
/// rotated).
const RUN_FILES: &[&str] = &[
    "summary.json",
    "trajectories.csv",
    "trajectories.png",
    "errors.png",
    "events.jsonl",
    "sim-events.jsonl",
    "sim.log",
    "sim.log.1",
    "scenario.toml",
];

/// The claim on a results folder; the lock is released and its file removed when it is
/// dropped (the lock alone when the process ends otherwise, e.g. killed).
#[derive(Debug)]
pub struct OutDirLock {
    file: File,
    path: PathBuf,
}

impl Drop for OutDirLock {
    /// Removes the lock file while the lock is still held (the module's documentation says
    /// why a claimer then cannot mistake the removed file for the folder's lock).
    fn drop(&mut self) {
        if same_file(&self.file, &self.path) {
            let _ = fs::remove_file(&self.path);
        }
    }
}

/// Whether `path` names the very file `file` is open on (not removed, not replaced).
fn same_file(file: &File, path: &Path) -> bool {
    match (file.metadata(), fs::symlink_metadata(path)) {
        (Ok(open), Ok(named)) => open.dev() == named.dev() && open.ino() == named.ino(),
        _ => false,
    }
}

/// How often a claim opens the lock file again when the holder removed it under the claim
/// (each time means another run ended in between: a few at most).
const CLAIM_TRIES: usize = 100;

/// Creates `dir` if needed and claims it for run `run_id`: exit 2 if another live run holds
/// it, or if it holds a finished run's results and `overwrite` is not set.
pub fn claim(dir: &Path, run_id: &str, overwrite: bool) -> Result<OutDirLock> {
    let shown = || escaped(&dir.display().to_string()).into_owned();
    // 0755 whatever the umask allows beyond it: a folder the run made is never one it refuses.
    fs::DirBuilder::new()
        .recursive(true)
        .mode(0o755)
        .create(dir)
        .map_err(|e| BadInput(format!("cannot create the output folder {}: {e}", shown())))?;
    check_private(dir, &shown())?;
    let path = dir.join(LOCK_FILE);
    let mut lock = None;
    for _ in 0..CLAIM_TRIES {
        let file = File::options()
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
                "the output folder {} is in use by another run ({}); wait for it or choose \
                 another --out",
                shown(),
                if holder.is_empty() {
                    "run id unknown".to_owned()
                } else {
                    escaped(holder).into_owned()
                }
            ))
            .into());
        }
        // Locked; but a run that ended between our open and our lock removed the file we
        // hold: then it is no one's lock, and the next open makes the folder's.
        if same_file(&file, &path) {
            lock = Some(OutDirLock {
                file,
                path: path.clone(),
            });
            break;
        }
    }
    let Some(mut lock) = lock else {
        return Err(anyhow::anyhow!(
            "cannot claim the output folder {}: its lock file was removed under each of {} \
             tries",
            shown(),
            CLAIM_TRIES
        ));
    };
    // From here on an error drops the claim, which removes the lock file again: a refused
    // run leaves nothing of its own in the folder.
    check_no_links(dir, &shown())?;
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
    let file = &mut lock.file;
    file.set_len(0)
        .and_then(|()| file.rewind())
        .and_then(|()| file.write_all(holder.as_bytes()))
        .with_context(|| format!("cannot write to the output folder {}", shown()))?;
    Ok(lock)
}

/// A folder a command writes results into without claiming it (`fleet join --out`): ours,
/// writable by no one else, and no link or non-file at a name a run writes (exit 2 otherwise).
pub fn check_folder(dir: &Path) -> Result<()> {
    let shown = escaped(&dir.display().to_string()).into_owned();
    check_private(dir, &shown)?;
    check_no_links(dir, &shown)
}

/// The folder must be ours and writable by no one else, as OpenSSH asks of `~/.ssh`: another
/// user who can write it could put a link at a name the run writes (`sim.log` → a file of
/// ours) between our check and our write.
fn check_private(dir: &Path, shown: &str) -> Result<()> {
    let meta = fs::metadata(dir)
        .map_err(|e| BadInput(format!("cannot use the output folder {shown}: {e}")))?;
    if !meta.is_dir() {
        return Err(BadInput(format!("the output folder {shown} is not a folder")).into());
    }
    let uid = fleet_protocol::registry::current_uid();
    if meta.uid() != uid {
        return Err(BadInput(format!(
            "the output folder {shown} is owned by uid {}, not by you (uid {uid}): a run writes \
             only into a folder of its user's; choose another --out",
            meta.uid()
        ))
        .into());
    }
    let mode = meta.mode() & 0o7777;
    if mode & 0o022 != 0 {
        return Err(BadInput(format!(
            "the output folder {shown} can be written by others (mode {mode:03o}), who could put \
             links in it for the run to write through: `chmod go-w` it or choose another --out"
        ))
        .into());
    }
    Ok(())
}

/// A name the run writes must not be a link or anything but a regular file: the run would
/// write through it (truncating the link's target, or creating a file where a dangling one
/// points). Refused, naming it, rather than removed: the user put it there.
fn check_no_links(dir: &Path, shown: &str) -> Result<()> {
    let entries = fs::read_dir(dir)
        .map_err(|e| BadInput(format!("cannot read the output folder {shown}: {e}")))?;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if !is_run_file(&name) {
            continue;
        }
        let Ok(kind) = entry.file_type() else {
            continue;
        };
        let what = if kind.is_symlink() {
            "a symbolic link"
        } else if kind.is_file() {
            continue;
        } else {
            "not a regular file"
        };
        return Err(BadInput(format!(
            "the output folder {shown} holds {}, which is {what}: a run does not write through \
             links or into anything but its own files; remove it or choose another --out",
            escaped(&name)
        ))
        .into());
    }
    Ok(())
}

/// Whether `name` is one a run writes into its folder.
fn is_run_file(name: &str) -> bool {
    RUN_FILES.contains(&name)
        || (name.starts_with("controller-e")
            && (name.ends_with(".log") || name.ends_with(".log.1")))
        || (name.starts_with("scenario-e") && name.ends_with(".toml"))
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
        .filter(|n| is_run_file(n) && !RUN_FILES.contains(&n.as_str()));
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
        assert!(dir.join(LOCK_FILE).exists(), "held: the lock file is there");
        let err = claim(&dir, "run-b", false).unwrap_err().to_string();
        assert!(
            err.contains("in use by another run (run run-a, pid"),
            "{err}"
        );
        assert!(
            dir.join(LOCK_FILE).exists(),
            "a refused claim leaves the holder's file"
        );
        drop(first);
        assert!(!dir.join(LOCK_FILE).exists(), "released: the file is gone");
        let second = claim(&dir, "run-b", false).unwrap();
        assert!(claim(&dir, "run-c", false).is_err(), "and it is held again");
        drop(second);
        assert!(!dir.join(LOCK_FILE).exists());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_lock_file_removed_by_its_holder_is_no_ones_lock() {
        let dir = scratch("stale");
        let first = claim(&dir, "run-a", false).unwrap();
        // A claimer that opened the file just before the holder removed it...
        let late = File::open(dir.join(LOCK_FILE)).unwrap();
        drop(first);
        // ...gets the lock on a file no one can find any more: not the folder's.
        // SAFETY: flock takes a descriptor we own and plain flags.
        assert_eq!(
            unsafe { libc::flock(late.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) },
            0
        );
        assert!(!same_file(&late, &dir.join(LOCK_FILE)));
        // The folder's lock is the file at the path, and the next claim makes and holds it.
        let next = claim(&dir, "run-b", false).unwrap();
        assert!(same_file(&next.file, &dir.join(LOCK_FILE)));
        assert!(claim(&dir, "run-c", false).is_err());
        drop((late, next));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_file_left_by_a_killed_run_is_claimed() {
        let dir = scratch("killed");
        fs::create_dir_all(&dir).unwrap();
        fs::write(dir.join(LOCK_FILE), "run gone, pid 1\n").unwrap();
        let lock = claim(&dir, "run-a", false).unwrap();
        assert_eq!(
            fs::read_to_string(dir.join(LOCK_FILE)).unwrap(),
            format!("run run-a, pid {}\n", std::process::id())
        );
        drop(lock);
        assert!(!dir.join(LOCK_FILE).exists());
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
        assert!(
            !dir.join(LOCK_FILE).exists(),
            "a refused claim leaves no lock file in a finished run's folder"
        );
        let lock = claim(&dir, "run-a", true).unwrap();
        assert!(!dir.join("summary.json").exists());
        assert!(!dir.join("controller-e2.log").exists());
        assert!(dir.join("notes.txt").exists());
        drop(lock);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_folder_others_can_write_or_another_users_is_refused() {
        use std::os::unix::fs::PermissionsExt;
        let dir = scratch("shared");
        fs::create_dir_all(&dir).unwrap();
        for mode in [0o777, 0o775, 0o1777] {
            fs::set_permissions(&dir, fs::Permissions::from_mode(mode)).unwrap();
            let err = claim(&dir, "run-a", false).unwrap_err().to_string();
            assert!(err.contains("can be written by others"), "{mode:o}: {err}");
            assert!(!dir.join(LOCK_FILE).exists(), "nothing made in it");
        }
        fs::set_permissions(&dir, fs::Permissions::from_mode(0o755)).unwrap();
        drop(claim(&dir, "run-a", false).unwrap());
        // Another user's folder (only root can make one here).
        if fleet_protocol::registry::current_uid() == 0 {
            let c = std::ffi::CString::new(dir.to_str().unwrap()).unwrap();
            // SAFETY: a valid path and plain ids.
            assert_eq!(unsafe { libc::chown(c.as_ptr(), 4242, 4242) }, 0);
            let err = claim(&dir, "run-a", false).unwrap_err().to_string();
            assert!(err.contains("owned by uid 4242, not by you"), "{err}");
        }
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn links_at_the_names_a_run_writes_are_refused_and_left_alone() {
        let dir = scratch("links");
        fs::create_dir_all(&dir).unwrap();
        let target = dir.with_extension("target");
        fs::write(&target, "keep").unwrap();
        for name in ["sim.log", "controller-e1.log", "summary.json"] {
            std::os::unix::fs::symlink(&target, dir.join(name)).unwrap();
            for overwrite in [false, true] {
                let err = claim(&dir, "run-a", overwrite).unwrap_err().to_string();
                assert!(
                    err.contains(&format!("holds {name}, which is a symbolic link")),
                    "{err}"
                );
            }
            assert!(
                fs::symlink_metadata(dir.join(name)).is_ok(),
                "the link stays"
            );
            fs::remove_file(dir.join(name)).unwrap();
        }
        assert_eq!(fs::read_to_string(&target).unwrap(), "keep");
        // A link of another name is the user's business.
        std::os::unix::fs::symlink(&target, dir.join("notes")).unwrap();
        drop(claim(&dir, "run-a", false).unwrap());
        fs::remove_dir_all(&dir).unwrap();
        fs::remove_file(&target).unwrap();
    }
}
