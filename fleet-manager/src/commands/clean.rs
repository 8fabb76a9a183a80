//! `fleet clean`: remove what dead runs left behind — the registry's dead runs and the domains
//! of killed `fleet join`s (found by their files), or a named domain (for sims and controllers
//! started by hand and killed).

use anyhow::Result;
use fleet_protocol::domain::validate_domain;

use super::BadInput;
use crate::cleanup::{clean_domain, domain_in_use};
use crate::cli::CleanArgs;
use crate::escape::escaped;
use crate::join_domains::clean_dead_joins;
use crate::registry;

pub fn execute(args: &CleanArgs) -> Result<u8> {
    // Bad input is refused before anything is cleaned.
    for domain in &args.domain {
        validate_domain(domain)
            .map_err(|e| BadInput(format!("--domain: {}", escaped(&e.to_string()))))?;
    }
    for reaped in registry::reap_dead_runs()? {
        println!("{}", reaped.describe());
    }
    for (domain, cleaned) in clean_dead_joins(|_| true) {
        match cleaned {
            Some(c) => println!(
                "cleaned up after dead join {domain} ({} dead nodes, {} files)",
                c.dead_nodes, c.swept
            ),
            None => println!(
                "warning: dead join {domain}: its domain is still in use by live processes; \
                 left it alone"
            ),
        }
    }
    for domain in &args.domain {
        if let Some(run) = registry::live_runs()?.iter().find(|r| &r.domain == domain) {
            return Err(BadInput(format!(
                "domain '{domain}' belongs to live run {} (pid {}): it cleans up itself",
                escaped(&run.id),
                run.pid
            ))
            .into());
        }
        if domain_in_use(domain) {
            return Err(BadInput(format!(
                "domain '{domain}' has live processes: stop them first"
            ))
            .into());
        }
        let cleaned = clean_domain(domain);
        println!(
            "cleaned domain {domain} ({} dead nodes, {} files)",
            cleaned.dead_nodes, cleaned.swept
        );
    }
    Ok(0)
}
