//! `fleet clean`: remove what dead runs left behind — the registry's dead runs, or a named
//! domain (for sims and controllers started by hand and killed).

use anyhow::Result;
use fleet_protocol::domain::validate_domain;

use super::BadInput;
use crate::cleanup::{clean_domain, domain_in_use};
use crate::cli::CleanArgs;
use crate::escape::escaped;
use crate::registry;

pub fn execute(args: &CleanArgs) -> Result<u8> {
    for reaped in registry::reap_dead_runs()? {
        println!("{}", reaped.describe());
    }
    for domain in &args.domain {
        validate_domain(domain)
            .map_err(|e| BadInput(format!("--domain: {}", escaped(&e.to_string()))))?;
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
