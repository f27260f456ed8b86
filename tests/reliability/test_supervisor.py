"""A run outlives its FMUs: ``run`` under the supervisor, with a C FMU that segfaults, exits, aborts or hangs.

Before, a native FMU that segfaulted or called ``exit(3)`` in ``fmi2DoStep`` ended
the run with rc -11 or 3, the summary "running" and no line naming the FMU; one
that hung could only be killed. ``rel_crash`` (tests/fixtures/crash_fmu.c) does
what ``REL_CRASH`` says, in the first ``fmi2DoStep`` at or after its
``fail_time`` of 0.05 s, in the first ``fmi2GetReal`` after its time reached it
(the get after the step from 0.049 s: at t = 0.05 s, which the breadcrumb
gives as that step's time + h) or in ``fmi2Instantiate``. Every run is a real
``python -m orchestrator run`` with its own ``TMPDIR``, which must be empty
afterwards (the FMUs the child extracted are removed by the supervisor).

Why 51 rows: the failing step is k = 50 (t = 0.05 s, the first with
t + h/2 >= fail_time), and under Gauss-Seidel the row of t_k is written before
the components step, so the rows of t_0 ... t_50 are in the file.
"""
import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from conftest import _c_fixture, _fault_system
from orchestrator.system.systems import MACCEPA_COMPONENTS

ROWS = 51
NO_TERMINATE = "the other components got no fmi2Terminate (their process was ended)"


@pytest.fixture(scope="module")
def crash_fmu(tmp_path_factory):
    """The test-only C FMU ``rel_crash`` (tests/fixtures/crash_fmu.c)."""
    return _c_fixture(tmp_path_factory, "rel_crash", "crash_fmu", fmi=2)


@pytest.fixture
def crash_scenario(built_fmus, crash_fmu, tmp_path):
    """A 0.2 s MACCEPA run of the native twins whose interaction torque comes from ``rel_crash`` (component
    ``fault``). Native, so that no component's own start-up (a Python FMU imports numpy and scipy in
    fmi2Instantiate, seconds on a loaded machine) comes near the tests' call timeout of 0.5 s."""
    _fault_system({name: built_fmus[f"{name}_c"] for name in MACCEPA_COMPONENTS.values()}, crash_fmu, tmp_path)
    path = tmp_path / "crash.toml"
    path.write_text('system = "fault.ssd"\n[experiment]\nstop_time = 0.2\n')
    return path


def start(root, tmp_path, args, crash=None):
    """``python -m orchestrator run ARGS --quiet`` with ``REL_CRASH=crash`` and TMPDIR ``tmp_path/tmp``."""
    tmp = tmp_path / "tmp"
    tmp.mkdir(exist_ok=True)
    env = dict(os.environ, TMPDIR=str(tmp))
    env.pop("REL_CRASH", None)
    if crash:
        env["REL_CRASH"] = crash
    return subprocess.Popen([sys.executable, "-m", "orchestrator", "run", *map(str, args), "--quiet"], cwd=root,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def ended(proc, out, tmp_path, rc, line, status, rows):
    """``rc``, stderr the one line ``error: <line>``, the summary ``status`` with that error and ``rows`` rows,
    the results readable up to them, nothing left in TMPDIR; the summary."""
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == rc, stderr
    assert stderr.strip().splitlines() == [f"error: {line}"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == status and summary["rows"] == rows and summary["supervised"] is True
    assert line.startswith(summary["error"])
    if rows:
        df = pd.read_csv(out / "results.csv")
        assert len(df) == rows and not df.isna().any().any()
    assert list((tmp_path / "tmp").iterdir()) == []
    return summary


def _wait_for_rows(proc, csv, rows, timeout=120.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        assert proc.poll() is None, proc.communicate()
        if csv.is_file() and csv.read_bytes().count(b"\n") > rows:
            return
        time.sleep(0.02)
    pytest.fail(f"{csv} did not reach {rows} rows in {timeout} s")


CRASHES = {  # REL_CRASH: what the line says happened, the summary's error type
    "segv:doStep": ("crashed (SIGSEGV) in fmi2DoStep at t = 0.05 s", "FmuCrashed"),
    "exit:doStep": ("exited with 3 in fmi2DoStep at t = 0.05 s", "FmuCrashed"),
    "abort:doStep": ("crashed (SIGABRT) in fmi2DoStep at t = 0.05 s", "FmuCrashed"),
    "segv:getReal": ("crashed (SIGSEGV) in fmi2GetReal at t = 0.05 s", "FmuCrashed"),
    "segv:instantiate": ("crashed (SIGSEGV) in fmi2Instantiate before start", "FmuCrashed"),
    "exit:instantiate": ("exited with 3 in fmi2Instantiate before start", "FmuCrashed"),
    "abort:instantiate": ("crashed (SIGABRT) in fmi2Instantiate before start", "FmuCrashed"),
}
QUICK = ("segv:doStep", "exit:doStep", "abort:instantiate", "segv:getReal")


@pytest.mark.parametrize("crash", [c if c in QUICK else pytest.param(c, marks=pytest.mark.long) for c in CRASHES])
def test_a_crash_inside_an_fmu_ends_the_summary_naming_component_call_and_time(crash_scenario, root, tmp_path, crash):
    out = tmp_path / "out"
    what, error_type = CRASHES[crash]
    in_step = not crash.endswith("instantiate")
    # fmi2GetReal at t = 0.05 s is fault's output after its step from 0.049 s, before the row of 0.05 s: 50 rows
    rows = ROWS - crash.endswith("getReal") if in_step else 0
    kept = f"the {rows} rows before are kept in {out / 'results.csv'}" if in_step else "no row was written"
    summary = ended(start(root, tmp_path, [crash_scenario, "--out", out], crash), out, tmp_path, 2,
                    f"fault {what}; {NO_TERMINATE}; {kept}", "failed", rows)
    assert summary["error_type"] == error_type and summary["component"] == "fault"
    assert summary["failure_time"] == (0.05 if in_step else None)


def test_a_crash_with_junit_writes_one_error_case_naming_the_fmu(crash_scenario, root, tmp_path):
    """``--junit`` on a run whose FMU segfaults: the supervisor writes the JUnit file the child could not, with
    one testcase ``crash::run`` in error, its message the summary's line (component, call, time) and the folder."""
    import junitparser

    out, junit = tmp_path / "out", tmp_path / "junit.xml"
    ended(start(root, tmp_path, [crash_scenario, "--out", out, "--junit", junit], "segv:doStep"), out, tmp_path, 2,
          f"fault crashed (SIGSEGV) in fmi2DoStep at t = 0.05 s; {NO_TERMINATE}; the {ROWS} rows before are kept "
          f"in {out / 'results.csv'}", "failed", ROWS)
    xml = junitparser.JUnitXml.fromfile(str(junit))
    assert (xml.tests, xml.failures, xml.errors) == (1, 0, 1)
    (case,) = [c for suite in xml for c in suite]
    assert case.name == "crash::run"
    assert case.result[0].message == (f"the run failed: fault crashed (SIGSEGV) in fmi2DoStep at t = 0.05 s; "
                                      f"{NO_TERMINATE}; run folder {out}")


@pytest.mark.parametrize("where, at, rows", [("doStep", "fmi2DoStep within call_timeout = 0.5 s at t = 0.05 s", ROWS),
                                             pytest.param("instantiate", "fmi2Instantiate within call_timeout = 0.5 s "
                                                          "before start", 0, marks=pytest.mark.long)])
def test_a_hung_call_is_ended_by_the_call_timeout(crash_scenario, root, tmp_path, where, at, rows):
    """``--call-timeout 0.5``; the same from the scenario's ``[experiment] call_timeout`` in the second case."""
    out = tmp_path / "out"
    args = [crash_scenario, "--out", out, "--call-timeout", "0.5"]
    if where == "instantiate":
        crash_scenario.write_text(crash_scenario.read_text() + "call_timeout = 0.5\n")
        args = args[:3]
    kept = f"the {ROWS} rows before are kept in {out / 'results.csv'}" if rows else "no row was written"
    summary = ended(start(root, tmp_path, args, f"hang:{where}"), out, tmp_path, 2,
                    f"fault did not return from {at}; it was stopped, and {NO_TERMINATE}; {kept}", "failed", rows)
    assert summary["error_type"] == "FmuHung"


@pytest.mark.parametrize("signum, rc, said", [(signal.SIGINT, 130, "interrupted by the user (Ctrl-C)"),
                                              (signal.SIGTERM, 143, "interrupted (SIGTERM)")])
def test_a_signal_during_a_hung_call_ends_the_run_within_1_s(crash_scenario, root, tmp_path, signum, rc, said):
    """No call timeout: the FMU sleeps in fmi2DoStep at t = 0.05 s until the signal; 1 s is the issue's bound (the
    supervisor waits 0.5 s for the call to return, then stops the child)."""
    out = tmp_path / "out"
    proc = start(root, tmp_path, [crash_scenario, "--out", out], "hang:doStep")
    _wait_for_rows(proc, out / "results.csv", ROWS)
    time.sleep(0.3)
    sent = time.monotonic()
    proc.send_signal(signum)
    proc.wait(timeout=60)
    took = time.monotonic() - sent
    ended(proc, out, tmp_path, rc, f"{said} while fault was in fmi2DoStep at t = 0.05 s, which did not return; it "
                                   f"was stopped, and {NO_TERMINATE}; the {ROWS} rows before are kept in "
                                   f"{out / 'results.csv'}", "interrupted", ROWS)
    assert took < 1.0


def test_no_supervisor_says_so_and_a_normal_run_is_supervised(built_fmus, root, tmp_path):
    """The same 0.05 s Fig. 5 run of the native twins twice: supervised (the summary says so; stderr empty) and with
    --no-supervisor (one note line, the summary says unsupervised); both results byte-identical (51 rows)."""
    fig5 = root / "scenarios" / "maccepa_fig5.toml"
    quiet = ["--stop-time", "0.05", "--native", "--set", "scenario.P_step_times=[]", "--set", "scenario.P_step_values=[]"]
    results = []
    for flags, supervised in (([], True), (["--no-supervisor"], False)):
        out = tmp_path / f"out_{supervised}"
        proc = start(root, tmp_path, [fig5, "--out", out, *quiet, *flags])
        _, stderr = proc.communicate(timeout=120)
        assert proc.returncode == 0, stderr
        summary = json.loads((out / "summary.json").read_text())
        assert summary["supervised"] is supervised and summary["rows"] == ROWS
        assert stderr.splitlines() == ([] if supervised else [
            'note: --no-supervisor: the run is not supervised; if an FMU crashes or exits, the summary stays '
            '"running", and --call-timeout is not applied'])
        results.append((out / "results.csv").read_bytes())
    assert results[0] == results[1]
    assert list((tmp_path / "tmp").iterdir()) == []
