"""The handover of a live swap: the old controller freezes its own state as opaque bytes of a
named state format and version; the new one thaws them if the format is its own."""

from __future__ import annotations

import ctypes
import sys
import time

import iceoryx2 as iox2

from .errors import FleetError
from .services import handover_service, handover_service_name
from .views import header_at, slice_len
from .wire import LAYOUT_FINGERPRINT, SCHEMA_VERSION, STATE_FORMAT_LEN, HandoverHeader

#: How long a controller taking over waits for its predecessor's frozen state (s).
HANDOVER_TIMEOUT = 2.0
#: How long a new controller in realtime holds its robots while it waits for the handover, s.
REALTIME_HANDOVER_WAIT = 0.25
#: What :meth:`Handover.wait_for` returns when its timeout passed with the predecessor still
#: there (its state may still come).
PENDING = object()


def format_field(name: str) -> bytes:
    """``name`` NUL-padded to the header's field; refused if it does not fit."""
    raw = name.encode("utf-8")
    if len(raw) > STATE_FORMAT_LEN or b"\0" in raw:
        raise ValueError(
            f"state format name {name!r} must be at most {STATE_FORMAT_LEN} bytes, no NUL"
        )
    return raw.ljust(STATE_FORMAT_LEN, b"\0")


#: The handover publisher holds at least this many bytes of frozen state.
MIN_CAPACITY = 4096


class Handover:
    """The handover service's ports of one controller, both opened at start: a publisher of a
    fixed size (twice the controller's frozen state at start, at least :data:`MIN_CAPACITY`
    bytes) and a subscriber. The size is fixed because a successor maps its predecessor's data
    segment when it connects: a segment grown at freezing time (iceoryx2's dynamic allocation)
    reaches it too late, after the predecessor has gone, and the handover is lost."""

    def __init__(self, node, group: str, robots: int, frozen_len: int = 0):
        """The ports of group ``group``'s handover service (``fleet/handover/<group>``), for
        a group of ``robots`` robots."""
        self.name = handover_service_name(group)
        self.service = handover_service(node, group)
        self.robots = robots
        self.capacity = max(MIN_CAPACITY, 2 * frozen_len)
        self.subscriber = self.service.subscriber_builder().create()
        self.latest = None
        self.publisher = (
            self.service.publisher_builder().initial_max_slice_len(self.capacity).create()
        )

    def freeze(self, data: bytes, state_format: tuple[str, int] | None, epoch: int, tick: int
               ) -> None:
        """Publishes ``data`` as the state of ``state_format`` as of ``tick``; with no format,
        an empty handover (format all NUL, version 0, no bytes), so that the successor
        rebuilds at once instead of waiting."""
        if len(data) > self.capacity:
            sys.stderr.write(
                f"fleet (python): warning: the frozen state ({len(data)} bytes) outgrew the "
                f"handover's {self.capacity}: handing over nothing, the successor rebuilds\n"
            )
            data, state_format = b"", None
        name, version = state_format if state_format is not None else ("", 0)
        field = format_field(name)
        try:
            loan = self.publisher.loan_slice_uninit(max(1, len(data)))
            ctypes.memmove(loan.payload_ptr, data, len(data))
            h = HandoverHeader.from_address(loan.user_header_ptr)
            h.schema_version = SCHEMA_VERSION
            h.from_epoch = epoch
            h.layout_fingerprint = LAYOUT_FINGERPRINT
            h.tick = tick
            h.robot_count = self.robots
            h.state_version = version
            h.state_len = len(data)
            ctypes.memmove(ctypes.addressof(h.state_format), field, STATE_FORMAT_LEN)
            del h
            loan.assume_init().send()
        except iox2.LoanError as e:
            raise FleetError(f"{self.name}: cannot loan a sample: {e!r}") from e

    def connect(self) -> None:
        """Connects the publisher to subscribers that came since the last call (a standby's):
        a sample sent over a connection made only at that send is lost if this process
        exits before the subscriber opened the connection, so the runtime calls this every
        tick, long before it may freeze."""
        self.publisher.update_connections()

    def poll(self) -> None:
        """Takes every waiting handover sample and keeps a copy of the newest. A standby calls
        this at every tick: its subscriber stays connected to every publisher, and a state a
        predecessor froze just before exiting is not lost with the predecessor's publisher."""
        while (sample := self.subscriber.receive()) is not None:
            try:
                h = header_at(HandoverHeader, sample.user_header_ptr)
                size = min(h.state_len, slice_len(sample))
                self.latest = (h, ctypes.string_at(sample.payload_ptr, size))
            finally:
                sample.delete()

    def _match(self, state_format: tuple[str, int], tick: int):
        """The newest sample's bytes if it is ``state_format``'s state of ``tick``; False if it
        is of that tick but not of that format (no use waiting); None if there is none yet."""
        if self.latest is None:
            return None
        h, data = self.latest
        if h.tick != tick:
            return None
        name, version = state_format
        if (h.schema_version == SCHEMA_VERSION and h.layout_fingerprint == LAYOUT_FINGERPRINT
                and h.robot_count == self.robots and h.format_name() == name
                and h.state_version == version and h.state_len == len(data)):
            return data
        return False

    def wait_for(self, state_format: tuple[str, int], tick: int, stop,
                 timeout: float = HANDOVER_TIMEOUT) -> bytes | None:
        """The bytes of a frozen state of ``state_format`` as of ``tick``, waiting up to
        ``timeout`` s; :data:`PENDING` if none came by then with the predecessor still there;
        None if ``stop()`` turned true, or at once if the handover of that tick is of another
        format or version (or an empty one), or once this controller's own handover
        publisher is the only one left (the predecessor is gone: a publisher's unread
        samples go with it)."""
        deadline = time.monotonic() + timeout
        while True:
            alone = self.service.dynamic_config.number_of_publishers <= 1
            self.poll()
            found = self._match(state_format, tick)
            if found is not None:
                return found or None
            if alone or stop():
                return None
            if time.monotonic() >= deadline:
                return PENDING
            time.sleep(0.0002)

    def close(self) -> None:
        """Deletes the ports (before the node goes)."""
        for port in (self.publisher, self.subscriber):
            if port is not None:
                port.delete()
        self.publisher = self.subscriber = self.service = None

