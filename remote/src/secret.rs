//! The per-run secret: 32 random bytes from the OS as 64 lower-case hex digits, which a join
//! presents to the bridge (Zenoh's usrpwd). `fleet run` writes it where only its user can read
//! it (`<registry>/<run-id>.secret`, mode 0600) beside the bridge's users file
//! (`<run-id>.zenoh-users`: `fleet-join:<hex>`); a join reads it from there or from
//! `--secret-file`, which is refused if anyone but its owner may read it (as ssh does keys).

use std::fs::OpenOptions;
use std::io::Write;
use std::os::unix::fs::{MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::zconfig::JOIN_USER;

/// Hex digits of a secret.
pub const SECRET_HEX_LEN: usize = 64;

#[derive(Clone, PartialEq, Eq)]
pub struct Secret {
    hex: String,
}

impl std::fmt::Debug for Secret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Secret(…)")
    }
}

#[derive(Debug, Error)]
pub enum SecretError {
    #[error("cannot draw the run's secret from the OS: {0}")]
    Random(String),
    #[error("cannot write {}: {error}", path.display())]
    Write {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("cannot read the secret file {}: {error}", path.display())]
    Read { path: PathBuf, error: String },
    #[error(
        "the secret file {} may be read by others (mode {mode:04o}): make it private first \
         (chmod 600 {})",
        path.display(), path.display()
    )]
    Readable { path: PathBuf, mode: u32 },
    #[error("the secret file {} belongs to another user (uid {uid})", path.display())]
    NotOwned { path: PathBuf, uid: u32 },
    #[error(
        "the secret file {} does not hold a run's secret ({SECRET_HEX_LEN} hex digits)",
        path.display()
    )]
    Malformed { path: PathBuf },
}

impl Secret {
    /// A new secret from the OS's random source.
    pub fn generate() -> Result<Self, SecretError> {
        let mut bytes = [0u8; 32];
        getrandom::fill(&mut bytes).map_err(|e| SecretError::Random(e.to_string()))?;
        Ok(Self {
            hex: bytes.iter().map(|b| format!("{b:02x}")).collect(),
        })
    }

    /// A secret given as text (surrounding white space ignored).
    pub fn parse(text: &str) -> Option<Self> {
        let hex = text.trim();
        (hex.len() == SECRET_HEX_LEN && hex.bytes().all(|b| b.is_ascii_hexdigit())).then(|| Self {
            hex: hex.to_ascii_lowercase(),
        })
    }

    pub fn hex(&self) -> &str {
        &self.hex
    }

    /// Reads a secret file, refusing one that is not the user's own, or that its group or
    /// others may read, before anything is sent anywhere.
    pub fn read_file(path: &Path) -> Result<Self, SecretError> {
        let read_err = |error: String| SecretError::Read {
            path: path.to_owned(),
            error,
        };
        let meta = std::fs::metadata(path).map_err(|e| read_err(e.to_string()))?;
        let mode = meta.permissions().mode() & 0o7777;
        if mode & 0o077 != 0 {
            return Err(SecretError::Readable {
                path: path.to_owned(),
                mode,
            });
        }
        // SAFETY: geteuid has no preconditions.
        let me = unsafe { libc::geteuid() };
        if meta.uid() != me {
            return Err(SecretError::NotOwned {
                path: path.to_owned(),
                uid: meta.uid(),
            });
        }
        let text = fleet_protocol::scenario::read::read_bounded(path, 4096, "a secret file")
            .map_err(|e| read_err(e.to_string()))?;
        Self::parse(&text).ok_or_else(|| SecretError::Malformed {
            path: path.to_owned(),
        })
    }
}

/// The two files of a run's secret in the registry folder.
#[derive(Debug, Clone)]
pub struct SecretFiles {
    pub secret: PathBuf,
    pub users: PathBuf,
    /// Where the bridge listens (written once known): a join on this host finds the run's
    /// secret by its `--connect` endpoint.
    pub listen: PathBuf,
}

impl SecretFiles {
    /// `<dir>/<run>.secret`, `<dir>/<run>.zenoh-users` and `<dir>/<run>.listen`.
    pub fn of(dir: &Path, run: &str) -> Self {
        Self {
            secret: dir.join(format!("{run}.secret")),
            users: dir.join(format!("{run}.zenoh-users")),
            listen: dir.join(format!("{run}.listen")),
        }
    }

    /// Writes where the bridge listens.
    pub fn write_listen(&self, locator: &str) -> Result<(), SecretError> {
        write_private(&self.listen, &format!("{locator}\n"))
    }

    /// The secret of the live run in `dir` whose bridge listens on `endpoint` (same host, same
    /// user: `fleet join` without `--secret-file`).
    pub fn find(dir: &Path, endpoint: &str) -> Option<Secret> {
        let entries = std::fs::read_dir(dir).ok()?;
        for entry in entries.flatten() {
            let path = entry.path();
            if path.extension().and_then(|e| e.to_str()) != Some("listen") {
                continue;
            }
            // One unreadable entry (a run ending meanwhile) does not end the search.
            let Ok(listens) =
                fleet_protocol::scenario::read::read_bounded(&path, 4096, "a listen file")
            else {
                continue;
            };
            if listens.trim() == endpoint {
                if let Ok(secret) = Secret::read_file(&path.with_extension("secret")) {
                    return Some(secret);
                }
            }
        }
        None
    }

    /// Writes both (mode 0600, never over an existing file).
    pub fn write(&self, secret: &Secret) -> Result<(), SecretError> {
        write_private(&self.secret, &format!("{}\n", secret.hex()))?;
        if let Err(e) = write_private(&self.users, &format!("{JOIN_USER}:{}\n", secret.hex())) {
            let _ = std::fs::remove_file(&self.secret);
            return Err(e);
        }
        Ok(())
    }

    /// Removes both (missing ones are fine).
    pub fn remove(&self) {
        let _ = std::fs::remove_file(&self.secret);
        let _ = std::fs::remove_file(&self.users);
        let _ = std::fs::remove_file(&self.listen);
    }
}

fn write_private(path: &Path, text: &str) -> Result<(), SecretError> {
    let err = |error| SecretError::Write {
        path: path.to_owned(),
        error,
    };
    let mut f = OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .custom_flags(libc::O_NOFOLLOW)
        .open(path)
        .map_err(err)?;
    f.write_all(text.as_bytes()).map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("fleet-secret-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn secrets_are_64_hex_digits_and_differ() {
        let (a, b) = (Secret::generate().unwrap(), Secret::generate().unwrap());
        assert_eq!(a.hex().len(), 64);
        assert!(a.hex().bytes().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
        assert_eq!(format!("{a:?}"), "Secret(…)", "never printed");
        assert_eq!(Secret::parse(&format!(" {}\n", a.hex())), Some(a));
        assert_eq!(Secret::parse("abc"), None);
        assert_eq!(Secret::parse(&"g".repeat(64)), None);
    }

    #[test]
    fn the_run_files_are_private_and_read_back() {
        let dir = scratch("files");
        let files = SecretFiles::of(&dir, "20261215-1-ab");
        let secret = Secret::generate().unwrap();
        files.write(&secret).unwrap();
        for f in [&files.secret, &files.users] {
            let mode = std::fs::metadata(f).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o600, "{}", f.display());
        }
        assert_eq!(
            std::fs::read_to_string(&files.users).unwrap(),
            format!("fleet-join:{}\n", secret.hex())
        );
        assert_eq!(Secret::read_file(&files.secret).unwrap(), secret);
        files.write_listen("tcp/127.0.0.1:5").unwrap();
        assert_eq!(
            SecretFiles::find(&dir, "tcp/127.0.0.1:5"),
            Some(secret.clone())
        );
        assert_eq!(SecretFiles::find(&dir, "tcp/127.0.0.1:6"), None);
        assert!(files.write(&secret).is_err(), "never over an existing file");
        files.remove();
        assert!(!files.secret.exists() && !files.users.exists() && !files.listen.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_secret_file_others_may_read_is_refused_naming_it() {
        let dir = scratch("mode");
        let f = dir.join("s");
        std::fs::write(&f, Secret::generate().unwrap().hex()).unwrap();
        for mode in [0o644, 0o640, 0o604] {
            std::fs::set_permissions(&f, std::fs::Permissions::from_mode(mode)).unwrap();
            let e = Secret::read_file(&f).unwrap_err();
            assert!(matches!(e, SecretError::Readable { .. }), "{mode:o}: {e}");
            assert!(e.to_string().contains("chmod 600"), "{e}");
        }
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o600)).unwrap();
        Secret::read_file(&f).unwrap();
        std::fs::write(&f, "not a secret").unwrap();
        assert!(matches!(
            Secret::read_file(&f),
            Err(SecretError::Malformed { .. })
        ));
        assert!(matches!(
            Secret::read_file(&dir.join("none")),
            Err(SecretError::Read { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
