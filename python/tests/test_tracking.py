"""The referee measures tracking against the task's own reference, which the sim publishes in
every state: examples/python/track.py tracks it from the published fields alone, within 2× the
built-in controller's error; a controller that ignores its trajectory gets its true error; a
live swap between two controllers that both track the published reference does not jump the
task."""

import json
import sys

import numpy as np

from fleet.description import parse
from harness import (
    REPO, assert_nothing_left, binary, fleet_run, python_command, run, trajectories,
)

COURSE = REPO / "configs" / "course.toml"
TRACK = REPO / "examples" / "python" / "track.py"
GO_TO_GOAL = REPO / "examples" / "python" / "go_to_goal.py"


def summary(out):
    return json.loads((out / "summary.json").read_text())


def robot(out):
    return summary(out)["per_robot"][0]


def run_ok(scenario, out, *args):
    r, domain = fleet_run(scenario, out, *args)
    assert r.returncode == 0, r.stdout + r.stderr
    assert_nothing_left(domain)
    return r


def test_the_published_reference_is_in_every_state_and_track_py_follows_it(tmp_path):
    run_ok(COURSE, tmp_path / "builtin")
    run_ok(COURSE, tmp_path / "track", "--controller", python_command(TRACK))
    builtin, track = robot(tmp_path / "builtin"), robot(tmp_path / "track")
    assert track["done"], track
    assert 0.0 < track["tracking_rms_m"] <= 2.0 * builtin["tracking_rms_m"], (track, builtin)
    assert track["tracking_max_m"] <= 2.0 * builtin["tracking_max_m"], (track, builtin)
    # Its claim is kept beside the referee's numbers, under its own name.
    assert track["claimed_tracking_rms_m"] > 0.0
    # The description says what the referee measured against: the reference's duration.
    described = parse(run([binary("fleet"), "check", COURSE, "--json"], 60, cwd=REPO).stdout)
    assert described.reference_duration[0] == builtin["reference_duration_s"]
    r = described.references[0]
    assert r["time_origin_s"] == 0.0 and len(r["cubic"]["cx"]) == 4 and "spline" not in r
    # The CSV's ref_x/ref_y are the referee's: the same in both runs (same task, same ticks).
    h, a = trajectories(tmp_path / "builtin")
    _, b = trajectories(tmp_path / "track")
    n = min(len(a), len(b))
    ref = [h.index("ref_x"), h.index("ref_y")]
    np.testing.assert_array_equal(a[:n, ref], b[:n, ref])


def test_a_controller_that_ignores_its_trajectory_gets_its_true_error(tmp_path):
    run_ok(COURSE, tmp_path / "go", "--controller", python_command(GO_TO_GOAL))
    r = robot(tmp_path / "go")
    s = summary(tmp_path / "go")
    # Straight to the goal: done, but metres from the reference, whatever it claims.
    assert r["done"], r
    assert r["tracking_rms_m"] > 0.3 and r["tracking_max_m"] > 1.0, r
    assert "claimed_tracking_rms_m" not in r, r
    assert s["tracking_rms_m"] == r["tracking_rms_m"]
    assert s["groups"][0]["tracking_max_m"] == r["tracking_max_m"]


def errors(out):
    """(t, distance robot → the referee's reference) of robot 0 at every row."""
    h, rows = trajectories(out)
    t = rows[:, h.index("t")]
    d = np.hypot(rows[:, h.index("x")] - rows[:, h.index("ref_x")],
                 rows[:, h.index("y")] - rows[:, h.index("ref_y")])
    return t, d


def test_a_realtime_swap_builtin_to_track_py_and_back_does_not_jump_the_task(tmp_path):
    words = json.dumps([sys.executable, str(TRACK)])
    swapped = tmp_path / "course-swaps.toml"
    swapped.write_text(COURSE.read_text() + f"""
[[events]]
at = 5.0
swap-controller = {{ command = {words} }}

[[events]]
at = 12.0
swap-controller = {{ command = "builtin" }}
""")
    run_ok(COURSE, tmp_path / "plain", "--mode", "realtime")
    run_ok(swapped, tmp_path / "swapped", "--mode", "realtime")
    s = summary(tmp_path / "swapped")
    assert [w["to_epoch"] for w in s["swaps"]] == [2, 3], s["swaps"]
    assert all(w["missed_ticks"] == 0 for w in s["swaps"]), s["swaps"]
    plain, swap = robot(tmp_path / "plain"), robot(tmp_path / "swapped")
    assert swap["done"], swap
    # Both controllers track the one published reference: the error around the swaps stays
    # what the never-swapped run has (millimetres), not the metres of two references.
    t0, d0 = errors(tmp_path / "plain")
    t1, d1 = errors(tmp_path / "swapped")
    window = lambda t: (t >= 4.0) & (t <= 14.0)  # noqa: E731
    assert d1[window(t1)].max() <= d0[window(t0)].max() + 0.01, (
        d1[window(t1)].max(), d0[window(t0)].max())
    assert swap["tracking_rms_m"] <= 1.5 * plain["tracking_rms_m"] + 0.005, (swap, plain)
