"""Per-call cost of the Python FMUs' binary: the project's (fmus/python_host/) against pythonfmu's, same FMU.

    python benchmarks/bench_python_host.py [--calls 100000] [--repeats 5]

``plant_maccepa.fmu`` is built once, and a copy of it gets pythonfmu's linux64
binary back (the FMU as pythonfmu builds it); the same for a trivial FMU with
the plant's ports and a ``do_step`` that does nothing (benchmarks/trivial.py),
where the binary's own cost is most of a call. Each pair is loaded into this
process with fmpy and timed side by side, alternating (which goes first too),
``--repeats`` times:

* ``fmi2GetReal`` of the plant's 6 outputs, ``fmi2SetReal`` of its 3 inputs and
  ``fmi2DoStep`` (h = 1 ms), each ``--calls`` times,
* once through fmpy's ``FMU2Slave`` methods (the interpreter lock released
  around each call) and once as our master calls them (ctypes functions bound
  to ready arguments, called with the lock held; orchestrator/engine/fmpy_calls.py).

Per operation: the median of the repeats in microseconds per call, and ours /
pythonfmu's (the ratio of the medians). Results go to stdout and benchmarks/latest_python_host.txt.

``--fmi 3``: the FMI 3.0 binary instead, on the pythonfmu3 test slave of
tests/pyfmu3/sftc_probe3.py (2 Float64 outputs, 1 Float64 input, a one-line
``do_step``) built by pythonfmu3, with our binary against pythonfmu3's, the same
operations through fmpy's ``FMU3Slave`` and as direct ctypes calls
(``fmi3GetFloat64``/``fmi3SetFloat64`` with nValues, ``fmi3DoStep`` with its four
out-arguments); results to benchmarks/latest_python_host3.txt.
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


def trivial_plant(out_dir: Path) -> Path:
    """The trivial twin of plant_maccepa.fmu (same ports, empty step), with the project's binary."""
    from pythonfmu.builder import FmuBuilder

    from benchmarks.trivial import _SCRIPT, _ports
    from fmu_build.native import find_compiler
    from fmu_build.python_host import host_binary, install

    inputs, outputs, feedthrough = _ports(out_dir / "plant_maccepa.fmu")
    script = out_dir / "trivial_plant_maccepa.py"
    script.write_text(_SCRIPT.format(model="plant_maccepa", cls="TrivialPlantMaccepa", inputs=inputs,
                                     outputs=outputs, feedthrough=feedthrough), encoding="utf-8")
    fmu = Path(FmuBuilder.build_FMU(script, dest=out_dir / "trivial"))
    sys.modules.pop(script.stem, None)
    install(fmu, host_binary(find_compiler()))
    return fmu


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
        # the master's way (orchestrator/engine/fmpy_calls.py): ready arguments, lock held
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


class Loaded3:
    """One instance of an FMI 3.0 FMU in fmpy, initialised: outputs y, x and input u of the probe slave."""

    def __init__(self, fmu: Path, name: str):
        from fmpy import extract, read_model_description
        from fmpy.fmi3 import FMU3Slave

        md = read_model_description(str(fmu))
        self.dir = extract(str(fmu))
        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=self.dir, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()
        self.outputs, self.inputs, self.k = [7, 8], [1], 0
        raw = self.fmu._functions
        untyped = ctypes.PYFUNCTYPE(ctypes.c_int)
        component = ctypes.c_void_p(self.fmu.component)
        out_vr = (ctypes.c_uint32 * 2)(*self.outputs)
        in_vr = (ctypes.c_uint32 * 1)(*self.inputs)
        self.out_values = (ctypes.c_double * 2)()
        self.in_values = (ctypes.c_double * 1)(0.5)
        self.get_direct = functools.partial(untyped(ctypes.cast(raw["fmi3GetFloat64"], ctypes.c_void_p).value),
                                            component, out_vr, ctypes.c_size_t(2), self.out_values, ctypes.c_size_t(2))
        self.set_direct = functools.partial(untyped(ctypes.cast(raw["fmi3SetFloat64"], ctypes.c_void_p).value),
                                            component, in_vr, ctypes.c_size_t(1), self.in_values, ctypes.c_size_t(1))
        flag, last = ctypes.c_bool(), ctypes.c_double()
        self._out = (flag, last)
        step = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                                 ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)
        raw_step = step(ctypes.cast(raw["fmi3DoStep"], ctypes.c_void_p).value)
        p_flag, p_last = ctypes.addressof(flag), ctypes.addressof(last)
        self.step_direct = lambda t, h, no_set: raw_step(self.fmu.component, t, h, no_set, p_flag, p_flag, p_flag,
                                                          p_last)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def probe_pair(out_dir: Path) -> tuple:
    """The pythonfmu3 probe FMU twice: (pythonfmu3's binary, ours)."""
    from pythonfmu3.builder import FmuBuilder

    from fmu_build.native import find_compiler
    from fmu_build.python_host import host_binary, install

    try:
        fmu = Path(FmuBuilder.build_FMU(ROOT / "tests" / "pyfmu3" / "sftc_probe3.py", dest=out_dir))
    finally:
        sys.modules.pop("sftc_probe3", None)
    theirs = out_dir / "theirs.fmu"
    shutil.copy(fmu, theirs)
    install(fmu, host_binary(find_compiler(), fmi=3))
    return theirs, fmu


def _time(loop, n: int) -> float:
    t0 = time.perf_counter()
    loop(n)
    return (time.perf_counter() - t0) / n * 1e6


def operations(x) -> dict:
    fmu, outputs, inputs = x.fmu, x.outputs, x.inputs
    fmi3 = isinstance(x, Loaded3)
    values = [0.5] if fmi3 else [0.0, 0.0, 3.8e-3]
    get, put = (fmu.getFloat64, fmu.setFloat64) if fmi3 else (fmu.getReal, fmu.setReal)

    def fmpy_get(n):
        for _ in range(n):
            get(outputs)

    def fmpy_set(n):
        for _ in range(n):
            put(inputs, values)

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
                raise RuntimeError("doStep failed")
        x.k = k + n

    if fmi3:
        return {"fmpy getFloat64 (2)": fmpy_get, "fmpy setFloat64 (1)": fmpy_set, "fmpy doStep": fmpy_step,
                "direct getFloat64 (2)": direct(x.get_direct), "direct setFloat64 (1)": direct(x.set_direct),
                "direct doStep": direct_step}
    return {"fmpy getReal (6)": fmpy_get, "fmpy setReal (3)": fmpy_set, "fmpy doStep": fmpy_step,
            "master getReal (6)": direct(x.get_direct), "master setReal (3)": direct(x.set_direct),
            "master doStep": direct_step}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=100_000, help="calls per operation and repeat")
    ap.add_argument("--repeats", type=int, default=5, help="alternating repeats (the median counts)")
    ap.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="3: the FMI 3.0 binary on a pythonfmu3 FMU")
    args = ap.parse_args(argv)
    if args.fmi == 3:
        return main3(args)

    import build_fmus

    load = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="sftc_bench_host_") as tmp:
        tmp = Path(tmp)
        plant = build_fmus.build(tmp, only=["plant_maccepa"], quiet=True)[0]
        pairs = {"plant_maccepa": plant, "trivial": trivial_plant(tmp)}
        loaded, ops = {}, {}
        for label, fmu in pairs.items():
            theirs = pythonfmu_variant(fmu, tmp / f"{label}_pythonfmu.fmu")
            loaded[label] = {"pythonfmu": Loaded(theirs, f"{label}_theirs"), "ours": Loaded(fmu, f"{label}_ours")}
            ops[label] = {k: operations(v) for k, v in loaded[label].items()}
        names = list(ops["plant_maccepa"]["ours"])
        for label in ops:  # warm-up: every batch resolved, caches filled
            for name in names:
                for k in ops[label]:
                    ops[label][k][name](1000)
        times = {(label, k, name): [] for label in ops for k in ops[label] for name in names}
        for r in range(args.repeats):
            for label in ops:
                for name in names:
                    for k in (("pythonfmu", "ours") if r % 2 == 0 else ("ours", "pythonfmu")):
                        times[label, k, name].append(_time(ops[label][k][name], args.calls))
        x, y = loaded["plant_maccepa"]["ours"], loaded["plant_maccepa"]["pythonfmu"]
        same = x.fmu.getReal(x.outputs) == y.fmu.getReal(y.outputs) and x.k == y.k
        steps = x.k
        for pair in loaded.values():
            for v in pair.values():
                v.close()

    lines = [
        f"Python FMUs' binary, per call: {platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs, "
        f"Linux {platform.release()}, Python {sys.version.split()[0]}; load average at start "
        f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}",
        f"{args.calls} calls per operation, median of {args.repeats} alternating repeats; the two plant_maccepa "
        f"instances took {steps} steps each and their 6 outputs agree bit for bit: {same}",
        "",
        "| FMU | operation | pythonfmu [us/call] | ours [us/call] | ours / pythonfmu |",
        "|---|---|---|---|---|",
    ]
    for label in ops:
        for name in names:
            a = statistics.median(times[label, "pythonfmu", name])
            b = statistics.median(times[label, "ours", name])
            lines.append(f"| {label} | {name} | {a:.2f} | {b:.2f} | {b / a:.2f} |")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    (ROOT / "benchmarks" / "latest_python_host.txt").write_text(text, encoding="utf-8")
    return 0


def main3(args) -> int:
    """The FMI 3.0 rows: the probe FMU with pythonfmu3's binary and with ours, side by side, alternating."""
    load = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="sftc_bench_host3_") as tmp:
        theirs, ours = probe_pair(Path(tmp))
        loaded = {"pythonfmu3": Loaded3(theirs, "probe_theirs"), "ours": Loaded3(ours, "probe_ours")}
        ops = {k: operations(v) for k, v in loaded.items()}
        names = list(ops["ours"])
        for name in names:
            for k in ops:
                ops[k][name](1000)
        times = {(k, name): [] for k in ops for name in names}
        for r in range(args.repeats):
            for name in names:
                for k in (("pythonfmu3", "ours") if r % 2 == 0 else ("ours", "pythonfmu3")):
                    times[k, name].append(_time(ops[k][name], args.calls))
        x, y = loaded["ours"], loaded["pythonfmu3"]
        same = x.fmu.getFloat64(x.outputs) == y.fmu.getFloat64(y.outputs) and x.k == y.k
        steps = x.k
        for v in loaded.values():
            v.close()
    end = os.getloadavg()
    lines = [
        f"Python FMUs' FMI 3.0 binary, per call: {platform.processor() or platform.machine()}, {os.cpu_count()} "
        f"logical CPUs, Linux {platform.release()}, Python {sys.version.split()[0]}; load average at start "
        f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, at end {end[0]:.2f}",
        f"{args.calls} calls per operation, median of {args.repeats} alternating repeats; the two probe instances "
        f"(tests/pyfmu3/sftc_probe3.py, built by pythonfmu3) took {steps} steps each and their 2 outputs agree "
        f"bit for bit: {same}",
        "",
        "| FMU | operation | pythonfmu3 [us/call] | ours [us/call] | ours / pythonfmu3 |",
        "|---|---|---|---|---|",
    ]
    for name in names:
        a, b = statistics.median(times["pythonfmu3", name]), statistics.median(times["ours", name])
        lines.append(f"| probe3 (FMI 3.0) | {name} | {a:.2f} | {b:.2f} | {b / a:.2f} |")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    (ROOT / "benchmarks" / "latest_python_host3.txt").write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
