//! Creating the iceoryx2 node of a fleet process, the same way in every process.

use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use thiserror::Error;

use crate::domain::{domain_config, DomainError};
use crate::services::Ipc;

#[derive(Debug, Error)]
pub enum NodeError {
    #[error(transparent)]
    Domain(#[from] DomainError),
    /// iceoryx2's own error is the source.
    #[error("cannot create iceoryx2 node '{name}' in domain '{domain}'")]
    Create {
        name: String,
        domain: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// A node named `name` in `domain`. iceoryx2's signal handling is off: every fleet process
/// handles SIGINT/SIGTERM itself (see [`crate::shutdown`]).
pub fn create_node(domain: &str, name: &str) -> Result<Node<Ipc>, NodeError> {
    let config = domain_config(domain)?;
    let fail = |source: Box<dyn std::error::Error + Send + Sync>| NodeError::Create {
        name: name.to_owned(),
        domain: domain.to_owned(),
        source,
    };
    let node_name = NodeName::new(name).map_err(|e| fail(Box::new(e)))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| fail(Box::new(e)))
}

/// Quietens iceoryx2's own logging (its "no config file" warning on every start) unless the
/// user asks for more with `IOX2_LOG_LEVEL`.
pub fn quiet_iceoryx2_logs() {
    set_log_level_from_env_or(LogLevel::Error);
}

/// Called by a process after its node is gone: if no node of `domain` remains (alive or
/// dead), removes the domain's global management segment, which iceoryx2 keeps one of per
/// prefix and never removes itself. So a sim and a controller started by hand leave nothing
/// in /dev/shm once both have stopped. (Under `fleet run` the manager cleans the domain.)
pub fn release_domain_if_unused(domain: &str) {
    let Ok(config) = crate::domain::domain_config(domain) else {
        return;
    };
    let mut nodes = 0;
    let _ = iceoryx2::node::Node::<Ipc>::list(&config, |_| {
        nodes += 1;
        CallbackProgression::Continue
    });
    if nodes == 0 {
        // SAFETY (iceoryx2's contract): no node of the domain exists, so no process uses it.
        let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<Ipc>(&config) };
    }
}
