"""The FMI 3.0 binary of the Python FMUs (fmus/python_host/fmi3_*.c) with a pythonfmu3-built FMU.

The fixture FMU is tests/pyfmu3/sftc_probe3.py, a slave written against
pythonfmu3's public API only (Fmi3Slave, Float64/Int32/Boolean/String ports, a
feedthrough output computed on get, an Euler state advanced in do_step, an
Fmi3StepResult with terminateSimulation), built here by pythonfmu3's FmuBuilder.
One copy keeps pythonfmu3's x86_64-linux binary, the other gets ours
(build_python_host.install). The same Python code runs behind both, so in fmpy
(a Python host, where pythonfmu3's binary works) every value they return must be
equal bit for bit. In a plain C host (tests/c_host/fmi3_host.c, run as
test_c_host.py runs its host: nothing preloaded, no PYTHONPATH/PYTHONHOME/SFTC_*)
pythonfmu3's binary cannot load (undefined symbol _Py_NoneStruct), ours must run
and equal fmpy's run bit for bit (both step with t = k h).
"""
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from capabilities import require, require_libpython
from test_c_host import _make_venv, _valgrind, host_env

pythonfmu3 = pytest.importorskip("pythonfmu3")

HERE = Path(__file__).resolve().parents[1]
H = 1e-3
VR = {"u": 1, "n": 2, "enable": 3, "gain": 4, "stop_at": 5, "label": 6, "y": 7, "x": 8, "count": 9, "high": 10}


@pytest.fixture(scope="module")
def compiler():
    from fmu_build.native import find_compiler

    cc = find_compiler()
    if cc is None:
        require("cc", "no C compiler on this machine (set CC or install gcc)")
    return cc


@pytest.fixture(scope="module")
def probe(tmp_path_factory, compiler):
    """{"ours": FMU with our binary, "theirs": the same FMU with pythonfmu3's binary}."""
    from pythonfmu3.builder import FmuBuilder

    from fmu_build.python_host import host_binary, install

    require_libpython()
    out = tmp_path_factory.mktemp("probe3")
    try:
        fmu = Path(FmuBuilder.build_FMU(HERE / "pyfmu3" / "sftc_probe3.py", dest=out, canGetAndSetFMUState=True,
                                        canSerializeFMUState=True))
    finally:
        sys.modules.pop("sftc_probe3", None)
    theirs = out / "theirs" / fmu.name
    theirs.parent.mkdir()
    shutil.copy(fmu, theirs)
    install(fmu, host_binary(compiler, fmi=3))
    return {"ours": fmu, "theirs": theirs}


def test_the_fmi3_binary_compiles_without_warnings_and_exports_every_fmi3_function(tmp_path, compiler):
    """C99, -Wall -Wextra -pedantic as errors; every function type of fmi3FunctionTypes.h is an exported symbol."""
    import re

    from fmu_build.native import fmi2_header_dir
    from fmu_build.python_host import compile_binary

    lib = compile_binary(tmp_path / "python_host3.so", compiler, extra_flags=("-Werror",), fmi=3)
    header = (fmi2_header_dir() / "fmi3FunctionTypes.h").read_text()
    wanted = set(re.findall(r"\b(fmi3[A-Za-z0-9]+)TYPE\b", header))
    nm = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True, text=True, check=True).stdout
    exported = {line.split()[-1] for line in nm.splitlines() if " T " in line}
    assert len(wanted) == 75 and wanted <= exported, sorted(wanted - exported)
    assert not {s for s in exported if s.startswith(("sftc_", "Py"))}  # the core stays hidden (one copy per FMU)


def test_install_puts_our_binary_where_pythonfmu3_put_its_own(probe, compiler):
    from fmu_build.python_host import PythonHostError, build_python, host_binary, install

    with zipfile.ZipFile(probe["ours"]) as zf:
        assert zf.read("binaries/x86_64-linux/SftcProbe3.so") == host_binary(compiler, fmi=3).read_bytes()
        assert "binaries/x86_64-windows/SftcProbe3.dll" in zf.namelist()  # pythonfmu3's Windows binary stays
        assert f"executable={build_python()}\n" in zf.read("resources/sftc_python.txt").decode()
    with pytest.raises(PythonHostError, match=r"is not the FMI 3\.0 binary .* pass host_binary\(compiler, fmi=3\)"):
        install(probe["theirs"], host_binary(compiler, fmi=2))


def fmpy_run(fmu: Path, steps: int, gain=3.0, u=0.5, n=4, stop_at=1e9):
    """Drive ``fmu`` through fmpy's FMU3Slave: feedthrough before the first step, ``steps`` steps at t = k h,
    an FMU state saved after steps // 2, serialised, restored: every value read, in order."""
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(fmu))
    folder = extract(str(fmu))
    logs = []
    f = FMU3Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="probe")
    f.instantiate(loggingOn=True, logMessage=lambda env, status, category, message: logs.append((status, message)))
    f.setFloat64([VR["gain"], VR["stop_at"]], [gain, stop_at])
    f.setString([VR["label"]], ["hello"])
    f.enterInitializationMode(startTime=0.0)
    f.exitInitializationMode()
    read = lambda: (f.getFloat64([VR["y"], VR["x"]]), f.getInt32([VR["count"]]), f.getBoolean([VR["high"]]))  # noqa: E731
    seen = [read()]
    f.setFloat64([VR["u"]], [u])
    f.setInt32([VR["n"]], [n])
    seen.append(read())                                         # the feedthrough outputs follow, x does not
    flags, state = [], None
    for k in range(steps):
        if k == steps // 2:
            state = f.serializeFMUState(f.getFMUState())
        flags.append(f.doStep(k * H, H))
        seen.append(read())
    seen.append(f.getString([VR["label"]]))
    f.setFMUState(f.deserializeFMUState(state))
    again = [f.doStep(k * H, H) for k in range(steps // 2, steps)]
    seen.append(read())
    f.terminate()
    f.freeInstance()
    shutil.rmtree(folder, ignore_errors=True)
    return seen, flags, again, logs


def test_our_binary_equals_pythonfmu3s_in_fmpy(probe):
    """Same slave, same calls: every value, flag and log message equal; and the numbers are the slave's formulas:
    y = gain u + x = 3 * 0.5 + x; x = k gain u h = 1.5e-3 k (k Euler sums of 1.5e-3: within 1e-15 of the closed
    form, k <= 8 roundings of <= 0.5 ulp(0.012) = 8.7e-19 each); count = steps + n; high = y > 1;
    terminateSimulation from t + h >= stop_at = 5 ms on (step k = 4)."""
    ours = fmpy_run(probe["ours"], 8, stop_at=5e-3)
    theirs = fmpy_run(probe["theirs"], 8, stop_at=5e-3)
    assert ours == theirs
    seen, flags, again, logs = ours
    assert seen[0] == ([0.0, 0.0], [0], [False])                 # u = 0 at start: y = x = 0
    assert seen[1] == ([1.5, 0.0], [4], [True])                  # after set, before any step
    for k in range(1, 9):
        (y, x), (count,), (high,) = seen[1 + k]
        assert x == pytest.approx(1.5e-3 * k, abs=1e-15) and y == pytest.approx(1.5 + x, abs=1e-15)
        assert count == k + 4 and high is True
    assert seen[10] == ["hello"]
    assert seen[11] == seen[9]                                    # the restored state steps to the same end
    assert [f[1] for f in flags] == [False] * 4 + [True] * 4      # terminateSimulation
    assert all(f[0] is False and f[2] is False for f in flags)    # no event handling, no early return
    assert [f[3] for f in flags] == pytest.approx([(k + 1) * H for k in range(8)], abs=0)  # lastSuccessfulTime
    assert again == flags[4:]
    assert logs[0] == (0, b"stop_at = 0.005 reached at t = 0.005")


def host3_command(host3, fmu: Path, workdir: Path, steps: int, *options) -> list:
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    folder = workdir / fmu.stem
    shutil.rmtree(folder, ignore_errors=True)
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    library = folder / "binaries" / "x86_64-linux" / f"{md.coSimulation.modelIdentifier}.so"
    return [str(host3), *options, str(library), md.guid, f"{folder / 'resources'}/", repr(H), str(steps),
            f"f:{VR['gain']}=3.0", f"f:{VR['stop_at']}=0.005", f"s:{VR['label']}=hello", f"f:{VR['u']}=0.5",
            f"i:{VR['n']}=4", "--", str(VR["y"]), str(VR["x"]), f"i:{VR['count']}", f"b:{VR['high']}"]


def test_the_fmu_runs_in_a_plain_c_host_with_nothing_preloaded(probe, host3, tmp_path):
    """fmi3_host: instantiate, set, initialise, 8 steps (stopping at the terminateSimulation request of step 4),
    state saved, serialised, deserialised and restored to the same end, unsupported functions refused with
    fmi3Error; outputs equal fmpy's run bit for bit (%.17g round-trips a double)."""
    proc = subprocess.run(host3_command(host3, probe["ours"], tmp_path, 8, "-s", "-u"), capture_output=True,
                          text=True, cwd=tmp_path, env=host_env(), timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[4:] == ["terminate 4", "state ok", "unsupported ok"], proc.stdout
    seen, _, _, _ = fmpy_run(probe["ours"], 5, stop_at=5e-3)     # the host stopped after step k = 4
    (y, x), (count,), (high,) = seen[1 + 5]
    got = [(int(vr), float(value)) for vr, value in (line.split() for line in lines[:4])]
    assert got == [(7, y), (8, x), (9, count), (10, int(high))], (lines, seen[1 + 5])
    for text in ("fmi3EnterEventMode is not supported by this FMU (hasEventMode = false",
                 "fmi3GetFloat32 is not supported by this FMU", "fmi3GetClock is not supported by this FMU",
                 "fmi3InstantiateModelExchange: this FMU supports co-simulation only"):
        assert text in proc.stderr, proc.stderr


def test_a_missing_requirement_is_an_instantiation_error_in_the_c_host(probe, host3, tmp_path):
    """SFTC_PYTHON names a bare venv without numpy (the probe's one requirement): fmi3InstantiateCoSimulation
    returns NULL with an fmi3Error message naming numpy, and the host exits normally with its own code 4."""
    python = _make_venv(tmp_path / "bare", system_site_packages=False)
    proc = subprocess.run(host3_command(host3, probe["ours"], tmp_path, 1), capture_output=True, text=True,
                          cwd=tmp_path, env=host_env(SFTC_PYTHON=str(python)), timeout=120)
    assert proc.returncode == 4, proc.stderr
    assert "fmi3_host: fmi3InstantiateCoSimulation returned NULL" in proc.stderr
    assert ("[status 3] [logStatusError] fmi3InstantiateCoSimulation: importing the FMU's Python module sftc_probe3 "
            "(resources/sftc_probe3.py) failed: ModuleNotFoundError: No module named 'numpy'") in proc.stderr


@pytest.mark.long
def test_valgrind_finds_no_error_in_the_c_host_run_and_a_failed_instantiation(valgrind, probe, host3, tmp_path):
    """Every call of the C host run above (state round trip and refusals included) under valgrind (about 25 s),
    and the missing-requirement instantiation."""
    proc = _valgrind(valgrind, host3_command(host3, probe["ours"], tmp_path, 8, "-s", "-u"), tmp_path, host_env())
    assert proc.returncode == 0 and proc.stdout.endswith("state ok\nunsupported ok\n"), proc.stdout
    python = _make_venv(tmp_path / "bare", system_site_packages=False)
    proc = _valgrind(valgrind, host3_command(host3, probe["ours"], tmp_path, 1), tmp_path,
                     host_env(SFTC_PYTHON=str(python)))
    assert proc.returncode == 4 and "No module named 'numpy'" in proc.stderr
