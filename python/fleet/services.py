"""The run's iceoryx2 node and services, opened with exactly the settings of
``protocol/src/services.rs`` (iceoryx2 refuses an opener whose settings differ from the
creator's), in the run's domain (the prefix rule of ``protocol/src/domain.rs``)."""

from __future__ import annotations

import ctypes
import os

import iceoryx2 as iox2

from .errors import FleetError
from .wire import (
    MAX_GROUPS, CommandHeader, DescriptionHeader, HandoverHeader, RobotCommand, RobotState,
    StateHeader,
)

STATE_SERVICE = "fleet/state"
COMMAND_SERVICE = "fleet/commands"
STATE_READY_EVENT = "fleet/state-ready"
COMMANDS_READY_EVENT = "fleet/commands-ready"
HANDOVER_SERVICE = "fleet/handover"
DESCRIPTION_SERVICE = "fleet/description"

#: ``MAX_COMMAND_PUBLISHERS``, ``MAX_HANDOVER_SUBSCRIBERS``, ``MAX_NODES`` of services.rs.
MAX_COMMAND_PUBLISHERS = 4
MAX_HANDOVER_SUBSCRIBERS = 4
MAX_NODES = 16
#: ``MAX_DESCRIPTION_SUBSCRIBERS`` (2 × MAX_GROUPS + 2) and ``MAX_GROUP_NAME`` of services.rs.
MAX_DESCRIPTION_SUBSCRIBERS = 2 * MAX_GROUPS + 2
MAX_GROUP_NAME = 32


def max_state_subscribers(groups: int) -> int:
    """Subscribers of the state service in a run of ``groups`` groups: 3G + 2."""
    return 3 * groups + 2


def max_event_notifiers(groups: int) -> int:
    """Notifiers of the ready events in a run of ``groups`` groups: 4G + 2."""
    return 4 * groups + 2


def max_nodes(groups: int) -> int:
    """Nodes of a run-wide service in a run of ``groups`` groups: max(16, 4G + 8)."""
    return max(MAX_NODES, 4 * groups + 8)


def command_service_name(group: str) -> str:
    """``fleet/commands/<group>``."""
    return f"{COMMAND_SERVICE}/{group}"


def handover_service_name(group: str) -> str:
    """``fleet/handover/<group>``."""
    return f"{HANDOVER_SERVICE}/{group}"


#: What ends the domain's name in its file prefix (``PREFIX_END`` of domain.rs): a character
#: no domain name may contain, so that no domain's prefix starts another's files.
PREFIX_END = "."


def domain_prefix(domain: str) -> str:
    """The file prefix of a domain (``fleet_<domain>.``): every /dev/shm file of the run
    starts with it, and no other domain's file does (``fleet_q.`` does not start
    ``fleet_q_r.…``)."""
    return f"fleet_{domain}{PREFIX_END}"


def owns(domain: str, file_name: str) -> bool:
    """Whether ``file_name`` is one of ``domain``'s files (and so no other domain's)."""
    return file_name.startswith(domain_prefix(domain))


def create_node(domain: str, name: str):
    """A node named ``name`` in ``domain``, iceoryx2's signal handling off (the package
    handles SIGINT/SIGTERM itself)."""
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    try:
        config = iox2.config.default()
        config.global_cfg.prefix = iox2.FileName.new(domain_prefix(domain))
        return (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(name))
            .config(config)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
    except Exception as e:  # iceoryx2 raises its own exception types
        raise FleetError(f"cannot create iceoryx2 node '{name}' in domain '{domain}': {e!r}") from e


def _open(service: str, build):
    try:
        return build().open_or_create()
    except Exception as e:
        raise FleetError(f"cannot open iceoryx2 service '{service}': {e!r}") from e


def _pubsub(node, service, payload, header):
    return (
        node.service_builder(iox2.ServiceName.new(service))
        .publish_subscribe(iox2.Slice[payload])
        .user_header(header)
    )


def state_service(node, groups: int = 1):
    """Sim → controllers: the fleet's state, one sample per control tick, in a run of
    ``groups`` controller groups (the description's ``groups``)."""
    return _open(STATE_SERVICE, lambda: (
        _pubsub(node, STATE_SERVICE, RobotState, StateHeader)
        .max_publishers(1)
        .max_subscribers(max_state_subscribers(groups))
        .max_nodes(max_nodes(groups))
        .subscriber_max_buffer_size(2)
        .history_size(1)
        .enable_safe_overflow(True)
    ))


def command_service(node, group: str):
    """Controllers → sim: one command per robot of the group named ``group``, one sample per
    control tick (``fleet/commands/<group>``)."""
    service = command_service_name(group)
    return _open(service, lambda: (
        _pubsub(node, service, RobotCommand, CommandHeader)
        .max_publishers(MAX_COMMAND_PUBLISHERS)
        .max_subscribers(2)
        .max_nodes(MAX_NODES)
        .subscriber_max_buffer_size(8)
        .history_size(0)
        .enable_safe_overflow(True)
    ))


def handover_service(node, group: str):
    """Old controller → new controller of the group named ``group``: the frozen state of a
    live swap (``fleet/handover/<group>``)."""
    service = handover_service_name(group)
    return _open(service, lambda: (
        _pubsub(node, service, ctypes.c_uint8, HandoverHeader)
        .max_publishers(MAX_COMMAND_PUBLISHERS)
        .max_subscribers(MAX_HANDOVER_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .subscriber_max_buffer_size(2)
        .history_size(1)
        .enable_safe_overflow(True)
    ))


def description_service(node):
    """Sim → controllers: the fleet description (JSON), once, before tick 0."""
    return _open(DESCRIPTION_SERVICE, lambda: (
        _pubsub(node, DESCRIPTION_SERVICE, ctypes.c_uint8, DescriptionHeader)
        .max_publishers(1)
        .max_subscribers(MAX_DESCRIPTION_SUBSCRIBERS)
        .max_nodes(max_nodes(MAX_GROUPS))
        .subscriber_max_buffer_size(1)
        .history_size(1)
        .enable_safe_overflow(True)
    ))


def _event(node, service, groups):
    return _open(service, lambda: (
        node.service_builder(iox2.ServiceName.new(service))
        .event()
        .max_notifiers(max_event_notifiers(groups))
        .max_listeners(max_state_subscribers(groups))
        .max_nodes(max_nodes(groups))
    ))


def state_ready_event(node, groups: int = 1):
    """"A state sample is waiting" (the sim notifies, controllers listen)."""
    return _event(node, STATE_READY_EVENT, groups)


def commands_ready_event(node, groups: int = 1):
    """"A command sample is waiting" (every group's controllers notify, the sim listens)."""
    return _event(node, COMMANDS_READY_EVENT, groups)


def release_domain_if_unused(domain: str) -> None:
    """Called after this process's node is gone: if no node of ``domain`` remains (alive or
    dead), removes the domain's global management segment from /dev/shm, which iceoryx2 keeps
    one of per prefix and never removes itself (the Rust processes do the same:
    ``fleet_protocol::node::release_domain_if_unused``)."""
    try:
        config = iox2.config.default()
        config.global_cfg.prefix = iox2.FileName.new(domain_prefix(domain))
        if iox2.Node.list(iox2.ServiceType.Ipc, config):
            return
        for name in os.listdir("/dev/shm"):
            if owns(domain, name) and name.endswith(".global_mgmt"):
                os.unlink(os.path.join("/dev/shm", name))
    except Exception:  # best effort: `fleet clean --domain D` removes what is left
        pass
