"""Benchmark: what recording costs per step, CSV against Arrow (and Parquet export), side by side.

    python benchmarks/bench_recording.py [--steps 20000] [--repeats 5]

1. The recorders alone: the rows of a real Fig. 5 run (28 columns: time and
   every output) written by ``CsvRecorder`` and ``ArrowRecorder`` (100-row
   batches, the 100 ms of 1 ms steps), interleaved, ``--repeats`` times each;
   and the conversion of the finished file to Parquet (``export``) per row.
2. The whole run: the Fig. 5 scenario for ``--steps`` steps through the
   master, CSV and Arrow interleaved, loop time per step (the stepping alone,
   from ``summary.json``).

Medians; the machine, its load average and the in-process loop's time per
step of the same scenario (the FMI-free floor) are printed with the numbers,
and written to benchmarks/latest_recording.txt.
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
sys.path.insert(0, str(ROOT))


def _rows(steps: int, tmp: Path):
    from orchestrator.engine.master import Master
    from orchestrator.engine.results_io import read_results
    from orchestrator.system.scenario import load_scenario

    master = Master(load_scenario(ROOT / "scenarios" / "maccepa_fig5.toml", stop_time=steps * 1e-3))
    result = master.run(tmp / "source", progress=False)
    columns, data = read_results(result.results)
    types = ["Real"] + [v.type for _, v in master.recorded]
    rows = [tuple(int(x) if t != "Real" else float(x) for x, t in zip(row, types)) for row in data]
    return columns, types, rows, master


def _time_recorder(make, rows) -> float:
    rec = make()
    row = rec.row
    t0 = time.perf_counter()
    for r in rows:
        row(r)
    rec.close()
    return (time.perf_counter() - t0) / len(rows) * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=20000, help="steps of the Fig. 5 run (1 ms each)")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    from orchestrator.engine.inprocess import run_in_process
    from orchestrator.engine.master import Master
    from orchestrator.engine.recorder import ArrowRecorder, CsvRecorder
    from orchestrator.engine.results_io import export_parquet
    from orchestrator.system.scenario import load_scenario, set_recording

    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        columns, types, rows, master = _rows(args.steps, tmp)
        units = ["s"] + ["" for _ in columns[1:]]
        per = {"csv": [], "arrow": [], "parquet": []}
        for i in range(args.repeats):
            per["csv"].append(_time_recorder(lambda: CsvRecorder(tmp / f"c{i}.csv", columns), rows))
            per["arrow"].append(_time_recorder(lambda: ArrowRecorder(tmp / f"a{i}.arrows", columns, types, units, 100),
                                               rows))
            t0 = time.perf_counter()
            export_parquet(tmp / f"a{i}.arrows", tmp / f"p{i}.parquet")
            per["parquet"].append((time.perf_counter() - t0) / len(rows) * 1e6)
        sizes = {k: (tmp / n).stat().st_size for k, n in (("csv", "c0.csv"), ("arrow", "a0.arrows"),
                                                            ("parquet", "p0.parquet"))}
        loop = {"csv": [], "arrow": []}
        for i in range(args.repeats):
            for fmt in ("csv", "arrow"):
                sc = load_scenario(ROOT / "scenarios" / "maccepa_fig5.toml", stop_time=args.steps * 1e-3)
                set_recording(sc, 1, fmt, "bench")
                s = Master(sc).run(tmp / f"run_{fmt}_{i}", progress=False).summary
                loop[fmt].append(s["loop_time"] / s["steps"] * 1e6)
        t0 = time.perf_counter()
        run_in_process(master)
        inproc = (time.perf_counter() - t0) / args.steps * 1e6
    med = {k: statistics.median(v) for k, v in per.items()}
    lmed = {k: statistics.median(v) for k, v in loop.items()}
    lines = [
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"load average {os.getloadavg()[0]:.1f}; in-process loop of the same scenario {inproc:.1f} us/step",
        f"Fig. 5, {len(columns)} columns, {len(rows)} rows, medians of {args.repeats} interleaved repeats",
        f"recorder alone [us/row]: CSV {med['csv']:.2f}, Arrow {med['arrow']:.2f} (ratio {med['arrow'] / med['csv']:.2f}); "
        f"Parquet export afterwards {med['parquet']:.2f} us/row",
        f"file size [bytes/row]: CSV {sizes['csv'] / len(rows):.0f}, Arrow {sizes['arrow'] / len(rows):.0f}, "
        f"Parquet {sizes['parquet'] / len(rows):.0f}",
        f"whole run, loop time [us/step]: CSV {lmed['csv']:.1f}, Arrow {lmed['arrow']:.1f} "
        f"(Arrow saves {lmed['csv'] - lmed['arrow']:.1f} us/step, {100 * (lmed['csv'] - lmed['arrow']) / lmed['csv']:.1f} %)",
        f"  per repeat CSV {', '.join(f'{x:.1f}' for x in loop['csv'])}; Arrow {', '.join(f'{x:.1f}' for x in loop['arrow'])}",
    ]
    text = "\n".join(lines)
    print(text)
    (ROOT / "benchmarks" / "latest_recording.txt").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
