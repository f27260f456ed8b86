"""Benchmark: the master's compiled stepping core (orchestrator/engine/core.py) in ratios, measured in one run.

    python3 benchmarks/bench_core.py [--seconds 10] [--repeats 3] [--sweep] [--out FILE]

For Fig. 5 (MACCEPA) and Fig. 8 (+SPEA), the contenders alternating (medians of
``--repeats``), stepping time per macro step (the summary's ``loop_time``; the
others' stepping call), results.arrows for our master:

* native FMUs (``--native``): the core (Gauss-Seidel and Jacobi), the Python
  loop (``--engine python``), benchmarks/native_loop.c (the same calls from C,
  no Python, no recording: the floor; its end state is checked against the
  core's last row bit for bit), Ecos and libcosim (Jacobi, the exported
  ``.ssp``). Ratios: core / C loop, core (Jacobi) / Ecos, / libcosim, core /
  Python loop;
* Python FMUs: the core, the Python loop, the in-process loop of the same
  blocks without FMI (:mod:`orchestrator.engine.inprocess`). Ratios: core /
  in-process, core / Python loop, and the master's share of a core step: the
  profile's "master" line of a core run with ``--profile`` (what is not inside
  a component's set inputs, doStep or get outputs, timed by the core) over the
  step;
* start-up to the first step (the summary's ``wall_time - loop_time``: extraction,
  instantiation, initialisation and, for the core, its plan) for both loops.

``--sweep``: campaigns/fault_size.toml with ``--native``, 2 workers, runs per
minute with the core and with the Python loop (``SFTC_ENGINE``).

Prints the tables with the machine and its load; writes them to ``--out`` (``benchmarks/latest_core.txt``).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.bench_native_loop import build_loop, c_loop, loop_script, native_scenario  # noqa: E402
from benchmarks.others import Unavailable, ecos_wall, libcosim_wall  # noqa: E402
from benchmarks.run import _inprocess_wall, alternate, machine  # noqa: E402

SYSTEMS = (("Fig. 5 MACCEPA", "maccepa_fig5.toml"), ("Fig. 8 +SPEA", "spea_fig8.toml"))
H = 1e-3


def master_summary(scenario: Path, seconds: float, engine: str, native: bool, algorithm=None, profile=False,
                   record: str | None = None, out=None) -> dict:
    from orchestrator.engine.master import Master

    sc = native_scenario(scenario, seconds, algorithm, native)
    if record:
        sc.record = record
    with tempfile.TemporaryDirectory() as tmp:
        master = Master(sc)
        master.messages.show = None
        return master.run(out or tmp, progress=False, engine=engine, profile=profile).summary


def _check_same_loop(scenario, seconds, exe, script, slots, work) -> int:
    """The C loop's values at t_stop equal the last row of the core's run, bit for bit (the same loop)."""
    from orchestrator.engine.results_io import read_results, results_in

    out = work / "core_run"
    summary = master_summary(scenario, seconds, "auto", True, record="all", out=out)
    if summary["engine"] != "core":
        raise RuntimeError(f"the core did not run: {summary.get('engine_hand_back')}")
    columns, data = read_results(results_in(out))
    last = dict(zip(columns, data[-1]))
    _, _, values = c_loop(exe, script)
    differ = [n for n, v in zip(slots, values) if n in last and last[n] != v]
    if differ:
        raise RuntimeError(f"the C loop is not the core's loop: {differ[:5]}")
    return len(slots)


def _us(wall, steps):
    return wall / steps * 1e6 if wall is not None else None


def _ratio(a, b):
    return f"{a / b:.2f}" if a is not None and b else "-"


def native_table(title, scenario, seconds, repeats, work) -> list:
    from orchestrator.engine.master import Master

    steps = int(round(seconds / H))
    master = Master(native_scenario(scenario, seconds))
    text, slots = loop_script(master, work / scenario.stem, seconds)
    script = work / f"{scenario.stem}.loop"
    script.write_text(text)
    exe = build_loop(work)
    n_checked = _check_same_loop(scenario, seconds, exe, script, slots, work / f"{scenario.stem}_check")
    ssp = work / f"{scenario.stem}_native.ssp"
    proc = subprocess.run([sys.executable, "-m", "orchestrator", "export-ssp", str(scenario), "--native", "--out",
                           str(ssp)], cwd=ROOT, capture_output=True, text=True)

    def other(fn):
        def run():
            if proc.returncode != 0:
                raise Unavailable(f"export-ssp --native failed: {proc.stderr.strip()[-200:]}")
            return fn(ssp, steps, H)
        return run
    starts = {"core": [], "python": []}

    def ours(engine, algorithm=None):
        def run():
            s = master_summary(scenario, seconds, engine, True, algorithm)
            if engine == "auto" and s["engine"] != "core":
                raise Unavailable(f"the core handed back: {s.get('engine_hand_back')}")
            starts["core" if engine == "auto" else "python"].append(s["wall_time"] - s["loop_time"])
            return s["loop_time"]
        return run
    med = alternate({
        "core, Gauss-Seidel": ours("auto"),
        "Python loop, Gauss-Seidel": ours("python"),
        "C loop (native_loop.c), Gauss-Seidel": lambda: c_loop(exe, script)[0],
        "core, Jacobi": ours("auto", "jacobi"),
        "Python loop, Jacobi": ours("python", "jacobi"),
        "Ecos (Jacobi)": other(ecos_wall),
        "libcosim (Jacobi)": other(libcosim_wall),
    }, repeats)
    us = {name: _us(wall, steps) for name, (wall, _) in med.items()}
    lines = [f"### {title}, native FMUs, {seconds:g} s at 1 ms (medians of {repeats})", "",
             "| loop | us/step |", "|---|---|"]
    lines += [f"| {name} | {us[name]:.2f} |" if us[name] is not None else f"| {name} | - ({why}) |"
              for name, (_, why) in med.items()]
    core, core_j = us["core, Gauss-Seidel"], us["core, Jacobi"]
    lines += ["", f"- core / C loop (Gauss-Seidel): **{_ratio(core, us['C loop (native_loop.c), Gauss-Seidel'])}** "
              "(target <= 1.3)",
              f"- core / Ecos (Jacobi): **{_ratio(core_j, us['Ecos (Jacobi)'])}** (target <= 0.8)",
              f"- core / libcosim (Jacobi): {_ratio(core_j, us['libcosim (Jacobi)'])}",
              f"- core / Python loop: {_ratio(core, us['Python loop, Gauss-Seidel'])} (Gauss-Seidel), "
              f"{_ratio(core_j, us['Python loop, Jacobi'])} (Jacobi)",
              f"- start-up to the first step [ms], median: core {_median(starts['core']) * 1e3:.1f}, Python loop "
              f"{_median(starts['python']) * 1e3:.1f}",
              f"- the C loop's {n_checked} values at t_stop equal the core's last row bit for bit", ""]
    return lines


def _median(xs):
    import statistics

    return statistics.median(xs) if xs else float("nan")


def python_table(title, scenario, seconds, repeats) -> list:
    steps = int(round(seconds / H))
    shares = []

    def ours(engine, profile=False):
        def run():
            s = master_summary(scenario, seconds, engine, False, profile=profile)
            if profile:
                shares.append((s["profile"]["master_us"], s["profile"]["wall_us_per_step"]))
            return s["loop_time"]
        return run
    med = alternate({"core": ours("auto"), "Python loop": ours("python"),
                     "in-process loop (no FMI)": lambda: _inprocess_wall(scenario, seconds),
                     "core --profile": ours("auto", profile=True)}, repeats)
    us = {name: _us(wall, steps) for name, (wall, _) in med.items()}
    core = us["core"]
    master_us, wall_us = (_median([m for m, _ in shares]), _median([w for _, w in shares]))
    lines = [f"### {title}, Python FMUs, {seconds:g} s at 1 ms (medians of {repeats})", "",
             "| loop | us/step |", "|---|---|"]
    lines += [f"| {name} | {us[name]:.1f} |" for name in med]
    lines += ["", f"- core / in-process loop: **{_ratio(core, us['in-process loop (no FMI)'])}** (target <= 1.25)",
              f"- core / Python loop: {_ratio(core, us['Python loop'])}",
              f"- the profile's master line under the core (everything but the components' set inputs, doStep, "
              f"get outputs, timed in C): {master_us:.1f} of {wall_us:.1f} us per step, **{master_us / wall_us * 100:.1f} %** "
              "(target <= 5 %)", ""]
    return lines


def sweep_lines(workers: int) -> list:
    from orchestrator.campaigns.sweep import run_sweep

    campaign = ROOT / "campaigns" / "fault_size.toml"
    rates = {}
    with tempfile.TemporaryDirectory(prefix="sftc_bench_core_sweep_") as tmp:
        for engine in ("auto", "python"):
            os.environ["SFTC_ENGINE"] = engine
            try:
                res = run_sweep(campaign, Path(tmp) / engine, workers=workers, progress=False, plot=False, native=True)
            finally:
                del os.environ["SFTC_ENGINE"]
            rates[engine] = 60.0 * len(res["rows"]) / res["wall_time"]
    return [f"### sweep {campaign.relative_to(ROOT)} --native, {workers} workers", "",
            f"- runs per minute: core {rates['auto']:.1f}, Python loop {rates['python']:.1f} (core / Python loop "
            f"{rates['auto'] / rates['python']:.2f})", ""]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated time per run [s]")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sweep", action="store_true", help="also the sweep throughput (2 workers)")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "latest_core.txt", help="the table's file")
    args = ap.parse_args(argv)
    lines = [f"Machine: {machine()}", ""]
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for title, scen in SYSTEMS:
            lines += native_table(title, ROOT / "scenarios" / scen, args.seconds, args.repeats, Path(tmp))
        for title, scen in SYSTEMS:
            lines += python_table(title, ROOT / "scenarios" / scen, min(args.seconds, 5.0), args.repeats)
    if args.sweep:
        lines += sweep_lines(2)
    lines.append(f"({time.perf_counter() - t0:.0f} s in all; load average at the end "
                 f"{' '.join(f'{x:.2f}' for x in os.getloadavg())})")
    text = "\n".join(lines)
    print(text)
    args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
