//! The services a controller opens, re-exported from `fleet-protocol` (with the iceoryx2
//! settings the sim opens them with, which must match): their names, and the functions that
//! open them on a node of the run's domain. [`run`](crate::run) opens them for you; these are
//! for a controller that runs its own loop. The manager's services (status, control, swap) are
//! not here: a controller has no use for them.

pub use fleet_protocol::node::create_node;
pub use fleet_protocol::services::{
    command_service, command_service_name, commands_ready_event, description_service,
    handover_service, handover_service_name, state_ready_event, state_service, CommandService,
    DescriptionService, EventService, HandoverService, Ipc, StateService, COMMANDS_READY_EVENT,
    COMMAND_SERVICE, DESCRIPTION_SERVICE, HANDOVER_SERVICE, STATE_READY_EVENT, STATE_SERVICE,
};
