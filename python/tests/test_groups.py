"""Controller groups through the real binaries, started by hand beside fleet-sim: a Python
controller drives only its group's robots beside the built-in controller's group, and one
started without --group (or with a name the fleet does not have) is refused naming the groups."""

import json
import os
import subprocess
import sys

import numpy as np

from harness import PARK, REPO, assert_nothing_left, binary, fleet_run, run, trajectories, wait

GROUPS_PYTHON = REPO / "configs" / "groups-python.toml"


def start(cmd, **kw) -> subprocess.Popen:
    return subprocess.Popen([str(c) for c in cmd], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True, text=True, **kw)


def test_a_python_group_parks_its_robots_beside_the_builtin_group_and_bad_groups_are_refused(
        tmp_path):
    domain = f"pytest-groups-{os.getpid()}"
    out = tmp_path / "out"
    sim = start([binary("fleet-sim"), "--scenario", GROUPS_PYTHON, "--domain", domain,
                 "--out", out, "--startup-timeout", "60"])
    controllers = []
    try:
        for args, message in [
            ([], "the fleet has 2 controller groups (builtin, python): say which"),
            (["--group", "nosuch"],
             "--group nosuch: the fleet has no such controller group (its groups: builtin, "
             "python)"),
        ]:
            r = run([sys.executable, PARK, "--domain", domain, *args], 60)
            assert r.returncode == 2, r.stderr
            assert message in r.stderr, r.stderr
        controllers.append(start([binary("fleet-controller"), "--domain", domain, "--group",
                                  "builtin", "--epoch", "1"]))
        env = dict(os.environ, FLEET_GROUP="python", FLEET_EPOCH="2")
        controllers.append(start([sys.executable, PARK, "--domain", domain], env=env))
        assert wait(sim, 120).returncode == 0
        for c in controllers:
            r = wait(c, 30)
            assert r.returncode == 0, r.stderr
    finally:
        for p in [sim, *controllers]:
            if p.poll() is None:
                p.kill()
                wait(p, 10)
    s = json.loads((out / "summary.json").read_text())
    assert s["all_done"] is True, s
    groups = {g["name"]: g for g in s["groups"]}
    assert groups["python"]["robots"] == [0, 5, 10, 15]
    assert groups["python"]["tasks_done"] == 4 and groups["python"]["watchdog_stops"] == 0
    assert groups["builtin"]["tasks_done"] == 12
    assert_nothing_left(domain)


def groups_python(path, events: str = ""):
    """configs/groups-python.toml with park.py under this test's Python, and ``events``."""
    text = GROUPS_PYTHON.read_text().replace(
        'command = ["python3", "../examples/python/park.py"]',
        f"command = [{json.dumps(sys.executable)}, {json.dumps(str(PARK))}]")
    path.write_text(text + events)
    return path


def test_each_groups_swap_hands_over_that_groups_robots_between_python_and_builtin(tmp_path):
    swaps = f"""
[[events]]
at = 4.0
swap-controller = {{ group = "python", command = "builtin" }}

[[events]]
at = 6.0
swap-controller = {{ group = "builtin", command = [{json.dumps(sys.executable)}, {json.dumps(str(PARK))}] }}
"""
    plain, d1 = fleet_run(groups_python(tmp_path / "plain.toml"), tmp_path / "plain")
    assert plain.returncode == 0, plain.stdout + plain.stderr
    swapped, d2 = fleet_run(groups_python(tmp_path / "swapped.toml", swaps), tmp_path / "swapped")
    assert swapped.returncode == 0, swapped.stdout + swapped.stderr
    assert_nothing_left(d1)
    assert_nothing_left(d2)
    s = json.loads((tmp_path / "swapped" / "summary.json").read_text())
    assert sorted((w["group"], w["at_tick"], w["missed_ticks"]) for w in s["swaps"]) == [
        ("builtin", 300, 0), ("python", 200, 0)], s["swaps"]
    assert s["all_done"] is True and s["watchdog_stops"] == 0
    # Each successor took over its own group's latches (4 and 12 robots), in the built-in's
    # format, whichever side it is.
    took_over = {}
    for log in (tmp_path / "swapped").glob("controller-e*.log"):
        text = log.read_text()
        if "took over the handed-over state" in text:
            group = "python" if ("group=python" in text or "group python" in text) else "builtin"
            took_over[group] = text
    assert set(took_over) == {"python", "builtin"}, took_over
    _, a = trajectories(tmp_path / "plain")
    h, b = trajectories(tmp_path / "swapped")
    assert a.shape == b.shape
    xy = [h.index("x"), h.index("y")]
    worst = np.abs(a[:, xy] - b[:, xy]).max()
    assert worst <= 1e-3, f"the swaps moved the trajectories by {worst} m"
