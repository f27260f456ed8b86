"""Benchmark: our fmpy master against the in-process loop of the same blocks (what FMI costs us).

    python benchmarks/bench_master.py [--seconds 10] [--repeats 3]

Both run the Fig. 5 system for the same simulated time; repeats alternate
(in-process, master, in-process, master, ...) so that machine noise hits both
alike, and the ratio of the medians is reported. Results go to stdout and to
benchmarks/latest_master.txt.
"""
from __future__ import annotations

import argparse
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated time per run [s]")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()

    import build_fmus
    from orchestrator.inprocess import run_in_process
    from orchestrator.master import Master
    from orchestrator.scenario import load_scenario

    build_fmus.build(build_fmus.DEFAULT_OUT, quiet=True)
    scenario = ROOT / "scenarios" / "maccepa_fig5.toml"
    walls = {"in-process": [], "master": []}
    for _ in range(args.repeats):
        sc = load_scenario(scenario, stop_time=args.seconds)
        m = Master(sc)
        t0 = time.perf_counter()
        run_in_process(m)
        walls["in-process"].append(time.perf_counter() - t0)
        sc = load_scenario(scenario, stop_time=args.seconds)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            Master(sc).run(tmp, progress=False)
            walls["master"].append(time.perf_counter() - t0)
    steps = int(round(args.seconds / 1e-3))
    lines = [f"machine: {platform.machine()}, {platform.processor() or 'cpu'}, Python {platform.python_version()}, "
             f"{platform.system()} {platform.release()}",
             f"Fig. 5 system, {args.seconds:g} s simulated at 1 ms, {args.repeats} alternating repeats (median)",
             f"{'loop':<12} {'wall [s]':>9} {'RTF':>7} {'us/step':>9}"]
    med = {k: statistics.median(v) for k, v in walls.items()}
    for k, w in med.items():
        lines.append(f"{k:<12} {w:9.2f} {w / args.seconds:7.3f} {w / steps * 1e6:9.0f}")
    lines.append(f"ratio master / in-process: {med['master'] / med['in-process']:.2f}")
    text = "\n".join(lines)
    print(text)
    (ROOT / "benchmarks" / "latest_master.txt").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
