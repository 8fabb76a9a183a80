"""The fleet description: the resolved scenario the sim publishes once before tick 0, as numpy
arrays (one row per robot, in id order) and plain values.

The JSON is the one ``protocol/src/description.rs`` writes (``fleet check SCENARIO --json``
prints the same): ``schema_version``, ``layout_fingerprint``, ``scenario`` (the frozen scenario,
kebab-case keys as in the TOML file, each table the serde struct of its section in
``protocol/src/scenario/section/``; ``noise`` and ``sensors`` only when the file gave them),
``robots``, ``referee`` and ``groups`` (the controller groups: ``name``, ``index``, ``robots``,
``host``, ``program``, ``avoidance``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from .errors import FleetError, Mismatch
from .wire import LAYOUT_FINGERPRINT, SCHEMA_VERSION, fingerprint_text

#: Per-robot parameter names of ``robots[i].params`` that are numbers (``footprint`` is a pair).
PARAM_NAMES = (
    "mass", "wheel_radius", "wheel_separation", "max_wheel_torque", "v_max", "omega_max",
)
#: Task kinds, and their codes in :attr:`Fleet.task_codes`.
TASK_KINDS = ("park", "trajectory", "path")


@dataclass(frozen=True)
class Referee:
    """The tolerances every verdict (``RobotState.task_done``) of the run is judged by."""

    position_tolerance: float
    heading_tolerance: float
    rest_speed: float
    rest_yaw_rate: float


@dataclass(frozen=True)
class Timing:
    """The run's rates and timing: ``control_hz``, ``physics_hz``, ``mode`` (``lockstep`` or
    ``realtime``), ``dt`` (the control period, s), ``duration`` (s)."""

    control_hz: float
    physics_hz: float
    mode: str
    dt: float
    duration: float


@dataclass(frozen=True, eq=False)
class Group:
    """A controller group: ``name``, ``index`` (its word in the state header's
    ``active_epochs``), ``robots`` (the ids it commands, ascending, as an int64 numpy array:
    its command samples hold one command per robot, in this order), ``host`` (``local`` or
    ``remote``), ``program`` (``"builtin"`` or the command's words) and ``avoidance`` (whether
    its controller avoids collisions). Without ``[[controllers]]`` a run has one group,
    ``fleet``, of every robot."""

    name: str
    index: int
    robots: np.ndarray
    host: str = "local"
    program: object = "builtin"
    avoidance: bool = False


@dataclass(frozen=True)
class Fleet:
    """The fleet of a run, from the description on the wire.

    Per robot (row ``i`` is robot id ``i``): ``starts`` and ``goals`` (n×3: x, y, θ; a goal is
    the pose the task ends at), ``tasks`` (kind names), ``task_codes`` (indices into
    :data:`TASK_KINDS`), ``heading_counts`` (whether the referee judges the heading),
    ``not_before`` (s), ``params`` (name → array of n: mass, wheel_radius, wheel_separation,
    max_wheel_torque, v_max, omega_max), ``footprints`` (n×2). Besides: ``referee``,
    ``timing``, ``world`` (the scenario's world table: size, obstacles, friction),
    ``scenario`` (the whole frozen scenario, as a dict with the TOML's keys), ``name`` and
    ``groups`` (the controller groups, by index: :class:`Group`; :meth:`group` by name).

    Tracking tasks: ``reference_duration`` (n: the time-scaled duration of each robot's
    reference, s; NaN for a park task) and ``references`` (per robot the description's
    ``reference`` dict, or None: time origin, grid step, length, and the geometry before time
    scaling, a trajectory's ``cubic`` or a path's ``spline``). The reference at each tick is in
    the states (``ref_*``, ``path_*``).
    """

    n: int
    starts: np.ndarray
    goals: np.ndarray
    tasks: tuple
    task_codes: np.ndarray
    heading_counts: np.ndarray
    not_before: np.ndarray
    params: dict
    footprints: np.ndarray
    referee: Referee
    timing: Timing
    world: dict
    scenario: dict
    name: str = ""
    robots: list = field(default_factory=list, repr=False)
    groups: tuple = ()
    reference_duration: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    references: tuple = field(default=(), repr=False)

    def group(self, name: str) -> Group | None:
        """The group named ``name``, or None."""
        return next((g for g in self.groups if g.name == name), None)


def _check_versions(schema, fingerprint) -> None:
    if schema != SCHEMA_VERSION:
        raise Mismatch(
            f"the sim speaks wire schema version {schema}, this program (the fleet Python "
            f"package) {SCHEMA_VERSION}: use the package of the same release"
        )
    ours = fingerprint_text(LAYOUT_FINGERPRINT)
    if fingerprint != ours:
        raise Mismatch(
            f"the sim's wire layout fingerprint is {fingerprint}, this program's {ours}: it was "
            "built against other layouts of the wire types"
        )


def parse(text: bytes | str) -> Fleet:
    """The :class:`Fleet` of a description's JSON text; its schema and layout fingerprint are
    checked first (:class:`~fleet.errors.Mismatch` names both sides'); a malformed description
    is a :class:`~fleet.errors.FleetError` naming the missing or wrong key."""
    try:
        d = json.loads(text)
    except (ValueError, UnicodeDecodeError) as e:
        raise FleetError(f"the fleet description is not valid JSON: {e}") from e
    if not isinstance(d, dict):
        raise FleetError("the fleet description is not a JSON object")
    _check_versions(d.get("schema_version"), d.get("layout_fingerprint"))
    try:
        return _fleet(d)
    except (KeyError, TypeError, ValueError, IndexError) as e:
        raise FleetError(f"the fleet description is not of this schema: {e!r}") from e


def _fleet(d: dict) -> Fleet:
    robots = d["robots"]
    n = len(robots)
    if [r["id"] for r in robots] != list(range(n)):
        raise ValueError("robots are not listed in id order 0..n-1")
    pose = lambda key: np.array([r[key] for r in robots], dtype=np.float64).reshape(n, 3)  # noqa: E731
    tasks = tuple(str(r["task"]) for r in robots)
    unknown = sorted(set(tasks) - set(TASK_KINDS))
    if unknown:
        raise ValueError(f"unknown task kinds {unknown}")
    params = {
        name: np.array([float(r["params"][name]) for r in robots], dtype=np.float64)
        for name in PARAM_NAMES
    }
    scenario = d["scenario"]
    timing = scenario["timing"]
    control_hz = float(timing["control-hz"])
    ref = d["referee"]
    groups = _groups(d["groups"], n)
    return Fleet(
        n=n,
        starts=pose("start"),
        goals=pose("goal"),
        tasks=tasks,
        task_codes=np.array([TASK_KINDS.index(t) for t in tasks], dtype=np.int64),
        heading_counts=np.array([bool(r["heading_counts"]) for r in robots], dtype=bool),
        not_before=np.array([float(r["not_before_s"]) for r in robots], dtype=np.float64),
        params=params,
        footprints=np.array(
            [r["params"]["footprint"] for r in robots], dtype=np.float64
        ).reshape(n, 2),
        referee=Referee(
            position_tolerance=float(ref["position_tolerance"]),
            heading_tolerance=float(ref["heading_tolerance"]),
            rest_speed=float(ref["rest_speed"]),
            rest_yaw_rate=float(ref["rest_yaw_rate"]),
        ),
        timing=Timing(
            control_hz=control_hz,
            physics_hz=float(timing["physics-hz"]),
            mode=str(timing["mode"]),
            dt=1.0 / control_hz,
            duration=float(scenario["scenario"]["duration"]),
        ),
        world=dict(scenario["world"]),
        scenario=scenario,
        name=str(scenario["scenario"].get("name") or ""),
        robots=robots,
        groups=groups,
        reference_duration=np.array(
            [float(r["reference"]["duration_s"]) if r.get("reference") else np.nan
             for r in robots], dtype=np.float64),
        references=tuple(r.get("reference") for r in robots),
    )


def _groups(listed: list, n: int) -> tuple:
    """The description's ``groups``, checked: indices 0.. in order, every robot in exactly one."""
    groups = []
    owner = np.full(n, -1, dtype=np.int64)
    for i, g in enumerate(listed):
        if int(g["index"]) != i:
            raise ValueError(f"groups[{i}] has index {g['index']}")
        ids = np.array([int(r) for r in g["robots"]], dtype=np.int64)
        if (ids.size == 0 or ids.min() < 0 or ids.max() >= n or np.unique(ids).size != ids.size
                or (owner[ids] != -1).any()):
            raise ValueError(f"groups[{i}] ({g['name']!r}): robots not of one group each")
        owner[ids] = i
        groups.append(Group(
            name=str(g["name"]), index=i, robots=ids, host=str(g.get("host", "local")),
            program=g.get("program", "builtin"), avoidance=bool(g.get("avoidance", False)),
        ))
    if not groups or (owner == -1).any():
        raise ValueError("groups do not cover every robot")
    return tuple(groups)
