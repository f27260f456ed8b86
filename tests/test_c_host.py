"""Every built FMU loads and steps in a plain C FMI 2.0 host (tests/c_host/fmi2_host.c), as in a non-Python tool.

The host is compiled here with the system C compiler against the FMI 2.0
headers fmpy ships. pythonfmu's binary expects the Python C API to be present
in the process (it does not link libpython), so a C host runs our Python FMUs
with ``LD_PRELOAD="<libpython3.X.so> libsftc_python_preload.so"``
(README.md, "Use our FMUs in your tool"; the second library, hosts/python_preload.c, starts
the interpreter first so pythonfmu does not finalise it at exit, which crashes
once scipy is loaded). Without any preload ``dlopen`` fails with
``undefined symbol: _Py_NoneStruct``, which the first test checks; libpython
alone is enough for an FMU that loads no scipy (second test).
Each FMU runs in its own process with the inputs of
test_built_fmus.py's fresh-interpreter check, and its outputs must equal what
fmpy computes for the same FMU and inputs to 1e-12 (same binary and calls;
fmpy's step sizes are differences of times, exact only to the last bits), and
meet the physical expectations listed per case.
"""
import math
import os
import shutil
import subprocess
import sysconfig
import zipfile
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
H = 1e-3
DEG30 = math.radians(30.0)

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


def libpython():
    """Path of the shared libpython of this interpreter, or None if Python is linked statically."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    path = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    return path if path.is_file() else None


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    from build_native import find_compiler, fmi2_header_dir

    cc = find_compiler()
    if cc is None:
        pytest.skip("no C compiler on this machine (set CC or install gcc)")
    exe = tmp_path_factory.mktemp("c_host") / "fmi2_host"
    proc = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", f"-I{fmi2_header_dir()}",
                           str(HERE / "c_host" / "fmi2_host.c"), "-o", str(exe), "-ldl"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe


@pytest.fixture(scope="module")
def python_preload(tmp_path_factory):
    """hosts/python_preload.c compiled as README says (None if there is no shared libpython to go with it)."""
    from build_native import find_compiler

    cc = find_compiler()
    if cc is None or libpython() is None:
        return None
    lib = tmp_path_factory.mktemp("preload") / "libsftc_python_preload.so"
    proc = subprocess.run([cc, "-shared", "-fPIC", "-Wall", "-Werror", str(HERE.parent / "hosts" / "python_preload.c"),
                           f"-I{sysconfig.get_paths()['include']}", "-o", str(lib)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return lib


def run_host(host, fmu: Path, start: dict, steps: int, outputs, workdir: Path, preload=(), env_extra=None):
    """Extract ``fmu`` into ``workdir`` and run it in the C host; return (CompletedProcess, {output: value})."""
    from fmpy import platform, read_model_description, sharedLibraryExtension

    md = read_model_description(str(fmu))
    unzip = workdir / fmu.stem
    if unzip.exists():
        shutil.rmtree(unzip)
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(unzip)
    variables = {v.name: v for v in md.modelVariables}
    args = []
    for name, value in start.items():
        v = variables[name]
        letter = {"Real": "r", "Integer": "i", "String": "s"}[v.type]
        args.append(f"{letter}:{v.valueReference}={value!r}" if letter == "r" else f"{letter}:{v.valueReference}={value}")
    library = unzip / "binaries" / platform / f"{md.coSimulation.modelIdentifier}{sharedLibraryExtension}"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_PRELOAD")}
    if preload:
        env["LD_PRELOAD"] = " ".join(str(p) for p in preload)
    env.update(env_extra or {})
    cmd = [str(host), str(library), md.guid, (unzip / "resources").as_uri(), repr(H), str(steps), *args, "--",
           *(str(variables[o].valueReference) for o in outputs)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=workdir, env=env, timeout=120)
    by_vr = {int(vr): float(x) for vr, x in (line.split() for line in proc.stdout.splitlines() if line.strip())}
    return proc, {o: by_vr.get(variables[o].valueReference) for o in outputs}


def test_without_the_preload_a_c_host_cannot_load_a_pythonfmu_fmu(host, built_fmus, tmp_path):
    proc, _ = run_host(host, built_fmus["plant_maccepa"], {}, 1, ("phi_o",), tmp_path)
    assert proc.returncode == 3
    assert "undefined symbol: _Py_NoneStruct" in proc.stderr


def test_libpython_alone_runs_an_fmu_that_loads_no_scipy(host, built_fmus, tmp_path):
    if libpython() is None:
        pytest.skip("this Python is linked statically (Py_ENABLE_SHARED = 0): there is no libpython to preload")
    start, steps, outputs, physical = CASES["plant_maccepa"]
    proc, got = run_host(host, built_fmus["plant_maccepa"], start, steps, outputs, tmp_path, preload=[libpython()])
    assert proc.returncode == 0, proc.stderr
    assert physical(got), got


@pytest.mark.parametrize("name", sorted(CASES))
def test_fmu_loads_and_steps_in_the_c_host(host, python_preload, built_fmus, tmp_path, name):
    from fmpy import simulate_fmu

    if name not in built_fmus:
        pytest.skip(f"{name} was not built (no C compiler)")
    if name not in NATIVE and libpython() is None:
        pytest.skip("this Python is linked statically (Py_ENABLE_SHARED = 0): there is no libpython to preload; "
                    "run the Python FMUs with a Python built with --enable-shared")
    start, steps, outputs, physical = CASES[name]
    preload = [] if name in NATIVE else [libpython(), python_preload]  # the native FMUs need no Python
    proc, got = run_host(host, built_fmus[name], start, steps, outputs, tmp_path, preload)
    assert proc.returncode == 0, proc.stderr
    assert physical(got), got
    ref = simulate_fmu(str(built_fmus[name]), stop_time=steps * H, step_size=H, output_interval=H,
                       start_values=start, output=list(outputs))
    for o in outputs:  # fmpy steps by differences of times, which differ from h = 1e-3 in the last bits
        assert got[o] == pytest.approx(float(ref[o][-1]), rel=1e-12, abs=1e-15), o


def test_a_missing_requirement_is_an_instantiation_error_in_the_c_host(host, python_preload, built_fmus, tmp_path):
    """A too-old numpy shadowing the real one: fmi2Instantiate returns NULL with the requirement message, no crash."""
    if libpython() is None:
        pytest.skip("this Python is linked statically: no libpython to preload")
    fake = tmp_path / "shadow" / "numpy"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text('__version__ = "1.2.0"\n')
    proc, _ = run_host(host, built_fmus["observer_maccepa"], {}, 1, ("P_hat",), tmp_path,
                       [libpython(), python_preload], env_extra={"PYTHONPATH": str(fake.parent)})
    assert proc.returncode == 4, proc.stderr  # fmi2Instantiate returned NULL
    assert "observer_maccepa.fmu needs numpy>=1.24 but version 1.2.0 is installed" in proc.stderr
    assert "pythonfmu deploy -f observer_maccepa.fmu" in proc.stderr
