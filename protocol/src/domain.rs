//! Domains: each run gets its own iceoryx2 file prefix, so runs on one host never see each other.

use std::path::{Path, PathBuf};

use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, SemanticString};
use thiserror::Error;

/// Longest domain name accepted (the prefix must fit in a file name with room for iceoryx2's
/// own suffixes).
pub const MAX_DOMAIN_LEN: usize = 48;

#[derive(Debug, Error, PartialEq, Eq)]
pub enum DomainError {
    #[error("domain name is empty")]
    Empty,
    #[error("domain name '{0}' is longer than {MAX_DOMAIN_LEN} characters")]
    TooLong(String),
    #[error("domain name '{0}' may contain only ASCII letters, digits, '-' and '_'")]
    BadCharacter(String),
}

/// Checks a domain name given on a command line.
pub fn validate_domain(domain: &str) -> Result<(), DomainError> {
    if domain.is_empty() {
        return Err(DomainError::Empty);
    }
    if domain.len() > MAX_DOMAIN_LEN {
        return Err(DomainError::TooLong(domain.to_owned()));
    }
    if !domain
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(DomainError::BadCharacter(domain.to_owned()));
    }
    Ok(())
}

/// What every domain's file prefix starts with.
pub const PREFIX_START: &str = "fleet_";

/// What ends the domain's name in its file prefix: a character no domain name may contain, so
/// that no domain's prefix is the start of another's (`fleet_P.` does not start
/// `fleet_P_x.…`, as `fleet_P_` started `fleet_P_x_…`) and a file's domain is read back
/// exactly ([`domain_of_file`]).
pub const PREFIX_END: char = '.';

/// The file prefix of a domain: every /dev/shm file and iceoryx2 node file of the domain
/// starts with it (`fleet_<domain>.`).
pub fn domain_prefix(domain: &str) -> String {
    format!("{PREFIX_START}{domain}{PREFIX_END}")
}

/// The domain whose prefix the file name `name` carries, if it carries one.
pub fn domain_of_file(name: &str) -> Option<&str> {
    let (domain, _) = name.strip_prefix(PREFIX_START)?.split_once(PREFIX_END)?;
    validate_domain(domain).ok().map(|()| domain)
}

/// Whether `path` is of a kind iceoryx2 makes in its folders: a regular file or a socket,
/// never a folder or a link (a results folder named `fleet_<domain>.out` is not the domain's).
pub fn is_iceoryx2_kind(path: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::symlink_metadata(path)
        .is_ok_and(|m| m.file_type().is_file() || m.file_type().is_socket())
}

/// Where iceoryx2 keeps its shared memory with the default configuration.
pub const SHM_DIR: &str = "/dev/shm";

/// Where the files of a domain live, the one statement of iceoryx2's file layout (0.10, the
/// default configuration) for everything that looks for them (cleanup, resource sampling,
/// the tests' leftover checks): shared memory in [`SHM_DIR`]; event sockets at iceoryx2's
/// root (`/tmp/iceoryx2`); service files in `root/services`; node files in `root/nodes`, and
/// inside node folders (named by node id alone). Each of those entries is a file or a socket
/// whose name starts with the domain's [`domain_prefix`]; iceoryx2's only folders are the node
/// folders.
#[derive(Debug, Clone)]
pub struct DomainFiles {
    pub prefix: String,
    /// The folders whose entries carrying the prefix belong to the domain.
    pub folders: Vec<PathBuf>,
    /// The folder of node folders, whose files carrying the prefix belong to the domain.
    pub nodes: PathBuf,
}

impl DomainFiles {
    pub fn of(domain: &str) -> Self {
        let root = domain_config(domain).map_or_else(
            |_| PathBuf::from("/tmp/iceoryx2"),
            |c| PathBuf::from(c.global.root_path().to_string()),
        );
        Self {
            prefix: domain_prefix(domain),
            folders: vec![
                PathBuf::from(SHM_DIR),
                root.clone(),
                root.join("services"),
                root.join("nodes"),
            ],
            nodes: root.join("nodes"),
        }
    }

    /// Whether a file name carries the domain's prefix (and so no other domain's).
    pub fn owns(&self, name: &std::ffi::OsStr) -> bool {
        name.to_string_lossy().starts_with(&self.prefix)
    }

    /// Whether `path` is one of the domain's files: its name carries the prefix and it is of
    /// a kind iceoryx2 makes.
    pub fn holds(&self, path: &Path) -> bool {
        path.file_name().is_some_and(|n| self.owns(n)) && is_iceoryx2_kind(path)
    }

    /// The node folders (named by node id: whether one is the domain's is in its files).
    pub fn node_folders(&self) -> Vec<PathBuf> {
        entries(&self.nodes).filter(|p| p.is_dir()).collect()
    }

    /// Every file and folder of the domain that exists now.
    pub fn existing(&self) -> Vec<PathBuf> {
        let mut found: Vec<PathBuf> = self
            .folders
            .iter()
            .chain(self.node_folders().iter())
            .flat_map(|dir| entries(dir))
            .filter(|p| self.holds(p))
            .collect();
        found.dedup();
        found
    }
}

/// Every domain that has files on this host now (by the prefixes of iceoryx2's files, in the
/// folders of [`DomainFiles`]).
pub fn domains_with_files() -> std::collections::BTreeSet<String> {
    let layout = DomainFiles::of("any");
    layout
        .folders
        .iter()
        .chain(layout.node_folders().iter())
        .flat_map(|dir| entries(dir))
        .filter(|p| is_iceoryx2_kind(p))
        .filter_map(|p| {
            let name = p.file_name()?.to_string_lossy().into_owned();
            domain_of_file(&name).map(str::to_owned)
        })
        .collect()
}

fn entries(dir: &Path) -> impl Iterator<Item = PathBuf> {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
}

/// The iceoryx2 configuration of a domain: the defaults, with the domain's own prefix.
pub fn domain_config(domain: &str) -> Result<Config, DomainError> {
    validate_domain(domain)?;
    let mut config = Config::default();
    config.global.prefix = FileName::new(domain_prefix(domain).as_bytes())
        .map_err(|_| DomainError::BadCharacter(domain.to_owned()))?;
    Ok(config)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_domains_files_are_found_by_prefix_and_no_others() {
        let domain = format!("layout-test-{}", std::process::id());
        let files = DomainFiles::of(&domain);
        assert_eq!(files.folders[0], Path::new(SHM_DIR));
        assert!(files.folders.contains(&files.nodes));
        let mine = Path::new(SHM_DIR).join(format!("{}x.data", files.prefix));
        let other = Path::new(SHM_DIR).join(format!("{}x.data", domain_prefix("other-dom")));
        std::fs::write(&mine, b"").unwrap();
        std::fs::write(&other, b"").unwrap();
        let found = files.existing();
        std::fs::remove_file(&mine).unwrap();
        std::fs::remove_file(&other).unwrap();
        assert_eq!(found, [mine]);
        assert!(files.existing().is_empty());
    }

    #[test]
    fn good_domains_get_their_own_prefix() {
        let config = domain_config("run-42_a").unwrap();
        assert_eq!(config.global.prefix.as_str(), "fleet_run-42_a.");
    }

    #[test]
    fn no_domains_prefix_starts_another_domains_files() {
        // Domains may contain '_' and '-': the prefix ends in a character they cannot contain.
        let p = DomainFiles::of("P");
        for other in ["P_x", "P-x", "P_", "Px"] {
            let name = format!("{}abc.data", domain_prefix(other));
            assert!(!p.owns(name.as_ref()), "{name} is not P's");
            assert_eq!(domain_of_file(&name), Some(other));
        }
        assert!(p.owns(format!("{}abc.data", domain_prefix("P")).as_ref()));
        assert_eq!(domain_of_file("fleet_P.x_y.data"), Some("P"));
        assert_eq!(domain_of_file("fleet_P_results"), None);
        assert_eq!(domain_of_file("iox2_abc.data"), None);
        assert_eq!(domain_of_file("fleet_a b.data"), None);
        assert!(validate_domain(&format!("a{PREFIX_END}b")).is_err());
    }

    #[test]
    fn only_files_and_sockets_are_a_domains_never_folders_or_links() {
        let domain = format!("kinds-test-{}", std::process::id());
        let files = DomainFiles::of(&domain);
        let shm = Path::new(SHM_DIR);
        let file = shm.join(format!("{}x.data", files.prefix));
        let folder = shm.join(format!("{}results", files.prefix));
        let link = shm.join(format!("{}link", files.prefix));
        std::fs::write(&file, b"").unwrap();
        std::fs::create_dir(&folder).unwrap();
        std::os::unix::fs::symlink(&file, &link).unwrap();
        let found = files.existing();
        let present = domains_with_files();
        std::fs::remove_file(&link).unwrap();
        std::fs::remove_dir(&folder).unwrap();
        std::fs::remove_file(&file).unwrap();
        assert_eq!(found, [file]);
        assert!(present.contains(&domain), "{present:?}");
    }

    #[test]
    fn bad_domains_are_refused_with_the_reason() {
        assert_eq!(validate_domain(""), Err(DomainError::Empty));
        assert!(matches!(
            validate_domain("a/b"),
            Err(DomainError::BadCharacter(_))
        ));
        assert!(matches!(
            validate_domain("a b"),
            Err(DomainError::BadCharacter(_))
        ));
        let long = "x".repeat(MAX_DOMAIN_LEN + 1);
        assert!(matches!(
            validate_domain(&long),
            Err(DomainError::TooLong(_))
        ));
    }
}
