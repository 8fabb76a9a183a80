"""Live swaps between the built-in controller and examples/python/park.py, both ways, with zero
missed ticks: scripted in a lockstep scenario, and with `fleet swap --controller` in realtime;
park.py to park.py in its own state format, byte-identical to a run without swaps; a controller
with a state format but no `thaw` rebuilds instead of claiming the state."""

import json
import os
import select
import signal
import subprocess
import sys
import time

import numpy as np

from harness import (
    DEMO, PARK, REPO, assert_nothing_left, binary, fleet_run, python_controller_args, run,
    trajectories, wait,
)

PARK_SMALL = REPO / "configs" / "tests" / "park-small.toml"


def with_swaps(base, path, command, *times):
    """``base`` with a scripted `[[events]]` swap to ``command`` (a list of words) at each
    of ``times`` (s), written to ``path``."""
    words = ", ".join(json.dumps(str(w)) for w in command)
    path.write_text(base.read_text() + "".join(f"""
[[events]]
at = {t}
swap-controller = {{ command = [{words}] }}
""" for t in times))
    return path


def test_scripted_swaps_builtin_to_python_to_builtin_keep_the_lockstep_run(tmp_path):
    scenario = tmp_path / "demo-swaps.toml"
    scenario.write_text(DEMO.read_text() + f"""
[[events]]
at = 5.0
swap-controller = {{ command = [{json.dumps(sys.executable)}, {json.dumps(str(PARK))}] }}

[[events]]
at = 12.0
swap-controller = {{ command = "builtin" }}
""")
    plain, d1 = fleet_run(DEMO, tmp_path / "plain")
    assert plain.returncode == 0, plain.stderr
    swapped, d2 = fleet_run(scenario, tmp_path / "swapped")
    assert swapped.returncode == 0, swapped.stdout + swapped.stderr
    assert_nothing_left(d1)
    assert_nothing_left(d2)
    s = json.loads((tmp_path / "swapped" / "summary.json").read_text())
    assert [w["at_tick"] for w in s["swaps"]] == [250, 600], s["swaps"]
    assert all(w["missed_ticks"] == 0 for w in s["swaps"]), s["swaps"]
    assert s["all_done"] is True and s["watchdog_stops"] == 0
    _, a = trajectories(tmp_path / "plain")
    h, b = trajectories(tmp_path / "swapped")
    assert a.shape == b.shape
    xy = [h.index("x"), h.index("y")]
    worst = np.abs(a[:, xy] - b[:, xy]).max()
    assert worst <= 1e-3, f"the swaps moved the trajectories by {worst} m"
    # Both ways the latch goes over in the built-in's own format.
    log = (tmp_path / "swapped" / "controller-e2.log").read_text()
    assert "took over the handed-over state (fleet-builtin v1)" in log, log
    log = (tmp_path / "swapped" / "controller-e3.log").read_text()
    assert "took over the handed-over state" in log, log


def test_park_py_swapped_to_itself_keeps_its_own_state_and_the_run_byte_identical(tmp_path):
    """The issue's promise for a third-party controller: its own state (park.py's latch, in
    its own "park-py" format, forced by PARK_PY_OWN_FORMAT) survives swaps to an identical
    controller, so trajectories.csv is byte-identical to a run without swaps."""
    env = dict(os.environ, PARK_PY_OWN_FORMAT="1")
    scenario = with_swaps(DEMO, tmp_path / "demo-self-swaps.toml", [sys.executable, PARK],
                          5.0, 12.0)
    plain, d1 = fleet_run(DEMO, tmp_path / "plain", *python_controller_args(), env=env)
    assert plain.returncode == 0, plain.stdout + plain.stderr
    assert_nothing_left(d1)
    swapped, d2 = fleet_run(scenario, tmp_path / "swapped", *python_controller_args(),
                            env=env)
    assert swapped.returncode == 0, swapped.stdout + swapped.stderr
    assert_nothing_left(d2)
    s = json.loads((tmp_path / "swapped" / "summary.json").read_text())
    assert [w["at_tick"] for w in s["swaps"]] == [250, 600], s["swaps"]
    assert all(w["missed_ticks"] == 0 for w in s["swaps"]), s["swaps"]
    for epoch in (2, 3):
        log = (tmp_path / "swapped" / f"controller-e{epoch}.log").read_text()
        assert "took over the handed-over state (park-py v1)" in log, log
    a = (tmp_path / "plain" / "trajectories.csv").read_bytes()
    b = (tmp_path / "swapped" / "trajectories.csv").read_bytes()
    assert a == b, "the swaps to an identical park.py changed trajectories.csv"


def test_a_state_format_without_thaw_rebuilds_instead_of_claiming_the_state(tmp_path):
    """The base `thaw` refuses (as the Rust trait's default): a controller that names a state
    format but does not override `thaw` gets `rebuild`, not a silent "took over"."""
    script = tmp_path / "no_thaw.py"
    script.write_text(
        "import sys\n"
        f"sys.path.insert(0, {str(PARK.parent)!r})\n"
        "import fleet, park\n\n"
        "class NoThaw(park.Park):\n"
        "    thaw = fleet.Controller.thaw\n\n"
        "    def setup(self):\n"
        "        super().setup()\n"
        "        self.state_format = ('no-thaw', 1)\n\n"
        "    def rebuild(self, tick, states):\n"
        "        self.log(f'rebuild called at tick {tick.tick}')\n\n"
        "fleet.run(NoThaw)\n"
    )
    scenario = with_swaps(PARK_SMALL, tmp_path / "no-thaw.toml", [sys.executable, script], 5.0)
    r, domain = fleet_run(scenario, tmp_path / "run", *python_controller_args(script))
    assert r.returncode == 0, r.stdout + r.stderr
    assert_nothing_left(domain)
    log = (tmp_path / "run" / "controller-e2.log").read_text()
    assert "took over" not in log, log
    assert "tick 250: no handover: rebuilding from the measured state" in log, log
    assert "rebuild called at tick 250" in log, log


def read_line(p, limit):
    """The first line of ``p``'s stdout within ``limit`` s."""
    ready, _, _ = select.select([p.stdout], [], [], limit)
    assert ready, f"fleet printed nothing in {limit} s"
    return p.stdout.readline()


def swap(domain, *args):
    return run([binary("fleet"), "swap", domain, *args], 120, cwd=REPO)


def start_long_realtime(out, *args, env=None):
    """`fleet run` of tests/long-realtime.toml (a minute, realtime) with ``args``, once it
    runs: its process and its domain. The caller stops it (SIGTERM to its group)."""
    p = subprocess.Popen(
        [binary("fleet"), "run", REPO / "configs/tests/long-realtime.toml", "--out", out,
         "--no-plot", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, text=True,
        cwd=REPO, env=env)
    try:
        first = read_line(p, 60)
        assert first.startswith("fleet: run "), first
        domain = first.split()[2].rstrip(":")
        deadline = time.monotonic() + 60
        while not (out / "trajectories.csv").exists():
            assert time.monotonic() < deadline, "the run did not start"
            time.sleep(0.05)
    except BaseException:
        os.killpg(p.pid, signal.SIGTERM)
        wait(p, 60)
        raise
    return p, domain


def test_fleet_swap_hands_a_realtime_fleet_to_python_and_back(tmp_path):
    out = tmp_path / "run"
    p, domain = start_long_realtime(out)
    try:
        to_python = swap(domain, "--controller", f"{sys.executable} {PARK}")
        assert to_python.returncode == 0, to_python.stdout + to_python.stderr
        assert "epoch 2 is in charge" in to_python.stdout, to_python.stdout
        time.sleep(1.0)
        back = swap(domain, "--controller", "builtin")
        assert back.returncode == 0, back.stdout + back.stderr
        assert "epoch 3 is in charge" in back.stdout, back.stdout
        e3 = out / "controller-e3.log"
        deadline = time.monotonic() + 10
        while "took over" not in e3.read_text() and "rebuilding" not in e3.read_text():
            assert time.monotonic() < deadline, e3.read_text()
            time.sleep(0.05)
    finally:
        os.killpg(p.pid, signal.SIGTERM) if p.poll() is None else None
        r = wait(p, 60)
    assert r.returncode == 128 + signal.SIGTERM, r.stderr
    assert_nothing_left(domain)
    s = json.loads((out / "summary.json").read_text())
    assert [w["to_epoch"] for w in s["swaps"]] == [2, 3], s["swaps"]
    assert all(w["missed_ticks"] == 0 for w in s["swaps"]), s["swaps"]
    for epoch in (2, 3):
        log = (out / f"controller-e{epoch}.log").read_text()
        assert "took over the handed-over state" in log, log


def test_a_python_successor_holds_while_a_hung_predecessor_never_hands_over(tmp_path):
    """Realtime: the old controller hangs while it freezes its state (the fixture's
    hang-in-freeze). The Python successor answers every tick meanwhile, holding the robots'
    motion, then rebuilds; the manager kills the hung one and `fleet swap` says the handover
    was lost. No tick is missed."""
    out = tmp_path / "run"
    env = dict(os.environ, FLEET_FIXTURE="hang-in-freeze")
    p, domain = start_long_realtime(out, "--controller-bin", binary("fixture-controller"),
                                    env=env)
    try:
        to_python = swap(domain, "--controller", f"{sys.executable} {PARK}")
        assert to_python.returncode == 0, to_python.stdout + to_python.stderr
        assert "epoch 2 is in charge" in to_python.stdout, to_python.stdout
        assert "the handover was lost" in to_python.stderr, to_python.stderr
    finally:
        os.killpg(p.pid, signal.SIGTERM) if p.poll() is None else None
        r = wait(p, 60)
    assert r.returncode == 128 + signal.SIGTERM, r.stderr
    assert_nothing_left(domain)
    s = json.loads((out / "summary.json").read_text())
    assert [w["to_epoch"] for w in s["swaps"]] == [2], s["swaps"]
    assert s["swaps"][0]["missed_ticks"] == 0, s["swaps"]
    log = (out / "controller-e2.log").read_text()
    assert "holding the robots' motion" in log and "no handover: rebuilding" in log, log
