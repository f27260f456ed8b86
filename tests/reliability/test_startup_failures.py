"""An FMU that cannot start: the run fails with the FMU's own reason, never with a crash.

A filterpy older than the observer FMUs need (``sftc_fmu.requirements``), put
on ``PYTHONPATH`` in front of the real one, makes the observer's
``fmi2Instantiate`` return NULL. The master then has no instance to
terminate or free (``fmi2Terminate(NULL)`` crashed the process with SIGSEGV
before), so it reports the FMU and the package and ends ``summary.json``
as ``failed``. Each case runs in a child process, because a crash would take
the test runner with it.
"""
import json
import os
import subprocess
import sys

import pytest

NEEDS = "observer_maccepa.fmu needs filterpy>=2.0.0 but version 1.0.0 is installed"


@pytest.fixture
def old_filterpy(tmp_path):
    """A folder holding a filterpy 1.0.0 (too old for the observers)."""
    fake = tmp_path / "shadow" / "filterpy"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text('__version__ = "1.0.0"\n')
    return fake.parent


def _env(root, shadow):
    """The environment with the old filterpy in front of the real one, then the project."""
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(shadow), str(root)])}


def test_missing_requirement_through_the_command_line(built_fmus, root, tmp_path, old_filterpy):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "orchestrator", "run", "scenarios/maccepa_fig5.toml", "--out", str(out),
                           "--stop-time", "0.05", "--quiet"], cwd=root, env=_env(root, old_filterpy),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode in (1, 2), (proc.returncode, proc.stderr[-2000:])  # 139 / -11 was the crash
    assert "component 'observer': could not instantiate" in proc.stderr and NEEDS in proc.stderr
    assert "Traceback" not in proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and NEEDS in summary["error"]
    assert (summary["steps"], summary["error_type"]) == (0, "FmuError")


def test_missing_requirement_through_the_python_api(built_fmus, root, tmp_path, old_filterpy):
    """``FmuInstance`` alone and ``Master(...).run()``: an ``FmuError`` each, then a clean exit."""
    out = tmp_path / "out"
    code = f"""
import sys
from orchestrator.engine.fmu import FmuInstance
from orchestrator.engine.master import Master
from orchestrator.errors import FmuError
from orchestrator.system.scenario import load_scenario
inst = FmuInstance("observer", {str(built_fmus["observer_maccepa"])!r})
try:
    inst.instantiate()
except FmuError as exc:
    print("instance:", exc)
inst.close()
inst.close()
try:
    Master(load_scenario("scenarios/maccepa_fig5.toml", stop_time=0.05)).run({str(out)!r}, progress=False)
except FmuError as exc:
    print("master:", exc)
"""
    proc = subprocess.run([sys.executable, "-c", code], cwd=root, env=_env(root, old_filterpy), capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert proc.stdout.count(NEEDS) == 2, proc.stdout
    assert "instance: component 'observer': could not instantiate" in proc.stdout
    assert "master: component 'observer': could not instantiate" in proc.stdout
    assert json.loads((out / "summary.json").read_text())["status"] == "failed"
