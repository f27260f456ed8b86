"""Benchmark: the all-native loop (every component its C twin, ``--native``) against the Python-FMU loop, our
master against libcosim with the same native FMUs, and our master against a loop of the same FMUs in plain C.

    python3 benchmarks/bench_native_loop.py [--seconds 10] [--repeats 3]

For Fig. 5 (MACCEPA) and Fig. 8 (+SPEA), side by side in one run (the contenders
alternate, medians of ``--repeats``), stepping time only:

* our master, Gauss-Seidel, results.arrows, the Python FMUs (the default system);
* our master, the same, every component native (``--native``);
* the native FMUs in benchmarks/native_loop.c: the master's Gauss-Seidel calls
  in the same order, from a C program with no Python and no recording -- the
  floor for this loop on this machine. Its values at ``t_stop`` must equal the
  last row of our master's native run bit for bit (checked here), which shows
  it is the same loop;
* Jacobi: our master and libcosim on the ``.ssp`` of the native system
  (``export-ssp --native``), each against the C loop's floor: the overhead per
  step [us] is a master's us/step minus the C loop's.

Prints the table with the machine and its load and writes it to
``benchmarks/latest_native_loop.txt``.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.others import Unavailable, libcosim_wall  # noqa: E402
from benchmarks.run import alternate, machine  # noqa: E402

SYSTEMS = (("Fig. 5 MACCEPA", "maccepa_fig5.toml"), ("Fig. 8 +SPEA", "spea_fig8.toml"))
H = 1e-3


def native_scenario(scenario: Path, seconds: float, algorithm=None, native=True):
    from orchestrator.system.native import use_native_fmus
    from orchestrator.system.scenario import load_scenario, set_recording

    sc = load_scenario(scenario, stop_time=seconds, algorithm=algorithm)
    if native:
        use_native_fmus(sc)
    set_recording(sc, 1, "arrow", "benchmark")
    return sc


def master_run(scenario: Path, seconds: float, algorithm=None, native=True, out=None) -> float:
    """Our master's stepping time [s] (``loop_time`` of the summary)."""
    from orchestrator.engine.master import Master

    sc = native_scenario(scenario, seconds, algorithm, native)
    with tempfile.TemporaryDirectory() as tmp:
        summary = Master(sc).run(out or tmp, progress=False).summary
    return summary["loop_time"]


def _value_line(kind: str, vr: int, value) -> str:
    if kind == "String":
        text = str(value).encode("utf-8").hex()
        return f"s {vr} {text or '-'}"
    if kind == "Real":
        return f"r {vr} {float(value).hex()}"
    return f"{'b' if kind == 'Boolean' else 'i'} {vr} {int(value)}"


def loop_script(master, work: Path, seconds: float) -> tuple:
    """native_loop.c's script for ``master``'s system, and the names of its value slots (``component.port``)."""
    from fmpy import extract

    slots, lines = {}, []
    for link in master.links:
        slots.setdefault(f"{link.src}.{link.src_var.name}", len(slots))
    comps = list(master.components)
    for c in comps:
        fmu = master.fmus[c]
        md = fmu.md
        folder = Path(extract(str(fmu.path), str(work / c)))
        lib = folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
        resources = (folder / "resources").as_uri()
        params = master.parameters.get(c, {})
        lines.append(f"{lib} {md.guid} {resources} {int(c in master.samplers)} {len(params)}")
        lines += [_value_line(fmu.variables[n].type, fmu.variables[n].valueReference, v) for n, v in params.items()]
        ins = [(l.dst_var.valueReference, slots[f"{l.src}.{l.src_var.name}"]) for l in master.links if l.dst == c]
        outs = sorted({(l.src_var.valueReference, slots[f"{l.src}.{l.src_var.name}"]) for l in master.links
                       if l.src == c}, key=lambda p: p[1])
        lines.append(" ".join([str(len(ins)), *(f"{v} {s}" for v, s in ins)]))
        lines.append(" ".join([str(len(outs)), *(f"{v} {s}" for v, s in outs)]))
    order = [comps.index(c) for c in master.samplers]
    head = f"{len(comps)} {len(slots)} {H!r} {int(round(seconds / H))}"
    return "\n".join([head, *lines, " ".join([str(len(order)), *map(str, order)])]) + "\n", list(slots)


def build_loop(work: Path) -> Path:
    import fmpy

    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise Unavailable("no C compiler")
    exe = work / "native_loop"
    subprocess.run([cc, "-O2", "-std=c99", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(ROOT / "benchmarks" / "native_loop.c"), "-o", str(exe), "-ldl"], check=True)
    return exe


def c_loop(exe: Path, script: Path) -> tuple:
    """(stepping wall [s], worst step [us], values at t_stop) of one run of native_loop."""
    proc = subprocess.run([str(exe), str(script)], capture_output=True, text=True, timeout=3600)
    if proc.returncode != 0:
        raise RuntimeError(f"native_loop failed (exit {proc.returncode}): {proc.stderr[-1000:]}")
    lines = proc.stdout.split("\n")
    wall, _, worst = (float(x) for x in lines[0].split())
    return wall, worst, [float.fromhex(x) for x in lines[1:] if x]


def check_same_loop(scenario: Path, seconds: float, exe: Path, script: Path, slots: list, work: Path):
    """The C loop's values at t_stop against the last row of our master's native run: equal, bit for bit."""
    from orchestrator.engine.master import Master
    from orchestrator.engine.results_io import read_results, results_in

    out = work / "master_run"
    sc = native_scenario(scenario, seconds)
    sc.record = "all"
    Master(sc).run(out, progress=False)
    columns, data = read_results(results_in(out))
    last = dict(zip(columns, data[-1]))
    _, _, values = c_loop(exe, script)
    differ = [f"{n}: master {last[n]!r}, C loop {v!r}" for n, v in zip(slots, values) if n in last and last[n] != v]
    if differ:
        raise RuntimeError("the C loop is not the master's loop: " + "; ".join(differ[:5]))
    return len(slots)


def system_table(title: str, scenario: Path, seconds: float, repeats: int, work: Path) -> list:
    from orchestrator.engine.master import Master

    steps = int(round(seconds / H))
    sc = native_scenario(scenario, seconds)
    master = Master(sc)
    text, slots = loop_script(master, work / scenario.stem, seconds)
    script = work / f"{scenario.stem}.loop"
    script.write_text(text)
    exe = build_loop(work)
    n_checked = check_same_loop(scenario, seconds, exe, script, slots, work / f"{scenario.stem}_check")
    worst = []

    def c_wall():
        wall, w, _ = c_loop(exe, script)
        worst.append(w)
        return wall

    ssp = work / f"{scenario.stem}_native.ssp"
    proc = subprocess.run([sys.executable, "-m", "orchestrator", "export-ssp", str(scenario), "--native",
                           "--out", str(ssp)], cwd=ROOT, capture_output=True, text=True)
    contenders = {
        "our master, Python FMUs": lambda: master_run(scenario, seconds, native=False),
        "our master, native FMUs": lambda: master_run(scenario, seconds),
        "C loop, native FMUs (no Python, no master)": c_wall,
        "our master (Jacobi), native FMUs": lambda: master_run(scenario, seconds, "jacobi"),
    }
    if proc.returncode == 0:
        contenders["libcosim (Jacobi), native FMUs"] = lambda: libcosim_wall(ssp, steps, H)
    med = alternate(contenders, repeats)
    floor = med["C loop, native FMUs (no Python, no master)"][0]
    python = med["our master, Python FMUs"][0]
    lines = [f"### {title}, {seconds:g} s at 1 ms, stepping only (medians of {repeats})", "",
             "| loop | wall [s] | us/step | / Python-FMU loop | / C loop | overhead over the C loop [us/step] |",
             "|---|---|---|---|---|---|"]
    for name, (wall, why) in med.items():
        if wall is None:
            lines.append(f"| {name} | - | - | - | - | {why} |")
            continue
        lines.append(f"| {name} | {wall:.3f} | {wall / steps * 1e6:.1f} | {wall / python:.4f} | {wall / floor:.2f} | "
                     f"{(wall - floor) / steps * 1e6:.1f} |")
    if proc.returncode != 0:
        lines.append(f"| libcosim (Jacobi), native FMUs | - | - | - | - | export-ssp --native failed: "
                     f"{proc.stderr.strip()[-200:]} |")
    lines += ["", f"The C loop's {n_checked} values at t_stop equal the last row of our master's native run bit for "
              f"bit. Worst C-loop step over the repeats: {max(worst):.1f} us (on a shared machine, a preemption "
              "shows here).", ""]
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated time per run [s]")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    lines = [f"Machine: {machine()}", ""]
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for title, scen in SYSTEMS:
            lines += system_table(title, ROOT / "scenarios" / scen, args.seconds, args.repeats, Path(tmp))
    lines.append(f"({time.perf_counter() - t0:.0f} s in all; load average at the end "
                 f"{' '.join(f'{x:.2f}' for x in os.getloadavg())})")
    text = "\n".join(lines)
    print(text)
    (ROOT / "benchmarks" / "latest_native_loop.txt").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
