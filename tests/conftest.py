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
