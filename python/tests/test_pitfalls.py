"""What docs/PROTOCOL.md's "Writing a controller without the package: pitfalls" says of the
iceoryx2 0.10 Python bindings, checked against them: a signal during ``Listener.timed_wait``,
a sim killed with SIGKILL, a user header without ``type_name()``. A change of the bindings'
behaviour fails here first, and the document is corrected with it."""

import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import iceoryx2 as iox2
import pytest

from fleet import services
from fleet.wire import CommandHeader
from harness import REPO, assert_nothing_left, binary, leftover_files, run, wait

#: A child that waits in ``Listener.timed_wait`` on the state-ready event, as a controller
#: does, and reports what ends the wait. With ``handler``, SIGTERM sets a flag (as the package
#: does); the child then cleans up and exits 128 + 15.
WAITER = r'''
import signal, sys
import iceoryx2 as iox2
from fleet import services

domain, mode = sys.argv[1], sys.argv[2]
got = []
if mode == "handler":
    signal.signal(signal.SIGTERM, lambda signum, frame: got.append(signum))
node = services.create_node(domain, "waiter")
event = services.state_ready_event(node)
listener = event.listener_builder().create()
print("waiting", flush=True)
try:
    # The flag is checked before each wait: a signal that lands between two waits does not
    # interrupt the next one.
    while not got:
        listener.timed_wait(iox2.Duration.from_secs_f64(1.0))
    print(f"the signal came between two waits, flag {got}", flush=True)
except iox2.ListenerWaitError as e:
    print(f"raised {e!r}, flag {got}", flush=True)
listener.delete()
del event
node = None
services.release_domain_if_unused(domain)
sys.exit(128 + got[0] if got else 1)
'''


def _start_waiter(tmp_path: Path, domain: str, mode: str) -> subprocess.Popen:
    script = tmp_path / "waiter.py"
    script.write_text(WAITER)
    p = subprocess.Popen([sys.executable, script, domain, mode], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, start_new_session=True, text=True)
    # Watchdog: a child that never gets to its wait is killed, and the readline returns.
    watchdog = threading.Timer(30, lambda: os.killpg(p.pid, signal.SIGKILL))
    watchdog.start()
    try:
        assert p.stdout.readline().strip() == "waiting", p.stderr.read()
        # Printed just before its wait: once it sleeps (state S), it sleeps in the wait, the
        # only call left that blocks.
        deadline = time.monotonic() + 20
        while Path(f"/proc/{p.pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "S":
            assert p.poll() is None and time.monotonic() < deadline, "never waited"
            time.sleep(0.01)
    finally:
        watchdog.cancel()
    return p


def test_sigterm_in_timed_wait_raises_listener_wait_error_interrupt_signal(tmp_path):
    domain = f"pytest-pit-term-{os.getpid()}"
    p = _start_waiter(tmp_path, domain, "handler")
    p.send_signal(signal.SIGTERM)
    r = wait(p, 20)
    # The handler ran (the flag is set) and the wait raised instead of returning.
    raised = "raised ListenerWaitError('InterruptSignal'), flag [15]"
    assert raised in r.stdout, r.stdout + r.stderr
    assert r.returncode == 128 + signal.SIGTERM, r.stderr
    assert_nothing_left(domain)


def test_without_a_handler_sigterm_ends_the_process_with_its_files_left(tmp_path):
    domain = f"pytest-pit-default-{os.getpid()}"
    p = _start_waiter(tmp_path, domain, "default")
    p.send_signal(signal.SIGTERM)
    r = wait(p, 20)
    assert r.returncode == -signal.SIGTERM, "killed by the signal, no clean-up ran"
    assert "raised" not in r.stdout
    assert leftover_files(domain), "its node and services stay in /dev/shm"
    cleaned = run([binary("fleet"), "clean", "--domain", domain], 30)
    assert cleaned.returncode == 0, cleaned.stderr
    assert_nothing_left(domain)


def _wait_for_text(path: Path, text: str, limit: float) -> None:
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text():
            return
        time.sleep(0.05)
    raise AssertionError(f"watchdog: no {text!r} in {path} within {limit} s")


def _config(domain: str):
    config = iox2.config.default()
    config.global_cfg.prefix = iox2.FileName.new(services.domain_prefix(domain))
    return config


@pytest.mark.parametrize("removal", ["try_remove_stale_resources", "a new node"])
def test_a_killed_sim_keeps_its_publisher_until_node_list_finds_it_dead(tmp_path, removal):
    """kill -9 of a sim started by hand: the state service still counts its publisher, so a
    controller waiting for that count to drop waits on; ``Node.list`` reports the sim's node
    as ``NodeState.Dead``, and once its stale resources are removed (by the dead node's view, or
    by iceoryx2 when another node is created in the domain) the count is 0, upon which the
    package's controller stops ("the sim went away", exit 0)."""
    domain = f"pytest-pit-kill-{os.getpid()}-{removal.replace(' ', '-')}"
    sim = subprocess.Popen(
        [binary("fleet-sim"), "--scenario", REPO / "configs/tests/long-lockstep.toml",
         "--domain", domain, "--out", tmp_path / "out"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    log = tmp_path / "controller.log"
    with open(log, "w") as err:
        ctl = subprocess.Popen(
            [sys.executable, REPO / "examples/python/go_to_goal.py", "--domain", domain],
            stdout=subprocess.DEVNULL, stderr=err, start_new_session=True)
    node = state = None
    try:
        _wait_for_text(log, "controller ready", 60)
        node = services.create_node(domain, "observer")
        state = services.state_service(node)
        assert state.dynamic_config.number_of_publishers == 1
        sim.kill()
        assert sim.wait(timeout=20) == -signal.SIGKILL
        # The dead sim's publisher is still counted: nothing has removed its resources.
        assert state.dynamic_config.number_of_publishers == 1
        assert ctl.poll() is None, "the controller cannot tell the sim is gone"
        nodes = iox2.Node.list(iox2.ServiceType.Ipc, _config(domain))
        dead = [n for n in nodes if isinstance(n, iox2.NodeState.Dead)]
        assert len(dead) == 1, nodes
        view = dead[0][0]  # the DeadNodeView inside the NodeState
        assert view.details.name.as_str() == "fleet-sim"
        assert view.details.process_id == sim.pid
        alive = {n[0].details.name.as_str() for n in nodes if isinstance(n, iox2.NodeState.Alive)}
        assert alive == {"fleet-controller-e1", "observer"}, alive
        if removal == "try_remove_stale_resources":
            view.try_remove_stale_resources()
        else:
            # Creating a node (dropped at once) cleans up the domain's dead nodes.
            services.create_node(domain, "newcomer")
        assert state.dynamic_config.number_of_publishers == 0
        assert wait(ctl, 20).returncode == 0
        assert "controller stopped: the sim went away" in log.read_text()
    finally:
        for p in (sim, ctl):
            if p.poll() is None:
                p.kill()
                p.wait()
        state = None
        node = None
    services.release_domain_if_unused(domain)
    assert_nothing_left(domain)


class _NoTypeName(ctypes.Structure):
    """``fleet::CommandHeader``'s fields without its ``type_name()``."""

    _fields_ = CommandHeader._fields_


class _Named(_NoTypeName):
    @staticmethod
    def type_name() -> str:
        return "fleet::CommandHeader"


def test_a_user_header_without_type_name_is_another_type(monkeypatch):
    domain = f"pytest-pit-header-{os.getpid()}"
    a = services.create_node(domain, "a")
    b = services.create_node(domain, "b")
    real = services.command_service(a, "fleet")
    # Without type_name() the bindings name the type after the Python class: the open fails.
    monkeypatch.setattr(services, "CommandHeader", _NoTypeName)
    with pytest.raises(Exception, match="IncompatibleTypes"):
        services.command_service(b, "fleet")
    # The same fields with the Rust type name open it.
    monkeypatch.setattr(services, "CommandHeader", _Named)
    opened = services.command_service(b, "fleet")
    del opened, real
    # The other way round: a controller that comes first with the unnamed header creates the
    # service under its Python name, and the sim's own type cannot open it.
    monkeypatch.setattr(services, "CommandHeader", _NoTypeName)
    first = services.command_service(a, "early")
    monkeypatch.setattr(services, "CommandHeader", CommandHeader)
    with pytest.raises(Exception, match="IncompatibleTypes"):
        services.command_service(b, "early")
    del first
    a = b = None
    services.release_domain_if_unused(domain)
    assert_nothing_left(domain)


def test_a_controller_without_state_takes_over_without_waiting_for_a_handover():
    """The package's rule for a controller with no ``state_format``: nothing to thaw, so at a
    takeover it rebuilds at once, never waiting for the predecessor's handover (the Rust
    runtime waits for the sample, then rebuilds; PROTOCOL.md's pitfalls say both)."""
    from types import SimpleNamespace

    from fleet.runtime import Runtime

    class Stateless:
        state_format = None

        def __init__(self):
            self.rebuilt = []

        def rebuild(self, tick, states):
            self.rebuilt.append(tick.tick)

    runtime = Runtime.__new__(Runtime)  # the rule alone: no node, no ports
    runtime.launch = SimpleNamespace(handover=True)
    runtime.stopped = lambda: False
    runtime.handover = SimpleNamespace(
        wait_for=lambda *args: pytest.fail("a controller without state waited for a handover"))
    ctl = Stateless()
    runtime._take_over(ctl, SimpleNamespace(tick=7, time=0.14), states=None)
    assert ctl.rebuilt == [7]
