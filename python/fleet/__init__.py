"""fleet: write a controller for the fleet simulator in Python.

Subclass :class:`Controller`, implement ``step(self, tick, states, commands)`` on numpy views of
the shared-memory samples, and call :func:`run`::

    import numpy as np
    import fleet

    class GoToGoal(fleet.Controller):
        def step(self, tick, states, commands):
            dx = self.fleet.goals[:, 0] - states["x"]
            ...
            commands["v"] = ...

    fleet.run(GoToGoal)

With controller groups (a scenario's ``[[controllers]]``) each group runs its own controller
process (``--group NAME``): ``states`` is the whole fleet, ``commands`` has one row per robot of
``self.group.robots`` (index the states and ``self.fleet`` arrays through it). Without
``[[controllers]]`` the one group holds every robot, as above.

The package speaks the fleet's wire protocol over the official iceoryx2 bindings: the run's
domain, the services' settings, the start-up handshake (the fleet description, the schema and
layout fingerprint checks), epochs, standby, handover, the end of the run and the clean-up.
"""

from .controller import Controller, Tick, run
from .description import TASK_KINDS, Fleet, Group, Referee, Timing
from .errors import BadInput, FleetError, Mismatch
from .wire import (
    COMMAND_DTYPE, LAYOUT_FINGERPRINT, PHASE_PARKING, PHASE_TRACKING, SCHEMA_VERSION,
    STATE_DTYPE, STATUS_COLLIDING, STATUS_OK, STATUS_STALLED, STATUS_WATCHDOG_STOPPED,
    TASK_ACTIVE, TASK_DONE,
)

__all__ = [
    "Controller", "Tick", "run", "Fleet", "Group", "Referee", "Timing", "TASK_KINDS",
    "FleetError", "BadInput", "Mismatch", "STATE_DTYPE", "COMMAND_DTYPE", "SCHEMA_VERSION",
    "LAYOUT_FINGERPRINT", "TASK_ACTIVE", "TASK_DONE", "PHASE_PARKING", "PHASE_TRACKING",
    "STATUS_OK", "STATUS_COLLIDING", "STATUS_STALLED", "STATUS_WATCHDOG_STOPPED",
]
