"""examples/python/park.py against a line-by-line scalar port of the Rust law (math's libm
functions are the ones Rust calls): the same commands, the latch, no NaN at the singular
places."""

import importlib.util
import math
from types import SimpleNamespace

import numpy as np
import pytest

import fleet

from harness import PARK

spec = importlib.util.spec_from_file_location("park_example", PARK)
park = importlib.util.module_from_spec(spec)
spec.loader.exec_module(park)

K1, K2, K3, PTOL, HTOL, VMAX, WMAX = 0.5, 1.2, 0.8, 0.05, 0.1, 0.5, 1.0


def wrap(a):
    r = math.fmod(a, 2 * math.pi)
    if r < 0.0:
        r += 2 * math.pi
    return r - 2 * math.pi if r > math.pi else r


def sinc(x):
    return 1.0 - x * x / 6.0 if abs(x) < 1e-4 else math.sin(x) / x


def rust_command(x, y, th, g):
    """parking_command of controller/src/laws/parking.rs, scalar: (v, ω, parked)."""
    c, s = math.cos(g[2]), math.sin(g[2])
    dx, dy = x - g[0], y - g[1]
    lx, ly = c * dx - (-s) * dy, (-s) * dx + c * dy
    he = wrap(th - g[2])
    rho = math.sqrt(lx * lx + ly * ly)
    alpha = wrap(math.atan2(ly, lx) - he + math.pi)
    delta = wrap(alpha + he)
    clip = lambda v, m: min(max(v, -m), m)  # noqa: E731
    if rho < PTOL:
        if abs(he) < HTOL:
            return 0.0, 0.0, True
        return 0.0, clip(-K2 * he, WMAX), False
    v = K1 * rho * math.cos(alpha)
    w = K2 * alpha + K1 * sinc(alpha) * math.cos(alpha) * (alpha + K3 * delta)
    return clip(v, VMAX), clip(w, WMAX), False


def controller(goals, robots=None):
    """park.py over a fleet of ``goals``, driving the group of ``robots`` (default: all)."""
    n = len(goals)
    c = park.Park()
    c.fleet = SimpleNamespace(
        n=n, goals=np.array(goals, dtype=float), tasks=("park",) * n,
        params={"v_max": np.full(n, VMAX), "omega_max": np.full(n, WMAX)})
    ids = np.arange(n) if robots is None else np.array(robots, dtype=np.int64)
    c.group = fleet.Group(name="fleet" if robots is None else "g", index=0, robots=ids)
    c.settings = {"parking": {"k1": K1, "k2": K2, "k3": K3, "position-tolerance": PTOL,
                              "heading-tolerance": HTOL}}
    c.setup()
    return c


def step(c, poses):
    states = np.zeros(len(poses), dtype=fleet.STATE_DTYPE)
    states["x"], states["y"], states["theta"] = np.array(poses, dtype=float).T
    commands = np.zeros(len(c.group.robots), dtype=fleet.COMMAND_DTYPE)
    c.step(fleet.Tick(0, 0.0), states, commands)
    return commands


def test_the_commands_are_the_rust_laws():
    rng = np.random.default_rng(3)
    n = 4000
    goals = np.column_stack([rng.uniform(-5, 5, n), rng.uniform(-5, 5, n),
                             rng.uniform(-4, 4, n)])
    poses = goals + np.column_stack([rng.normal(0, 2, n), rng.normal(0, 2, n),
                                     rng.uniform(-7, 7, n)])
    # The singular places: on the goal, on the goal position facing away, α = ±π, α = 0.
    poses[0] = goals[0]
    poses[1] = goals[1] + [0, 0, math.pi]
    poses[2] = goals[2] + [1e-9, 0, 0]
    poses[3] = [goals[3][0] + math.cos(goals[3][2]), goals[3][1] + math.sin(goals[3][2]),
                goals[3][2] + math.pi]
    poses[4] = [goals[4][0] - math.cos(goals[4][2]), goals[4][1] - math.sin(goals[4][2]),
                goals[4][2]]
    out = step(controller(goals), poses)
    assert np.isfinite(out["v"]).all() and np.isfinite(out["omega"]).all()
    for i in range(n):
        v, w, parked = rust_command(*poses[i], goals[i])
        assert out["v"][i] == pytest.approx(v, abs=1e-12), i
        assert out["omega"][i] == pytest.approx(w, abs=1e-12), i
        assert out["task_status"][i] == int(parked), i


def test_the_latch_holds_until_pushed_two_tolerances_away():
    c = controller([[0.0, 0.0, 0.0]])
    assert step(c, [[0.01, 0.0, 0.0]])["task_status"][0] == fleet.TASK_DONE
    # Nudged, but within 2 tolerances: still parked, command zero.
    out = step(c, [[0.09, 0.0, 0.15]])
    assert (out["task_status"][0], out["v"][0], out["omega"][0]) == (fleet.TASK_DONE, 0, 0)
    # Pushed out: re-engaged.
    out = step(c, [[0.2, 0.0, 0.0]])
    assert out["task_status"][0] == fleet.TASK_ACTIVE and out["v"][0] != 0.0


def test_an_unusable_state_stops_and_keeps_the_latch():
    c = controller([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    step(c, [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    out = step(c, [[float("nan"), 0.0, 0.0], [float("inf"), 0.0, 0.0]])
    assert (out["v"] == 0).all() and (out["omega"] == 0).all()
    assert (out["task_status"] == fleet.TASK_ACTIVE).all()
    assert c.parked.tolist() == [True, False]


def test_the_latch_survives_freeze_and_thaw_in_the_builtin_format():
    c = controller([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 0.0, 0.0]])
    step(c, [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    assert c.state_format == ("fleet-builtin", 1)
    data = c.freeze()
    assert len(data) == 3 * 32
    # The built-in's bytes: phase u32, parked u32, then zeros (controller/src/task/snapshot.rs).
    assert data[4:8] == (1).to_bytes(4, "little") and data[36:40] == bytes(4)
    d = controller([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 0.0, 0.0]])
    assert d.thaw(data) is True
    assert d.parked.tolist() == [True, False, True]
    assert d.thaw(data[:-1]) is False


def test_a_group_drives_only_its_robots_each_as_the_whole_fleet_would():
    goals = [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 0.0, 0.0], [3.0, 3.0, 1.0]]
    poses = [[-1.0, 0.5, 0.2], [2.0, 2.0, 1.0], [2.5, -0.5, -0.4], [0.0, 0.0, 0.0]]
    whole = step(controller(goals), poses)
    group = controller(goals, robots=[1, 3])
    ours = step(group, poses)
    assert len(ours) == 2  # commands[j] drives robot group.robots[j]
    for j, robot in enumerate([1, 3]):
        assert (ours[j]["v"], ours[j]["omega"]) == (whole[robot]["v"], whole[robot]["omega"])
    # The group's handover holds its own robots only (the built-in's 32 bytes each).
    assert len(group.freeze()) == 2 * park.BUILTIN_SNAPSHOT.itemsize
