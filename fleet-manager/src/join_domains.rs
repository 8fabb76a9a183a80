//! The local domains of `fleet join`s: `j<pid>-<group>`, one per join process. A join killed
//! (`kill -9`) cannot clean its own domain, so its files are found by their names: the next
//! join of the group and `fleet clean` remove those of joins whose process is gone.

use std::path::Path;

use fleet_protocol::domain::{domains_with_files, MAX_DOMAIN_LEN};

use crate::cleanup::{clean_domain, domain_in_use, Cleaned};

/// The join's own domain: `j<pid>-<group>` (at most [`MAX_DOMAIN_LEN`] characters).
pub fn join_domain(group: &str, pid: u32) -> String {
    let mut d = format!("j{pid}-{group}");
    d.truncate(MAX_DOMAIN_LEN);
    d
}

/// The pid of the join whose domain `domain` is, if it is named as a join's.
fn join_pid(domain: &str) -> Option<u32> {
    let rest = domain.strip_prefix('j')?;
    let (digits, _group) = rest.split_once('-')?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// Whether `domain` is the domain of a join whose process is gone (and not this process's).
fn is_dead_join(domain: &str) -> bool {
    join_pid(domain).is_some_and(|pid| {
        pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists()
    })
}

/// Cleans the domains of dead joins that `wanted` accepts and no live process uses; returns
/// each domain found with its cleanup (`None`: a process of it is alive, left alone).
pub fn clean_dead_joins(wanted: impl Fn(&str) -> bool) -> Vec<(String, Option<Cleaned>)> {
    domains_with_files()
        .into_iter()
        .filter(|d| is_dead_join(d) && wanted(d))
        .map(|domain| {
            let cleaned = (!domain_in_use(&domain)).then(|| clean_domain(&domain));
            (domain, cleaned)
        })
        .collect()
}

/// Cleans the domains of this group's joins that were killed (before a join makes its own).
pub fn clean_dead_joins_of(group: &str) {
    clean_dead_joins(|domain| {
        join_pid(domain).is_some_and(|pid| join_domain(group, pid) == domain)
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_joins_domain_names_its_pid_and_nothing_else_does() {
        assert_eq!(join_domain("away", 42), "j42-away");
        assert_eq!(join_pid("j42-away"), Some(42));
        assert_eq!(join_pid("j42-a_b-c"), Some(42));
        for other in ["j-away", "jx42-away", "j42", "k42-away", "run-42", "j4 2-a"] {
            assert_eq!(join_pid(other), None, "{other}");
        }
        let long = join_domain(&"g".repeat(60), 7);
        assert_eq!(long.len(), MAX_DOMAIN_LEN);
        assert_eq!(join_pid(&long), Some(7));
    }

    #[test]
    fn only_a_join_whose_process_is_gone_is_dead() {
        assert!(!is_dead_join(&join_domain("g", std::process::id())));
        // pid 1 is always alive.
        assert!(!is_dead_join("j1-g"));
        let mut gone = std::process::Command::new("true").spawn().unwrap();
        let pid = gone.id();
        gone.wait().unwrap();
        assert!(is_dead_join(&join_domain("g", pid)));
        assert!(!is_dead_join("run-1"));
    }
}
