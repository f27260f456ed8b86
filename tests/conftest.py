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
    from orchestrator.engine.master import Master
    from orchestrator.system.scenario import load_scenario
    from orchestrator.system.ssp_archive import load_ssp
    from orchestrator.interop.ssp_export import export_ssp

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


@pytest.fixture(scope="session")
def fault_fmu(tmp_path_factory):
    """The test-only FMU ``rel_fault`` (tests/fixtures/fault_fmu.py), built once per session."""
    import build_fmus
    from sftc_core.blocks.registry import FmuSpec

    return build_fmus.build_one(FmuSpec("rel_fault", "tests/fixtures/fault_fmu.py"), tmp_path_factory.mktemp("fixture_fmus"))


@pytest.fixture(scope="session")
def third_party_plant(tmp_path_factory):
    """``make(units="none"|"deg", dependencies="absent"|"none")``: the test-only FMU of
    tests/fixtures/third_party_plant.py (our MACCEPA plant block with pythonfmu's defaults), built once per variant."""
    import build_fmus
    from sftc_core.blocks.registry import FmuSpec

    cache = {}
    out = tmp_path_factory.mktemp("third_party_fmus")

    def make(units: str = "none", dependencies: str = "absent"):
        key = (units, dependencies)
        if key not in cache:
            name = f"tp_plant_{units}_{dependencies}"
            spec = FmuSpec(name, "tests/fixtures/third_party_plant.py", {"units": units, "dependencies": dependencies})
            cache[key] = build_fmus.build_one(spec, out)
        return cache[key]

    return make


@pytest.fixture(scope="session")
def gain_fmu(tmp_path_factory):
    """The test-only FMU ``rel_gain`` (tests/fixtures/gain_fmu.py, y = g u + offset, feedthrough), built once."""
    import build_fmus
    from sftc_core.blocks.registry import FmuSpec

    return build_fmus.build_one(FmuSpec("rel_gain", "tests/fixtures/gain_fmu.py"), tmp_path_factory.mktemp("gain_fmu"))


@pytest.fixture(scope="session")
def error_fmu(tmp_path_factory):
    """The test-only C FMU ``rel_error`` (tests/fixtures/error_fmu.c), compiled once per session; skip without gcc."""
    import shutil
    import subprocess
    import zipfile

    import fmpy

    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        pytest.skip("no C compiler to build the fmi2Error test FMU")
    out = tmp_path_factory.mktemp("error_fmu")
    lib = out / "rel_error.so"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run([gcc, "-shared", "-fPIC", "-O1", f"-I{headers}", "-o", str(lib),
                    str(ROOT / "tests" / "fixtures" / "error_fmu.c")], check=True, capture_output=True)
    fmu = out / "rel_error.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.write(ROOT / "tests" / "fixtures" / "error_fmu.xml", "modelDescription.xml")
        zf.write(lib, "binaries/linux64/rel_error.so")
    return fmu


def _fmi3_fixture(tmp_path_factory, model: str, source: str):
    """Compile the test-only FMI 3.0 C FMU ``model`` from tests/fixtures/<source>.c and .xml; skip without a C
    compiler."""
    import shutil
    import subprocess
    import zipfile

    import fmpy

    from build_native import fmi2_header_dir

    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        pytest.skip("no C compiler to build the FMI 3.0 test FMUs")
    out = tmp_path_factory.mktemp(model)
    lib = out / f"{model}.so"
    subprocess.run([gcc, "-std=c99", "-shared", "-fPIC", "-O1", f"-I{fmi2_header_dir()}", "-o", str(lib),
                    str(ROOT / "tests" / "fixtures" / f"{source}.c")], check=True, capture_output=True)
    fmu = out / f"{model}.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.write(ROOT / "tests" / "fixtures" / f"{source}.xml", "modelDescription.xml")
        zf.write(lib, f"binaries/{fmpy.platform_tuple}/{model}.so")
    return fmu


@pytest.fixture(scope="session")
def stop_fmu3(tmp_path_factory):
    """The test-only FMI 3.0 C FMU ``rel_stop`` (tests/fixtures/stop_fmu3.c): its fmi3DoStep ends the run."""
    return _fmi3_fixture(tmp_path_factory, "rel_stop", "stop_fmu3")


@pytest.fixture(scope="session")
def array_fmu3(tmp_path_factory):
    """The test-only FMI 3.0 C FMU ``rel_poly`` (tests/fixtures/array_fmu3.c): array and structural parameters."""
    return _fmi3_fixture(tmp_path_factory, "rel_poly", "array_fmu3")


def _fault_system(built_fmus, fmu, tmp_path):
    from orchestrator.system.ssd_writer import write_ssd
    from orchestrator.system.systems import MACCEPA_COMPONENTS, MACCEPA_CONNECTIONS

    components = {c: built_fmus[m] for c, m in MACCEPA_COMPONENTS.items()}
    components["fault"] = fmu
    connections = [c for c in MACCEPA_CONNECTIONS if c != ("scenario", "tau_int", "plant", "tau_int")]
    write_ssd(tmp_path / "fault.ssd", "fault", components, [*connections, ("fault", "y", "plant", "tau_int")])


@pytest.fixture
def fault_system(built_fmus, fault_fmu, root, tmp_path):
    """``make(mode, body="")``: a MACCEPA system whose interaction torque comes from ``rel_fault``; returns the scenario path."""
    _fault_system(built_fmus, fault_fmu, tmp_path)

    def make(mode: str, body: str = "", stop_time: float = 0.02) -> Path:
        path = tmp_path / f"fault_{mode}.toml"
        path.write_text(f'system = "fault.ssd"\n[experiment]\nstop_time = {stop_time}\nseed = 1\n'
                        f'[parameters.fault]\nmode = "{mode}"\n{body}')
        return path

    return make


@pytest.fixture
def error_system(built_fmus, error_fmu, tmp_path):
    """A MACCEPA system whose interaction torque comes from the C FMU ``rel_error``; returns the scenario path."""
    _fault_system(built_fmus, error_fmu, tmp_path)
    path = tmp_path / "error.toml"
    path.write_text('system = "fault.ssd"\n[experiment]\nstop_time = 0.02\n')
    return path
