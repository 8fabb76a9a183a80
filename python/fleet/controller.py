"""The controller model: subclass :class:`Controller`, implement :meth:`Controller.step`, and
hand the class to :func:`run`, which does the rest (arguments, node, services, handshake,
epochs, standby, handover, end of run, signals and clean-up)."""

from __future__ import annotations

import sys

import numpy as np


class Tick:
    """One control tick: ``tick`` (0, 1, 2, …) and ``time`` (the simulated time, s). It can be
    used where an int is expected (``int(tick)`` is ``tick.tick``)."""

    __slots__ = ("tick", "time")

    def __init__(self, tick: int, time: float):
        self.tick = tick
        self.time = time

    def __index__(self) -> int:
        """The tick number, so a :class:`Tick` indexes and slices like an int (``a[tick]``,
        ``range(tick)``, ``hex(tick)``)."""
        return self.tick

    def __int__(self) -> int:
        """The tick number: ``int(tick) == tick.tick``."""
        return self.tick

    def __repr__(self) -> str:
        """``Tick(tick=N, time=T)``, as in a log line or a traceback."""
        return f"Tick(tick={self.tick}, time={self.time})"


class Controller:
    """Base class of a fleet controller written in Python.

    The runtime builds the controller with no arguments, sets :attr:`fleet` (a
    :class:`fleet.Fleet`: goals, limits, world, timing, as numpy arrays and plain values),
    :attr:`group` (the controller group it drives: ``name``, ``index``, ``robots``),
    :attr:`settings` (this epoch's ``[controller]`` table as a dict with the TOML's keys, e.g.
    ``self.settings["parking"]["k1"]``), :attr:`epoch` and :attr:`domain`, then calls
    :meth:`setup` once before the first tick.

    Controller groups: a scenario's ``[[controllers]]`` split the fleet into groups, each
    driven by its own controller process (``--group NAME`` / ``FLEET_GROUP``). ``states`` is
    the whole fleet (row i is robot id i); ``commands`` has one row per robot of the group:
    ``commands[j]`` drives robot ``self.group.robots[j]``, so index the states through it
    (``states[self.group.robots]``, ``self.fleet.goals[self.group.robots]``). Without
    ``[[controllers]]`` the one group holds every robot (``robots`` is ``0..n-1``).

    Set :attr:`state_format` to ``(name, version)`` to hand your own state over at a live
    swap to a controller of the same format (:meth:`freeze` / :meth:`thaw`, override both);
    without it, or when :meth:`thaw` returns False (the default), a controller taking over
    mid-run calls :meth:`rebuild` instead.
    """

    #: ``(name, version)`` of the bytes :meth:`freeze` returns, or None (nothing to hand over).
    state_format: tuple[str, int] | None = None

    fleet = None
    #: The controller group it drives (a :class:`fleet.Group`: ``name``, ``index``,
    #: ``robots`` as an int64 numpy array of robot ids).
    group = None
    settings: dict = {}
    epoch: int = 0
    domain: str = ""

    def setup(self) -> None:
        """Called once, after :attr:`fleet`, :attr:`group`, :attr:`settings` and
        :attr:`epoch` are set and before the first tick: precompute per-robot arrays here."""

    def step(self, tick: Tick, states: np.ndarray, commands: np.ndarray) -> None:
        """Fill ``commands`` for ``states`` at ``tick``.

        ``states`` is a read-only numpy structured array (dtype :data:`fleet.STATE_DTYPE`: x,
        y, theta, v, omega, wheel_left, wheel_right, status, task_done, and the task's
        reference at this tick as the sim computes it: ref_x, ref_y, ref_theta, ref_v,
        ref_omega, ref_accel, NaN for a park task; a path's path_progress, path_x, path_y, NaN
        otherwise), a zero-copy view of the state sample in shared memory (``states["ref_x"]``
        is a view too, no copy); ``commands`` (dtype :data:`fleet.COMMAND_DTYPE`: v,
        omega, ref_x, ref_y, tracking_error, reference_duration, task_status, phase) is a view
        of the loaned command sample, prefilled with stop commands (v = ω = 0, no reference:
        NaN, task active, phase parking). Both are valid only during this call: do not keep
        them, copy what you need (``states["x"].copy()``). Row i of ``states`` is robot id i
        (the whole fleet); row j of ``commands`` is robot ``self.group.robots[j]`` (the group's).
        """
        raise NotImplementedError(f"{type(self).__name__}.step")

    def freeze(self) -> bytes:
        """This controller's own state as bytes (in :attr:`state_format`), for its successor
        at a live swap. Called once, when another epoch took over."""
        return b""

    def thaw(self, data: bytes) -> bool | None:
        """Take over a predecessor's frozen state: ``data`` is what its :meth:`freeze`
        returned, handed over only when its :attr:`state_format` name and version equal this
        controller's.

        Return True (or None, i.e. no ``return``) when the state is taken: the runtime logs
        "took over the handed-over state" and :meth:`rebuild` is not called. Return False to
        refuse it (bytes of another length, say): the runtime calls :meth:`rebuild` instead.
        This default refuses, as the Rust trait's does: a controller that sets
        :attr:`state_format` without overriding :meth:`thaw` rebuilds from the measured
        state rather than silently restoring nothing."""
        return False

    def rebuild(self, tick: Tick, states: np.ndarray) -> None:
        """Rebuild the state from the measured ``states`` when taking over mid-run without a
        handover (the predecessor died, or another state format)."""

    def log(self, message: str) -> None:
        """A line in this controller's log (stderr: ``controller-eN.log`` under ``fleet
        run``)."""
        print(f"{type(self).__name__}: {message}", file=sys.stderr, flush=True)


def run(controller_class, argv: list[str] | None = None):
    """Run ``controller_class`` (a :class:`Controller` subclass) as the fleet controller process
    with the standard arguments and environment, and exit: 0 at the end of the run, when the
    sim went away or when another epoch took over; 2 for bad input; 1 for a failure; 128 +
    the signal for SIGINT/SIGTERM."""
    from .runtime import main

    sys.exit(main(controller_class, argv))
