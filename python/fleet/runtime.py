"""The controller process: the protocol every fleet controller follows (docs/PROTOCOL.md), as
the Rust runtime does it.

1. A node in the run's domain, iceoryx2's signal handling off, SIGINT/SIGTERM handled here.
2. Wait for the fleet description; check its schema and layout fingerprint; build the Fleet.
3. Its controller group (``--group``, else the description's only one): it reads the whole
   fleet's state and answers with one command per robot of its group, on its group's command
   service; it is in charge while the state header's ``active_epochs[group]`` is its epoch.
4. Per state sample (newest only): check it; an epoch that was active and no longer is freezes
   its state to the handover service and exits; one that becomes active mid-run thaws its
   predecessor's state (or rebuilds); a standby answers each tick once, the active one every
   tick; the end-of-run flag is answered, then the process exits.
5. Ports deleted before the node, so nothing of this process stays in /dev/shm.
"""

from __future__ import annotations

import ctypes
import gc
import signal
import sys
import time
import traceback

import numpy as np

from . import description, launch, profile
from .controller import Tick
from .errors import BadInput, FleetError, Mismatch
from .handover import HANDOVER_TIMEOUT, PENDING, REALTIME_HANDOVER_WAIT, Handover
from .services import (
    command_service, commands_ready_event, create_node, description_service,
    release_domain_if_unused, state_ready_event, state_service,
)
from .views import SliceView, header_at, slice_len
from .wire import (
    COMMAND_DTYPE, LAYOUT_FINGERPRINT, PHASE_PARKING, SCHEMA_VERSION, STATE_DTYPE,
    STATE_FLAG_END_OF_RUN, TASK_ACTIVE, CommandHeader, DescriptionHeader, StateHeader,
    fingerprint_text,
)

#: How often a waiting controller looks up from its wait (s).
WAKE_INTERVAL = 0.1

#: Why the loop stopped: the run ended, the sim went away, another epoch took over.
END_OF_RUN, SIM_GONE, DEACTIVATED = "end of run", "the sim went away", "deactivated"


class _Signals:
    """SIGINT/SIGTERM set a flag the loops check (and interrupt their waits)."""

    def __init__(self):
        self.received = 0
        # While the user's set-up runs no loop checks the flag: a signal then stops it at once.
        self.raise_now = False
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, self._on)

    def _on(self, signum, _frame):
        self.received = signum
        if self.raise_now:
            self.raise_now = False
            raise _Stopped()

    def __call__(self) -> bool:
        return self.received != 0


class _Stopped(Exception):
    """A signal arrived: leave through the normal clean-up."""


def _log(message: str) -> None:
    sys.stderr.write(f"fleet (python): {message}\n")
    sys.stderr.flush()


def _stop_commands(n: int) -> np.ndarray:
    """What ``commands`` holds before ``step``: stop, no reference, task active, parking."""
    c = np.zeros(n, dtype=COMMAND_DTYPE)
    for name in ("ref_x", "ref_y", "tracking_error"):
        c[name] = np.nan
    c["task_status"] = TASK_ACTIVE
    c["phase"] = PHASE_PARKING
    return c


def _deep_merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


class Runtime:
    """The node, the ports and the loop of one controller process."""

    def __init__(self, controller_class, run: launch.Launch, file_settings: dict | None,
                 signals: _Signals):
        self.cls = controller_class
        self.launch = run
        self.file_settings = file_settings
        self.stopped = signals
        self.profile = profile.Profile() if profile.enabled() else None
        self.node = create_node(run.domain, f"fleet-controller-e{run.epoch}")
        self.services = []
        self.ports = []
        self.handover = None
        # A takeover waiting for the predecessor's handover: (of tick, since, held yet).
        self._waiting = None

    # -- set-up -------------------------------------------------------------------------
    def _port(self, port):
        self.ports.append(port)
        return port

    def _check_signal(self):
        if self.stopped():
            raise _Stopped

    def wait_for_description(self):
        """The Fleet of the description the sim published, checked."""
        service = description_service(self.node)
        self.services.append(service)
        sub = self._port(service.subscriber_builder().create())
        while True:
            self._check_signal()
            sample = sub.receive()
            if sample is None:
                time.sleep(0.005)
                continue
            try:
                h = header_at(DescriptionHeader, sample.user_header_ptr)
                self._check_header("description", h.schema_version, h.layout_fingerprint)
                size = min(h.text_len, slice_len(sample))
                text = ctypes.string_at(sample.payload_ptr, size)
            finally:
                sample.delete()
            fleet = description.parse(text)
            if fleet.n != h.robot_count:
                raise FleetError(
                    f"the fleet description lists {fleet.n} robots but its header says "
                    f"{h.robot_count}"
                )
            return fleet

    @staticmethod
    def _check_header(what: str, schema: int, fingerprint: int) -> None:
        if schema != SCHEMA_VERSION:
            raise Mismatch(
                f"the sim's {what} speaks wire schema version {schema}, this program (the "
                f"fleet Python package) {SCHEMA_VERSION}: use the package of the same release"
            )
        if fingerprint != LAYOUT_FINGERPRINT:
            raise Mismatch(
                f"the sim's {what} carries the wire layout fingerprint "
                f"{fingerprint_text(fingerprint)}, this program's "
                f"{fingerprint_text(LAYOUT_FINGERPRINT)}: it was built against other layouts "
                "of the wire types"
            )

    def settings(self, fleet) -> dict:
        """This epoch's settings: the scenario file's [controller] table over the
        description's (``scenario.controller``), then ``--set`` lines."""
        settings = fleet.scenario.get("controller", {}) or {}
        if self.file_settings is not None:
            settings = _deep_merge(settings, self.file_settings)
        return launch.apply_sets(settings, self.launch.sets)

    def make_controller(self, fleet):
        """The user's controller, built with no arguments, given the fleet, this epoch's
        settings, epoch and domain, and set up; its ``state_format`` checked."""
        self._check_signal()
        self.stopped.raise_now = True
        try:
            ctrl = self.cls()
            ctrl.fleet = fleet
            ctrl.group = launch.choose_group(fleet, self.launch.group)
            ctrl.settings = self.settings(fleet)
            ctrl.epoch = self.launch.epoch
            ctrl.domain = self.launch.domain
            ctrl.setup()
        finally:
            self.stopped.raise_now = False
        fmt = ctrl.state_format
        if fmt is not None:
            from .handover import format_field
            try:
                name, version = fmt
                format_field(name)
                if not 0 <= int(version) <= 0xFFFFFFFF:
                    raise ValueError("its version must fit 32 bits")
            except (TypeError, ValueError) as e:
                raise BadInput(f"{self.cls.__name__}.state_format {fmt!r}: {e}") from e
        return ctrl

    # -- the loop -------------------------------------------------------------------------
    def run(self) -> str:
        """The description, then the controller, then the tick loop until the run ends, the
        sim goes away or another epoch takes over (which of the three it returns)."""
        fleet = self.wait_for_description()
        ctrl = self.make_controller(fleet)
        n, epoch = fleet.n, self.launch.epoch
        group, groups = ctrl.group, len(fleet.groups)
        g, m = group.index, len(group.robots)

        commands = command_service(self.node, group.name)
        state = state_service(self.node, groups)
        self.services += [commands, state]
        publisher = self._port(commands.publisher_builder().initial_max_slice_len(m).create())
        subscriber = self._port(state.subscriber_builder().create())
        listener = self._port(state_ready_event(self.node, groups).listener_builder().create())
        notifier = self._port(
            commands_ready_event(self.node, groups).notifier_builder().create()
        )
        frozen = ctrl.freeze() if ctrl.state_format is not None else b""
        self.handover = Handover(self.node, group.name, m, len(frozen))
        _log(f"controller ready: group {group.name} of {m} robots (fleet of {n}), epoch "
             f"{epoch}, domain {self.launch.domain}")

        state_view = SliceView(STATE_DTYPE, n, writeable=False)
        command_view = SliceView(COMMAND_DTYPE, m, writeable=True)
        stop_commands = _stop_commands(m)
        stop_address, stop_bytes = stop_commands.ctypes.data, stop_commands.nbytes
        signals = self.stopped
        clock = time.perf_counter_ns
        monotonic_ns = time.monotonic_ns
        prof = self.profile
        seen_sim = was_active = False
        last_tick = None
        while True:
            self._check_signal()
            try:
                listener.timed_wait(_WAKE)
            except Exception:  # interrupted by a signal: the flag says so
                self._check_signal()
                raise
            woke = clock()
            newest = None
            while (sample := subscriber.receive()) is not None:
                if newest is not None:
                    newest.delete()
                newest = sample
            if newest is None:
                if seen_sim and state.dynamic_config.number_of_publishers == 0:
                    return SIM_GONE
                continue
            seen_sim = True
            taken_ns = monotonic_ns()
            try:
                h = StateHeader.from_address(newest.user_header_ptr)
                tick, flags, active_epoch = h.tick, h.flags, h.active_epoch(g)
                if h.schema_version != SCHEMA_VERSION or h.layout_fingerprint != LAYOUT_FINGERPRINT:
                    self._check_header("state", h.schema_version, h.layout_fingerprint)
                if h.robot_count != n or slice_len(newest) != n:
                    raise FleetError(
                        f"the sim publishes {slice_len(newest)} robots but its fleet "
                        f"description has {n}"
                    )
                if h.group_count != groups:
                    raise FleetError(
                        f"the sim's state names {h.group_count} controller groups but its "
                        f"fleet description {groups}"
                    )
                states = state_view.at(newest.payload_ptr)
                now = Tick(tick, h.sim_time)
                del h
                active = active_epoch == epoch
                if was_active and not active:
                    self._freeze(ctrl, epoch, last_tick or 0)
                    _log(f"epoch {epoch}: epoch {active_epoch} took over: handed over, exiting")
                    newest.delete()
                    newest = None
                    self._linger(subscriber, listener, state, tick)
                    return DEACTIVATED
                if not was_active:
                    self.handover.poll()
                if active and not was_active and tick > 0:
                    self._take_over(ctrl, now, states)
                hold = active and self._handover_step(ctrl, now, states, fleet.timing)
                was_active |= active
                if last_tick is not None and tick <= last_tick and not active:
                    continue  # a standby answers each tick once
                last_tick = tick
                loan = publisher.loan_slice_uninit(m)
                address = loan.payload_ptr
                ctypes.memmove(address, stop_address, stop_bytes)  # 10x np.copyto's speed
                out = command_view.at(address)
                step_start = clock()
                if hold:  # still waiting for the handover: the robots keep their motion
                    robots = group.robots
                    out["v"] = states["v"][robots]
                    out["omega"] = states["omega"][robots]
                elif active:  # a standby answers with stops: the sim only sees it is ready
                    signals.raise_now = True  # a signal stops a step that never returns
                    try:
                        ctrl.step(now, states, out)
                    finally:
                        signals.raise_now = False
                step_end = clock()
                del out, states
                ch = CommandHeader.from_address(loan.user_header_ptr)
                ch.schema_version = SCHEMA_VERSION
                ch.epoch = epoch
                ch.layout_fingerprint = LAYOUT_FINGERPRINT
                ch.tick = tick
                ch.robot_count = m
                sent_ns = monotonic_ns()
                # The controller's own time on this tick: from taking the sample to sending.
                ch.compute_ns = min(sent_ns - taken_ns, _U32_MAX)
                ch.sent_at_ns = sent_ns
                del ch
                loan.assume_init().send()
                notifier.notify()
                if prof is not None:
                    prof.tick(tick, woke, step_start, step_end, clock())
                self.handover.connect()
            finally:
                if newest is not None:
                    newest.delete()
            if flags & STATE_FLAG_END_OF_RUN:
                return END_OF_RUN

    def _freeze(self, ctrl, epoch: int, tick: int) -> None:
        if ctrl.state_format is None:
            self.handover.freeze(b"", None, epoch, tick)
            return
        data = ctrl.freeze()
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise FleetError(
                f"{type(ctrl).__name__}.freeze() returned {type(data).__name__}, not bytes"
            )
        self.handover.freeze(bytes(data), ctrl.state_format, epoch, tick)

    def _linger(self, subscriber, listener, state, tick: int) -> None:
        """After freezing: keeps the handover publisher (and so its sample) alive until the
        sim publishes a later tick (lockstep: the successor has answered, so it took over),
        the sim is gone, or the successor's handover wait is over. A publisher's samples are
        lost with it if a subscriber has not taken them yet."""
        deadline = time.monotonic() + HANDOVER_TIMEOUT + 0.5
        while time.monotonic() < deadline and not self.stopped():
            try:
                listener.timed_wait(_WAKE)
            except Exception:
                return
            later = False
            while (sample := subscriber.receive()) is not None:
                later |= header_at(StateHeader, sample.user_header_ptr).tick > tick
                sample.delete()
            if later or state.dynamic_config.number_of_publishers == 0:
                return

    def _take_over(self, ctrl, now: Tick, states) -> None:
        """Begins taking over at ``now``: waits for the predecessor's handover (see
        :meth:`_handover_step`), or rebuilds at once if there is none to wait for."""
        if self.launch.handover and ctrl.state_format is not None:
            self._waiting = (now.tick - 1, time.monotonic(), False)
            return
        _log(f"tick {now.tick}: no handover: rebuilding from the measured state")
        ctrl.rebuild(now, states)

    def _handover_step(self, ctrl, now: Tick, states, timing) -> bool:
        """One tick of a takeover in progress: True while it still waits, and the tick holds
        the robots' motion. In lockstep (the sim waits for this answer) it waits up to
        HANDOVER_TIMEOUT; in realtime a quarter of a tick each tick, for at most
        REALTIME_HANDOVER_WAIT, so that no tick is missed; then it rebuilds."""
        if self._waiting is None:
            return False
        of_tick, since, held = self._waiting
        lockstep = timing.mode == "lockstep"
        limit = HANDOVER_TIMEOUT if lockstep else REALTIME_HANDOVER_WAIT
        budget = limit if lockstep else 0.25 * timing.dt
        waited = time.monotonic() - since
        budget = max(0.0, min(budget, limit - waited))
        fmt = ctrl.state_format
        data = self.handover.wait_for(fmt, of_tick, self.stopped, budget)
        if data is PENDING and time.monotonic() - since < limit:
            if not held:
                _log(f"tick {now.tick}: the handover has not come yet: holding the robots' "
                     f"motion meanwhile")
                self._waiting = (of_tick, since, True)
            return True
        self._waiting = None
        if data is not PENDING and data is not None and ctrl.thaw(data) is not False:
            _log(f"tick {now.tick}: took over the handed-over state ({fmt[0]} v{fmt[1]})")
            return False
        _log(f"tick {now.tick}: no handover: rebuilding from the measured state")
        ctrl.rebuild(now, states)
        return False

    # -- clean-up -------------------------------------------------------------------------
    def close(self) -> None:
        """Ports first, then the services, then the node (iceoryx2 keeps the files of a node
        dropped with ports still open)."""
        if self.handover is not None:
            self.handover.close()
        for port in reversed(self.ports):
            try:
                port.delete()
            except Exception:  # already gone
                pass
        self.ports.clear()
        self.services.clear()
        self.handover = None
        gc.collect()
        self.node = None
        gc.collect()
        release_domain_if_unused(self.launch.domain)


_U32_MAX = 2**32 - 1
_WAKE = None  # the iceoryx2 Duration of WAKE_INTERVAL, made once iceoryx2 is imported


def main(controller_class, argv: list[str] | None = None) -> int:
    """Runs ``controller_class`` as a controller process; returns the exit code."""
    global _WAKE
    import iceoryx2 as iox2

    _WAKE = iox2.Duration.from_secs_f64(WAKE_INTERVAL)
    signals = _Signals()
    runtime = None
    try:
        run = launch.parse_launch(argv)
        # The file is read and checked (its SHA-256 too) before any node exists: a bad or
        # edited file is refused with nothing started.
        file_settings = (None if run.scenario is None
                         else launch.read_settings(run.scenario, run.scenario_sha256))
        runtime = Runtime(controller_class, run, file_settings, signals)
        why = runtime.run()
        _log(f"controller stopped: {why}")
        code = 0
    except _Stopped:
        code = 128 + signals.received
        _log(f"controller stopped: signal {signals.received}")
    except FleetError as e:
        _log(f"error: {e}")
        code = e.exit_code
    except Exception:  # the user's code or iceoryx2: a failed run, with its traceback
        traceback.print_exc()
        code = 1
    finally:
        if runtime is not None:
            if runtime.profile is not None:
                _log(runtime.profile.summary())
            runtime.close()
    if signals.received and code == 0:
        code = 128 + signals.received
    return code
