"""Controller groups through the real binaries, started by hand beside fleet-sim: a Python
controller drives only its group's robots beside the built-in controller's group, and one
started without --group (or with a name the fleet does not have) is refused naming the groups."""

import json
import os
import subprocess
import sys

from harness import PARK, REPO, assert_nothing_left, binary, run, wait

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
