"""Per-step cost of the native controllers and scenarios, against the Python FMUs they reimplement.

    python3 benchmarks/bench_native.py [--steps 20000] [--repeats 5] [--only FMU ...]

For each of controller_maccepa_c, controller_spea_c, scenario_maccepa_c,
scenario_spea_c, observer_spea_unit_c (as observer_1) and observer_maccepa_c, on the inputs the
component read in the first 20 s (``--steps``) of the in-process Fig. 5 / Fig. 8 run and with that
run's parameters (``--only observer_maccepa_c --steps 100000``: the MACCEPA observer over the whole
Fig. 5 run):

* in-process C, no Python (benchmarks/native_step_timer.c, built here with the
  system compiler): fmi2SetReal of the inputs, fmi2DoStep (which evaluates the
  controller: the inputs changed), fmi2GetReal of the outputs, every step;
  fmi2DoStep timed alone with CLOCK_MONOTONIC (about 20 ns per reading on
  Linux x86-64 is part of every number): worst case over all steps of all
  repeats (on a loaded machine a preemption), 99th percentile, median, mean;
  and the worst case of the code itself: the maximum over the steps of the
  minimum over the repeats of each step (the same inputs in every repeat, so a
  data-dependent cost such as the Newton-Raphson iterations is kept and a
  preemption dropped);
* in-process Python: the block's ``do_step`` with its inputs set as attributes
  (no FMI), microseconds per step;
* through fmpy, side by side in one process (the two FMUs alternate, medians of
  ``--repeats``): the same calls on the Python FMU and on the native FMU, in
  microseconds per step (ctypes' cost included, the same for both).

Prints the table with the machine and its load, and writes it to
``benchmarks/latest_native.txt``.
"""
from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

H = 1e-3
RUNS = {"controller_maccepa_c": ("maccepa_fig5", "controller"), "controller_spea_c": ("spea_fig8", "controller"),
        "scenario_maccepa_c": ("maccepa_fig5", "scenario"), "scenario_spea_c": ("spea_fig8", "scenario"),
        "observer_spea_unit_c": ("spea_fig8", "observer_1"), "observer_maccepa_c": ("maccepa_fig5", "observer")}


def recorded(scenario: str, component: str, steps: int):
    """(parameters, input names, inputs per step) of ``component`` in the in-process Gauss-Seidel run."""
    from orchestrator.engine.inprocess import run_in_process
    from orchestrator.engine.master import Master
    from orchestrator.system.scenario import load_scenario

    master = Master(load_scenario(ROOT / "scenarios" / f"{scenario}.toml", stop_time=steps * H))
    columns, data = run_in_process(master)
    index = {c: i for i, c in enumerate(columns)}
    links = [(l.dst_var.name, f"{l.src}.{l.src_var.name}") for l in master.links if l.dst == component]
    inputs = data[:, [index[src] for _, src in links]] if links else np.empty((steps, 0))
    return dict(master.parameters.get(component, {})), [n for n, _ in links], np.ascontiguousarray(inputs)


def timer(build: Path) -> Path:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    import fmpy

    exe = build / "native_step_timer"
    subprocess.run([cc, "-O2", "-std=c99", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(ROOT / "benchmarks" / "native_step_timer.c"), "-o", str(exe), "-ldl"], check=True)
    return exe


def in_process_c(exe, fmu: Path, parameters, input_names, inputs, steps, repeats, work: Path) -> dict:
    md = read_model_description(str(fmu))
    vr = {v.name: v for v in md.modelVariables}
    unzipped = extract(str(fmu), str(work / fmu.stem))
    lib = Path(unzipped) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    data = work / f"{fmu.stem}.bin"
    inputs[:steps].astype("=f8").tofile(data)
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    args = [f"{vr[n].valueReference}:{v}" if isinstance(v, str) else f"{vr[n].valueReference}={float(v)!r}"
            for n, v in parameters.items()]
    proc = subprocess.run([str(exe), str(lib), md.guid, str(data), str(steps), str(repeats),
                           ",".join(str(vr[n].valueReference) for n in input_names) or "-",
                           ",".join(map(str, outputs)), *args], capture_output=True, text=True, check=True)
    return {k: float(v) for k, v in (line.split() for line in proc.stdout.splitlines())}


class FmpyDriver:
    def __init__(self, fmu: Path, parameters, input_names):
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v for v in self.md.modelVariables}
        self.unzipped = extract(str(fmu))
        self.parameters, self.inputs = parameters, [self.vr[n].valueReference for n in input_names]
        self.outputs = [v.valueReference for v in self.md.modelVariables if v.causality == "output" and v.type == "Real"]

    def run(self, inputs, steps) -> float:
        """Microseconds per step of set, doStep, get."""
        f = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipped, modelIdentifier=self.md.coSimulation.modelIdentifier,
                      instanceName="bench")
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        for name, value in self.parameters.items():
            v = self.vr[name]
            (f.setString if v.type == "String" else f.setReal)([v.valueReference], [value])
        f.exitInitializationMode()
        rows = inputs.tolist()
        u, y = self.inputs, self.outputs
        t0 = time.perf_counter()
        for k in range(steps):
            if u:
                f.setReal(u, rows[k])
            f.doStep(k * H, H)
            f.getReal(y)
        dt = time.perf_counter() - t0
        f.terminate()
        f.freeInstance()
        return dt / steps * 1e6


def python_block_us(contract, parameters, input_names, inputs, steps, prepare=None) -> float:
    """Microseconds per ``do_step`` of the Python block, its inputs set as attributes (no FMI).

    ``prepare(block)``, if given, is called after the block's initialisation."""
    from sftc_core.blocks.registry import spec

    block = spec(contract).make_block()
    for name, value in parameters.items():
        setattr(block, name, value)
    block.check_parameters()
    block.initialize(0.0)
    if prepare is not None:
        prepare(block)
    rows, update = inputs.tolist(), block.__dict__.update
    t0 = time.perf_counter()
    for k in range(steps):
        update(zip(input_names, rows[k]))
        block.do_step(k * H, H)
    return (time.perf_counter() - t0) / steps * 1e6


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--only", nargs="+", choices=sorted(RUNS), metavar="FMU",
                        help="only these FMUs (the table is printed, benchmarks/latest_native.txt is not rewritten)")
    args = parser.parse_args(argv)
    import build_fmus

    fmus = {p.stem: p for p in build_fmus.build(build_fmus.DEFAULT_OUT, quiet=True)}
    load_before = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory(prefix="sftc_bench_native_") as tmp:
        work = Path(tmp)
        exe = timer(work)
        for name, (scenario, component) in RUNS.items():
            if args.only and name not in args.only:
                continue
            parameters, input_names, inputs = recorded(scenario, component, args.steps)
            c = in_process_c(exe, fmus[name], parameters, input_names, inputs, args.steps, args.repeats, work)
            python, native = FmpyDriver(fmus[name[:-2]], parameters, input_names), FmpyDriver(fmus[name], parameters, input_names)
            py_times, c_times = [], []
            for _ in range(args.repeats):
                py_times.append(python.run(inputs, args.steps))
                c_times.append(native.run(inputs, args.steps))
            block = []
            for _ in range(args.repeats):
                block.append(python_block_us(name[:-2], parameters, input_names, inputs, args.steps))
            rows.append((name, c, statistics.median(block), statistics.median(py_times), statistics.median(c_times)))
    load_after = os.getloadavg()
    lines = [f"# native components, {args.steps} steps of 1 ms (the first {args.steps * H:g} s of Fig. 5 / Fig. 8 "
             f"inputs), {args.repeats} repeats",
             f"# machine: {platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores, Python "
             f"{platform.python_version()}, load average {load_before[0]:.2f} before, {load_after[0]:.2f} after",
             "", "[us]; in-process C (native_step_timer.c): fmi2DoStep max / p99 / median / mean, worst case of the "
             "code (max over steps of the min over repeats), whole step (set + doStep + get) mean; in-process Python block do_step; through fmpy, set + doStep "
             "+ get of the Python FMU and of the native FMU",
             "| FMU | doStep max | p99 | median | mean | code worst | C step | Python block | fmpy: Python FMU "
             "| fmpy: native | native / Python FMU |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, c, block, py, nat in rows:
        lines.append(f"| {name} | {c['dostep_max_us']:.1f} | {c['dostep_p99_us']:.2f} | {c['dostep_median_us']:.2f} | "
                     f"{c['dostep_mean_us']:.3f} | {c['dostep_worst_code_us']:.2f} | "
                     f"{c['step_mean_us']:.3f} | {block:.2f} | {py:.2f} | {nat:.2f} | {nat / py:.3f} |")
    text = "\n".join(lines) + "\n"
    print(text)
    for name, c, *_ in rows:
        print(f"{name}: fmi2DoStep + fmi2GetReal max {c['dostep_get_max_us']:.1f} us, median "
              f"{c['dostep_get_median_us']:.2f} us")
    if not args.only:
        (ROOT / "benchmarks" / "latest_native.txt").write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
