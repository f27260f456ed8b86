"""Benchmark: what the supervisor and the breadcrumb cost per step, Fig. 5 and Fig. 8, Python and native FMUs.

    python benchmarks/bench_supervisor.py [--seconds 2] [--repeats 3]

1. The breadcrumb: every FMI call of the step loop writes its code first,
   ``fmi2DoStep`` its time too (:mod:`orchestrator.engine.breadcrumb`). The
   cost of each kind is timed on the shared mapping itself, the statements of
   ``FmuInstance.do_step`` and ``FmuInstance.get`` against the same functions
   without them, interleaved; the FMI calls per step are counted in one run
   of each system (``FmuInstance`` get, set and doStep counted), so the cost
   per step is doSteps x ns + gets and sets x ns, set against the loop time
   per step measured in 2, and per FMI call their mean (each the fastest of
   its repeats: the machine's load only ever adds).
2. The supervisor: ``python -m orchestrator run`` of each system supervised
   and with ``--no-supervisor``, interleaved, ``--repeats`` times; the loop
   time per step from ``summary.json`` (the stepping alone) and the wall time
   of the whole command (start-up, the child's spawn and imports included).

Medians; the machine and its load average are printed with the numbers and
written to benchmarks/latest_supervisor.txt.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

SYSTEMS = {"Fig. 5": "maccepa_fig5", "Fig. 8": "spea_fig8"}


def calls_per_step(scenario: str, native: bool, tmp: Path) -> tuple:
    """``(doStep calls, get and set calls)`` of the step loop per macro step, counted over a 0.2 s run."""
    from orchestrator.engine import fmu as fmu_module
    from orchestrator.engine.master import Master
    from orchestrator.system.native import use_native_fmus
    from orchestrator.system.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios" / f"{scenario}.toml", stop_time=0.2)
    if native:
        use_native_fmus(sc)
    counted = {"do_step": 0, "get": 0, "set": 0}
    originals = {name: getattr(fmu_module.FmuInstance, name) for name in ("get", "set", "do_step")}

    def counting(original):
        def call(self, *args):
            if name_of(original) == "do_step" or args[0].n:
                counted[name_of(original)] += 1
            return original(self, *args)
        return call

    def name_of(f):
        return f.__name__

    try:
        for name, original in originals.items():
            setattr(fmu_module.FmuInstance, name, counting(original))
        summary = Master(sc).run(tmp / f"count_{scenario}_{native}", progress=False).summary
    finally:
        for name, original in originals.items():
            setattr(fmu_module.FmuInstance, name, original)
    return counted["do_step"] / summary["steps"], (counted["get"] + counted["set"]) / summary["steps"]


def crumb_ns(repeats: int) -> tuple:
    """ns per call: ``(doStep's writes, a get's write, the function without them)`` on a shared mapping."""
    from orchestrator.engine import breadcrumb

    with tempfile.TemporaryDirectory() as tmpdir:
        path = Path(tmpdir) / "crumb"
        breadcrumb.create(path)
        crumb = breadcrumb.Breadcrumb(str(path))

        class Inst:
            pass

        inst = Inst()
        inst._crumb, inst._step_code = crumb.view, crumb.code("plant", "fmi2DoStep")
        inst.get_code = crumb.code("plant", "fmi2GetReal")

        def step(time=0.5, self=inst):
            view = self._crumb
            view[1] = time
            view[0] = self._step_code

        def get(batch=inst, self=inst):
            self._crumb[0] = batch.get_code

        def without(time=0.5, self=inst):
            pass

        n = 2_000_000
        times = {step: [], get: [], without: []}
        for _ in range(repeats * 3):
            for f in times:
                times[f].append(timeit.timeit(f, number=n) / n * 1e9)
    return tuple(min(times[f]) for f in (step, get, without))  # the least disturbed of the repeats (timeit's advice)


def cli_run(scenario: str, native: bool, supervised: bool, seconds: float, out: Path) -> tuple:
    """``(loop time per step [us], wall time of the command [s])`` of one ``python -m orchestrator run``."""
    cmd = [sys.executable, "-m", "orchestrator", "run", str(ROOT / "scenarios" / f"{scenario}.toml"), "--out",
           str(out), "--stop-time", str(seconds), "--quiet", "--overwrite"]
    cmd += ["--native"] if native else []
    cmd += [] if supervised else ["--no-supervisor"]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    s = json.loads((out / "summary.json").read_text())
    assert s["supervised"] is supervised and s["status"] == "completed"
    return s["loop_time"] / s["steps"] * 1e6, wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per run (1 ms steps)")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    step_ns, get_ns, without_ns = crumb_ns(args.repeats)
    step_cost, get_cost = step_ns - without_ns, get_ns - without_ns
    lines = [f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
             f"load average {os.getloadavg()[0]:.1f} at the start",
             f"breadcrumb per call: doStep {step_cost:.1f} ns (time and code), get or set {get_cost:.1f} ns (code) "
             f"on the shared mapping ({step_ns:.1f}, {get_ns:.1f} ns against the same function without them, "
             f"{without_ns:.1f} ns; the fastest of {args.repeats * 3})",
             f"runs of {args.seconds:g} s at 1 ms, supervised and --no-supervisor interleaved, medians of {args.repeats}:",
             "| system | FMUs | doStep + get/set calls/step | breadcrumb ns/call | breadcrumb us/step (% of the step) | "
             "loop us/step supervised | unsupervised | ratio | wall s supervised | unsupervised |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        for label, scenario in SYSTEMS.items():
            for native in (False, True):
                steps, gets = calls_per_step(scenario, native, tmp)
                loop = {True: [], False: []}
                wall = {True: [], False: []}
                for i in range(args.repeats):
                    for supervised in (True, False):
                        per_step, w = cli_run(scenario, native, supervised, args.seconds, tmp / f"{scenario}_{i}")
                        loop[supervised].append(per_step)
                        wall[supervised].append(w)
                ls, lu = statistics.median(loop[True]), statistics.median(loop[False])
                ws, wu = statistics.median(wall[True]), statistics.median(wall[False])
                cost = (steps * step_cost + gets * get_cost) / 1000
                lines.append(f"| {label} | {'native' if native else 'Python'} | {steps:.0f} + {gets:.0f} | "
                             f"{1000 * cost / (steps + gets):.1f} | {cost:.2f} ({100 * cost / lu:.2f} %) | {ls:.1f} | "
                             f"{lu:.1f} | {ls / lu:.3f} | {ws:.2f} | {wu:.2f} |")
                print(lines[-1], flush=True)
    lines.append(f"load average {os.getloadavg()[0]:.1f} at the end")
    text = "\n".join(lines)
    print(text)
    (ROOT / "benchmarks" / "latest_supervisor.txt").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
