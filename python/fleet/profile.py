"""Per-tick timings of the package's own work (``FLEET_PROFILE=1``): for each answered tick,
the time from the wake-up on the state-ready event to the commands-ready notification, and the
part of it spent in the user's ``step``; the package's share is the difference. Written to the
log (stderr) as one line per tick and a summary at exit."""

from __future__ import annotations

import os
import sys
import time

import numpy as np


def enabled() -> bool:
    """Whether ``FLEET_PROFILE`` asks for timings (set and not ``0``)."""
    return os.environ.get("FLEET_PROFILE", "0") not in ("", "0")


class Profile:
    """Collects (tick, total ns, step ns) per answered tick; :meth:`summary` at exit."""

    def __init__(self):
        self.rows = []
        self.clock = time.perf_counter_ns

    def tick(self, tick: int, woke: int, step_start: int, step_end: int, sent: int) -> None:
        """Records one tick's timestamps (perf_counter_ns) and writes its line."""
        total, step = sent - woke, step_end - step_start
        self.rows.append((total, step))
        sys.stderr.write(
            f"fleet profile: tick {tick} total_us {total / 1e3:.1f} step_us {step / 1e3:.1f} "
            f"package_us {(total - step) / 1e3:.1f}\n"
        )

    def summary(self) -> str:
        """Medians and 99th percentiles of the total, the step and the package's share."""
        if not self.rows:
            return "fleet profile: no tick answered"
        a = np.array(self.rows, dtype=np.float64) / 1e3
        total, step = a[:, 0], a[:, 1]
        package = total - step
        p = lambda x, q: float(np.percentile(x, q))  # noqa: E731
        return (
            f"fleet profile: {len(a)} ticks; total p50 {p(total, 50):.1f} µs p99 "
            f"{p(total, 99):.1f} µs; step p50 {p(step, 50):.1f} µs; package p50 "
            f"{p(package, 50):.1f} µs p99 {p(package, 99):.1f} µs "
            f"({100 * p(package, 50) / max(p(total, 50), 1e-9):.1f}% of the total p50)"
        )
