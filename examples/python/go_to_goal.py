"""Drive every robot of its group to its goal position, then turn it to its goal heading
(README)."""
import numpy as np

import fleet


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


class GoToGoal(fleet.Controller):
    def step(self, tick, states, commands):
        ids = self.group.robots  # commands[j] drives robot ids[j]; states is the whole fleet
        states = states[ids]
        goal = self.fleet.goals[ids]
        p = {name: values[ids] for name, values in self.fleet.params.items()}
        dx, dy = goal[:, 0] - states["x"], goal[:, 1] - states["y"]
        distance = np.hypot(dx, dy)
        bearing = wrap(np.arctan2(dy, dx) - states["theta"])
        far = distance > 0.03
        v = np.where(far, 0.8 * distance * np.cos(bearing), 0.0)
        omega = np.where(far, 2.0 * bearing, 1.5 * wrap(goal[:, 2] - states["theta"]))
        commands["v"] = np.clip(v, 0.0, p["v_max"])
        commands["omega"] = np.clip(omega, -p["omega_max"], p["omega_max"])


fleet.run(GoToGoal)
