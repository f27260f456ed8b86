"""Shared fixtures: the FMUs are built once per test session into build/fmus (where systems/*.ssd look)."""
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

FMU_NAMES = ("plant_maccepa", "observer_maccepa", "controller_maccepa", "scenario_maccepa",
             "plant_spea", "observer_spea_unit", "controller_spea", "scenario_spea")


@pytest.fixture(scope="session")
def built_fmus():
    """Build every FMU into build/fmus once; return {name: path}."""
    import build_fmus

    paths = build_fmus.build(build_fmus.DEFAULT_OUT, quiet=True)
    return {p.stem: p for p in paths}


@pytest.fixture(scope="session")
def root():
    return ROOT


def results_table(path):
    """``(columns, array)`` of a results.csv."""
    import csv

    import numpy as np

    with open(path, encoding="utf-8") as f:
        columns = next(csv.reader(f))
    return columns, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


@pytest.fixture(scope="session")
def interop_runs(built_fmus, tmp_path_factory):
    """Per system ('maccepa_fig5', 'spea_fig8') and stop time: the exported .ssp and our Jacobi run of it.

    ``interop_runs(name, stop_time)`` -> ``(master, ssp_path, (columns, array))``, computed once per session.
    """
    from orchestrator.master import Master
    from orchestrator.scenario import load_scenario
    from orchestrator.ssp_archive import load_ssp
    from orchestrator.ssp_export import export_ssp

    cache = {}
    base = tmp_path_factory.mktemp("interop")

    def get(name, stop_time):
        key = (name, stop_time)
        if key not in cache:
            master = Master(load_scenario(ROOT / "scenarios" / f"{name}.toml", stop_time=stop_time, algorithm="jacobi"))
            ssp = export_ssp(master, base / f"{name}_{stop_time:g}s.ssp")
            run = Master(load_ssp(ssp)).run(base / f"{name}_{stop_time:g}s_jacobi", progress=False)
            cache[key] = (master, ssp, results_table(run.results))
        return cache[key]

    return get
