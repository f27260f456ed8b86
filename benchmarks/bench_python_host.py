"""Per-call cost of the Python FMUs' binary: the project's (fmus/python_host/) against pythonfmu's, same FMU.

    python benchmarks/bench_python_host.py [--calls 100000] [--repeats 5]

``plant_maccepa.fmu`` is built once, and a copy of it gets pythonfmu's linux64
binary back (the FMU as pythonfmu builds it). Both are loaded into this
process with fmpy and timed side by side, alternating (which goes first too),
``--repeats`` times:

* ``fmi2GetReal`` of the plant's 6 outputs, ``fmi2SetReal`` of its 3 inputs and
  ``fmi2DoStep`` (h = 1 ms), each ``--calls`` times,
* once through fmpy's ``FMU2Slave`` methods (the interpreter lock released
  around each call) and once as our master calls them (ctypes functions bound
  to ready arguments, called with the lock held; orchestrator/fmu.py).

Per operation: the median of the repeats in microseconds per call, and ours /
pythonfmu's (the ratio of the medians). Results go to stdout and benchmarks/latest_python_host.txt.
"""
from __future__ import annotations

import argparse
import ctypes
import functools
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

H = 1e-3


def pythonfmu_variant(fmu: Path, out: Path) -> Path:
    """A copy of ``fmu`` with pythonfmu's own linux64 binary (and without resources/sftc_python.txt)."""
    import pythonfmu

    theirs = Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            if info.filename.startswith("binaries/linux64/"):
                dst.write(theirs, info.filename)
            elif info.filename != "resources/sftc_python.txt":
                dst.writestr(info, src.read(info.filename))
    return out


class Loaded:
    """One instance of an FMU in fmpy, initialised, with its outputs and inputs resolved."""

    def __init__(self, fmu: Path, name: str):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        md = read_model_description(str(fmu))
        self.dir = extract(str(fmu))
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.dir, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        self.inputs = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
        self.k = 0
        # the master's way (orchestrator/fmu.py, FmuInstance._bind_calls): ready arguments, lock held
        raw = self.fmu._functions
        untyped = ctypes.PYFUNCTYPE(ctypes.c_int)
        component = ctypes.c_void_p(self.fmu.component)
        out_vr = (ctypes.c_uint * len(self.outputs))(*self.outputs)
        in_vr = (ctypes.c_uint * len(self.inputs))(*self.inputs)
        self.out_values = (ctypes.c_double * len(self.outputs))()
        self.in_values = (ctypes.c_double * len(self.inputs))(0.0, 0.0, 3.8e-3)
        self.get_direct = functools.partial(untyped(ctypes.cast(raw["fmi2GetReal"], ctypes.c_void_p).value),
                                            component, out_vr, ctypes.c_size_t(len(self.outputs)), self.out_values)
        self.set_direct = functools.partial(untyped(ctypes.cast(raw["fmi2SetReal"], ctypes.c_void_p).value),
                                            component, in_vr, ctypes.c_size_t(len(self.inputs)), self.in_values)
        step = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)
        self.step_direct = functools.partial(step(ctypes.cast(raw["fmi2DoStep"], ctypes.c_void_p).value),
                                             self.fmu.component)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def _time(loop, n: int) -> float:
    t0 = time.perf_counter()
    loop(n)
    return (time.perf_counter() - t0) / n * 1e6


def operations(x: Loaded) -> dict:
    fmu, outputs, inputs, values = x.fmu, x.outputs, x.inputs, [0.0, 0.0, 3.8e-3]

    def fmpy_get(n):
        for _ in range(n):
            fmu.getReal(outputs)

    def fmpy_set(n):
        for _ in range(n):
            fmu.setReal(inputs, values)

    def fmpy_step(n):
        k = x.k
        for i in range(n):
            fmu.doStep((k + i) * H, H)
        x.k = k + n

    def direct(call):
        def loop(n):
            for _ in range(n):
                if call():
                    raise RuntimeError("an FMI call failed")
        return loop

    def direct_step(n):
        k, step = x.k, x.step_direct
        for i in range(n):
            if step((k + i) * H, H, 1):
                raise RuntimeError("fmi2DoStep failed")
        x.k = k + n

    return {"fmpy getReal (6)": fmpy_get, "fmpy setReal (3)": fmpy_set, "fmpy doStep": fmpy_step,
            "master getReal (6)": direct(x.get_direct), "master setReal (3)": direct(x.set_direct),
            "master doStep": direct_step}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=100_000, help="calls per operation and repeat")
    ap.add_argument("--repeats", type=int, default=5, help="alternating repeats (the median counts)")
    args = ap.parse_args(argv)

    import build_fmus

    load = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="sftc_bench_host_") as tmp:
        ours_fmu = build_fmus.build(Path(tmp) / "ours", only=["plant_maccepa"], quiet=True)[0]
        theirs_fmu = pythonfmu_variant(ours_fmu, Path(tmp) / "plant_maccepa_pythonfmu.fmu")
        loaded = {"pythonfmu": Loaded(theirs_fmu, "theirs"), "ours": Loaded(ours_fmu, "ours")}
        ops = {k: operations(v) for k, v in loaded.items()}
        for name in ops["ours"]:  # warm-up: every batch resolved, caches filled
            for k in ops:
                ops[k][name](1000)
        times = {k: {name: [] for name in ops[k]} for k in ops}
        for r in range(args.repeats):
            for name in ops["ours"]:
                for k in (("pythonfmu", "ours") if r % 2 == 0 else ("ours", "pythonfmu")):
                    times[k][name].append(_time(ops[k][name], args.calls))
        same = [a == b for a, b in zip(loaded["ours"].fmu.getReal(loaded["ours"].outputs),
                                       loaded["pythonfmu"].fmu.getReal(loaded["pythonfmu"].outputs))]
        steps = loaded["ours"].k, loaded["pythonfmu"].k
        for x in loaded.values():
            x.close()

    lines = [
        f"Python FMUs' binary, per call: {platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs, "
        f"Linux {platform.release()}, Python {sys.version.split()[0]}; load average at start "
        f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}",
        f"plant_maccepa.fmu, {args.calls} calls per operation, median of {args.repeats} alternating repeats; "
        f"both instances took {steps[0]} steps and their 6 outputs agree bit for bit: {all(same)}",
        "",
        "| operation | pythonfmu [us/call] | ours [us/call] | ours / pythonfmu |",
        "|---|---|---|---|",
    ]
    for name in ops["ours"]:
        a, b = statistics.median(times["pythonfmu"][name]), statistics.median(times["ours"][name])
        lines.append(f"| {name} | {a:.2f} | {b:.2f} | {b / a:.2f} |")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    (ROOT / "benchmarks" / "latest_python_host.txt").write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
