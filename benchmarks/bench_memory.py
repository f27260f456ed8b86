"""Benchmark: memory of a long run stays flat over the whole process (resident set size against simulated time).

    python benchmarks/bench_memory.py [--stop-time 3600] [--every 1] [--compiled-plant]

Runs the Fig. 5 system (noise, UKF, two faults) for ``--stop-time`` simulated
seconds at 1 ms through ``python -m orchestrator run`` in a child process,
recording two signals only (a 1-hour run of every port would be a 1.4 GB CSV).
Every ``--every`` wall seconds it samples the child's RSS (/proc/PID/statm)
and the simulated time of the last complete CSV row; when the child exits,
its peak RSS over its whole life (its own ``VmHWM``, which the child writes
from an ``atexit`` handler) covers the end of the run too -- the end-of-run
metrics and everything after the last sample. (Not ``ru_maxrss`` from
``wait4``: Linux carries the parent's peak RSS over into a spawned child's, so
from a pytest process of 280 MiB every child would report 280 MiB.)
It prints the samples, the RSS at 10 min, the end and the whole-life peak,
and writes benchmarks/latest_memory.txt. ``--compiled-plant`` swaps in the C
plant (``plant_maccepa_c.fmu``), which runs the hour in about half the time.
"""
from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def rss_mib(pid: int) -> float:
    """Resident set size of process ``pid`` [MiB]."""
    with open(f"/proc/{pid}/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2 ** 20


def last_time(csv: Path) -> float:
    """Simulated time [s] of the last complete row of a growing results.csv (0 before the first row)."""
    try:
        with open(csv, "rb") as f:
            f.seek(0, os.SEEK_END)
            size = f.tell()
            f.seek(max(0, size - 400))
            lines = f.read().split(b"\n")
    except OSError:
        return 0.0
    for line in reversed(lines[:-1]):  # lines[-1] is after the last newline: empty or partial
        try:
            return float(line.split(b",", 1)[0])
        except ValueError:
            continue
    return 0.0


#: runs ``python -m orchestrator ARGS`` and, at exit, writes the process's peak RSS (VmHWM, KiB) to PEAK_FILE
LAUNCHER = """\
import atexit, runpy, sys
peak_file = sys.argv.pop(1)
def write_peak():
    with open("/proc/self/status") as f:
        kib = next(line.split()[1] for line in f if line.startswith("VmHWM:"))
    with open(peak_file, "w") as f:
        f.write(kib)
atexit.register(write_peak)
sys.argv[0] = "orchestrator"
runpy.run_module("orchestrator", run_name="__main__", alter_sys=True)
"""


def measure(stop_time: float, every: float, out_dir: Path, fmus=()) -> tuple:
    """Run and sample; return ``([(wall s, simulated s, RSS MiB), ...], whole-life peak RSS MiB)``. ``fmus``:
    ``component=path.fmu`` swaps."""
    scenario = (ROOT / "scenarios" / "maccepa_fig5.toml").read_text()
    scenario = scenario.replace('system = "../systems/maccepa.ssd"', f'system = "{ROOT / "systems" / "maccepa.ssd"}"')
    scenario = scenario.replace('record = "all"', 'record = ["plant.phi_o", "observer.P_hat"]')
    scenario = scenario.split("\n[expect]")[0]  # the claims need signals this run does not record
    path = out_dir / "long.toml"
    path.write_text(scenario)
    csv = out_dir / "run" / "results.csv"
    peak_file = out_dir / "peak_rss_kib.txt"
    proc = subprocess.Popen([sys.executable, "-c", LAUNCHER, str(peak_file), "run", str(path), "--out", str(out_dir / "run"),
                             "--stop-time", repr(stop_time), "--quiet",
                             "--no-supervisor",  # the master's own process is the one measured
                             *(a for f in fmus for a in ("--fmu", str(f)))],
                            cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    samples = []
    t0 = time.monotonic()
    while True:
        pid, status, _ = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        try:
            samples.append((time.monotonic() - t0, last_time(csv), rss_mib(proc.pid)))
        except OSError:
            pass
        time.sleep(every)
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read()
    if proc.returncode != 0:
        raise RuntimeError(f"the run failed: {err}")
    return samples, int(peak_file.read_text()) / 1024.0


def at(samples: list, t_sim: float) -> float:
    """RSS [MiB] of the first sample at or after simulated time ``t_sim``."""
    return next(r for _, t, r in samples if t >= t_sim)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stop-time", type=float, default=3600.0, help="simulated time [s]")
    ap.add_argument("--every", type=float, default=1.0, help="sampling period [wall s]")
    ap.add_argument("--compiled-plant", action="store_true", help="the C plant FMU instead of the Python one")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        fmus = [f"plant={ROOT / 'build' / 'fmus' / 'plant_maccepa_c.fmu'}"] if args.compiled_plant else []
        samples, peak = measure(args.stop_time, args.every, Path(tmp), fmus)
    mark = min(600.0, args.stop_time / 6.0)  # 10 min simulated of a 1-hour run
    early = at(samples, mark)
    late = samples[-1][2]
    lines = [f"machine: {platform.machine()}, Python {platform.python_version()}, Linux {platform.release()}, "
             f"load average {os.getloadavg()[0]:.1f} at the end",
             f"Fig. 5 system{' with the compiled plant' if args.compiled_plant else ''}, {args.stop_time:g} s "
             f"simulated at 1 ms, RSS sampled every {args.every:g} s",
             "wall [s]   simulated [s]   RSS [MiB]"]
    step = max(1, len(samples) // 12)
    lines += [f"{w:8.0f}   {t:13.1f}   {r:9.1f}" for w, t, r in samples[::step]]
    lines += [f"RSS at {mark:g} s: {early:.1f} MiB, at the last sample ({samples[-1][1]:.0f} s): {late:.1f} MiB, "
              f"whole-life peak (end of run and metrics included): {peak:.1f} MiB, peak / 10 min {peak / early:.4f}"]
    text = "\n".join(lines)
    print(text)
    if args.stop_time >= 3600.0:
        (ROOT / "benchmarks" / "latest_memory.txt").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
