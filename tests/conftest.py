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


@pytest.fixture(scope="session")
def fault_fmu(tmp_path_factory):
    """The test-only FMU ``rel_fault`` (tests/fixtures/fault_fmu.py), built once per session."""
    import build_fmus
    from sftc_core.blocks.registry import FmuSpec

    return build_fmus.build_one(FmuSpec("rel_fault", "tests/fixtures/fault_fmu.py"), tmp_path_factory.mktemp("fixture_fmus"))


@pytest.fixture
def fault_system(built_fmus, fault_fmu, root, tmp_path):
    """``make(mode, body="")``: a MACCEPA system whose interaction torque comes from ``rel_fault``; returns the scenario path."""
    from orchestrator.ssd_writer import write_ssd
    from orchestrator.systems import MACCEPA_COMPONENTS, MACCEPA_CONNECTIONS

    components = {c: built_fmus[m] for c, m in MACCEPA_COMPONENTS.items()}
    components["fault"] = fault_fmu
    connections = [c for c in MACCEPA_CONNECTIONS if c != ("scenario", "tau_int", "plant", "tau_int")]
    write_ssd(tmp_path / "fault.ssd", "fault", components, [*connections, ("fault", "y", "plant", "tau_int")])

    def make(mode: str, body: str = "", stop_time: float = 0.02) -> Path:
        path = tmp_path / f"fault_{mode}.toml"
        path.write_text(f'system = "fault.ssd"\n[experiment]\nstop_time = {stop_time}\nseed = 1\n'
                        f'[parameters.fault]\nmode = "{mode}"\n{body}')
        return path

    return make
