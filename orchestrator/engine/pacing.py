"""Real-time pacing (``run --realtime [FACTOR]``): each macro step released at its wall-clock deadline.

The deadline of the step that reaches ``t_{k+1}`` is ``wall_0 + FACTOR (k + 1) h``,
computed from the start of the stepping loop, so waiting errors never
accumulate. ``FACTOR`` is the real-time factor the summary reports (wall time
per simulated time): 1 is real time, 2 half speed, 0.5 twice as fast. After a
step the pacer sleeps until ``SPIN`` before the deadline (``time.sleep`` wakes
up late by tens of microseconds), then spins on ``time.perf_counter``.

Lateness of a step is the time from its deadline to the moment it is
released: the wake-up error when the step finished early, the overrun when
it finished after its deadline. An overrun is counted (policy ``count``, the
default, goes on and catches up as the following steps allow) or stops the run
(policy ``stop``, :class:`~orchestrator.errors.RealtimeOverrun`).
"""
from __future__ import annotations

import time
from array import array

from ..errors import RealtimeOverrun

POLICIES = ("count", "stop")
SPIN = 2e-4  # s spun before a deadline instead of slept


class Pacer:
    """Called after every macro step ``k``; waits for its deadline; keeps the lateness of every step."""

    def __init__(self, factor: float, step: float, n_steps: int, policy: str = "count", t0: float = 0.0) -> None:
        self.factor = float(factor)
        self.t0 = t0
        self.period = self.factor * step
        self.step = step
        self.stop = policy == "stop"
        self.policy = policy
        self.lateness = array("d", bytes(8 * n_steps))
        self.overruns = 0
        self.steps = 0
        self.wall0 = None

    def start(self) -> None:
        self.wall0 = time.perf_counter()

    def __call__(self, k: int) -> None:
        target = self.wall0 + (k + 1) * self.period
        clock = time.perf_counter
        now = clock()
        self.steps = k + 1
        if now > target:
            self.overruns += 1
            self.lateness[k] = now - target
            if self.stop:
                self._stop(k, now - target)
            return
        if target - now > SPIN:
            time.sleep(target - now - SPIN)
        while clock() < target:
            pass
        self.lateness[k] = clock() - target

    def _stop(self, k: int, late: float) -> None:
        t = self.t0 + (k + 1) * self.step
        raise RealtimeOverrun(
            f"real-time pacing: the step to t = {t:.6g} s finished {late * 1e3:.3g} ms after its "
            f"wall-clock deadline (--realtime {self.factor:g}: {self.period * 1e3:.3g} ms per {self.step * 1e3:g} ms "
            "step); the run cannot keep up: give a larger factor, use faster FMUs (e.g. a compiled plant), or run "
            "with --realtime-policy count to count overruns and go on", time=t)

    def summary(self, simulated: float) -> dict:
        """Achieved real-time factor (wall time since :meth:`start` per ``simulated`` second), lateness
        p50/p99/max [s] and overruns of the steps made."""
        import numpy as np

        loop_time = time.perf_counter() - self.wall0 if self.wall0 is not None else 0.0
        late = np.frombuffer(self.lateness, dtype=float)[:self.steps]
        pct = np.percentile(late, [50, 99]) if late.size else (0.0, 0.0)
        return {"factor": self.factor, "policy": self.policy, "steps": self.steps,
                "achieved_factor": loop_time / max(simulated, 1e-12),
                "lateness_p50": float(pct[0]), "lateness_p99": float(pct[1]),
                "lateness_max": float(late.max()) if late.size else 0.0, "overruns": self.overruns}


def format_realtime(s: dict) -> str:
    """One line for the command line."""
    return (f"real time: factor {s['achieved_factor']:.4f} achieved for {s['factor']:g} asked; step lateness p50 "
            f"{s['lateness_p50'] * 1e6:.0f} us, p99 {s['lateness_p99'] * 1e6:.0f} us, max {s['lateness_max'] * 1e3:.3g} ms; "
            f"{s['overruns']} overrun(s) of {s['steps']} steps")
