"""Per-component timing of a co-simulation (``Master.run(profile=True)``, ``run --profile``).

With profiling on, the master wraps each component's three per-step calls
(setting inputs, ``fmi2DoStep``, getting outputs) in a timer; with it off the
hot loop calls the unwrapped functions, so it costs nothing. The split reports,
per component, microseconds per macro step in ``doStep`` and in ``get/set``
(the fmpy/ctypes call, the FMU's wrapper and its value copy), and for the
master itself: wall time minus every timed call (scheduling, the divergence
checks, recording, and the timers' own overhead of ~0.2 us per call). Under
Gauss-Seidel a feedthrough component (observer, controller) computes its
outputs on the get after its inputs are set (FMI 2.0), so its work shows under
``get/set`` and its ``doStep`` only commits; under Jacobi it is in ``doStep``.
"""
from __future__ import annotations

import time

_SET, _STEP, _GET = 0, 1, 2


class StepProfile:
    """Accumulated seconds per component: ``[set inputs, doStep, get outputs]``."""

    def __init__(self, components) -> None:
        self.seconds = {c: [0.0, 0.0, 0.0] for c in components}

    def wrap(self, component: str, which: int, fn):
        """``fn`` with its wall time added to ``seconds[component][which]``."""
        acc = self.seconds[component]
        clock = time.perf_counter

        def timed(*args):
            t0 = clock()
            try:
                return fn(*args)
            finally:
                acc[which] += clock() - t0

        return timed

    def wrap_port(self, component: str, set_inputs, do_step, get_outputs) -> tuple:
        return (self.wrap(component, _SET, set_inputs), self.wrap(component, _STEP, do_step),
                self.wrap(component, _GET, get_outputs))

    def summary(self, wall: float, steps: int) -> dict:
        """``{"steps", "wall_us_per_step", "components": {c: {"do_step_us", "get_set_us"}}, "master_us"}`` per step."""
        n = max(steps, 1)
        comps = {c: {"do_step_us": s[_STEP] / n * 1e6, "get_set_us": (s[_SET] + s[_GET]) / n * 1e6}
                 for c, s in self.seconds.items()}
        timed = sum(sum(s) for s in self.seconds.values())
        return {"steps": steps, "wall_us_per_step": wall / n * 1e6, "components": comps,
                "master_us": (wall - timed) / n * 1e6}


def format_profile(profile: dict) -> str:
    """The profile as a small table (microseconds per macro step)."""
    lines = [f"{'component':<14} {'doStep [us]':>12} {'get/set [us]':>13}"]
    for c, v in profile["components"].items():
        lines.append(f"{c:<14} {v['do_step_us']:12.1f} {v['get_set_us']:13.1f}")
    lines.append(f"{'master':<14} {profile['master_us']:12.1f} {'':>13}  (scheduling, checks, recording)")
    lines.append(f"{'total':<14} {profile['wall_us_per_step']:12.1f} {'':>13}  per macro step")
    return "\n".join(lines)
