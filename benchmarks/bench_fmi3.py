"""Benchmark: the systems of FMI 3.0 FMUs beside those of FMI 2.0 FMUs, in our master and in Ecos.

    python3 benchmarks/bench_fmi3.py [--seconds 10] [--repeats 3]

For Fig. 5 (MACCEPA) and Fig. 8 (+SPEA), side by side in one run (the contenders
alternate, medians of ``--repeats``), stepping time only, 1 ms steps:

* the in-process loop of the same blocks (Python, no FMI): the machine's state
  in this run, as in benchmarks/run.py;
* our master, Gauss-Seidel and Jacobi, results.arrows, every component its
  native FMU built for FMI 2.0 (``--native``), built for FMI 3.0
  (``build_fmus.py --fmi 3``), and mixed (plant and scenario FMI 2.0, controller
  and observers FMI 3.0);
* Ecos (ecospy) on the exported ``.ssp`` of the FMI 3.0 system, of the FMI
  2.0 one and of the mixed one (``sim.step(n)``, no recording; the FMUs of a step in parallel
  threads), and libcosim on the FMI 2.0 one (it runs FMI 2.0 only).

Prints the table with the ratios FMI 3.0 / FMI 2.0 per step of each engine, the machine
and its load, and writes it to ``benchmarks/latest_fmi3.txt``. When the Python FMUs
are built for FMI 3.0 too, ``--python`` adds their rows (the default system).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.others import Unavailable, ecos_wall, libcosim_wall  # noqa: E402
from benchmarks.run import _inprocess_wall, alternate, machine  # noqa: E402

SYSTEMS = (("Fig. 5 MACCEPA", "maccepa_fig5.toml", ("controller", "observer")),
           ("Fig. 8 +SPEA", "spea_fig8.toml", ("controller", "observer_1", "observer_2")))
H = 1e-3


def _scenario(scenario: Path, seconds: float, algorithm: str, fmus):
    from orchestrator.system.scenario import load_scenario, set_recording

    sc = load_scenario(scenario, stop_time=seconds, algorithm=algorithm, fmus=fmus)
    set_recording(sc, 1, "arrow", "benchmark")
    return sc


def master_run(scenario: Path, seconds: float, algorithm: str, fmus) -> float:
    """Our master's stepping time [s] (``loop_time`` of the summary)."""
    from orchestrator.engine.master import Master

    with tempfile.TemporaryDirectory() as tmp:
        return Master(_scenario(scenario, seconds, algorithm, fmus)).run(tmp, progress=False).summary["loop_time"]


def export(scenario: Path, seconds: float, fmus, out: Path) -> Path:
    from orchestrator.engine.master import Master
    from orchestrator.interop.ssp_export import export_ssp

    return export_ssp(Master(_scenario(scenario, seconds, "jacobi", fmus)), out)


def system_table(title: str, scenario: Path, mixed: tuple, seconds: float, repeats: int, work: Path,
                 python: bool) -> list:
    from orchestrator.system.fmi_version import fmi3_overrides
    from orchestrator.system.native import native_overrides

    steps = int(round(seconds / H))
    native2 = native_overrides(scenario)
    # mixed: the components in ``mixed`` as native FMI 3.0 FMUs, the others as native FMI 2.0 ones
    kinds = {"native FMI 2.0": native2, "native FMI 3.0": fmi3_overrides(scenario),
             "mixed 2.0/3.0": [s for s in native2 if s.split("=", 1)[0] not in mixed]
             + fmi3_overrides(scenario, only=mixed)}
    if python:
        kinds["Python FMI 2.0"] = []
        kinds["Python FMI 3.0"] = fmi3_overrides(scenario, native=False)
    ssp2 = export(scenario, seconds, kinds["native FMI 2.0"], work / f"{scenario.stem}_fmi2.ssp")
    ssp3 = export(scenario, seconds, kinds["native FMI 3.0"], work / f"{scenario.stem}_fmi3.ssp")
    ssp_mixed = export(scenario, seconds, kinds["mixed 2.0/3.0"], work / f"{scenario.stem}_mixed.ssp")
    contenders = {"in-process loop (same blocks, Python, no FMI)": lambda: _inprocess_wall(scenario, seconds)}
    for algorithm in ("gauss-seidel", "jacobi"):
        for kind, fmus in kinds.items():
            contenders[f"our master ({algorithm}), {kind}"] = (
                lambda a=algorithm, f=fmus: master_run(scenario, seconds, a, f))
    contenders["Ecos (Jacobi), native FMI 2.0, .ssp"] = lambda: ecos_wall(ssp2, steps, H)
    contenders["Ecos (Jacobi), native FMI 3.0, .ssp"] = lambda: ecos_wall(ssp3, steps, H)
    contenders["Ecos (Jacobi), mixed 2.0/3.0, .ssp"] = lambda: ecos_wall(ssp_mixed, steps, H)
    contenders["libcosim (Jacobi), native FMI 2.0, .ssp"] = lambda: libcosim_wall(ssp2, steps, H)
    for fmus in kinds.values():  # warm-up, not timed: the first run in a process pays one-off imports and caches
        master_run(scenario, 0.1, "jacobi", fmus)
    med = alternate(contenders, repeats)
    ref = med["in-process loop (same blocks, Python, no FMI)"][0]
    lines = [f"### {title}, {seconds:g} s at 1 ms, stepping only (medians of {repeats})", "",
             "| loop | wall [s] | us/step | / in-process loop |", "|---|---|---|---|"]
    for name, (wall, why) in med.items():
        if wall is None:
            lines.append(f"| {name} | - | - | {why} |")
        else:
            lines.append(f"| {name} | {wall:.3f} | {wall / steps * 1e6:.1f} | {wall / ref:.3f} |")
    lines += ["", "FMI 3.0 / FMI 2.0 per step (same engine, same C code):", ""]
    pairs = [(f"our master ({a}), native", f"our master ({a}), native FMI 3.0", f"our master ({a}), native FMI 2.0")
             for a in ("gauss-seidel", "jacobi")]
    pairs += [(f"our master ({a}), mixed", f"our master ({a}), mixed 2.0/3.0", f"our master ({a}), native FMI 2.0")
              for a in ("gauss-seidel", "jacobi")]
    if python:
        pairs += [(f"our master ({a}), Python", f"our master ({a}), Python FMI 3.0", f"our master ({a}), Python FMI 2.0")
                  for a in ("gauss-seidel", "jacobi")]
    pairs.append(("Ecos, native", "Ecos (Jacobi), native FMI 3.0, .ssp", "Ecos (Jacobi), native FMI 2.0, .ssp"))
    pairs.append(("Ecos, mixed", "Ecos (Jacobi), mixed 2.0/3.0, .ssp", "Ecos (Jacobi), native FMI 2.0, .ssp"))
    for label, three, two in pairs:
        if med[three][0] is None or med[two][0] is None:
            lines.append(f"* {label}: - ({med[three][1] or med[two][1]})")
        else:
            lines.append(f"* {label}: {med[three][0] / med[two][0]:.3f}")
    lines.append("")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated time per run [s]")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--python", action="store_true", help="also the Python FMUs, FMI 2.0 and 3.0 (build/fmus3)")
    args = ap.parse_args(argv)

    import build_fmus

    build_fmus.build(build_fmus.DEFAULT_OUT, quiet=True)
    build_fmus.build(build_fmus.DEFAULT_OUT_FMI3, quiet=True, fmi=3)
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    lines = [f"# bench_fmi3: {started}", f"Machine: {machine()}", ""]
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for title, scen, mixed in SYSTEMS:
            lines += system_table(title, ROOT / "scenarios" / scen, mixed, args.seconds, args.repeats, Path(tmp),
                                  args.python)
    lines.append(f"({time.perf_counter() - t0:.0f} s in all; load average at the end "
                 f"{' '.join(f'{x:.2f}' for x in os.getloadavg())})")
    text = "\n".join(lines)
    print(text)
    (ROOT / "benchmarks" / "latest_fmi3.txt").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
