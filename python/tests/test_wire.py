"""The Python wire types are the Rust ones: names, sizes, alignments, field order, types and
offsets, and so the layout fingerprint."""

import ctypes
import json
import re

import numpy as np

from fleet import wire

from harness import REPO, binary, run

LAYOUT_RS = REPO / "protocol" / "src" / "layout.rs"
PROTOCOL_MD = REPO / "docs" / "PROTOCOL.md"
TYPE_SIZES = {"f64": 8, "u64": 8, "u32": 4, "u8": 1}


def rust_layouts():
    """layout.rs's LAYOUTS as written: per type its name and its fields (name, type word) in
    order; offsets tile the fields (a Rust test checks that the compiler's offset_of! agrees)."""
    text = LAYOUT_RS.read_text()
    out = []
    for m in re.finditer(r'layout!\(\s*(\w+),\s*"([^"]+)",\s*\{(.*?)\}\s*\)', text, re.S):
        fields, offset = [], 0
        for name, ty in re.findall(r'(\w+):\s*"([^"]+)"', m.group(3)):
            fields.append((name, ty, offset))
            array = re.fullmatch(r"(\w+)\[(\d+)\]", ty)
            offset += (int(array.group(2)) * TYPE_SIZES[array.group(1)] if array
                       else TYPE_SIZES[ty])
        out.append((m.group(2), fields, offset))
    assert len(out) == 6, f"layout.rs: found {len(out)} layouts"
    return out


def protocol_md_layouts():
    """docs/PROTOCOL.md's tables of the payloads and headers: name → (size, align, fields)."""
    text = PROTOCOL_MD.read_text()
    out = {}
    for m in re.finditer(r"^### `(fleet::\w+)` — (\d+) bytes, align (\d+)\n(.*?)(?=^#)", text,
                         re.S | re.M):
        rows = re.findall(r"^\| (\d+) \| `(\w+)` \| `([^`]+)` \|", m.group(4), re.M)
        out[m.group(1)] = (int(m.group(2)), int(m.group(3)),
                           [(name, ty, int(off)) for off, name, ty in rows])
    return out


def test_every_type_has_the_rust_name_fields_types_and_offsets():
    ours = wire.layouts()
    theirs = rust_layouts()
    assert [t["type_name"] for t in ours] == [name for name, _, _ in theirs]
    for t, (name, fields, size) in zip(ours, theirs):
        assert [(f["name"], f["type"], f["offset"]) for f in t["fields"]] == fields, name
        assert t["size"] == size, name
        assert t["align"] == 8, name


def test_the_protocol_document_agrees():
    doc = protocol_md_layouts()
    for t in wire.layouts():
        size, align, fields = doc[t["type_name"]]
        assert (t["size"], t["align"]) == (size, align), t["type_name"]
        assert [(f["name"], f["type"], f["offset"]) for f in t["fields"]] == fields


def test_the_dtypes_have_the_structures_offsets():
    for struct, dtype in ((wire.RobotState, wire.STATE_DTYPE),
                          (wire.RobotCommand, wire.COMMAND_DTYPE)):
        assert dtype.itemsize == ctypes.sizeof(struct)
        for name, _ in struct._fields_:
            assert dtype.fields[name][1] == getattr(struct, name).offset, name
        # A value written through the dtype reads back through the structure.
        a = np.zeros(2, dtype=dtype)
        a[1][struct._fields_[-1][0]] = 7
        a[1][struct._fields_[0][0]] = 1.5
        s = struct.from_buffer_copy(a.tobytes()[dtype.itemsize:])
        assert getattr(s, struct._fields_[-1][0]) == 7
        assert getattr(s, struct._fields_[0][0]) == 1.5


def test_the_fingerprint_is_the_pinned_rust_constant():
    m = re.search(r"pub const LAYOUT_FINGERPRINT: u64 = (0x[0-9a-f_]+);", LAYOUT_RS.read_text())
    assert m, "layout.rs: no LAYOUT_FINGERPRINT"
    assert wire.LAYOUT_FINGERPRINT == int(m.group(1).replace("_", ""), 16)


def test_the_fingerprint_is_the_one_fleet_check_prints():
    r = run([binary("fleet"), "check", REPO / "configs" / "demo.toml", "--json"], 60)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["layout_fingerprint"] == wire.fingerprint_text(wire.LAYOUT_FINGERPRINT)
    assert d["schema_version"] == wire.SCHEMA_VERSION


def test_fnv1a64_reference_values():
    assert wire.fnv1a64(b"") == 0xCBF29CE484222325
    assert wire.fnv1a64(b"a") == 0xAF63DC4C8601EC8C


def test_a_reordered_layout_changes_the_fingerprint():
    text = wire.canonical_text()
    swapped = text.replace("  x f64 0\n  y f64 8\n", "  y f64 0\n  x f64 8\n")
    assert swapped != text
    assert wire.fnv1a64(swapped.encode()) != wire.LAYOUT_FINGERPRINT
