"""Campaign throughput with the native system: ``sweep campaigns/fault_size.toml`` with the Python FMUs and with
``--native``, side by side (alternating, the same 2-worker LocalCluster size), runs per minute.

    python3 benchmarks/bench_sweep_native.py [--repeats 1] [--workers 2]

The campaign is the standard one (15 runs of the Fig. 5 system, 30 s each, a
pretension fault of 10-50 % at 10 s for three k_int,d). The wall time is from
the first submitted run to the last result (cluster start-up excluded). The
two tables must tell the same story: the largest difference of the tracking RMS
and of the pretension-estimate RMS between a Python run and its native twin is
printed. They are not zero: the native MACCEPA plant draws its torque noise
from its own generator (splitmix64 and the polar method: the Python plant's
statistics, another sequence), so each pair of runs differs by the noise
realisation, which moves a run's tracking RMS by up to about 0.2 deg where the
fault leaves the loop at the Eq. (12) floor; the native observer and controller
equal the Python ones bit for bit on the same inputs.
Writes ``benchmarks/latest_sweep_native.txt``.
"""
from __future__ import annotations

import argparse
import csv
import os
import platform
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

CAMPAIGN = ROOT / "campaigns" / "fault_size.toml"


def _table(path: Path) -> list:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)

    import build_fmus
    from orchestrator.campaigns.sweep import run_sweep

    build_fmus.build(build_fmus.DEFAULT_OUT, quiet=True)
    walls = {"Python FMUs": [], "native FMUs (--native)": []}
    tables = {}
    failed = 0
    with tempfile.TemporaryDirectory(prefix="sftc_bench_sweep_native_") as tmp:
        for rep in range(args.repeats):
            for name, native in (("Python FMUs", False), ("native FMUs (--native)", True)):
                res = run_sweep(CAMPAIGN, Path(tmp) / f"{int(native)}_{rep}", workers=args.workers, progress=False,
                                plot=False, native=native)
                failed += sum(r["status"] != "completed" for r in res["rows"])
                walls[name].append((res["wall_time"], len(res["rows"])))
                tables[name] = _table(res["table"])
                print(f"repeat {rep + 1}, {name}: {len(res['rows'])} runs in {res['wall_time']:.1f} s", flush=True)
    python, native = tables["Python FMUs"], tables["native FMUs (--native)"]
    keys = [k for k in python[0] if k.startswith("tracking_rms") or k.startswith("estimate_rms")]
    worst = {}
    for k in keys:
        diffs = [abs(float(a[k]) - float(b[k])) for a, b in zip(python, native) if a[k] and b[k]]
        if diffs:
            worst[k] = max(diffs)
    rows = []
    for name, w in walls.items():
        wall = statistics.median(x for x, _ in w)
        n = w[0][1]
        rows.append((name, n, wall, 60.0 * n / wall))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
             f"{platform.system()} {platform.release()}; load average at the end {load:.2f}",
             f"sweep {CAMPAIGN.relative_to(ROOT)}: {args.workers} workers, {args.repeats} repeat(s), median; "
             f"{failed} failed run(s)",
             "system                    runs   wall [s]   runs/min"]
    lines += [f"{name:24}  {n:4}   {wall:8.1f}   {rate:8.1f}" for name, n, wall, rate in rows]
    lines.append(f"native / Python runs per minute: {rows[1][3] / rows[0][3]:.2f}")
    lines += [f"largest |Python - native| of {k}: {v:.3g}" for k, v in worst.items()]
    text = "\n".join(lines)
    print(text)
    (ROOT / "benchmarks" / "latest_sweep_native.txt").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
