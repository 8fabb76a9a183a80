"""The fleet description as the Rust side writes it, parsed into numpy arrays; another schema
or layout refused by name."""

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest

from fleet import description, wire
from fleet.errors import FleetError, Mismatch
from fleet.services import create_node, description_service
from fleet.views import header_at, slice_len

from harness import DEMO, REPO, assert_nothing_left, binary, run, wait


def demo_description_from_the_sim(tmp_path) -> bytes:
    """The description fleet-sim publishes for the demo, read off the wire."""
    import ctypes

    domain = f"pytest-desc-{os.getpid()}"
    sim = subprocess.Popen(
        [binary("fleet-sim"), "--scenario", DEMO, "--domain", domain, "--out", tmp_path / "sim",
         "--startup-timeout", "30"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, text=True)
    text = None
    try:
        node = create_node(domain, "pytest-description")
        service = description_service(node)
        sub = service.subscriber_builder().create()
        deadline = time.monotonic() + 20
        while text is None and time.monotonic() < deadline:
            sample = sub.receive()
            if sample is None:
                time.sleep(0.01)
                continue
            h = header_at(wire.DescriptionHeader, sample.user_header_ptr)
            text = ctypes.string_at(sample.payload_ptr, min(h.text_len, slice_len(sample)))
            sample.delete()
        sub.delete()
        del sub, service, node
    finally:
        sim.send_signal(signal.SIGTERM)
        wait(sim, 20)
    assert text is not None, "the sim published no description within 20 s"
    assert_nothing_left(domain)
    return text


def check_demo(fleet):
    assert fleet.n == 36
    assert fleet.tasks == ("park",) * 36
    assert (fleet.task_codes == 0).all() and fleet.heading_counts.all()
    np.testing.assert_array_equal(fleet.starts[0], [-6.0, 7.0, 3.14159])
    np.testing.assert_array_equal(fleet.goals[0], [-6.0, 7.0, 0.0])
    assert (fleet.goals[:, 2] == 0.0).all()
    assert (fleet.goals[1:, 0] >= 1.5).all() and (fleet.goals[1:, 0] <= 9.0).all()
    assert (fleet.params["v_max"] == 0.5).all() and (fleet.params["omega_max"] == 1.0).all()
    assert fleet.footprints.shape == (36, 2)
    assert fleet.referee.position_tolerance == 0.05
    assert fleet.referee.heading_tolerance == 0.1
    assert fleet.timing.control_hz == 50 and fleet.timing.dt == 0.02
    assert fleet.timing.mode == "lockstep"
    assert fleet.world["size"] == [20.0, 20.0] and len(fleet.world["obstacles"]) == 4
    assert fleet.scenario["controller"]["parking"]["k1"] == 0.5
    assert fleet.name == "demo"


def test_the_sims_description_of_the_demo(tmp_path):
    check_demo(description.parse(demo_description_from_the_sim(tmp_path)))


def test_fleet_check_json_is_the_same_description(tmp_path):
    r = run([binary("fleet"), "check", DEMO, "--json"], 60, cwd=REPO)
    assert r.returncode == 0, r.stderr
    fleet = description.parse(r.stdout)
    check_demo(fleet)
    wire_fleet = description.parse(demo_description_from_the_sim(tmp_path))
    np.testing.assert_array_equal(fleet.goals, wire_fleet.goals)
    np.testing.assert_array_equal(fleet.starts, wire_fleet.starts)


def minimal(**changes):
    d = {
        "schema_version": wire.SCHEMA_VERSION,
        "layout_fingerprint": wire.fingerprint_text(wire.LAYOUT_FINGERPRINT),
        "scenario": {
            "scenario": {"name": "t", "duration": 5.0},
            "timing": {"control-hz": 50, "physics-hz": 200, "mode": "lockstep"},
            "world": {"size": [10.0, 10.0], "obstacles": []},
            "controller": {"parking": {"k1": 0.5}},
        },
        "robots": [{
            "id": 0, "start": [0.0, 0.0, 0.0], "goal": [1.0, 2.0, 0.5], "task": "park",
            "heading_counts": True, "not_before_s": 0.0,
            "params": {"mass": 10.0, "footprint": [0.4, 0.36], "wheel_radius": 0.05,
                       "wheel_separation": 0.3, "max_wheel_torque": 1.5, "v_max": 0.5,
                       "omega_max": 1.0},
        }],
        "referee": {"position_tolerance": 0.05, "heading_tolerance": 0.1,
                    "rest_speed": 0.02, "rest_yaw_rate": 0.05},
        "groups": [{"name": "fleet", "index": 0, "robots": [0], "host": "local",
                    "program": "builtin", "avoidance": False}],
    }
    d.update(changes)
    return json.dumps(d)


def test_a_minimal_description_parses():
    f = description.parse(minimal())
    assert f.n == 1 and f.goals.tolist() == [[1.0, 2.0, 0.5]]


def test_another_schema_is_refused_naming_both():
    with pytest.raises(Mismatch, match=rf"schema version 99, .* {wire.SCHEMA_VERSION}"):
        description.parse(minimal(schema_version=99))


def test_another_layout_is_refused_naming_both():
    with pytest.raises(Mismatch, match=r"0x0000000000000001, this program's 0x[0-9a-f]{16}"):
        description.parse(minimal(layout_fingerprint="0x0000000000000001"))


@pytest.mark.parametrize("text", [b"not json", b"[1, 2]", minimal(robots=[{"id": 0}]),
                                  minimal(robots=[{"id": 3}])])
def test_a_malformed_description_is_an_error_not_a_crash(text):
    with pytest.raises(FleetError, match="fleet description"):
        description.parse(text)


def _two_robots(groups):
    d = json.loads(minimal())
    d["robots"].append(dict(d["robots"][0], id=1))
    d["groups"] = groups
    return json.dumps(d)


def test_the_groups_come_with_their_robots_as_int_arrays():
    f = description.parse(_two_robots([
        {"name": "left", "index": 0, "robots": [1], "host": "local", "program": "builtin",
         "avoidance": True},
        {"name": "right", "index": 1, "robots": [0], "host": "remote",
         "program": ["python3", "park.py"], "avoidance": False},
    ]))
    assert [g.name for g in f.groups] == ["left", "right"]
    assert f.group("right").robots.tolist() == [0] and f.group("right").robots.dtype == np.int64
    assert (f.groups[0].avoidance, f.groups[1].host) == (True, "remote")
    assert f.group("middle") is None


@pytest.mark.parametrize("groups", [
    [],
    [{"name": "a", "index": 0, "robots": [0]}],
    [{"name": "a", "index": 0, "robots": [0, 1]}, {"name": "b", "index": 1, "robots": [1]}],
    [{"name": "a", "index": 0, "robots": [0, 0, 1]}],
    [{"name": "a", "index": 1, "robots": [0, 1]}],
    [{"name": "a", "index": 0, "robots": [0, 2]}],
])
def test_groups_that_do_not_cover_each_robot_once_are_an_error(groups):
    with pytest.raises(FleetError, match="fleet description"):
        description.parse(_two_robots(groups))
