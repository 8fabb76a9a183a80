"""What the tests share: the repository's paths and binaries, subprocesses under watchdogs,
and the checks that a run left nothing behind."""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from fleet.services import domain_prefix

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("FLEET_BIN_DIR", REPO / "target" / "release"))
PARK = REPO / "examples" / "python" / "park.py"
DEMO = REPO / "configs" / "demo.toml"


def binary(name: str) -> Path:
    """A release binary of the workspace (built by `cargo build --release` / the Rust tests)."""
    path = BIN / name
    if not path.exists():
        raise AssertionError(f"{path} is missing: run `cargo build --release` first")
    return path


def run(cmd, timeout: float, **kw) -> subprocess.CompletedProcess:
    """Runs ``cmd`` in its own process group; past ``timeout`` s the whole group is killed
    and the test fails naming the command."""
    p = subprocess.Popen([str(c) for c in cmd], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         start_new_session=True, text=True, **kw)
    return wait(p, timeout, cmd)


def wait(p: subprocess.Popen, timeout: float, cmd=None) -> subprocess.CompletedProcess:
    """Waits for ``p`` at most ``timeout`` s (then kills its process group and fails)."""
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
        raise AssertionError(
            f"watchdog: {cmd or p.args} still running after {timeout} s\n"
            f"stdout:\n{out}\nstderr:\n{err}"
        ) from None
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


def leftover_files(domain: str) -> list[str]:
    """Files of ``domain`` still in /dev/shm or iceoryx2's folders."""
    prefix = domain_prefix(domain)
    found = []
    for d in ("/dev/shm", "/tmp/iceoryx2", "/tmp/iceoryx2/services", "/tmp/iceoryx2/nodes"):
        try:
            found += [f"{d}/{n}" for n in os.listdir(d) if n.startswith(prefix)]
        except OSError:
            pass
    nodes = Path("/tmp/iceoryx2/nodes")
    if nodes.is_dir():
        for sub in nodes.iterdir():
            if sub.is_dir():
                found += [str(f) for f in sub.iterdir() if f.name.startswith(prefix)]
    return found


def processes_of(domain: str) -> list[int]:
    """Live processes whose command line has ``--domain DOMAIN``."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            args = Path(f"/proc/{entry}/cmdline").read_bytes().split(b"\0")
            state = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            continue
        if state != "Z" and any(
            a == b"--domain" and b == domain.encode() for a, b in zip(args, args[1:])
        ):
            pids.append(int(entry))
    return pids


def assert_nothing_left(domain: str, limit: float = 3.0) -> None:
    """No file and no process of ``domain`` is left (waiting up to ``limit`` s for exits)."""
    deadline = time.monotonic() + limit
    while (processes_of(domain) or leftover_files(domain)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not processes_of(domain), f"run {domain} left processes: {processes_of(domain)}"
    assert not leftover_files(domain), f"run {domain} left files: {leftover_files(domain)}"


def run_id(stdout: str) -> str:
    """The run id (= the run's domain) that `fleet run` printed ("fleet: run ID: ...")."""
    m = re.search(r"^fleet: run ([^:\s]+):", stdout, re.M)
    assert m, f"no run id in fleet's output:\n{stdout}"
    return m.group(1)


def fleet_help(*words) -> str:
    """`fleet WORDS --help`."""
    return run([binary("fleet"), *words, "--help"], 30).stdout


def python_controller_args(script: Path = PARK) -> list[str]:
    """The `fleet run` arguments that run ``script`` under this test's Python."""
    return ["--controller", python_command(script)]


def python_command(script: Path = PARK) -> str:
    """``script`` under this test's Python, as one `--controller` string."""
    return f"{shlex.quote(sys.executable)} {shlex.quote(str(script))}"


def fleet_run(scenario: Path, out: Path, *args, timeout: float = 180, env=None) -> tuple[
        subprocess.CompletedProcess, str]:
    """`fleet run SCENARIO --out OUT --no-plot ARGS` under a watchdog (in ``env`` if given);
    the result and the run's domain."""
    r = run([binary("fleet"), "run", scenario, "--out", out, "--no-plot", *args], timeout,
            cwd=REPO, env=env)
    return r, run_id(r.stdout)


def trajectories(out: Path) -> tuple[list[str], np.ndarray]:
    """trajectories.csv of a run: its header and its rows (empty cells are NaN)."""
    lines = (out / "trajectories.csv").read_text().splitlines()
    header = lines[0].split(",")
    rows = np.array(
        [[float(v) if v else np.nan for v in line.split(",")] for line in lines[1:]]
    )
    return header, rows
