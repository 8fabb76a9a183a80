"""Through the real sim: examples/python/park.py parks the demo fleet, within 1 mm of the
built-in controller; the package answers signals and bad input with the protocol's exit codes
and leaves nothing behind."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from harness import (
    DEMO, PARK, assert_nothing_left, binary, fleet_run, leftover_files, python_controller_args,
    run, trajectories, wait,
)


def test_park_py_parks_the_demo_fleet_within_a_millimetre_of_the_builtin(tmp_path):
    builtin, d1 = fleet_run(DEMO, tmp_path / "builtin")
    assert builtin.returncode == 0, builtin.stdout + builtin.stderr
    assert_nothing_left(d1)
    py, d2 = fleet_run(DEMO, tmp_path / "python", *python_controller_args())
    assert py.returncode == 0, py.stdout + py.stderr
    assert "tasks done 36/36" in py.stdout, py.stdout
    assert_nothing_left(d2)
    h1, a = trajectories(tmp_path / "builtin")
    h2, b = trajectories(tmp_path / "python")
    assert h1 == h2
    assert a.shape == b.shape, "the runs did not last as many ticks"
    np.testing.assert_array_equal(a[:, :2], b[:, :2])  # the same (t, robot) rows
    xy = [h1.index("x"), h1.index("y")]
    worst = np.abs(a[:, xy] - b[:, xy]).max()
    assert worst <= 1e-3, f"trajectories differ by {worst} m"


def test_a_python_controller_started_by_hand_beside_the_sim_leaves_nothing(tmp_path):
    domain = f"pytest-hand-{os.getpid()}"
    sim = subprocess.Popen(
        [binary("fleet-sim"), "--scenario", DEMO, "--domain", domain, "--out", tmp_path],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, text=True)
    try:
        ctrl = run([sys.executable, PARK, "--domain", domain, "--scenario", DEMO], 120)
    finally:
        sim_out = wait(sim, 60)
    assert ctrl.returncode == 0, ctrl.stderr
    assert "controller stopped: end of run" in ctrl.stderr
    assert sim_out.returncode == 0, sim_out.stderr
    assert '"all_done": true' in (tmp_path / "summary.json").read_text()
    assert_nothing_left(domain)


def test_sigterm_ends_a_waiting_controller_with_143_and_nothing_left():
    domain = f"pytest-term-{os.getpid()}"
    p = subprocess.Popen([sys.executable, PARK, "--domain", domain],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                         text=True)
    deadline = time.monotonic() + 20
    while not leftover_files(domain) and time.monotonic() < deadline:
        time.sleep(0.05)  # until its node exists and it waits for the description
    assert leftover_files(domain), "the controller made no node within 20 s"
    p.send_signal(signal.SIGTERM)
    r = wait(p, 20)
    assert r.returncode == 128 + signal.SIGTERM, r.stderr
    assert_nothing_left(domain)


@pytest.mark.parametrize("args, code, message", [
    (["--domain", "d", "--epoch", "0"], 2, "1 or more"),
    (["--domain", "d", "--scenario", "/nonexistent/s.toml"], 2, "cannot read"),
    (["--domain", "d", "--bogus"], 2, "unrecognized arguments"),
    (["--domain", "a b"], 2, "may contain only"),  # as the Rust controllers: bad input
])
def test_bad_input_exits_with_the_rust_sides_code_naming_it(args, code, message):
    r = run([sys.executable, PARK, *args], 30)
    assert r.returncode == code, r.stderr
    assert message in r.stderr


def test_the_readme_example_is_go_to_goal_py_and_parks_the_demo(tmp_path):
    from harness import REPO

    example = REPO / "examples" / "python" / "go_to_goal.py"
    readme = (REPO / "README.md").read_text()
    body = example.read_text().split('"""', 2)[2].lstrip("\n")
    assert f"```python\n{body}```" in readme, "README's example is not go_to_goal.py"
    r, domain = fleet_run(DEMO, tmp_path / "run", *python_controller_args(example))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "tasks done 36/36" in r.stdout, r.stdout
    assert_nothing_left(domain)


def test_a_step_that_raises_exits_1_with_its_traceback_and_leaves_nothing(tmp_path):
    script = tmp_path / "broken.py"
    script.write_text(
        "import fleet\n\n"
        "class Broken(fleet.Controller):\n"
        "    def step(self, tick, states, commands):\n"
        "        raise RuntimeError('broken on purpose')\n\n"
        "fleet.run(Broken)\n"
    )
    domain = f"pytest-broken-{os.getpid()}"
    sim = subprocess.Popen(
        [binary("fleet-sim"), "--scenario", DEMO, "--domain", domain, "--out", tmp_path / "o",
         "--startup-timeout", "30"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, text=True)
    try:
        ctrl = run([sys.executable, script, "--domain", domain], 60)
    finally:
        sim.send_signal(signal.SIGTERM)
        wait(sim, 30)
    assert ctrl.returncode == 1, ctrl.stderr
    assert "RuntimeError: broken on purpose" in ctrl.stderr
    assert_nothing_left(domain)


def test_a_python_controller_of_other_layouts_is_refused_by_name(tmp_path):
    """A package built against other wire layouts (its fingerprint patched) refuses the sim's
    description naming both fingerprints, and `fleet run` says so: exit 1, not a hang."""
    script = tmp_path / "other_layout.py"
    script.write_text(
        "import sys\n"
        f"sys.path.insert(0, {str(PARK.parent)!r})\n"
        "import fleet.description, fleet.runtime\n"
        "fleet.runtime.LAYOUT_FINGERPRINT = fleet.description.LAYOUT_FINGERPRINT = 1\n"
        "import park\n"
        "fleet.run(park.Park)\n"
    )
    r, domain = fleet_run(DEMO, tmp_path / "run", *python_controller_args(script))
    assert r.returncode == 1, r.stdout + r.stderr
    assert "wire layout fingerprint 0x" in r.stderr, r.stderr
    assert "this program's 0x0000000000000001" in r.stderr, r.stderr
    assert_nothing_left(domain)


@pytest.mark.parametrize("stuck_in, said", [
    ("setup", "never connected to the sim within the startup timeout (3.0 s)"),
    ("step", "never answered the first state within the startup timeout (3.0 s)"),
])
def test_a_controller_stuck_at_the_start_is_named_stopped_at_once_and_the_run_has_results(
        tmp_path, stuck_in, said):
    """A controller that never connects (stuck in ``setup``) or never answers tick 0 (stuck
    in its first ``step``) fails the run naming the controller, not the sim that waited for
    it; the sim still writes its summary (no tick ran); and the Python controller, sent
    SIGTERM in the user's code, stops there and then."""
    script = tmp_path / "stuck.py"
    body = "        while True:\n            time.sleep(1)\n"
    script.write_text(
        "import time\n\nimport fleet\n\n"
        "class Stuck(fleet.Controller):\n"
        "    def setup(self):\n"
        + (body if stuck_in == "setup" else "        pass\n") +
        "\n    def step(self, tick, states, commands):\n"
        + (body if stuck_in == "step" else "        pass\n") +
        "\nfleet.run(Stuck)\n"
    )
    r, domain = fleet_run(DEMO, tmp_path / "out", "--startup-timeout", "3",
                          "--controller", f"{sys.executable} {script}")
    assert r.returncode == 1, r.stdout + r.stderr
    assert said in r.stderr, r.stderr
    assert "stuck.py" in r.stderr.split(said)[0], r.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["ended_by"] == "no-controller" and summary["ticks"] == 0, summary
    log = (tmp_path / "out" / "controller-e1.log").read_text()
    assert "controller stopped: signal 15" in log, "stopped by SIGTERM, not killed: " + log
    assert_nothing_left(domain)
