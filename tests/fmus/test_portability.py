"""Our FMUs in someone else's Python: requirements carried in resources/, checked at instantiation, coexistence.

* ``resources/requirements.txt`` of each FMU names exactly the third-party
  distributions its code imports when the FMU is instantiated (pythonfmu
  always, numpy/scipy/filterpy for the Kalman filters), with the minimum
  versions of pyproject.toml;
* a too-old or missing package is an instantiation error whose log message
  names the FMU, the package, the version found and required, and the fix;
  the importer's process goes on (no crash);
* two of our FMUs and a third-party pythonfmu FMU (built here from a tiny
  script that ships its own top-level module called ``sftc_core``) are alive
  and stepping in one process, each computing with its own code.
"""
import json
import shutil
import subprocess
import sys
import textwrap
import tomllib
import zipfile

import pytest

PY = sys.executable

# The third-party distributions an FMU's own code imports from instantiation to its first step, in a fresh
# interpreter: a wrapped __import__ records every top-level import made from a file inside the extracted FMU.
_IMPORTS = r"""
import builtins, json, os, sys, importlib.metadata as md
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path = sys.argv[1]
unzip = os.path.realpath(extract(path))
direct = set()


real_import = builtins.__import__


def recording_import(name, globals=None, locals=None, fromlist=(), level=0):
    if level == 0 and globals and os.path.realpath(globals.get("__file__") or "").startswith(unzip):
        direct.add(name.split(".")[0])
    return real_import(name, globals, locals, fromlist, level)


builtins.__import__ = recording_import
model = read_model_description(path)
fmu = FMU2Slave(guid=model.guid, unzipDirectory=unzip, modelIdentifier=model.coSimulation.modelIdentifier,
                instanceName="probe")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
fmu.terminate()
fmu.freeInstance()
d = md.packages_distributions()
print(json.dumps(sorted({dist.lower() for m in direct for dist in d.get(m, [])})))
sys.stdout.flush()
# everything this probe checks has been printed: skip the interpreter's teardown, which checks nothing
os._exit(0)
"""


def _requirements(fmu) -> dict:
    from sftc_fmu.requirements import parse_requirement

    with zipfile.ZipFile(fmu) as zf:
        text = zf.read("resources/requirements.txt").decode()
    return dict(parse_requirement(line) for line in text.splitlines() if line and not line.startswith("#"))


_FILTERS = {"pythonfmu", "numpy", "filterpy", "scipy"}


@pytest.mark.parametrize("name, expected, declared", [
    ("plant_maccepa", {"pythonfmu"}, {"pythonfmu"}),
    ("controller_maccepa", {"pythonfmu"}, {"pythonfmu"}),
    # the pretension UKF is the project's own (sftc_core/ukf_pretension.py) and imports no third-party package;
    # the FMU still declares the filter packages (registry KALMAN_FILTER_PACKAGES), which the requirement-check
    # tests use it for: a superset, never a missing one
    ("observer_maccepa", {"pythonfmu"}, _FILTERS),
    ("observer_spea_unit", {"pythonfmu", "numpy", "filterpy"}, _FILTERS),
])
def test_requirements_txt_names_what_the_fmu_imports(built_fmus, tmp_path, name, expected, declared):
    """Imported directly: pythonfmu, and numpy + filterpy for the EKF; scipy is listed because filterpy imports it."""
    reqs = _requirements(built_fmus[name])
    proc = subprocess.run([PY, "-c", _IMPORTS, str(built_fmus[name])], capture_output=True, text=True, cwd=tmp_path,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    direct = set(json.loads(proc.stdout.strip().splitlines()[-1]))
    assert direct == expected
    assert set(reqs) == declared


def test_requirement_versions_are_pyprojects(root, built_fmus):
    from sftc_fmu.requirements import MINIMUM_VERSIONS, parse_requirement

    deps = dict(parse_requirement(d) for d in tomllib.loads((root / "pyproject.toml").read_text())["project"]["dependencies"])
    for name, version in MINIMUM_VERSIONS.items():
        assert deps[name][0] == (">=", version), name  # the lower bound (an upper bound may follow)
    import pythonfmu

    assert _requirements(built_fmus["observer_maccepa"])["pythonfmu"] == [(">=", pythonfmu.__version__), ("<", "0.8")]


def test_version_comparison():
    from sftc_fmu.requirements import _satisfies, version_tuple

    assert version_tuple("1.26.4") == (1, 26, 4) and version_tuple("2.0.0rc1") == (2, 0, 0)
    assert _satisfies((1, 24), ">=", (1, 24, 0)) and not _satisfies((1, 23, 5), ">=", (1, 24))
    assert _satisfies((0, 7, 0), "<", (0, 8)) and not _satisfies((0, 8, 1), "<", (0, 8))


_INSTANTIATE = r"""
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path = sys.argv[1]
log = []
model = read_model_description(path)
fmu = FMU2Slave(guid=model.guid, unzipDirectory=extract(path), modelIdentifier=model.coSimulation.modelIdentifier,
                instanceName="obs")
fmu.fmiCallLogger = None
import fmpy.fmi2 as f
cb = f.fmi2CallbackFunctions()
cb.logger = f.fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: log.append((status, msg.decode())))
cb.allocateMemory = f.fmi2CallbackAllocateMemoryTYPE(f.calloc)
cb.freeMemory = f.fmi2CallbackFreeMemoryTYPE(f.free)
cb.stepFinished = f.fmi2StepFinishedTYPE()
try:
    fmu.instantiate(callbacks=cb, loggingOn=True)
    outcome = "instantiated"
except Exception as exc:
    outcome = str(exc)
print(json.dumps({"outcome": outcome, "log": log}))
"""


@pytest.mark.parametrize("package, fake, found", [
    ("filterpy", '__version__ = "1.0.0"\n', "version 1.0.0 is installed"),
    ("scipy", 'raise ModuleNotFoundError("No module named \'scipy\'", name="scipy")\n',
     "it is not installed (ModuleNotFoundError: No module named 'scipy')"),
])
def test_a_missing_or_old_package_is_an_fmi_error_not_a_crash(built_fmus, tmp_path, package, fake, found):
    shadow = tmp_path / "shadow" / package
    shadow.mkdir(parents=True)
    (shadow / "__init__.py").write_text(fake)
    env = {"PYTHONPATH": str(shadow.parent), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run([PY, "-c", _INSTANTIATE, str(built_fmus["observer_spea_unit"])], capture_output=True,
                          text=True, cwd=tmp_path, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr  # the importer's process survives
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["outcome"] == "Failed to instantiate model"
    messages = " ".join(m for status, m in out["log"] if status >= 3)  # fmi2Error or fmi2Fatal
    spec = {"filterpy": "filterpy>=2.0.0", "scipy": "scipy>=1.13.1"}[package]
    assert f"observer_spea_unit.fmu needs {spec} but {found}" in messages
    assert "pythonfmu deploy -f observer_spea_unit.fmu" in messages
    assert f"-m pip install '{spec}'" in messages


_THIRD_PARTY = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real
from sftc_core import GAIN   # the third party's own module, named like ours before bundling


class Gain(Fmi2Slave):
    author = "someone else"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = GAIN * self.u
        return True
'''

_COEXIST = r"""
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
paths = json.loads(sys.argv[1])
fmus = {}
for name, path in paths.items():
    md = read_model_description(path)
    f = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    f.instantiate()
    f.vr = {v.name: v.valueReference for v in md.modelVariables}
    fmus[name] = f
plant, ctrl, gain = fmus["plant_maccepa"], fmus["controller_maccepa"], fmus["gain"]
plant.setReal([plant.vr["phi_i_0"]], [0.1])
ctrl.setReal([ctrl.vr["phi_o_d"]], [0.5235987755982988])
for f in fmus.values():
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
for k in range(200):   # interleaved: all three instances alive in this process
    gain.setReal([gain.vr["u"]], [float(k)])
    for f in fmus.values():
        f.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
out = {"phi_o": plant.getReal([plant.vr["phi_o"]])[0], "alpha_d": ctrl.getReal([ctrl.vr["alpha_d"]])[0],
       "y": gain.getReal([gain.vr["y"]])[0], "modules": sorted(m for m in sys.modules if m.startswith("sftc"))}
print(json.dumps(out))
"""


def test_our_fmus_and_a_third_party_pythonfmu_fmu_coexist_in_one_process(built_fmus, tmp_path):
    from sftc_core.blocks.controller_maccepa import MaccepaControllerBlock
    from sftc_core.maccepa import MaccepaParams, MaccepaPlant

    src = tmp_path / "src"
    src.mkdir()
    (src / "gain.py").write_text(textwrap.dedent(_THIRD_PARTY))
    (src / "sftc_core.py").write_text("GAIN = 3.0\n")
    # built in its own process, as its author would: this process has our sftc_core imported
    proc = subprocess.run([PY, "-m", "pythonfmu", "build", "-f", "gain.py", "sftc_core.py", "-d", str(tmp_path)],
                          capture_output=True, text=True, cwd=src, timeout=120)
    assert proc.returncode == 0, proc.stderr
    (gain,) = tmp_path.glob("*.fmu")  # named after the class: Gain.fmu
    paths = {"plant_maccepa": str(built_fmus["plant_maccepa"]), "controller_maccepa": str(built_fmus["controller_maccepa"]),
             "gain": str(gain)}
    proc = subprocess.run([PY, "-c", _COEXIST, json.dumps(paths)], capture_output=True, text=True, cwd=tmp_path,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    # the third party's FMU uses its own sftc_core (GAIN = 3): y = 3 u with u = 199 in the last step
    assert out["y"] == 3.0 * 199
    # ours use their bundled cores: the same numbers as the core computed here without FMI
    plant = MaccepaPlant(MaccepaParams(), (0.0, 0.1, 0.0, 0.0))
    for _ in range(200):
        plant.step(1e-3, 0.0, 0.0, 3.8e-3)
    assert out["phi_o"] == plant.state[0]
    ctrl = MaccepaControllerBlock()
    ctrl.phi_o_d = 0.5235987755982988
    ctrl.initialize(0.0)
    for k in range(200):
        ctrl.do_step(k * 1e-3, 1e-3)
    assert out["alpha_d"] == pytest.approx(ctrl.alpha_d, rel=1e-12)
    assert "sftc_core" in out["modules"]  # the third party's
    assert any(m.startswith("sftc_core_plant_maccepa_") for m in out["modules"])
    assert any(m.startswith("sftc_core_controller_maccepa_") for m in out["modules"])


_TWO_VERSIONS = r"""
import json, sys
from fmpy import simulate_fmu
out = [float(simulate_fmu(p, stop_time=0.5, step_size=1e-3, start_values={"phi_i_0": 0.1}, output=["phi_o"])["phi_o"][-1])
       for p in sys.argv[1:]]
print(json.dumps(out))
"""


def test_two_versions_of_one_fmu_each_run_their_own_code_in_one_process(built_fmus, root, tmp_path):
    """plant_maccepa built from a copy of the sources with another default mu_v, loaded after ours in one process."""
    copy = tmp_path / "v2"
    for item in ("sftc_core", "sftc_fmu", "fmus", "fmu_build", *(p.name for p in root.glob("*.py"))):  # the build code
        (shutil.copytree if (root / item).is_dir() else shutil.copy)(root / item, copy / item)
    maccepa = copy / "sftc_core" / "maccepa.py"
    text = maccepa.read_text()
    maccepa.write_text(text.replace("viscous: float = 0.2", "viscous: float = 2.0"))
    proc = subprocess.run([PY, "build_fmus.py", "--only", "plant_maccepa", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, cwd=copy, timeout=300)
    assert proc.returncode == 0, proc.stderr
    v2 = tmp_path / "out" / "plant_maccepa.fmu"
    runs = {}
    for order in ((built_fmus["plant_maccepa"], v2), (v2,)):
        proc = subprocess.run([PY, "-c", _TWO_VERSIONS, *map(str, order)], capture_output=True, text=True,
                              cwd=tmp_path, timeout=120)
        assert proc.returncode == 0, proc.stderr
        runs[len(order)] = json.loads(proc.stdout.strip().splitlines()[-1])
    ours_then_v2, v2_alone = runs[2], runs[1][0]
    assert ours_then_v2[1] == v2_alone  # v2 in the same process as ours computes what it computes alone
    assert ours_then_v2[0] != ours_then_v2[1]  # and not with our code (10x the input friction: another response)
