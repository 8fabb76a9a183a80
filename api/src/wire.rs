//! The wire a controller speaks, re-exported from `fleet-protocol` (the sim's own
//! definitions, so that the layouts cannot differ): the state and command elements, their
//! headers, the handover's header, and the schema checks. `docs/PROTOCOL.md` gives every
//! offset.

pub use fleet_protocol::wire::{
    check_wire, CommandHeader, HandoverHeader, PublishedReference, RobotCommand, RobotState,
    StateHeader, TaskPhase, TaskStatus, WireMismatch, LAYOUT_FINGERPRINT, MAX_GROUPS,
    SCHEMA_VERSION, STATE_FLAG_END_OF_RUN, STATE_FORMAT_LEN,
};
