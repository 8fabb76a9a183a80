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
    RunStatus, StateHeader, SwapReply, SwapRequest, MAX_GROUPS,
};

/// The iceoryx2 service flavour every fleet process uses: inter-process, single-threaded ports.
pub type Ipc = ipc::Service;

/// Sim → controllers: the fleet's state, one sample per control tick.
pub const STATE_SERVICE: &str = "fleet/state";
/// Controllers → sim: one command per robot of a group, one sample per control tick. Each
/// controller group has its own: `fleet/commands/<group name>` ([`command_service_name`]).
pub const COMMAND_SERVICE: &str = "fleet/commands";
/// Sim → controllers: "a state sample is waiting".
pub const STATE_READY_EVENT: &str = "fleet/state-ready";
/// Controllers → sim: "a command sample is waiting".
pub const COMMANDS_READY_EVENT: &str = "fleet/commands-ready";
/// Sim → manager: run progress.
pub const STATUS_SERVICE: &str = "fleet/status";
/// Manager → sim: activate an epoch.
pub const CONTROL_SERVICE: &str = "fleet/control";
/// Old controller → new controller: the frozen task state of a live swap, per group:
/// `fleet/handover/<group name>` ([`handover_service_name`]).
pub const HANDOVER_SERVICE: &str = "fleet/handover";
/// Sim → controllers: the fleet description (the resolved scenario as JSON), once, at start.
pub const DESCRIPTION_SERVICE: &str = "fleet/description";
/// `fleet swap` → manager: request-response.
pub const SWAP_SERVICE: &str = "fleet/swap";

/// Publishers a group's command service admits: the active controller, a standby during a
/// live swap, and spare room so that a rogue publisher is seen and refused by epoch, not by a
/// full service.
pub const MAX_COMMAND_PUBLISHERS: usize = 4;
/// Subscribers of a group's handover service: the standby controller, plus spare room.
pub const MAX_HANDOVER_SUBSCRIBERS: usize = 4;
/// Subscribers of the description service: every group's active and standby controller at
/// start, a bridge, and tools (the sample is written once; the capacity costs address space).
pub const MAX_DESCRIPTION_SUBSCRIBERS: usize = 2 * MAX_GROUPS + 2;
/// Clients of `fleet/swap`: the `fleet swap`s that may wait for the manager at once.
pub const MAX_SWAP_CLIENTS: usize = 4;
/// Nodes that may take part in one service, at least.
pub const MAX_NODES: usize = 16;

/// Subscribers of the state service in a run of `groups` controller groups: per group the
/// active controller, a standby and a bridge, plus two tools.
pub const fn max_state_subscribers(groups: usize) -> usize {
    3 * groups + 2
}

/// Notifiers of the ready events in a run of `groups` groups: per group the active
/// controller, a standby, a bridge and a spare, plus the sim and one more.
pub const fn max_event_notifiers(groups: usize) -> usize {
    4 * groups + 2
}

/// Nodes that may take part in a run-wide service of a run of `groups` groups.
pub const fn max_nodes(groups: usize) -> usize {
    let n = 4 * groups + 8;
    if n > MAX_NODES {
        n
    } else {
        MAX_NODES
    }
}

/// Longest group name: it goes into service names and Zenoh keys.
pub const MAX_GROUP_NAME: usize = 32;

/// Whether `name` may name a controller group: 1 to [`MAX_GROUP_NAME`] characters of
/// `A-Z a-z 0-9 _ -`.
pub fn is_group_name(name: &str) -> bool {
    (1..=MAX_GROUP_NAME).contains(&name.len())
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

/// `fleet/commands/<group>`.
pub fn command_service_name(group: &str) -> String {
    format!("{COMMAND_SERVICE}/{group}")
}

/// `fleet/handover/<group>`.
pub fn handover_service_name(group: &str) -> String {
    format!("{HANDOVER_SERVICE}/{group}")
}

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
        service: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

fn open_failed<E>(service: &str) -> impl FnOnce(E) -> ServiceError + '_
where
    E: std::error::Error + Send + Sync + 'static,
{
    move |e| ServiceError::Open {
        service: service.to_owned(),
        source: Box::new(e),
    }
}

fn name(service: &str) -> Result<ServiceName, ServiceError> {
    ServiceName::new(service).map_err(open_failed(service))
}

/// The state service of a run of `groups` controller groups (the fleet description's
/// `groups`; 1 without `[[controllers]]`). One publisher (the sim): a second sim in the same
/// domain is refused. History 1: a controller that subscribes late receives the newest state.
pub fn state_service(node: &Node<Ipc>, groups: usize) -> Result<StateService, ServiceError> {
    node.service_builder(&name(STATE_SERVICE)?)
        .publish_subscribe::<[RobotState]>()
        .user_header::<StateHeader>()
        .max_publishers(1)
        .max_subscribers(max_state_subscribers(groups))
        .max_nodes(max_nodes(groups))
        .subscriber_max_buffer_size(2)
        // A controller that starts mid-run (a restart, a standby) gets the newest state at once.
        .history_size(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(open_failed(STATE_SERVICE))
}

/// The command service of the group named `group`. Overflow overwrites the oldest sample, so
/// a flooding publisher can never make the sim wait.
pub fn command_service(node: &Node<Ipc>, group: &str) -> Result<CommandService, ServiceError> {
    let service = command_service_name(group);
    node.service_builder(&name(&service)?)
        .publish_subscribe::<[RobotCommand]>()
        .user_header::<CommandHeader>()
        .max_publishers(MAX_COMMAND_PUBLISHERS)
        .max_subscribers(2)
        .max_nodes(MAX_NODES)
        .subscriber_max_buffer_size(8)
        .history_size(0)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(open_failed(&service))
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

/// The handover of a live swap of the group named `group`. History 1: the new controller may
/// subscribe after the old one froze its state.
pub fn handover_service(node: &Node<Ipc>, group: &str) -> Result<HandoverService, ServiceError> {
    let service = handover_service_name(group);
    node.service_builder(&name(&service)?)
        .publish_subscribe::<[u8]>()
        .user_header::<HandoverHeader>()
        .max_publishers(MAX_COMMAND_PUBLISHERS)
        .max_subscribers(MAX_HANDOVER_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .subscriber_max_buffer_size(2)
        .history_size(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(open_failed(&service))
}

/// The fleet description. One publisher (the sim), history 1: every controller, whenever it
/// starts, receives the one sample the sim published before tick 0.
pub fn description_service(node: &Node<Ipc>) -> Result<DescriptionService, ServiceError> {
    node.service_builder(&name(DESCRIPTION_SERVICE)?)
        .publish_subscribe::<[u8]>()
        .user_header::<DescriptionHeader>()
        .max_publishers(1)
        .max_subscribers(MAX_DESCRIPTION_SUBSCRIBERS)
        .max_nodes(max_nodes(MAX_GROUPS))
        .subscriber_max_buffer_size(1)
        .history_size(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(open_failed(DESCRIPTION_SERVICE))
}

/// Which end of `fleet/swap` opens it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SwapEnd {
    /// The manager: creates the service (or opens it).
    Server,
    /// `fleet swap`: only opens it (a run without the service is gone, or not serving yet).
    Client,
}

/// `fleet swap`'s requests to the manager of a run. A client slot is held for the whole wait
/// for the answer: more concurrent `fleet swap`s than [`MAX_SWAP_CLIENTS`] find the service
/// full (iceoryx2's `ExceedsMaxSupportedClients`, or `ExceedsMaxNumberOfNodes` for more than
/// [`MAX_NODES`] − 1) until one ends.
pub fn swap_service(node: &Node<Ipc>, end: SwapEnd) -> Result<SwapService, ServiceError> {
    let builder = node
        .service_builder(&name(SWAP_SERVICE)?)
        .request_response::<SwapRequest, SwapReply>()
        .max_servers(1)
        .max_clients(MAX_SWAP_CLIENTS)
        .max_nodes(MAX_NODES);
    match end {
        SwapEnd::Server => builder.open_or_create().map_err(open_failed(SWAP_SERVICE)),
        SwapEnd::Client => builder.open().map_err(open_failed(SWAP_SERVICE)),
    }
}

fn event_service(
    node: &Node<Ipc>,
    service: &'static str,
    groups: usize,
) -> Result<EventService, ServiceError> {
    node.service_builder(&name(service)?)
        .event()
        .max_notifiers(max_event_notifiers(groups))
        .max_listeners(max_state_subscribers(groups))
        .max_nodes(max_nodes(groups))
        .open_or_create()
        .map_err(open_failed(service))
}

/// "A state sample is waiting" (sim notifies, controllers listen), in a run of `groups` groups.
pub fn state_ready_event(node: &Node<Ipc>, groups: usize) -> Result<EventService, ServiceError> {
    event_service(node, STATE_READY_EVENT, groups)
}

/// "A command sample is waiting" (every group's controllers notify, the sim listens), in a
/// run of `groups` groups.
pub fn commands_ready_event(node: &Node<Ipc>, groups: usize) -> Result<EventService, ServiceError> {
    event_service(node, COMMANDS_READY_EVENT, groups)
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
            let (sa, sb) = (state_service(&a, 1).unwrap(), state_service(&b, 1).unwrap());
            let (ca, cb) = (
                command_service(&a, "fleet").unwrap(),
                command_service(&b, "fleet").unwrap(),
            );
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
            state_ready_event(&a, 1).unwrap();
            commands_ready_event(&b, 1).unwrap();
        }
        assert_nothing_left(&domain);
    }

    /// Each group has its own command and handover services; a run of three groups has room
    /// on the run-wide services for every group's active and standby controller.
    #[test]
    fn groups_have_their_own_command_services_and_room_on_the_shared_ones() {
        let domain = format!("svc-groups-test-{}", std::process::id());
        {
            let a = create_node(&domain, "a").unwrap();
            let left = command_service(&a, "left").unwrap();
            let right = command_service(&a, "right").unwrap();
            assert_eq!(left.name().as_str(), "fleet/commands/left");
            assert_eq!(right.name().as_str(), "fleet/commands/right");
            let h = handover_service(&a, "left").unwrap();
            assert_eq!(h.name().as_str(), "fleet/handover/left");
            let state = state_service(&a, 3).unwrap();
            assert!(state.static_config().max_subscribers() >= 2 * 3);
            // A controller that knows the group count opens it with the same settings.
            let b = create_node(&domain, "b").unwrap();
            state_service(&b, 3).unwrap();
            commands_ready_event(&a, 3).unwrap();
            commands_ready_event(&b, 3).unwrap();
        }
        assert_nothing_left(&domain);
        assert!(is_group_name("candidate-2_b"));
        assert!(!is_group_name(""));
        assert!(!is_group_name("a/b"));
        assert!(!is_group_name(&"x".repeat(MAX_GROUP_NAME + 1)));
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
            let e = state_service(&node, 1).unwrap_err();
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
