"""Peak memory against simulated time: the same scenario run for two durations in fresh interpreters.

    python3 -m benchmarks.memory                    # Fig. 5, 120 s and 3600 s (about 10 min)
    python3 -m benchmarks.memory --seconds 12 120   # quicker trend

Each run is a fresh ``python -m orchestrator run`` whose peak resident set
size (``ru_maxrss``) is read after it exits; results stream to disk, so the
peak must not grow with the simulated time (target: the long run within 10 %
of the short one).
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_CHILD = """
import resource, sys
sys.argv = ["orchestrator"] + sys.argv[1:]
from orchestrator.cli import main
rc = main(sys.argv[1:])
print("maxrss_kib", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
sys.exit(rc)
"""


def peak_rss(scenario: Path, seconds: float, record_format: str = "csv") -> tuple:
    """``(peak RSS [MiB], wall [s])`` of one run of ``scenario`` for ``seconds`` in a fresh interpreter."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", _CHILD, "run", str(scenario), "--out", tmp, "--quiet",
                               "--stop-time", repr(seconds), "--record-format", record_format],
                              cwd=ROOT, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"run of {scenario.name} for {seconds} s failed: {proc.stderr.strip()[-400:]}")
    kib = next(int(line.split()[1]) for line in proc.stdout.splitlines() if line.startswith("maxrss_kib"))
    return kib / 1024.0, wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "maccepa_fig5.toml")
    ap.add_argument("--seconds", type=float, nargs=2, default=(120.0, 3600.0), metavar=("SHORT", "LONG"))
    ap.add_argument("--record-format", choices=("csv", "arrow"), default="csv")
    args = ap.parse_args(argv)
    rows = []
    for seconds in args.seconds:
        mib, wall = peak_rss(args.scenario, seconds, args.record_format)
        rows.append((seconds, mib, wall))
        print(f"{args.scenario.name}, {seconds:g} s simulated ({args.record_format}): peak RSS {mib:.1f} MiB, "
              f"wall {wall:.1f} s (RTF {wall / seconds:.3f})", flush=True)
    print(f"peak RSS long / short: {rows[1][1] / rows[0][1]:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
