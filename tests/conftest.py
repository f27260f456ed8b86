"""Shared fixtures: the FMUs are built once per test session into build/fmus (where systems/*.ssd look).

Capabilities and SFTC_REQUIRE (tests/capabilities.py): a test that needs something the machine may lack skips
through ``capabilities.require(name, reason)`` or the marker ``capabilities.skip_unless(name, reason)``, never a
bare ``pytest.skip``, so that the skip names the capability. The names: ``cc`` (a C compiler), ``valgrind``,
``libpython`` (a shared libpython of the test Python), ``ecos`` (ecospy and libtbb.so.12), ``cross`` (the
aarch64 cross compiler and qemu-user); a new one (``wine``, ``mingw``, ...) is any lower-case word, best added
to capabilities.CAPABILITIES. ``SFTC_REQUIRE=cc,valgrind,...`` (.ci/run sets it per tier) turns a skip of a
listed capability into a failure with its reason (the hooks of tests/capabilities.py, a plugin of this conftest);
unset, nothing is required. The run's header shows what is required; addopts' ``-rfEs`` lists every skip and why.
"""
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
#: the folders the test modules are grouped in, like the source; some import another group's module's helpers
GROUPS = ('core', 'fmus', 'engine', 'system', 'interop', 'analyses', 'campaigns', 'reliability', 'paper')
for _group in GROUPS:
    if str(Path(__file__).resolve().parent / _group) not in sys.path:
        sys.path.append(str(Path(__file__).resolve().parent / _group))

pytest.register_assert_rewrite("capabilities")  # before its import here: it is also a plugin (pytest_plugins)
import capabilities  # noqa: E402  (tests/ is on sys.path: pytest puts a conftest's folder there)

#: pytester: tests/test_capabilities.py runs pytest inside pytest; capabilities: SFTC_REQUIRE's hooks
pytest_plugins = ["pytester", "capabilities"]

FMU_NAMES = ("plant_maccepa", "observer_maccepa", "controller_maccepa", "scenario_maccepa",
             "plant_spea", "observer_spea_unit", "controller_spea", "scenario_spea")


@pytest.fixture(scope="session")
def built_fmus():
    """Build every FMU into build/fmus once; return {name: path}."""
    import build_fmus

    paths = build_fmus.build(build_fmus.DEFAULT_OUT, quiet=True)
    return {p.stem: p for p in paths}


@pytest.fixture(scope="session")
def valgrind():
    """The valgrind executable on PATH (``valgrind``: required in CI; list this fixture first, so that a missing
    valgrind skips, or fails, before the FMUs are built)."""
    import shutil

    path = shutil.which("valgrind")
    if path is None:
        capabilities.require("valgrind", "valgrind is not on PATH (Debian: apt-get install valgrind; .ci/run does)")
    return path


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
def built_fmus3(built_fmus):
    """Build the FMI 3.0 FMUs into build/fmus3 once (after the FMI 2.0 ones the systems name); {name: path}."""
    import build_fmus
    from fmu_build.native import find_compiler

    if find_compiler() is None:
        capabilities.require("cc", "no C compiler: the native FMUs (the FMI 3.0 builds) are not built")
    paths = build_fmus.build(build_fmus.DEFAULT_OUT_FMI3, quiet=True, fmi=3)
    return {p.stem: p for p in paths}


@pytest.fixture(scope="session")
def interop_runs(built_fmus, tmp_path_factory):
    """Per system ('maccepa_fig5', 'spea_fig8'), stop time and FMU swaps: the exported .ssp and our Jacobi run of it.

    ``interop_runs(name, stop_time, fmus=())`` -> ``(master, ssp_path, (columns, array))``, computed once per
    session; ``fmus`` are ``component=path.fmu`` swaps (e.g. the FMI 3.0 builds, fmi3_overrides).
    """
    from orchestrator.engine.master import Master
    from orchestrator.system.scenario import load_scenario
    from orchestrator.system.ssp_archive import load_ssp
    from orchestrator.interop.ssp_export import export_ssp

    cache = {}
    base = tmp_path_factory.mktemp("interop")

    def get(name, stop_time, fmus=()):
        key = (name, stop_time, tuple(fmus))
        if key not in cache:
            master = Master(load_scenario(ROOT / "scenarios" / f"{name}.toml", stop_time=stop_time, algorithm="jacobi",
                                          fmus=fmus))
            stem = f"{name}_{stop_time:g}s_{len(cache)}"
            ssp = export_ssp(master, base / f"{stem}.ssp")
            run = Master(load_ssp(ssp)).run(base / f"{stem}_jacobi", progress=False)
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


def _c_fixture(tmp_path_factory, model: str, source: str, fmi: int):
    """Compile the test-only C FMU ``model`` (FMI ``fmi``) from tests/fixtures/<source>.c and .xml into an FMU;
    skip without a C compiler."""
    import subprocess
    import zipfile

    import fmpy

    from fmu_build.native import find_compiler, fmi2_header_dir

    cc = find_compiler()
    if cc is None:
        capabilities.require("cc", f"no C compiler to build the test FMU {model}")
    out = tmp_path_factory.mktemp(model)
    lib = out / f"{model}.so"
    subprocess.run([cc, "-std=c99", "-shared", "-fPIC", "-O1", f"-I{fmi2_header_dir()}", "-o", str(lib),
                    str(ROOT / "tests" / "fixtures" / f"{source}.c")], check=True, capture_output=True)
    fmu = out / f"{model}.fmu"
    platform = fmpy.platform_tuple if fmi == 3 else fmpy.platform
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.write(ROOT / "tests" / "fixtures" / f"{source}.xml", "modelDescription.xml")
        zf.write(lib, f"binaries/{platform}/{model}.so")
    return fmu


@pytest.fixture(scope="session")
def error_fmu(tmp_path_factory):
    """The test-only C FMU ``rel_error`` (tests/fixtures/error_fmu.c): its fmi2DoStep returns fmi2Error."""
    return _c_fixture(tmp_path_factory, "rel_error", "error_fmu", fmi=2)


@pytest.fixture(scope="session")
def stair_fmu(tmp_path_factory):
    """The test-only C FMU ``rel_stair`` (tests/fixtures/stair_fmu.c), compiled once."""
    return _c_fixture(tmp_path_factory, "rel_stair", "stair_fmu", fmi=2)


@pytest.fixture(scope="session")
def types_fmu3(tmp_path_factory):
    """The test-only FMI 3.0 C FMU ``rel_types`` (tests/fixtures/types_fmu3.c): Float32, Int8, UInt64, Binary and
    String ports, a 2-D array parameter."""
    return _c_fixture(tmp_path_factory, "rel_types", "types_fmu3", fmi=3)


@pytest.fixture(scope="session")
def stop_fmu3(tmp_path_factory):
    """The test-only FMI 3.0 C FMU ``rel_stop`` (tests/fixtures/stop_fmu3.c): its fmi3DoStep ends the run."""
    return _c_fixture(tmp_path_factory, "rel_stop", "stop_fmu3", fmi=3)


@pytest.fixture(scope="session")
def array_fmu3(tmp_path_factory):
    """The test-only FMI 3.0 C FMU ``rel_poly`` (tests/fixtures/array_fmu3.c): array and structural parameters."""
    return _c_fixture(tmp_path_factory, "rel_poly", "array_fmu3", fmi=3)


@pytest.fixture(scope="session")
def host3(tmp_path_factory):
    """tests/c_host/fmi3_host.c, the plain C FMI 3.0 host, compiled once (warnings are errors)."""
    import subprocess

    from fmu_build.native import find_compiler, fmi2_header_dir

    cc = find_compiler()
    if cc is None:
        capabilities.require("cc", "no C compiler on this machine (set CC or install gcc)")
    exe = tmp_path_factory.mktemp("c_host3") / "fmi3_host"
    proc = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", f"-I{fmi2_header_dir()}",
                           str(ROOT / "tests" / "c_host" / "fmi3_host.c"), "-o", str(exe), "-ldl"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe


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
