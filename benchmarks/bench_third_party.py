"""What taking third-party FMUs as they are costs per step: loop iterations, unit conversion, and what rates save.

    python benchmarks/bench_third_party.py [--seconds 10] [--repeats 3] [--baseline REV]

Side by side, alternating, every run in a fresh process (``PYTHONPATH`` set to the
tree it measures), stepping loop only (``summary.json`` ``loop_time``), median of the
repeats:

* Fig. 5 with our FMUs on today's master (``--baseline``, default the merge base of
  HEAD and ``main``, exported with ``git archive`` and using this tree's build/fmus)
  and on this tree: what the new checks and plans cost a run that needs none of them;
* this tree, our ``plant_maccepa.fmu`` with its ``dependencies`` attribute removed
  (FMI's default "depends on every input"): the plant joins the observer and the
  controller in an algebraic loop solved by fixed-point iteration every step;
* this tree, the test fixture plant (tests/fixtures/third_party_plant.py, pythonfmu's
  defaults, ``dependencies=""``) without units and exporting deg, rpm and mm: the
  difference is the unit conversion on the plant's eight converted connections;
* the in-process loop of the same blocks (no FMI) on Fig. 5, the machine's state in the same runs;
* Fig. 8 with the EKFs tuned fast, every component at 1 ms, then both EKFs every 10
  steps with their inputs averaged (``[rates]``): the cost per step saved.

Ratios are of medians, and of minima (the least disturbed run of each, on a shared
machine). Results go to stdout and benchmarks/latest_third_party.txt.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tarfile
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

_RUN = """
import json, sys, tempfile
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario
scenario, seconds, fmus = sys.argv[1], float(sys.argv[2]), sys.argv[3:]
master = Master(load_scenario(scenario, stop_time=seconds, fmus=fmus))
with tempfile.TemporaryDirectory() as out:
    s = master.run(out, progress=False).summary
print(json.dumps({"loop_time": s["loop_time"], "steps": s["steps"], "iterations": s.get("loop_iterations")}))
"""

_IN_PROCESS = """
import json, sys, time
from orchestrator.engine.inprocess import run_in_process
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario
master = Master(load_scenario(sys.argv[1], stop_time=float(sys.argv[2])))
t0 = time.perf_counter()
run_in_process(master)
print(json.dumps({"loop_time": time.perf_counter() - t0, "steps": master.scenario.n_steps, "iterations": None}))
"""

_GATHER = """
import dataclasses, json, sys, timeit
from orchestrator.engine.master import Master
from orchestrator.engine.transfer import plan
from orchestrator.system.scenario import load_scenario
master = Master(load_scenario(sys.argv[1], stop_time=0.01, fmus=sys.argv[3:]))
plain = [dataclasses.replace(l, scale=1.0, offset=0.0) for l in master.links]
out = {}
for name, links in (("converted", master.links), ("plain", plain)):
    ports = plan(master.components, master.fmus, links, master.recorded)[0]
    buf = [1.0] * plan(master.components, master.fmus, links, master.recorded)[1]
    getters = [g for p in ports.values() for _, g in p.inputs]
    def step():
        for g in getters:
            g(buf)
    out[name] = min(timeit.repeat(step, number=20000, repeat=7)) / 20000
print(json.dumps(out))
"""


class Unavailable(Exception):
    """A contender that cannot run here (the reason is its message)."""


def machine() -> str:
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    return f"{platform.processor() or 'cpu'}, {os.cpu_count()} logical CPUs, Python {platform.python_version()}; " \
           f"load average at start {load}"


def baseline_tree(rev: str, into: Path) -> Path:
    """``rev`` of this repository exported into ``into`` with this tree's build/ linked in."""
    tar = into / "baseline.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", "-o", str(tar), rev], check=True)
    tree = into / "baseline"
    with tarfile.open(tar) as tf:
        tf.extractall(tree, filter="data")
    (tree / "build").symlink_to(ROOT / "build")
    return tree


def without_dependencies(fmu: Path, out: Path) -> Path:
    """A copy of ``fmu`` whose outputs declare no ``dependencies`` attribute."""
    import re

    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                data = re.sub(rb'\s+dependencies="[^"]*"', b"", data)
            dst.writestr(info, data)
    return out


def fixture(units: str, out: Path) -> Path:
    import build_fmus
    from sftc_core.blocks.registry import FmuSpec

    spec = FmuSpec(f"tp_plant_{units}_none", "tests/fixtures/third_party_plant.py",
                   {"units": units, "dependencies": "none"})
    return build_fmus.build_one(spec, out)


def rated(scenario: Path, out: Path) -> Path:
    text = scenario.read_text().replace('system = "../systems/', f'system = "{ROOT}/systems/')
    path = out / f"{scenario.stem}_10ms.toml"
    path.write_text(text + '\n[rates]\nobserver_1 = { every = 10, inputs = "mean" }\n'
                    'observer_2 = { every = 10, inputs = "mean" }\n')
    return path


def run(tree: Path, scenario: Path, seconds: float, fmus=(), script: str = _RUN) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    proc = subprocess.run([sys.executable, "-c", script, str(scenario), repr(seconds), *fmus], cwd=tree, env=env,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise Unavailable(proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else f"exit {proc.returncode}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def gather_cost(scenario: Path, deg_fixture: Path):
    """Seconds per step of every input gather of the deg/rpm/mm fixture's plan, converted and not (None if failed)."""
    proc = subprocess.run([sys.executable, "-c", _GATHER, str(scenario), "0", f"plant={deg_fixture}"], cwd=ROOT,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)), capture_output=True, text=True)
    return json.loads(proc.stdout.strip().splitlines()[-1]) if proc.returncode == 0 else None


def alternate(contenders: dict, repeats: int) -> dict:
    results = {name: [] for name in contenders}
    reasons = {}
    for _ in range(repeats):
        for name, fn in contenders.items():
            if name not in reasons:
                try:
                    results[name].append(fn())
                except Unavailable as exc:
                    reasons[name] = str(exc)
    out = {}
    for name, runs in results.items():
        if runs:
            out[name] = (statistics.median(r["loop_time"] for r in runs), runs[0]["steps"], runs[0].get("iterations"),
                         None, min(r["loop_time"] for r in runs))
        else:
            out[name] = (None, None, None, reasons.get(name), None)
    return out


def table(title: str, med: dict, ref_name: str) -> list:
    ref = med[ref_name][0]
    ref_min = med[ref_name][4]
    lines = [f"### {title}", "", f"| run | stepping [s] | us/step | / {ref_name} | min us/step | min / min | "
             "loop iterations mean / max |", "|---|---|---|---|---|---|---|"]
    for name, (wall, steps, iterations, why, fastest) in med.items():
        if wall is None:
            lines.append(f"| {name} | - | - | - | - | - | not run: {why} |")
            continue
        it = f"{iterations['mean']:.2f} / {iterations['max']}" if iterations else "-"
        ratio = f"{wall / ref:.3f}" if ref else "-"
        lines.append(f"| {name} | {wall:.2f} | {wall / steps * 1e6:.0f} | {ratio} | {fastest / steps * 1e6:.0f} | "
                     f"{fastest / ref_min:.3f} | {it} |")
    return lines + [""]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--baseline", help="git revision of today's master (default: merge base of HEAD and main)")
    args = parser.parse_args(argv)
    rev = args.baseline or subprocess.run(["git", "-C", str(ROOT), "merge-base", "HEAD", "main"], check=True,
                                          capture_output=True, text=True).stdout.strip()
    fig5, fig8 = ROOT / "scenarios" / "maccepa_fig5.toml", ROOT / "scenarios" / "spea_fig8_fast.toml"
    s = args.seconds
    lines = ["## Third-party FMUs: loop iterations, unit conversion, rates", "", machine() + f"; baseline {rev[:10]}.", ""]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        base = baseline_tree(rev, tmp)
        bare = without_dependencies(ROOT / "build" / "fmus" / "plant_maccepa.fmu", tmp / "plant_maccepa.fmu")
        plain, deg = fixture("none", tmp / "fixtures"), fixture("deg", tmp / "fixtures")
        med = alternate({
            "today's master, our FMUs": lambda: run(base, base / "scenarios" / fig5.name, s),
            "in-process loop of our blocks (no FMI; the machine's state)": lambda: run(ROOT, fig5, s,
                                                                                      script=_IN_PROCESS),
            "this master, our FMUs": lambda: run(ROOT, fig5, s),
            "this master, our plant without dependencies (loop iterated)": lambda: run(ROOT, fig5, s, [f"plant={bare}"]),
            "this master, fixture plant, no units": lambda: run(ROOT, fig5, s, [f"plant={plain}"]),
            "this master, fixture plant in deg/rpm/mm (8 conversions)": lambda: run(ROOT, fig5, s, [f"plant={deg}"]),
        }, args.repeats)
        lines += table(f"Fig. 5 MACCEPA, {s:g} s at 1 ms, Gauss-Seidel", med, "today's master, our FMUs")
        plain_t, deg_t = med["this master, fixture plant, no units"][0], med[
            "this master, fixture plant in deg/rpm/mm (8 conversions)"][0]
        if plain_t and deg_t:
            steps = med["this master, fixture plant, no units"][1]
            plain_m, deg_m = med["this master, fixture plant, no units"][4], med[
                "this master, fixture plant in deg/rpm/mm (8 conversions)"][4]
            lines += [f"Unit conversion, whole runs: {(deg_t - plain_t) / steps * 1e6:+.1f} us/step of medians "
                      f"({deg_t / plain_t:.3f} x the same fixture without units), {(deg_m - plain_m) / steps * 1e6:+.1f} "
                      f"us/step of minima ({deg_m / plain_m:.3f} x).", ""]
        gather = gather_cost(fig5, deg)
        if gather:
            ref_m = med["today's master, our FMUs"][4] / med["today's master, our FMUs"][1]
            extra = gather["converted"] - gather["plain"]
            lines += [f"Unit conversion, the master's input gathers alone (every input batch of a step, best of 7 x "
                      f"20,000): {gather['converted'] * 1e6:.2f} us converted against {gather['plain'] * 1e6:.2f} us "
                      f"plain, {extra * 1e6:+.2f} us/step = {extra / ref_m:.2%} of today's fastest step.", ""]
        med = alternate({
            "this master, EKFs at 1 ms": lambda: run(ROOT, fig8, s),
            "this master, EKFs every 10 steps, inputs averaged": lambda: run(ROOT, rated(fig8, tmp), s),
        }, args.repeats)
        lines += table(f"Fig. 8 +SPEA (fast EKF tuning), {s:g} s at 1 ms", med, "this master, EKFs at 1 ms")
        a, b = med["this master, EKFs at 1 ms"], med["this master, EKFs every 10 steps, inputs averaged"]
        if a[0] and b[0]:
            lines += [f"Saved by the 10 ms EKFs: {(a[0] - b[0]) / a[1] * 1e6:.1f} us per 1 ms step "
                      f"({1 - b[0] / a[0]:.1%} of the step; minima: {(a[4] - b[4]) / a[1] * 1e6:.1f} us, "
                      f"{1 - b[4] / a[4]:.1%}).", ""]
    lines += [f"Load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}.", ""]
    text = "\n".join(lines)
    print(text)
    (ROOT / "benchmarks" / "latest_third_party.txt").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
