"""Every built FMU loads and steps in a plain C FMI 2.0 host (tests/c_host/fmi2_host.c), as in a non-Python tool.

The host is compiled here with the system C compiler against the FMI 2.0
headers fmpy ships. It runs with nothing preloaded and without PYTHONPATH,
PYTHONHOME, SFTC_PYTHON or SFTC_PYTHON_LIBRARY: the Python FMUs' binary
(fmus/python_host/, put into each FMU by build_fmus.py) loads the shared
libpython that resources/sftc_python.txt names, the one of the Python that
built the FMUs. Each FMU runs in its own process with the inputs of
test_built_fmus.py's fresh-interpreter check, and its outputs must equal what
fmpy computes for the same FMU and inputs to 1e-12 (the same Python code runs
in both hosts; fmpy's step sizes are differences of times, exact only to the
last bits), and meet the physical expectations listed per case.
"""
import math
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from capabilities import require, require_python_in_c_host
from test_valgrind_suppressions import unnamed_cpython_hint

HERE = Path(__file__).resolve().parents[1]
H = 1e-3
DEG30 = math.radians(30.0)
#: variables of the caller's environment the host runs without (each would change which Python the FMUs get)
CLEARED = ("PYTHONPATH", "PYTHONHOME", "LD_PRELOAD", "SFTC_PYTHON", "SFTC_PYTHON_LIBRARY")

# name: (start values, steps, outputs, check of the outputs {name: value} after the last step)
CASES = {
    # released from a 0.1 rad deflection: the spring pulls the pendulum forward
    "plant_maccepa": ({"phi_i_0": 0.1, "P": 3.8e-3}, 200, ("phi_o", "alpha"), lambda o: o["phi_o"] > 1e-3),
    "plant_maccepa_c": ({"phi_i_0": 0.1, "P": 3.8e-3}, 200, ("phi_o", "alpha"), lambda o: o["phi_o"] > 1e-3),
    # the 30 deg sine at 0.2 Hz is at its crest at t = 1.25 s
    "scenario_maccepa": ({}, 1250, ("phi_o_d", "P"), lambda o: abs(o["phi_o_d"] - DEG30) < 1e-6 and o["P"] == 3.8e-3),
    # no deflection, no information: the estimate stays at its start value 0
    "observer_maccepa": ({}, 50, ("P_hat",), lambda o: abs(o["P_hat"]) < 1e-12),
    # holding 30 deg against gravity with P-hat = 3.8 mm needs about 4.5 deg of deflection
    "controller_maccepa": ({"phi_o_d": DEG30}, 10, ("alpha_d", "tau_i"), lambda o: 0.06 < o["alpha_d"] < 0.09),
    # elastic unit 1 follows a 0.2 rad setpoint through its drive loop
    "plant_spea": ({"phi_d_1": 0.2}, 500, ("phi_1",), lambda o: abs(o["phi_1"] - 0.2) < 2e-3),
    "plant_spea_c": ({"phi_d_1": 0.2}, 500, ("phi_1",), lambda o: abs(o["phi_1"] - 0.2) < 2e-3),
    # EKF without excitation keeps its start estimate 7.4 N m/rad
    "observer_spea_unit": ({}, 50, ("k_hat",), lambda o: abs(o["k_hat"] - 7.4) < 7.4e-3),
    # Eq. (17), PEA: k_c = k_int,d - (k_1 + k_2) = 100 - (7.4 + 7.8)
    "controller_spea": ({"phi_o_d": DEG30}, 10, ("k_c", "phi_d_1"), lambda o: abs(o["k_c"] - 84.8) < 1e-9),
    # fault schedule with no step: k_2 stays at its initial 7.8 N m/rad
    "scenario_spea": ({}, 10, ("k_2",), lambda o: o["k_2"] == 7.8),
}

NATIVE = ("plant_maccepa_c", "plant_spea_c")
OBSERVERS = ("observer_maccepa", "observer_spea_unit")


def python_fmus_carry_our_binary(built_fmus) -> bool:
    with zipfile.ZipFile(built_fmus["plant_maccepa"]) as zf:
        return "resources/sftc_python.txt" in zf.namelist()


def _compile(tmp_path_factory, name: str) -> Path:
    from fmu_build.native import find_compiler, fmi2_header_dir

    cc = find_compiler()
    if cc is None:
        require("cc", "no C compiler on this machine (set CC or install gcc)")
    exe = tmp_path_factory.mktemp("c_host") / name
    proc = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", f"-I{fmi2_header_dir()}",
                           str(HERE / "c_host" / f"{name}.c"), "-o", str(exe), "-ldl"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe


@pytest.fixture(scope="module")
def host(tmp_path_factory, built_fmus):
    return _compile(tmp_path_factory, "fmi2_host")


@pytest.fixture(scope="module")
def calls(tmp_path_factory, built_fmus):
    """tests/c_host/fmi2_calls.c: every FMI function of one FMU, with the outcomes the standard prescribes."""
    return _compile(tmp_path_factory, "fmi2_calls")


@pytest.fixture(scope="module")
def python_host(built_fmus):
    """Skip unless the Python FMUs carry the project's binary with a shared libpython to start."""
    require_python_in_c_host(python_fmus_carry_our_binary(built_fmus))


def host_env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in CLEARED}
    env.update(extra)
    return env


def unzip(fmu: Path, workdir: Path) -> Path:
    folder = workdir / fmu.stem
    if folder.exists():
        shutil.rmtree(folder)
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    return folder


def host_command(host, fmu: Path, start: dict, steps: int, outputs, workdir: Path, rounds: int = 1) -> list:
    """The fmi2_host command line that runs the extracted ``fmu`` (extracted into ``workdir``)."""
    from fmpy import platform, read_model_description, sharedLibraryExtension

    md = read_model_description(str(fmu))
    folder = unzip(fmu, workdir)
    variables = {v.name: v for v in md.modelVariables}
    args = []
    for name, value in start.items():
        v = variables[name]
        letter = {"Real": "r", "Integer": "i", "String": "s"}[v.type]
        args.append(f"{letter}:{v.valueReference}={value!r}" if letter == "r" else f"{letter}:{v.valueReference}={value}")
    library = folder / "binaries" / platform / f"{md.coSimulation.modelIdentifier}{sharedLibraryExtension}"
    out_letter = {"Integer": "i:", "Boolean": "b:"}
    return [str(host), "-r", str(rounds), str(library), md.guid, (folder / "resources").as_uri(), repr(H), str(steps),
            *args, "--", *(f"{out_letter.get(variables[o].type, '')}{variables[o].valueReference}" for o in outputs)]


def run_host(host, fmu: Path, start: dict, steps: int, outputs, workdir: Path, env=None, rounds: int = 1):
    """Run ``fmu`` in the C host; return (CompletedProcess, [{output: value} per round])."""
    from fmpy import read_model_description

    vrs = {v.name: v.valueReference for v in read_model_description(str(fmu)).modelVariables}
    cmd = host_command(host, fmu, start, steps, outputs, workdir, rounds)
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=workdir, env=env or host_env(), timeout=600)
    lines = [line.split() for line in proc.stdout.splitlines() if line.strip()]
    values = [float(x) for _, x in lines]
    n = len(outputs)
    rows = [dict(zip(outputs, values[i:i + n])) for i in range(0, len(values) - n + 1, n)]
    assert all(int(vr) == vrs[outputs[i % n]] for i, (vr, _) in enumerate(lines)), proc.stdout
    return proc, rows


@pytest.mark.parametrize("name", sorted(CASES))
def test_fmu_loads_and_steps_in_the_c_host(host, built_fmus, tmp_path, name):
    from fmpy import simulate_fmu

    if name not in built_fmus:
        require("cc", f"{name} was not built (no C compiler)")
    if name not in NATIVE:
        require_python_in_c_host(python_fmus_carry_our_binary(built_fmus))
    start, steps, outputs, physical = CASES[name]
    proc, rows = run_host(host, built_fmus[name], start, steps, outputs, tmp_path)
    assert proc.returncode == 0, proc.stderr
    got = rows[0]
    assert physical(got), got
    ref = simulate_fmu(str(built_fmus[name]), stop_time=steps * H, step_size=H, output_interval=H,
                       start_values=start, output=list(outputs))
    for o in outputs:  # fmpy steps by differences of times, which differ from h = 1e-3 in the last bits
        assert got[o] == pytest.approx(float(ref[o][-1]), rel=1e-12, abs=1e-15), o


def test_python_fmus_ship_our_binary_and_keep_pythonfmus_win64_one(built_fmus, python_host):
    from fmu_build.native import find_compiler
    from fmu_build.python_host import build_python, host_binary, shared_libpython

    ours = host_binary(find_compiler()).read_bytes()
    for name in CASES:
        if name in NATIVE:
            continue
        with zipfile.ZipFile(built_fmus[name]) as zf:
            names = zf.namelist()
            assert zf.read(f"binaries/linux64/{name}.so") == ours, name
            assert f"binaries/win64/{name}.dll" in names, name
            config = dict(line.split("=", 1) for line in zf.read("resources/sftc_python.txt").decode().splitlines()
                          if not line.startswith("#"))
        assert config == {"executable": build_python(), "library": str(shared_libpython())}, name


def test_the_binary_compiles_without_warnings(tmp_path):
    """C99, -Wall -Wextra -pedantic as errors, against the FMI headers fmpy ships, with no Python headers."""
    from fmu_build.native import find_compiler
    from fmu_build.python_host import compile_binary

    cc = find_compiler()
    if cc is None:
        require("cc", "no C compiler")
    lib = compile_binary(tmp_path / "python_host.so", cc, extra_flags=("-Werror",))
    assert lib.stat().st_size > 0


def test_a_missing_requirement_is_an_instantiation_error_in_the_c_host(host, built_fmus, python_host, tmp_path):
    """A too-old numpy shadowing the real one: fmi2Instantiate returns NULL with the requirement message.

    The host then returns its own code 4 ("fmi2Instantiate returned NULL") from main: a normal exit, through
    every exit handler (pythonfmu's binary aborted there, SIGABRT, which would show as a negative code).
    """
    fake = tmp_path / "shadow" / "numpy"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text('__version__ = "1.2.0"\n')
    proc, _ = run_host(host, built_fmus["observer_maccepa"], {}, 1, ("P_hat",), tmp_path,
                       env=host_env(PYTHONPATH=str(fake.parent)))
    assert proc.returncode == 4, proc.stderr
    assert "fmi2_host: fmi2Instantiate returned NULL" in proc.stderr
    assert "[status 3] [logStatusError] fmi2Instantiate: importing the FMU's Python module" in proc.stderr
    assert "observer_maccepa.fmu needs numpy>=2.1.3 but version 1.2.0 is installed" in proc.stderr
    assert "pythonfmu deploy -f observer_maccepa.fmu" in proc.stderr


def test_an_fmu_closed_and_opened_again_in_one_process(host, built_fmus, python_host, tmp_path):
    """Three rounds of dlopen, instantiate, 50 steps, free, dlclose: the same outputs each time.

    The binary stays mapped after dlclose (-z nodelete) and the interpreter keeps running, so the second
    round finds the FMU's module already imported and builds a fresh slave from it.
    """
    proc, rows = run_host(host, built_fmus["observer_maccepa"], {}, 50, ("P_hat", "k_s_hat"), tmp_path, rounds=3)
    assert proc.returncode == 0, proc.stderr
    assert len(rows) == 3 and rows[0] == rows[1] == rows[2], rows


def _make_venv(path: Path, system_site_packages: bool) -> Path:
    cmd = [sys.executable, "-m", "venv", "--without-pip", str(path)]
    if system_site_packages:
        cmd.insert(4, "--system-site-packages")
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return path / "bin" / "python"


def test_an_fmu_built_in_a_virtual_environment_finds_its_packages(host, built_fmus, python_host, root, tmp_path):
    """An FMU built by a venv's python starts that venv in the C host, with its site-packages first.

    The venv sees the system's packages (--system-site-packages), so the observer runs; a too-old numpy
    then put into the venv's own site-packages is what the FMU finds, which only that venv's sys.path does.
    """
    python = _make_venv(tmp_path / "venv", system_site_packages=True)
    out = tmp_path / "fmus"
    proc = subprocess.run([str(python), str(root / "build_fmus.py"), "--only", "observer_maccepa", "--out", str(out)],
                          capture_output=True, text=True, cwd=tmp_path, env=host_env(), timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    fmu = out / "observer_maccepa.fmu"
    with zipfile.ZipFile(fmu) as zf:
        assert f"executable={python}\n" in zf.read("resources/sftc_python.txt").decode()
    proc, rows = run_host(host, fmu, {}, 50, ("P_hat",), tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert abs(rows[0]["P_hat"]) < 1e-12  # CASES["observer_maccepa"]: no deflection, no information
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    (site / "numpy").mkdir()
    (site / "numpy" / "__init__.py").write_text('__version__ = "1.2.0"\n')
    proc, _ = run_host(host, fmu, {}, 1, ("P_hat",), tmp_path)
    assert proc.returncode == 4, proc.stderr
    assert f"needs numpy>=2.1.3 but version 1.2.0 is installed ({site / 'numpy' / '__init__.py'})" in proc.stderr
    assert f"at {tmp_path / 'venv'} that runs it" in proc.stderr  # sys.prefix is the venv


def test_sftc_python_selects_another_python(host, built_fmus, python_host, tmp_path):
    """SFTC_PYTHON names the interpreter: a bare venv (no packages) runs the plant, which needs none besides
    the pythonfmu the FMU bundles, and the observer reports that numpy is missing from that venv."""
    python = _make_venv(tmp_path / "bare", system_site_packages=False)
    start, steps, outputs, physical = CASES["plant_maccepa"]
    proc, rows = run_host(host, built_fmus["plant_maccepa"], start, steps, outputs, tmp_path,
                          env=host_env(SFTC_PYTHON=str(python)))
    assert proc.returncode == 0, proc.stderr
    assert physical(rows[0]), rows
    proc, _ = run_host(host, built_fmus["observer_maccepa"], {}, 1, ("P_hat",), tmp_path,
                       env=host_env(SFTC_PYTHON=str(python)))
    assert proc.returncode == 4, proc.stderr
    assert "observer_maccepa.fmu needs numpy>=2.1.3 but it is not installed" in proc.stderr
    assert f"at {tmp_path / 'bare'} that runs it" in proc.stderr


def test_sftc_python_library_overrides_the_baked_library(host, built_fmus, python_host, tmp_path):
    missing = tmp_path / "nowhere" / "libpython3.99.so"
    proc, _ = run_host(host, built_fmus["plant_maccepa"], {}, 1, ("phi_o",), tmp_path,
                       env=host_env(SFTC_PYTHON_LIBRARY=str(missing)))
    assert proc.returncode == 4, proc.stderr
    assert f"fmi2Instantiate: cannot load the Python library {missing}: " in proc.stderr
    assert "set SFTC_PYTHON to a python executable (or SFTC_PYTHON_LIBRARY to a libpython3.X.so)" in proc.stderr


def calls_command(calls, fmu: Path, workdir: Path) -> list:
    """fmi2_calls on ``fmu`` with its parameter phi_i_0 = 0.1 rad and its output phi_o (the MACCEPA plants)."""
    from fmpy import platform, read_model_description, sharedLibraryExtension

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    folder = unzip(fmu, workdir)
    library = folder / "binaries" / platform / f"{md.coSimulation.modelIdentifier}{sharedLibraryExtension}"
    return [str(calls), str(library), md.guid, (folder / "resources").as_uri(), str(vr["phi_i_0"]), "0.1",
            str(vr["phi_o"])]


def test_every_fmi_function_of_a_python_fmu_from_c(calls, built_fmus, python_host, tmp_path):
    """Instantiation refused for model exchange and for a wrong resource location (then accepted: a failure
    before the interpreter started is tried again), unknown references as fmi2Error, status inquiries,
    FMU state saved, serialised, restored and deserialised to the same output bit for bit, fmi2Reset to the
    same run, the unsupported functions as fmi2Error."""
    proc = subprocess.run(calls_command(calls, built_fmus["plant_maccepa"], tmp_path), capture_output=True, text=True,
                          cwd=tmp_path, env=host_env(), timeout=120)
    assert proc.returncode == 0 and proc.stdout.endswith("ok all\n"), proc.stdout + proc.stderr
    assert "fmi2GetReal: the slave's get_real raised TypeError: Variable with valueReference=999999" in proc.stderr


def _valgrind(valgrind, cmd, workdir, env):
    """Run ``cmd`` under ``valgrind`` (Python's allocations through malloc, tests/c_host/valgrind.supp)."""
    proc = subprocess.run([valgrind, f"--suppressions={HERE / 'c_host' / 'valgrind.supp'}", *cmd], capture_output=True,
                          text=True, cwd=workdir, env=dict(env, PYTHONMALLOC="malloc"), timeout=900)
    summary = re.search(r"ERROR SUMMARY: (\d+) errors from (\d+) contexts \(suppressed: (\d+) from (\d+)\)", proc.stderr)
    assert summary, proc.stderr[-3000:]
    assert "Invalid read" not in proc.stderr and "Invalid write" not in proc.stderr, proc.stderr[-6000:]
    assert summary.group(1) == "0", unnamed_cpython_hint() + proc.stderr[-6000:]
    return proc


def test_valgrind_finds_no_error_in_every_call_and_a_failed_instantiation(valgrind, calls, host, built_fmus,
                                                                         python_host, tmp_path):
    proc = _valgrind(valgrind, calls_command(calls, built_fmus["plant_maccepa"], tmp_path), tmp_path, host_env())
    assert proc.returncode == 0 and proc.stdout.endswith("ok all\n"), proc.stdout + proc.stderr[-3000:]
    fake = tmp_path / "shadow" / "numpy"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text('__version__ = "1.2.0"\n')
    proc = _valgrind(valgrind, host_command(host, built_fmus["observer_maccepa"], {}, 1, ("P_hat",), tmp_path), tmp_path,
                     host_env(PYTHONPATH=str(fake.parent)))
    assert proc.returncode == 4 and "needs numpy>=2.1.3 but version 1.2.0 is installed" in proc.stderr


@pytest.mark.long
@pytest.mark.parametrize("name", OBSERVERS)
def test_valgrind_finds_no_error_in_an_observer_run(valgrind, host, built_fmus, python_host, tmp_path, name):
    """numpy, scipy and filterpy loaded and used for 50 steps, then the process exits."""
    start, steps, outputs, physical = CASES[name]
    proc = _valgrind(valgrind, host_command(host, built_fmus[name], start, steps, outputs, tmp_path), tmp_path, host_env())
    got = dict(zip(outputs, (float(line.split()[1]) for line in proc.stdout.splitlines())))
    assert proc.returncode == 0 and physical(got), proc.stdout + proc.stderr[-3000:]


@pytest.mark.long
@pytest.mark.parametrize("name", OBSERVERS)
def test_an_observer_exits_cleanly_fifty_times_in_a_row(host, built_fmus, python_host, tmp_path, name):
    """pythonfmu's binary crashed at exit (SIGSEGV) once scipy was loaded; each run must end with 0."""
    start, steps, outputs, physical = CASES[name]
    cmd = host_command(host, built_fmus[name], start, steps, outputs, tmp_path)
    codes = []
    for _ in range(50):
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, env=host_env(), timeout=120)
        codes.append(proc.returncode)
        assert proc.returncode == 0, (codes, proc.stderr)
    assert codes == [0] * 50


def test_without_a_compiler_the_fmus_keep_pythonfmus_binary_and_the_build_says_what_is_lost(
        monkeypatch, tmp_path, capsys):
    import pythonfmu

    import build_fmus
    from fmu_build import native as build_native

    monkeypatch.setattr(build_native, "find_compiler", lambda: None)
    (fmu,) = build_fmus.build(tmp_path, only=["plant_maccepa"])
    note = capsys.readouterr().out
    assert "note: the Python FMUs keep pythonfmu's linux64 binary: no C compiler found" in note
    assert "They run in Python hosts (fmpy, our master, libcosimpy), but C/C++ FMI tools cannot load them" in note
    theirs = Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so"
    with zipfile.ZipFile(fmu) as zf:
        assert zf.read("binaries/linux64/plant_maccepa.so") == theirs.read_bytes()
        assert "resources/sftc_python.txt" not in zf.namelist()


def test_a_python_without_a_shared_libpython_is_told_what_to_install(monkeypatch):
    from fmu_build import python_host as build_python_host

    monkeypatch.setattr(build_python_host, "shared_libpython", lambda: None)
    note = build_python_host.status("cc")
    minor = f"{sys.version_info.major}.{sys.version_info.minor}"
    assert f"Python {sys.version.split()[0]} at {sys.prefix} has no shared libpython" in note
    assert f"`apt-get install libpython{minor}`" in note and "--enable-shared" in note
    assert "the Python FMUs run in Python hosts (fmpy, our master, libcosimpy)" in note
    assert "library=" not in build_python_host.config_text()


def test_an_fmu_that_names_no_libpython_says_so_in_a_c_host(host, built_fmus, python_host, tmp_path):
    """What an FMU built by a Python without a shared libpython does in a C host: NULL and the way out."""
    fmu = tmp_path / "plant_maccepa.fmu"
    with zipfile.ZipFile(built_fmus["plant_maccepa"]) as src, zipfile.ZipFile(fmu, "w") as dst:
        for info in src.infolist():
            data = src.read(info.filename)
            if info.filename == "resources/sftc_python.txt":
                data = b"".join(line for line in data.splitlines(keepends=True) if not line.startswith(b"library="))
            dst.writestr(info, data)
    proc, _ = run_host(host, fmu, {}, 1, ("phi_o",), tmp_path)
    assert proc.returncode == 4, proc.stderr
    assert "fmi2Instantiate: this process runs no Python, and the FMU names no shared libpython to load" in proc.stderr
    assert "Set SFTC_PYTHON to a python executable that has one" in proc.stderr
