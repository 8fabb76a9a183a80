"""Live swaps between the built-in controller and examples/python/park.py, both ways, with zero
missed ticks: scripted in a lockstep scenario, and with `fleet swap --controller` in realtime."""

import json
import os
import select
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from harness import (
    DEMO, PARK, REPO, assert_nothing_left, binary, fleet_help, fleet_run, run, trajectories,
    wait,
)


def needs_program_swaps():
    if "--controller" not in fleet_help("swap"):
        pytest.skip("this fleet cannot swap to another program yet")


def test_scripted_swaps_builtin_to_python_to_builtin_keep_the_lockstep_run(tmp_path):
    needs_program_swaps()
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


def read_line(p, limit):
    """The first line of ``p``'s stdout within ``limit`` s."""
    ready, _, _ = select.select([p.stdout], [], [], limit)
    assert ready, f"fleet printed nothing in {limit} s"
    return p.stdout.readline()


def swap(domain, *args):
    return run([binary("fleet"), "swap", domain, *args], 120, cwd=REPO)


def test_fleet_swap_hands_a_realtime_fleet_to_python_and_back(tmp_path):
    needs_program_swaps()
    out = tmp_path / "run"
    p = subprocess.Popen(
        [binary("fleet"), "run", REPO / "configs/tests/long-realtime.toml", "--out", out,
         "--no-plot"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, text=True,
        cwd=REPO)
    try:
        first = read_line(p, 60)
        assert first.startswith("fleet: run "), first
        domain = first.split()[2].rstrip(":")
        deadline = time.monotonic() + 60
        while not (out / "trajectories.csv").exists():
            assert time.monotonic() < deadline, "the run did not start"
            time.sleep(0.05)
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
