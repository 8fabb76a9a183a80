#!/usr/bin/env python3
"""The built-in controller's park task, ported to numpy and vectorised over the fleet.

The parking law of docs/CONTROL.md (Aicardi et al. 1995, V = k1·ρ·cos α), with the
built-in's gains (`[controller.parking]`), its saturation (V and ω each clipped to the robot's
v-max and omega-max; a non-finite command becomes a stop), its turn in place below the
position tolerance (V = 0, ω = −k2·θ'), and its parked latch: a parked robot commands zero
until it is pushed REENGAGE tolerances away. The arithmetic is the Rust one, operation for
operation (controller/src/laws/parking.rs, angle.rs, limits.rs, controller/src/task/park.rs),
so through the real sim its trajectories match the built-in's up to the last bits of a few
atan2 values.

Every robot of its controller group is driven to its final goal (``self.group.robots``: the
whole fleet without ``[[controllers]]``; the states are indexed by it, and ``commands[j]`` is
robot ``self.group.robots[j]``'s). With a group of park tasks only, the latch is handed
over in the built-in controller's own state format ("fleet-builtin" v1), so a live swap
between this controller and the built-in one keeps every robot's latch in both directions.
Otherwise, or with PARK_PY_OWN_FORMAT=1 in the environment, it goes over in this program's own
format ("park-py" v1: one bit per robot), which only another park.py takes over (a swap to the
built-in then rebuilds).

    fleet run configs/demo.toml --controller "python3 examples/python/park.py"
"""

import os

import numpy as np

import fleet

#: A parked robot is re-engaged once it is pushed this many tolerances away (task/park.rs).
REENGAGE = 2.0
PI, TAU = np.pi, 2.0 * np.pi

#: The built-in's handover bytes per robot (controller/src/task/snapshot.rs), little-endian.
BUILTIN_SNAPSHOT = np.dtype([
    ("phase", "<u4"), ("parked", "<u4"), ("tracker_v", "<f8"), ("progress", "<f8"),
    ("tracking_finished", "<u4"), ("pad", "<u4"),
])


def wrap(a):
    """Wraps angles to (−π, π] as Rust's `rem_euclid(TAU)` then `- TAU` above π does."""
    r = np.fmod(a, TAU)
    r = np.where(r < 0.0, r + TAU, r)
    return np.where(r > PI, r - TAU, r)


def sinc(x):
    """sin(x)/x, 1 − x²/6 below 1e-4 (angle.rs)."""
    return np.where(np.abs(x) < 1e-4, 1.0 - x * x / 6.0, np.sin(x) / x)


class Park(fleet.Controller):
    """Parks every robot of its group at its goal with the built-in's parking law and latch."""

    def setup(self):
        p = self.settings["parking"]
        self.k1, self.k2, self.k3 = float(p["k1"]), float(p["k2"]), float(p["k3"])
        self.ptol = float(p["position-tolerance"])
        self.htol = float(p["heading-tolerance"])
        ids = self.group.robots
        # The whole fleet in id order (one group): the states need no gathering.
        self.ids = None if np.array_equal(ids, np.arange(self.fleet.n)) else ids
        goals = self.fleet.goals[ids]
        self.gx, self.gy, self.gth = goals[:, 0].copy(), goals[:, 1].copy(), goals[:, 2].copy()
        self.gc, self.gs = np.cos(self.gth), np.sin(self.gth)
        self.v_max = self.fleet.params["v_max"][ids]
        self.omega_max = self.fleet.params["omega_max"][ids]
        self.m = len(ids)
        self.parked = np.zeros(self.m, dtype=bool)
        own = os.environ.get("PARK_PY_OWN_FORMAT", "") not in ("", "0")
        if not own and all(self.fleet.tasks[i] == "park" for i in ids):
            self.state_format = ("fleet-builtin", 1)
        else:
            self.state_format = ("park-py", 1)

    def polar(self, x, y, th):
        """ρ, α, δ and the heading error of every robot in its goal's frame (parking.rs)."""
        dx, dy = x - self.gx, y - self.gy
        lx = self.gc * dx + self.gs * dy
        ly = self.gc * dy - self.gs * dx
        heading = wrap(th - self.gth)
        rho = np.sqrt(lx * lx + ly * ly)
        alpha = wrap(np.arctan2(ly, lx) - heading + PI)
        return rho, alpha, wrap(alpha + heading), heading

    def step(self, tick, states, commands):
        if self.ids is not None:
            states = states[self.ids]  # the group's robots, in the order of ``commands``
        with np.errstate(all="ignore"):  # a non-finite state is handled below, not warned of
            self.drive(states, commands)

    def drive(self, states, commands):
        """The commands and the latch for ``states`` (the group's robots')."""
        x, y, th = states["x"], states["y"], states["theta"]
        finite = np.isfinite(x) & np.isfinite(y) & np.isfinite(th)
        rho, alpha, delta, heading = self.polar(x, y, th)
        # The latch: a parked robot stays parked (command zero) unless pushed far enough.
        pushed = (rho > REENGAGE * self.ptol) | (np.abs(heading) > REENGAGE * self.htol)
        hold = finite & self.parked & ~pushed
        # The law, saturated (parking_command): turn in place near the goal position.
        near = rho < self.ptol
        parked_now = near & (np.abs(heading) < self.htol)
        cos_a = np.cos(alpha)
        v = np.where(near, 0.0, self.k1 * rho * cos_a)
        omega = np.where(
            near,
            -self.k2 * heading,
            self.k2 * alpha + self.k1 * sinc(alpha) * cos_a * (alpha + self.k3 * delta),
        )
        ok = np.isfinite(v) & np.isfinite(omega)
        v = np.where(ok, np.clip(v, -self.v_max, self.v_max), 0.0)
        omega = np.where(ok, np.clip(omega, -self.omega_max, self.omega_max), 0.0)
        stop = hold | parked_now | ~finite
        commands["v"] = np.where(stop, 0.0, v)
        commands["omega"] = np.where(stop, 0.0, omega)
        # A robot whose state cannot be used stops, not done, and keeps its latch.
        self.parked = np.where(finite, hold | parked_now, self.parked)
        commands["task_status"] = np.where(finite & self.parked, fleet.TASK_DONE, fleet.TASK_ACTIVE)

    def freeze(self):
        if self.state_format[0] == "fleet-builtin":
            s = np.zeros(self.m, dtype=BUILTIN_SNAPSHOT)
            s["phase"] = fleet.PHASE_PARKING
            s["parked"] = self.parked
            return s.tobytes()
        return np.packbits(self.parked).tobytes()

    def thaw(self, data):
        n = self.m
        if self.state_format[0] == "fleet-builtin":
            if len(data) != n * BUILTIN_SNAPSHOT.itemsize:
                return False
            self.parked = np.frombuffer(data, dtype=BUILTIN_SNAPSHOT)["parked"] != 0
        else:
            if len(data) != (n + 7) // 8:
                return False
            self.parked = np.unpackbits(np.frombuffer(data, np.uint8), count=n).astype(bool)
        return True


if __name__ == "__main__":
    fleet.run(Park)
