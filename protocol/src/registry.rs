//! Where the host's run registry lives: a folder only its user can write, so that nobody else
//! can plant a record that makes `fleet run` or `fleet clean` signal a process or sweep a
//! domain. The manager checks the folder's owner and mode before it reads or writes it
//! (`fleet-manager/src/registry.rs`); this only says where it is, for the manager and the tests.

use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// The environment variable that chooses the registry folder (it gets the same checks).
pub const REGISTRY_ENV: &str = "FLEET_REGISTRY";

/// The registry folder: `$FLEET_REGISTRY`; else `$XDG_RUNTIME_DIR/fleet/registry` when that
/// runtime folder is set and is ours; else `/tmp/fleet-registry-<uid>`.
pub fn registry_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os(REGISTRY_ENV).filter(|d| !d.is_empty()) {
        return PathBuf::from(dir);
    }
    let uid = current_uid();
    if let Some(runtime) = std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from) {
        if runtime.is_absolute() && owned_dir(&runtime, uid) {
            return runtime.join("fleet").join("registry");
        }
    }
    PathBuf::from(format!("/tmp/fleet-registry-{uid}"))
}

/// The effective user id of this process.
pub fn current_uid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

fn owned_dir(path: &Path, uid: u32) -> bool {
    std::fs::symlink_metadata(path).is_ok_and(|m| m.is_dir() && m.uid() == uid)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_folder_is_per_user() {
        // FLEET_REGISTRY is not set in the unit tests' environment.
        if std::env::var_os(REGISTRY_ENV).is_none() && std::env::var_os("XDG_RUNTIME_DIR").is_none()
        {
            let uid = current_uid();
            assert_eq!(
                registry_dir(),
                PathBuf::from(format!("/tmp/fleet-registry-{uid}"))
            );
        }
    }
}
