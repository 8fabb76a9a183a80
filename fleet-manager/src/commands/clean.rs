//! `fleet clean`: remove what dead runs left behind — the registry's dead runs, or a named
//! domain (for sims and controllers started by hand and killed).

use anyhow::Result;
use fleet_protocol::domain::domain_config;
use fleet_protocol::services::Ipc;
use iceoryx2::node::{Node, NodeState};
use iceoryx2::prelude::CallbackProgression;

use super::BadInput;
use crate::cleanup::clean_domain;
use crate::cli::CleanArgs;
use crate::registry;

pub fn execute(args: &CleanArgs) -> Result<u8> {
    for (record, cleaned) in registry::reap_dead_runs() {
        println!(
            "cleaned dead run {} ({} dead nodes, {} files)",
            record.id, cleaned.dead_nodes, cleaned.swept
        );
    }
    for domain in &args.domain {
        let config = domain_config(domain).map_err(|e| BadInput(format!("--domain: {e}")))?;
        let mut alive = 0;
        let _ = Node::<Ipc>::list(&config, |state| {
            if let NodeState::Alive(_) = state {
                alive += 1;
            }
            CallbackProgression::Continue
        });
        if alive > 0 {
            return Err(BadInput(format!(
                "domain '{domain}' has {alive} live process(es): stop them first"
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
