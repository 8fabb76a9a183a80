"""The fleet's wire types, as ctypes structures and numpy dtypes, and their layout fingerprint.

Each structure mirrors a ``#[repr(C)]`` struct of ``protocol/src/wire.rs`` field for field;
``type_name()`` returns its Rust ``#[type_name]``, which iceoryx2 checks together with the size
and the alignment. iceoryx2 does not check field order, so the state and command headers also
carry :data:`LAYOUT_FINGERPRINT`, the 64-bit FNV-1a hash of :func:`canonical_text`, computed here
from these Python definitions exactly as ``protocol/src/layout.rs`` computes it from the Rust
ones: a Python build against other layouts is refused by name, not silently misread.
"""

from __future__ import annotations

import ctypes

import numpy as np

#: Version of every layout and of what its fields mean (``SCHEMA_VERSION`` in wire.rs).
SCHEMA_VERSION = 6

#: Most controller groups a run may have (``MAX_GROUPS``): the state header carries one active
#: epoch per group in a fixed array of this length.
MAX_GROUPS = 16

#: State header flag: the last state sample of the run; a controller answers it and exits.
STATE_FLAG_END_OF_RUN = 1

#: Bytes of a handover's state-format name.
STATE_FORMAT_LEN = 64

#: ``TaskStatus`` words of a command: still working, done.
TASK_ACTIVE, TASK_DONE = 0, 1
#: ``TaskPhase`` words of a command: the parking law, a tracker.
PHASE_PARKING, PHASE_TRACKING = 0, 1
#: ``RobotStatus`` words of a state.
STATUS_OK, STATUS_COLLIDING, STATUS_STALLED, STATUS_WATCHDOG_STOPPED = 0, 1, 2, 3

f64, u32, u64 = ctypes.c_double, ctypes.c_uint32, ctypes.c_uint64


class RobotState(ctypes.Structure):
    """One robot's measured state at a control tick (``fleet::RobotState``, 136 bytes), with
    the referee's verdict (``task_done``) and the task's reference at the tick, computed by the
    sim: ``ref_x``, ``ref_y``, ``ref_theta``, ``ref_v``, ``ref_omega``, ``ref_accel`` (NaN for a
    park task), and a path task's ``path_progress``, ``path_x``, ``path_y`` (NaN otherwise)."""

    _fields_ = [
        ("x", f64), ("y", f64), ("theta", f64), ("v", f64), ("omega", f64),
        ("wheel_left", f64), ("wheel_right", f64), ("status", u32), ("task_done", u32),
        ("ref_x", f64), ("ref_y", f64), ("ref_theta", f64), ("ref_v", f64), ("ref_omega", f64),
        ("ref_accel", f64), ("path_progress", f64), ("path_x", f64), ("path_y", f64),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name of the Rust struct."""
        return "fleet::RobotState"


class RobotCommand(ctypes.Structure):
    """One robot's command for a control tick (``fleet::RobotCommand``, 56 bytes)."""

    _fields_ = [
        ("v", f64), ("omega", f64), ("ref_x", f64), ("ref_y", f64), ("tracking_error", f64),
        ("reference_duration", f64), ("task_status", u32), ("phase", u32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name of the Rust struct."""
        return "fleet::RobotCommand"


class StateHeader(ctypes.Structure):
    """User header of a state sample (``fleet::StateHeader``, 104 bytes): ``robot_count`` is
    the whole fleet's; per controller group ``g`` (its index in the description's ``groups``),
    ``active_epochs[g]`` is the epoch whose commands the sim applies to that group's robots
    (words past ``group_count`` are 0)."""

    _fields_ = [
        ("schema_version", u32), ("flags", u32), ("layout_fingerprint", u64), ("tick", u64),
        ("sim_time", f64), ("robot_count", u32), ("group_count", u32),
        ("active_epochs", u32 * MAX_GROUPS),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name of the Rust struct."""
        return "fleet::StateHeader"

    def active_epoch(self, group: int) -> int:
        """The epoch in charge of group ``group`` (0 for a group the header does not have)."""
        if 0 <= group < min(self.group_count, MAX_GROUPS):
            return int(self.active_epochs[group])
        return 0


class CommandHeader(ctypes.Structure):
    """User header of a command sample (``fleet::CommandHeader``)."""

    _fields_ = [
        ("schema_version", u32), ("epoch", u32), ("layout_fingerprint", u64), ("tick", u64),
        ("robot_count", u32), ("compute_ns", u32), ("sent_at_ns", u64),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name of the Rust struct."""
        return "fleet::CommandHeader"


class DescriptionHeader(ctypes.Structure):
    """User header of the fleet description sample (``fleet::DescriptionHeader``)."""

    _fields_ = [
        ("schema_version", u32), ("robot_count", u32), ("layout_fingerprint", u64),
        ("text_len", u64),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name of the Rust struct."""
        return "fleet::DescriptionHeader"


class HandoverHeader(ctypes.Structure):
    """User header of a handover sample (``fleet::HandoverHeader``): a controller's frozen
    state, opaque bytes of a named ``state_format`` and ``state_version``."""

    _fields_ = [
        ("schema_version", u32), ("from_epoch", u32), ("layout_fingerprint", u64), ("tick", u64),
        ("robot_count", u32), ("state_version", u32), ("state_len", u64),
        ("state_format", ctypes.c_uint8 * STATE_FORMAT_LEN),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name of the Rust struct."""
        return "fleet::HandoverHeader"

    def format_name(self) -> str:
        """The state format's name (NUL padding removed; lossy if it is not UTF-8)."""
        raw = bytes(self.state_format)
        return raw.split(b"\0", 1)[0].decode("utf-8", "replace")


#: The controller-facing types, in the order the fingerprint takes them (``LAYOUTS``).
LAYOUT_TYPES = (
    RobotState, RobotCommand, StateHeader, CommandHeader, DescriptionHeader, HandoverHeader,
)


def _type_word(ctype) -> str:
    """The type word of layout.rs for a field's ctype: f64, u32, u64, or u8[N] / u32[N] for an
    array."""
    if issubclass(ctype, ctypes.Array):
        if ctype._type_ not in (ctypes.c_uint8, ctypes.c_uint32):
            raise TypeError(f"no layout word for an array of {ctype._type_.__name__}")
        return f"{_type_word(ctype._type_)}[{ctype._length_}]"
    words = {
        ctypes.c_double: "f64", ctypes.c_uint32: "u32", ctypes.c_uint64: "u64",
        ctypes.c_uint8: "u8",
    }
    for t, word in words.items():
        if ctype is t:
            return word
    raise TypeError(f"no layout word for {ctype.__name__}")


def layouts() -> list[dict]:
    """Every controller-facing type as data: type name, size, alignment, and its fields'
    names, type words and offsets, from the ctypes definitions."""
    out = []
    for t in LAYOUT_TYPES:
        fields = [
            {"name": name, "type": _type_word(ctype), "offset": getattr(t, name).offset}
            for name, ctype in t._fields_
        ]
        out.append({
            "type_name": t.type_name(), "size": ctypes.sizeof(t),
            "align": ctypes.alignment(t), "fields": fields,
        })
    return out


def canonical_text() -> str:
    """The text the fingerprint hashes: per type ``TYPE_NAME SIZE ALIGN``, then per field
    ``  NAME TYPE OFFSET``, each line ending in a newline (as layout.rs writes it)."""
    lines = []
    for t in layouts():
        lines.append(f"{t['type_name']} {t['size']} {t['align']}\n")
        lines.extend(f"  {f['name']} {f['type']} {f['offset']}\n" for f in t["fields"])
    return "".join(lines)


def fnv1a64(data: bytes) -> int:
    """64-bit FNV-1a (offset basis 0xcbf29ce484222325, prime 0x100000001b3)."""
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


#: The fingerprint of these definitions; equal to Rust's ``LAYOUT_FINGERPRINT`` (a test checks).
LAYOUT_FINGERPRINT = fnv1a64(canonical_text().encode())


def fingerprint_text(value: int) -> str:
    """A fingerprint as the description writes it: ``0x`` and 16 hex digits."""
    return f"{value:#018x}"


def dtype_of(struct) -> np.dtype:
    """The numpy structured dtype with exactly the ctypes structure's field offsets and size."""
    names, formats, offsets = [], [], []
    for name, ctype in struct._fields_:
        names.append(name)
        formats.append(np.dtype(ctype))
        offsets.append(getattr(struct, name).offset)
    return np.dtype({
        "names": names, "formats": formats, "offsets": offsets,
        "itemsize": ctypes.sizeof(struct), "aligned": True,
    })


#: dtype of one robot's state: x y theta v omega wheel_left wheel_right (f8), status task_done (u4).
STATE_DTYPE = dtype_of(RobotState)
#: dtype of one robot's command: v omega ref_x ref_y tracking_error reference_duration (f8),
#: task_status phase (u4).
COMMAND_DTYPE = dtype_of(RobotCommand)
