//! Domains: each run gets its own iceoryx2 file prefix, so runs on one host never see each other.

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

/// The file prefix of a domain: every /dev/shm file and iceoryx2 node file of the domain
/// starts with it.
pub fn domain_prefix(domain: &str) -> String {
    format!("fleet_{domain}_")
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
    fn good_domains_get_their_own_prefix() {
        let config = domain_config("run-42_a").unwrap();
        assert_eq!(config.global.prefix.as_str(), "fleet_run-42_a_");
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
