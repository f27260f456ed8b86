"""Campaign speed-up: the same random sweep of short scenarios on a LocalCluster of 1 and of 2 workers.

    python3 benchmarks/bench_sweep.py [--runs 50] [--stop-time 2] [--repeats 1]

Each run is the Fig. 5 system (MACCEPA, noise on) for ``--stop-time`` s with a random pretension
fault (10-50 % at 0.5-1.5 s) and a random k_int,d; 1 and 2 workers alternate, the wall time is
measured from the first submitted task to the last result (cluster start-up excluded, reported
apart). Prints the table and writes it to ``benchmarks/latest_sweep.txt``.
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

CAMPAIGN = """
description = "benchmark: random pretension faults on short Fig. 5 runs"
scenario = "{scenario}"
sampling = "random"
runs = {runs}
seed = 11
[fixed]
"observer.arm_time" = 0.3
[parameters]
"fault.size" = {{ min = 0.1, max = 0.5 }}
"fault.time" = {{ min = 0.5, max = 1.5 }}
"controller.k_int_d" = {{ min = 40.0, max = 60.0 }}
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--stop-time", type=float, default=2.0)
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args()

    import build_fmus
    from orchestrator.campaigns.sweep import run_sweep

    build_fmus.build(build_fmus.DEFAULT_OUT, quiet=True)
    walls = {1: [], 2: []}
    failed = 0
    with tempfile.TemporaryDirectory(prefix="sftc_bench_sweep_") as tmp:
        camp = Path(tmp) / "bench.toml"
        camp.write_text(CAMPAIGN.format(scenario=(ROOT / "scenarios" / "maccepa_fig5.toml").as_posix(), runs=args.runs))
        for rep in range(args.repeats):
            for workers in (1, 2):
                t0 = time.perf_counter()
                res = run_sweep(camp, Path(tmp) / f"out_{workers}_{rep}", workers=workers, stop_time=args.stop_time,
                                progress=False, plot=False)
                total = time.perf_counter() - t0
                failed += sum(r["status"] != "completed" for r in res["rows"])
                walls[workers].append((res["wall_time"], total))
                print(f"repeat {rep + 1}, {workers} worker(s): {res['wall_time']:.1f} s (with cluster start {total:.1f} s)",
                      flush=True)
    w1 = statistics.median(w for w, _ in walls[1])
    w2 = statistics.median(w for w, _ in walls[2])
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()} "
        f"{platform.release()}; load average at the end {load:.2f}",
        f"sweep: {args.runs} runs of the Fig. 5 system, {args.stop_time:g} s simulated each at 1 ms, random faults; "
        f"{args.repeats} repeat(s), median; {failed} failed run(s)",
        "workers   wall [s]   s/run   runs/min",
        f"1        {w1:9.1f}   {w1 / args.runs:5.2f}   {60 * args.runs / w1:8.1f}",
        f"2        {w2:9.1f}   {w2 / args.runs:5.2f}   {60 * args.runs / w2:8.1f}",
        f"speed-up 2 / 1 workers: {w1 / w2:.2f}",
    ]
    text = "\n".join(lines)
    print(text)
    (ROOT / "benchmarks" / "latest_sweep.txt").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
