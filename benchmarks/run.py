"""Benchmark suite: our master against the in-process loop, libcosim and fmpy.ssp, side by side.

    python3 -m benchmarks                       # 10 s per system, 3 alternating repeats
    python3 -m benchmarks --target-seconds 0    # without the 120 s target runs
    python3 benchmarks/run.py --no-others       # skip libcosim / fmpy.ssp

Prints a Markdown table and writes it to ``benchmarks/latest.md``. Every
comparison runs in the same process invocation with the contenders alternating
(A, B, C, A, B, C, ...) so that machine noise hits all alike; the median of the
repeats is reported and the ratios are of medians. Rows:

0. The full-length targets: 120 s of Fig. 5 and Fig. 8, wall time including
   instantiation, CSV and Arrow results, with the Python plant and (when it
   was built) the compiled plant FMU.
1. Fig. 5 MACCEPA and Fig. 8 +SPEA at 1 ms (Gauss-Seidel): the in-process
   loop of the same blocks (the floor for Python code), our master writing
   CSV, writing Arrow, and writing Arrow with the compiled plant FMU: wall time, real-time factor, us per macro step;
   then one profiled run with the split per FMU (doStep, get/set) and the master.
2. The same systems in Jacobi against libcosim and fmpy.ssp on the exported
   ``.ssp`` (needs ``orchestrator export-ssp``; skipped with that reason until
   it exists, see :func:`benchmarks.others.export_ssp`).
3. Trivial FMUs with the same port counts (:mod:`benchmarks.trivial`), Jacobi:
   our master against libcosim and fmpy.ssp, i.e. master overhead per step.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.others import Unavailable, export_ssp, fmpy_ssp_wall, libcosim_wall  # noqa: E402

SYSTEMS = (("Fig. 5 MACCEPA", "maccepa", "maccepa_fig5.toml"), ("Fig. 8 +SPEA", "spea", "spea_fig8.toml"))
#: the compiled plant FMU of each system that build_fmus.py makes when a C compiler is present
NATIVE_PLANTS = {"maccepa": "plant_maccepa_c.fmu", "spea": "plant_spea_c.fmu"}
TARGET_RTF = 0.10  # issue 7: 120 s of either experiment in under 12 s of wall time


def native_plant(system: str):
    """``["plant=<path>"]`` for the system's compiled plant FMU if it was built, else None."""
    path = ROOT / "build" / "fmus" / NATIVE_PLANTS[system]
    return [f"plant={path}"] if path.is_file() else None


def machine() -> str:
    cpu = platform.processor() or "cpu"
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    load = " ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    return (f"{cpu}, {os.cpu_count()} logical CPUs, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}; load average at start {load}")


def _master_run(scenario: Path, seconds: float, algorithm=None, record_format="csv", record_every=None,
                profile=False, fmus=()) -> dict:
    from orchestrator.engine.master import Master
    from orchestrator.system.scenario import load_scenario, set_recording

    sc = load_scenario(scenario, stop_time=seconds, algorithm=algorithm, fmus=fmus or ())
    set_recording(sc, record_every or 1, record_format, "benchmark")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        summary = Master(sc).run(tmp, progress=False, profile=profile).summary
        summary["total_wall"] = time.perf_counter() - t0
    return summary


def _inprocess_wall(scenario: Path, seconds: float) -> float:
    from orchestrator.engine.inprocess import run_in_process
    from orchestrator.engine.master import Master
    from orchestrator.system.scenario import load_scenario

    master = Master(load_scenario(scenario, stop_time=seconds))
    t0 = time.perf_counter()
    run_in_process(master)
    return time.perf_counter() - t0


def alternate(contenders: dict, repeats: int) -> dict:
    """Call each ``name -> fn()`` (returning seconds) ``repeats`` times, interleaved; medians (None if unavailable)."""
    walls = {name: [] for name in contenders}
    reasons = {}
    for _ in range(repeats):
        for name, fn in contenders.items():
            if name in reasons:
                continue
            try:
                walls[name].append(fn())
            except Unavailable as exc:
                reasons[name] = str(exc)
    return {name: (statistics.median(w) if w else None, reasons.get(name)) for name, w in walls.items()}


def _row(name, wall, seconds, steps, ref=None, reason=None) -> str:
    if wall is None:
        return f"| {name} | - | - | - | {reason} |"
    ratio = f"{wall / ref:.2f}" if ref else ""
    return f"| {name} | {wall:.2f} | {wall / seconds:.3f} | {wall / steps * 1e6:.0f} | {ratio} |"


def _timed(fn, key):
    """``fn()`` returns a run summary; return its ``key`` [s] and keep the summary's total wall in ``totals``."""
    def run():
        summary = fn()
        run.totals.append(summary["total_wall"])
        return summary[key]
    run.totals = []
    return run


def real_systems(seconds: float, repeats: int, others: bool) -> list:
    from orchestrator.engine.profiling import format_profile

    lines = []
    steps = int(round(seconds / 1e-3))
    for title, system, scen in SYSTEMS:
        scenario = ROOT / "scenarios" / scen
        csv = _timed(lambda: _master_run(scenario, seconds), "loop_time")
        arrow = _timed(lambda: _master_run(scenario, seconds, record_format="arrow"), "loop_time")
        contenders = {
            "in-process loop (same blocks, no FMI)": lambda: _inprocess_wall(scenario, seconds),
            "our master, results.csv": csv,
            "our master, results.arrows": arrow,
        }
        native = native_plant(system)
        if native:
            contenders["our master, results.arrows, compiled plant FMU"] = _timed(
                lambda: _master_run(scenario, seconds, record_format="arrow", fmus=native), "loop_time")
        med = alternate(contenders, repeats)
        ref = med["in-process loop (same blocks, no FMI)"][0]
        lines += [f"### {title}, {seconds:g} s simulated at 1 ms, Gauss-Seidel", "",
                  "Stepping loop only; the master's wall time with instantiation (FMU extraction, "
                  "interpreter start-up in each FMU) is "
                  f"{statistics.median(csv.totals):.2f} s (CSV) and {statistics.median(arrow.totals):.2f} s (Arrow), "
                  f"RTF {statistics.median(csv.totals) / seconds:.3f} and {statistics.median(arrow.totals) / seconds:.3f}.", "",
                  "| loop | stepping [s] | RTF | us/step | / in-process |", "|---|---|---|---|---|"]
        lines += [_row(name, w, seconds, steps, ref, why) for name, (w, why) in med.items()]
        if native:
            lines += ["", "The compiled-plant row's ratio is against the same in-process loop, which runs the "
                      "Python plant: it shows what the compiled plant buys, not what FMI costs."]
        prof = _master_run(scenario, seconds, record_format="csv", profile=True)["profile"]
        lines += ["", "Split per macro step (one profiled run, results.csv; the timers add ~0.2 us per call):", "",
                  "```", format_profile(prof), "```", ""]
        if others:
            lines += jacobi_against_others(title, scenario, seconds, repeats)
    return lines


def target_runs(seconds: float) -> list:
    """The issue's targets: each experiment over ``seconds`` (120 s), wall time including instantiation."""
    lines = [f"### Full-length runs: {seconds:g} s simulated, wall time including instantiation", "",
             f"Target: RTF <= {TARGET_RTF:.2f} ({TARGET_RTF * seconds:.0f} s wall). One run each, in a row.", "",
             "| experiment | results | plant | wall [s] | RTF | target |", "|---|---|---|---|---|---|"]
    for title, system, scen in SYSTEMS:
        scenario = ROOT / "scenarios" / scen
        variants = [("results.csv", "Python", "csv", ()), ("results.arrows", "Python", "arrow", ())]
        native = native_plant(system)
        if native:
            variants += [("results.csv", "compiled", "csv", native), ("results.arrows", "compiled", "arrow", native)]
        for results, plant, fmt, fmus in variants:
            wall = _master_run(scenario, seconds, record_format=fmt, fmus=fmus)["total_wall"]
            rtf = wall / seconds
            lines.append(f"| {title} | {results} | {plant} | {wall:.2f} | {rtf:.3f} | "
                         f"{'met' if rtf <= TARGET_RTF else 'not met'} |")
    return lines + [""]


def jacobi_against_others(title: str, scenario: Path, seconds: float, repeats: int) -> list:
    steps = int(round(seconds / 1e-3))
    with tempfile.TemporaryDirectory() as tmp:
        try:
            ssp = export_ssp(scenario, Path(tmp) / f"{scenario.stem}.ssp")
        except Unavailable as exc:
            return [f"{title} against libcosim and fmpy.ssp (Jacobi, same .ssp): skipped, {exc}.", ""]
        med = alternate({
            "our master (Jacobi)": lambda: _master_run(scenario, seconds, "jacobi", "arrow")["loop_time"],
            "libcosim": lambda: libcosim_wall(ssp, steps, 1e-3),
            "fmpy.ssp": lambda: fmpy_ssp_wall(ssp, steps, 1e-3),
        }, repeats)
    ours = med["our master (Jacobi)"][0]
    lines = [f"{title}, Jacobi, same `.ssp`, stepping only:", "",
             "| master | wall [s] | RTF | us/step | / ours |", "|---|---|---|---|---|"]
    return lines + [_row(n, w, seconds, steps, ours, why) for n, (w, why) in med.items()] + [""]


def trivial_systems(seconds: float, repeats: int, others: bool) -> list:
    from benchmarks.trivial import build_trivial_system

    steps = int(round(seconds / 1e-3))
    lines = [f"### Master overhead: trivial FMUs with the same port counts, {seconds:g} s at 1 ms, Jacobi", "",
             "Stepping only (instantiation excluded), our master profiled. 'Inside the FMUs' is the time "
             "in the FMUs' doStep/get/set calls as our profiled runs measure it; our own overhead is the "
             "profile's master time (timers included); another master's is its us/step minus the time "
             "inside the FMUs (the same FMUs and calls in every master).", ""]
    with tempfile.TemporaryDirectory() as tmp:
        for title, system, _ in SYSTEMS:
            triv = build_trivial_system(system, ROOT / "build" / "fmus", Path(tmp) / f"trivial_{system}")
            counts = ", ".join(f"{c} {i}/{o}" for c, (i, o) in triv["ports"].items())
            profiled = {"fmu": [], "own": []}

            def ours():
                prof = _master_run(triv["scenario"], seconds, "jacobi", "arrow", record_every=steps,
                                   profile=True)["profile"]
                profiled["fmu"].append(sum(v["do_step_us"] + v["get_set_us"] for v in prof["components"].values()))
                profiled["own"].append(prof["master_us"])
                return prof["wall_us_per_step"] * steps * 1e-6

            contenders = {"our master": ours}
            if others:
                contenders["libcosim"] = lambda: libcosim_wall(triv["dir"], steps, 1e-3)
                contenders["fmpy.ssp"] = lambda: fmpy_ssp_wall(triv["ssp"], steps, 1e-3)
            med = alternate(contenders, repeats)
            fmu_us = statistics.median(profiled["fmu"])
            own_ours = statistics.median(profiled["own"])
            ours_wall = med["our master"][0]
            lines += [f"{title} twin (inputs/outputs: {counts}); inside the FMUs {fmu_us:.0f} us/step:", "",
                      "| master | us/step | / ours | own overhead [us/step] | own / ours |", "|---|---|---|---|---|"]
            for name, (w, why) in med.items():
                if w is None:
                    lines.append(f"| {name} | - | - | - | {why} |")
                    continue
                us = w / steps * 1e6
                own = own_ours if name == "our master" else us - fmu_us
                lines.append(f"| {name} | {us:.0f} | {w / ours_wall:.2f} | {own:.0f} | {own / own_ours:.1f} |")
            lines.append("")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated time per run of the real systems [s]")
    ap.add_argument("--trivial-seconds", type=float, default=2.0, help="simulated time per trivial-system run [s]")
    ap.add_argument("--repeats", type=int, default=3, help="alternating repeats per comparison (median)")
    ap.add_argument("--no-others", action="store_true", help="skip libcosim and fmpy.ssp")
    ap.add_argument("--target-seconds", type=float, default=120.0,
                    help="simulated time of the full-length target runs [s]; 0 skips them")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "latest.md")
    args = ap.parse_args(argv)

    import build_fmus

    build_fmus.build(build_fmus.DEFAULT_OUT, quiet=True)
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    lines = ["## Latest benchmark", "", f"{started}; {machine()}.", "",
             "RTF = wall time / simulated time. Absolute times depend on the machine and its load; "
             "the ratios are measured side by side.", ""]
    if args.target_seconds > 0:
        lines += target_runs(args.target_seconds)
    lines += real_systems(args.seconds, args.repeats, not args.no_others)
    lines += trivial_systems(args.trivial_seconds, args.repeats, not args.no_others)
    load = " ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    lines.append(f"Load average at the end: {load}.")
    text = "\n".join(lines) + "\n"
    print(text)
    args.out.write_text(text, encoding="utf-8")
    print(f"written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
