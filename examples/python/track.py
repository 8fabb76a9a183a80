#!/usr/bin/env python3
"""A flatness-based tracker that uses only the reference the sim publishes.

Every tick the state sample carries each robot's reference at that tick (``ref_x``, ``ref_y``,
``ref_theta``, ``ref_v``, ``ref_omega``, ``ref_accel``: docs/PROTOCOL.md, "The task's
reference"); this controller needs nothing else of a trajectory or path task: no spline, no
time scaling of its own. From them the flat outputs' derivatives are

    ẋ_d = V cos θ,   ẏ_d = V sin θ,   ẍ_d = a cos θ − V ω sin θ,   ÿ_d = a sin θ + V ω cos θ

and the law is dynamic feedback linearisation with the integrated speed V (docs/CONTROL.md):
u = ẍ_d + kp (x_d − x) + kd (ẋ_d − V cos θ) (and in y), a = cos θ u1 + sin θ u2,
ω = (−sin θ u1 + cos θ u2) / V (V floored at 5% of v-max), V ← V + a·dt, clipped to the
limits. Near the reference's end (the reference point within `switch-distance` of where the
reference ends and the robot within twice that), or once the reference's time is over, each robot hands over to
the parking law of park.py (beside this file), which also drives the park tasks.

Vectorised over the controller group with numpy, gains from the scenario's
``[controller.tracking]``; taking over mid-run (a live swap) it starts V from the measured
speed.

    fleet run configs/course.toml --controller "python3 examples/python/track.py"
"""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from park import Park  # noqa: E402  (the parking law and its latch, beside this file)

import fleet  # noqa: E402

#: The law divides by V; below this fraction of v-max it divides by the floor instead.
V_FLOOR_FRACTION = 0.05


class Track(Park):
    """Tracks each robot's published reference, then parks it; parks park tasks."""

    def setup(self):
        super().setup()
        # V and the hand-over are this program's own state; a successor rebuilds them.
        self.state_format = None
        t = self.settings["tracking"]
        self.kp = np.asarray(t["kp"], dtype=np.float64)
        self.kd = np.asarray(t["kd"], dtype=np.float64)
        self.switch = float(t["switch-distance"])
        ids = self.group.robots
        self.dt = self.fleet.timing.dt
        self.duration = self.fleet.reference_duration[ids]
        self.tracks = np.isfinite(self.duration)
        self.v_floor = V_FLOOR_FRACTION * self.v_max
        self.finished = ~self.tracks
        # Where each reference ends: a path's last waypoint (its park pose may lie beyond), a
        # trajectory's goal.
        ends = [r["spline"]["knots"][-1] if r and "spline" in r else g[:2]
                for r, g in ((self.fleet.references[i], self.fleet.goals[i]) for i in ids)]
        self.end = np.array(ends, dtype=np.float64).reshape(len(ids), 2)
        self.speed = None  # the integrated V, from the first state (or the measured speed)

    def rebuild(self, tick, states):
        s = states if self.ids is None else states[self.ids]
        self.speed = np.where(np.isfinite(s["v"]), s["v"], 0.0)

    def step(self, tick, states, commands):
        s = states if self.ids is None else states[self.ids]
        if self.speed is None:
            self.speed = np.where(np.isfinite(s["ref_v"]), s["ref_v"], 0.0)
        with np.errstate(all="ignore"):
            self.drive(s, commands)  # the parking law for every robot, and its latch
            self.track(tick.time, s, commands)

    def track(self, t, s, commands):
        """Overwrites the commands of the robots still tracking with the flatness law's."""
        x, y, th = s["x"], s["y"], s["theta"]
        xd, yd, thd = s["ref_x"], s["ref_y"], s["ref_theta"]
        ex, ey = self.end[:, 0], self.end[:, 1]
        near_end = (np.hypot(xd - ex, yd - ey) < self.switch) & (
            np.hypot(x - ex, y - ey) < 2.0 * self.switch)
        self.finished |= self.tracks & (near_end | (t >= self.duration))
        on = ~self.finished & np.isfinite(xd) & np.isfinite(x)
        vd, wd, ad = s["ref_v"], s["ref_omega"], s["ref_accel"]
        cd, sd = np.cos(thd), np.sin(thd)
        vxd, vyd = vd * cd, vd * sd
        axd, ayd = ad * cd - vd * wd * sd, ad * sd + vd * wd * cd
        c, sn = np.cos(th), np.sin(th)
        v = self.speed
        u1 = axd + self.kp[0] * (xd - x) + self.kd[0] * (vxd - v * c)
        u2 = ayd + self.kp[1] * (yd - y) + self.kd[1] * (vyd - v * sn)
        divisor = np.where(np.abs(v) >= self.v_floor, v, self.v_floor)
        omega = (-sn * u1 + c * u2) / divisor
        v_next = np.clip(v + (c * u1 + sn * u2) * self.dt, -self.v_max, self.v_max)
        ok = on & np.isfinite(omega) & np.isfinite(v_next)
        self.speed = np.where(ok, v_next, self.speed)
        commands["v"] = np.where(ok, v_next, commands["v"])
        commands["omega"] = np.where(
            ok, np.clip(omega, -self.omega_max, self.omega_max), commands["omega"])
        commands["phase"] = np.where(ok, fleet.PHASE_TRACKING, commands["phase"])
        # Its claim, for the results: the point it tracks and its distance to it.
        commands["ref_x"] = np.where(ok, xd, np.nan)
        commands["ref_y"] = np.where(ok, yd, np.nan)
        commands["tracking_error"] = np.where(ok, np.hypot(xd - x, yd - y), np.nan)
        commands["task_status"] = np.where(ok, fleet.TASK_ACTIVE, commands["task_status"])


if __name__ == "__main__":
    fleet.run(Track)
