//! Every service of a run: its name and its settings, built in exactly one place.
//!
//! iceoryx2's `open_or_create` treats settings as minimums, so the sim, the controllers and the
//! manager all call these functions rather than spelling the settings themselves.

use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe, request_response};
use thiserror::Error;

use crate::wire::{
    CommandHeader, ControlRequest, DescriptionHeader, HandoverHeader, RobotCommand, RobotState,
    RunStatus, StateHeader, SwapReply, SwapRequest,
};

/// The iceoryx2 service flavour every fleet process uses: inter-process, single-threaded ports.
pub type Ipc = ipc::Service;

/// Sim → controllers: the fleet's state, one sample per control tick.
pub const STATE_SERVICE: &str = "fleet/state";
/// Controllers → sim: one command per robot, one sample per control tick.
pub const COMMAND_SERVICE: &str = "fleet/commands";
/// Sim → controllers: "a state sample is waiting".
pub const STATE_READY_EVENT: &str = "fleet/state-ready";
/// Controllers → sim: "a command sample is waiting".
pub const COMMANDS_READY_EVENT: &str = "fleet/commands-ready";
/// Sim → manager: run progress.
pub const STATUS_SERVICE: &str = "fleet/status";
/// Manager → sim: activate an epoch.
pub const CONTROL_SERVICE: &str = "fleet/control";
/// Old controller → new controller: the frozen task state of a live swap.
pub const HANDOVER_SERVICE: &str = "fleet/handover";
/// Sim → controllers: the fleet description (the resolved scenario as JSON), once, at start.
pub const DESCRIPTION_SERVICE: &str = "fleet/description";
/// `fleet swap` → manager: request-response.
pub const SWAP_SERVICE: &str = "fleet/swap";

/// Publishers the command service admits: the active controller, a standby during a live swap,
/// and spare room so that a rogue publisher is seen and refused by epoch, not by a full service.
pub const MAX_COMMAND_PUBLISHERS: usize = 4;
/// Subscribers of the state service: the active and the standby controller, plus tools.
pub const MAX_STATE_SUBSCRIBERS: usize = 4;
/// Nodes that may take part in one service.
pub const MAX_NODES: usize = 16;

pub type StateService = publish_subscribe::PortFactory<Ipc, [RobotState], StateHeader>;
pub type CommandService = publish_subscribe::PortFactory<Ipc, [RobotCommand], CommandHeader>;
pub type StatusService = publish_subscribe::PortFactory<Ipc, RunStatus, ()>;
pub type ControlService = publish_subscribe::PortFactory<Ipc, ControlRequest, ()>;
pub type HandoverService = publish_subscribe::PortFactory<Ipc, [u8], HandoverHeader>;
pub type DescriptionService = publish_subscribe::PortFactory<Ipc, [u8], DescriptionHeader>;
pub type SwapService = request_response::PortFactory<Ipc, SwapRequest, (), SwapReply, ()>;
pub type EventService = event::PortFactory<Ipc>;

/// Why a service could not be opened; iceoryx2's own error is the source.
#[derive(Debug, Error)]
pub enum ServiceError {
    #[error("cannot open iceoryx2 service '{service}'")]
    Open {
        service: &'static str,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

fn open_failed<E>(service: &'static str) -> impl FnOnce(E) -> ServiceError
where
    E: std::error::Error + Send + Sync + 'static,
{
    move |e| ServiceError::Open {
        service,
        source: Box::new(e),
    }
}

fn name(service: &'static str) -> Result<ServiceName, ServiceError> {
    ServiceName::new(service).map_err(open_failed(service))
}

/// The state service. One publisher (the sim): a second sim in the same domain is refused.
/// History 1: a controller that subscribes late receives the newest state.
pub fn state_service(node: &Node<Ipc>) -> Result<StateService, ServiceError> {
    node.service_builder(&name(STATE_SERVICE)?)
        .publish_subscribe::<[RobotState]>()
        .user_header::<StateHeader>()
        .max_publishers(1)
        .max_subscribers(MAX_STATE_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .subscriber_max_buffer_size(2)
        // A controller that starts mid-run (a restart, a standby) gets the newest state at once.
        .history_size(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(open_failed(STATE_SERVICE))
}

/// The command service. Overflow overwrites the oldest sample, so a flooding publisher can
/// never make the sim wait.
pub fn command_service(node: &Node<Ipc>) -> Result<CommandService, ServiceError> {
    node.service_builder(&name(COMMAND_SERVICE)?)
        .publish_subscribe::<[RobotCommand]>()
        .user_header::<CommandHeader>()
        .max_publishers(MAX_COMMAND_PUBLISHERS)
        .max_subscribers(2)
        .max_nodes(MAX_NODES)
        .subscriber_max_buffer_size(8)
        .history_size(0)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(open_failed(COMMAND_SERVICE))
}

/// The run-status service. History 1, so a manager that subscribes late sees the newest status.
pub fn status_service(node: &Node<Ipc>) -> Result<StatusService, ServiceError> {
    node.service_builder(&name(STATUS_SERVICE)?)
        .publish_subscribe::<RunStatus>()
        .max_publishers(1)
        .max_subscribers(4)
        .max_nodes(MAX_NODES)
        .subscriber_max_buffer_size(1)
        .history_size(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(open_failed(STATUS_SERVICE))
}

/// Manager → sim requests. The sim drains it every tick; history 1 so that a request sent
/// before the sim subscribed still reaches it (requests carry ids: a repeat is harmless).
pub fn control_service(node: &Node<Ipc>) -> Result<ControlService, ServiceError> {
    node.service_builder(&name(CONTROL_SERVICE)?)
        .publish_subscribe::<ControlRequest>()
        .max_publishers(2)
        .max_subscribers(2)
        .max_nodes(MAX_NODES)
        .subscriber_max_buffer_size(8)
        .history_size(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(open_failed(CONTROL_SERVICE))
}

/// The handover of a live swap. History 1: the new controller may subscribe after the old one
/// froze its state.
pub fn handover_service(node: &Node<Ipc>) -> Result<HandoverService, ServiceError> {
    node.service_builder(&name(HANDOVER_SERVICE)?)
        .publish_subscribe::<[u8]>()
        .user_header::<HandoverHeader>()
        .max_publishers(MAX_COMMAND_PUBLISHERS)
        .max_subscribers(MAX_STATE_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .subscriber_max_buffer_size(2)
        .history_size(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(open_failed(HANDOVER_SERVICE))
}

/// The fleet description. One publisher (the sim), history 1: every controller, whenever it
/// starts, receives the one sample the sim published before tick 0.
pub fn description_service(node: &Node<Ipc>) -> Result<DescriptionService, ServiceError> {
    node.service_builder(&name(DESCRIPTION_SERVICE)?)
        .publish_subscribe::<[u8]>()
        .user_header::<DescriptionHeader>()
        .max_publishers(1)
        .max_subscribers(MAX_STATE_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .subscriber_max_buffer_size(1)
        .history_size(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(open_failed(DESCRIPTION_SERVICE))
}

/// `fleet swap`'s requests to the manager of a run.
pub fn swap_service(node: &Node<Ipc>) -> Result<SwapService, ServiceError> {
    node.service_builder(&name(SWAP_SERVICE)?)
        .request_response::<SwapRequest, SwapReply>()
        .max_servers(1)
        .max_clients(4)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(open_failed(SWAP_SERVICE))
}

fn event_service(node: &Node<Ipc>, service: &'static str) -> Result<EventService, ServiceError> {
    node.service_builder(&name(service)?)
        .event()
        .max_notifiers(MAX_COMMAND_PUBLISHERS + 2)
        .max_listeners(MAX_STATE_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(open_failed(service))
}

/// "A state sample is waiting" (sim notifies, controllers listen).
pub fn state_ready_event(node: &Node<Ipc>) -> Result<EventService, ServiceError> {
    event_service(node, STATE_READY_EVENT)
}

/// "A command sample is waiting" (controllers notify, the sim listens).
pub fn commands_ready_event(node: &Node<Ipc>) -> Result<EventService, ServiceError> {
    event_service(node, COMMANDS_READY_EVENT)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::create_node;

    /// Every process opens the services through these functions: a second node opening them
    /// gets the same settings, and the limits the protocol relies on hold.
    #[test]
    fn services_open_alike_from_two_nodes_with_the_protocol_limits() {
        let domain = format!("svc-test-{}", std::process::id());
        {
            let a = create_node(&domain, "a").unwrap();
            let b = create_node(&domain, "b").unwrap();
            let (sa, sb) = (state_service(&a).unwrap(), state_service(&b).unwrap());
            let (ca, cb) = (command_service(&a).unwrap(), command_service(&b).unwrap());
            let (st, stb) = (sa.static_config(), sb.static_config());
            assert_eq!(st.max_publishers(), 1);
            assert_eq!(st.max_subscribers(), stb.max_subscribers());
            assert_eq!(
                ca.static_config().max_publishers(),
                cb.static_config().max_publishers()
            );
            // Active controller, standby, and at least one more to be refused by epoch.
            assert!(ca.static_config().max_publishers() >= 3);
            assert!(st.max_subscribers() >= 2, "active and standby controller");
            status_service(&a).unwrap();
            state_ready_event(&a).unwrap();
            commands_ready_event(&b).unwrap();
        }
        assert_nothing_left(&domain);
    }

    /// iceoryx2's error is kept as the source (`{:#}` shows it), not flattened to a string.
    #[test]
    fn an_open_failure_keeps_the_iceoryx2_error_as_its_source() {
        let domain = format!("svc-error-test-{}", std::process::id());
        {
            let node = create_node(&domain, "a").unwrap();
            let _other_type = node
                .service_builder(&name(STATE_SERVICE).unwrap())
                .publish_subscribe::<u64>()
                .open_or_create()
                .unwrap();
            let e = state_service(&node).unwrap_err();
            assert_eq!(e.to_string(), "cannot open iceoryx2 service 'fleet/state'");
            let source = std::error::Error::source(&e).expect("iceoryx2's error");
            assert!(source.to_string().contains("IncompatibleTypes"), "{source}");
        }
        assert_nothing_left(&domain);
    }

    /// Removes the test domain's management segment (its nodes are gone) and checks that no
    /// file of the domain is left in /dev/shm.
    fn assert_nothing_left(domain: &str) {
        let config = crate::domain::domain_config(domain).unwrap();
        // SAFETY: every node of this test's own domain is gone.
        unsafe { iceoryx2::testing::remove_global_mgmt_segment::<Ipc>(&config) }.unwrap();
        let left = crate::domain::DomainFiles::of(domain).existing();
        assert!(left.is_empty(), "services left files behind: {left:?}");
    }
}
