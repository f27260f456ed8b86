"""Long and repeated use: many instantiate/free cycles of every FMU in one process, and a long run's memory.

Memory per cycle. pythonfmu re-executes an FMU's slave module at every
``fmi2Instantiate`` and keeps a reference to it after ``fmi2FreeInstance``, so
each cycle leaves the thin wrapper class and its module namespace behind:
11 gc-tracked objects (class, its ABC data, weakref, frozenset of abstract
methods, one function, one dict, three lists, two tuples), measured 4.5 to
8.5 KiB of RSS per cycle over 900 cycles. Everything of ours is freed: the
tests require that no instance of a project or filterpy class and no numpy
array survives, at most ``MAX_OBJECTS`` = 11 objects per cycle, and (1,000
cycles, where RSS noise averages out) at most ``MAX_GROWTH_KIB`` = 12 KiB per
cycle; leaking a block (a UKF or the +SPEA plant: tens of KiB) or a library
(MiB) fails that.

    python -m pytest -m long tests/reliability/test_endurance.py     # 1,000 cycles of each FMU, 1 h simulated

The long run's memory (Fig. 5 system, 1 h simulated at 1 ms with the compiled plant, 3.6 million
steps) is checked here; ``python3 benchmarks/bench_memory.py --stop-time 3600`` measures the full
hour with the Python plant (docs/reference/reliability.md, "Long and repeated use").
"""
import json
import subprocess
import sys

import pytest

from conftest import FMU_NAMES

MAX_GROWTH_KIB = 12.0
MAX_OBJECTS = 11


def _cycles(root, built_fmus, n, mark):
    proc = subprocess.run([sys.executable, str(root / "tests" / "fixtures" / "cycle_fmus.py"), str(n), str(mark),
                           *(str(built_fmus[name]) for name in FMU_NAMES)], capture_output=True, text=True, timeout=3600)
    assert proc.returncode == 0, f"cycling crashed (exit {proc.returncode}): {proc.stderr[-2000:]}"
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert sorted(out) == sorted(FMU_NAMES)
    return out


def _check_objects(out, n, mark):
    print("per cycle: RSS [KiB]", {k: round((r["rss_end"] - r["rss_mark"]) / (n - mark), 2) for k, r in out.items()},
          "objects", {k: r["objects"] / (n - mark) for k, r in out.items()},
          "wall [s]", {k: round(r["wall"], 2) for k, r in out.items()})
    for name, r in out.items():
        assert (r["project_instances"], r["ndarrays"]) == (0, 0), name
        assert r["objects"] <= MAX_OBJECTS * (n - mark) + 5, name  # + the census's own few objects


def test_60_instantiate_free_cycles_of_every_fmu(root, built_fmus):
    _check_objects(_cycles(root, built_fmus, 60, 20), 60, 20)


@pytest.mark.long
def test_1000_instantiate_free_cycles_of_every_fmu(root, built_fmus):
    out = _cycles(root, built_fmus, 1000, 100)
    _check_objects(out, 1000, 100)
    growth = {name: (r["rss_end"] - r["rss_mark"]) / 900 for name, r in out.items()}
    assert max(growth.values()) <= MAX_GROWTH_KIB, growth


LONG_RUN = 3600.0  # s simulated: 3.6 million steps


@pytest.mark.long
def test_a_long_run_keeps_memory_flat(root, built_fmus, tmp_path):
    """RSS at 10 min, at the end of 1 h simulated (Fig. 5 system, 1 ms) and the whole-life peak within 10 %.

    The compiled plant (when built) makes each step about 1.5x cheaper (benchmarks: 74 against 114 us); the
    master, the recorder and the three Python FMUs run as always. The leak this catches: 10 % of the RSS at
    10 min (116.4 MiB measured, so 11.6 MiB = 12.2e6 B) over the at least 2.94 million steps between 600 s and
    the last sample (taken after 3540 s) is 4.15 B per step, so a leak of 5 bytes per step (14.0 MiB) fails it
    and one of 4 (11.2 MiB) may not. The peak is the
    child's own ``VmHWM`` at exit, so it covers the end of the run -- the metrics that once loaded the
    whole results file -- which a sampler can miss; it is not ``ru_maxrss``, which on Linux includes this
    pytest process's peak (284 MiB in CI after the other long tests, against the run's own 123 MiB).
    """
    sys.path.insert(0, str(root / "benchmarks"))
    from bench_memory import at, measure

    fmus = [f"plant={built_fmus['plant_maccepa_c']}"] if "plant_maccepa_c" in built_fmus else []
    samples, peak = measure(LONG_RUN, 5.0, tmp_path, fmus)
    early, late = at(samples, LONG_RUN / 6.0), samples[-1][2]
    assert samples[-1][1] >= LONG_RUN - 60.0  # the last sample, taken every 5 s wall, falls in the run's last minute
    print(f"RSS at {LONG_RUN / 6.0:g} s: {early:.1f} MiB, at {samples[-1][1]:.0f} s: {late:.1f} MiB, whole-life peak "
          f"{peak:.1f} MiB")
    assert abs(late - early) <= 0.10 * early
    assert peak - early <= 0.10 * early
