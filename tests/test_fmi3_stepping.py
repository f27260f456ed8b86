"""An FMI 3.0 FMU that ends the run from ``fmi3DoStep``: terminateSimulation, and an early return not allowed.

The master instantiates FMI 3.0 FMUs with ``eventModeUsed = false`` and
``earlyReturnAllowed = false`` (fmpy's defaults). The test-only C FMU
``rel_stop`` (tests/fixtures/stop_fmu3.c) drives the Python MACCEPA plant's
interaction torque (a mixed FMI 2.0/3.0 system) and, in the step from
``stop_at`` = 5 ms, returns ``fmi3OK`` with ``terminateSimulation`` set
(``request`` = 0) or with ``earlyReturn`` set (``request`` = 1). Either way the
run stops at t = 5 ms with :class:`FmuTerminated` naming the component, the FMU
file, the flag and the time, the FMU's own message, and results.csv holds the
six rows t = 0 ... 5 ms completed before (the step from 5 ms did not complete for
every component), through fmpy's loaded entry points and its public methods.
"""
import pytest

from orchestrator.engine.master import Master
from orchestrator.errors import FmuTerminated
from orchestrator.system.scenario import load_scenario
from test_run_failures import check_results_complete


@pytest.fixture
def stop_system(built_fmus, stop_fmu3, tmp_path):
    """``make(request)``: the scenario of a MACCEPA system whose torque comes from ``rel_stop``."""
    from conftest import _fault_system

    _fault_system(built_fmus, stop_fmu3, tmp_path)

    def make(request: int):
        path = tmp_path / f"stop_{request}.toml"
        path.write_text(f'system = "fault.ssd"\n[experiment]\nstop_time = 0.02\n[parameters.fault]\nrequest = {request}\n')
        return path
    return make


MESSAGES = {
    0: r"asked to end the simulation \(terminateSimulation = true\); the FMU reports: rel_stop: the end of the "
       r"experiment at t = 0\.005 s; the run stops at t = 0\.005 s, its results up to then are kept; the FMU's log "
       r"above says why",
    1: r"returned early at lastSuccessfulTime = 0\.005 s \(earlyReturn = true\) although the master instantiated it "
       r"with earlyReturnAllowed = false; the FMU reports: rel_stop: returning early at t = 0\.005 s; the run stops "
       r"at t = 0\.005 s, its results up to then are kept; the FMU does not follow the FMI 3\.0 standard here",
}


@pytest.mark.parametrize("call_path", ["direct", "public"])
@pytest.mark.parametrize("request_", [0, 1], ids=["terminateSimulation", "earlyReturn"])
def test_an_fmi3_step_that_ends_the_run_stops_it_with_the_fmus_reason(stop_system, tmp_path, monkeypatch, request_,
                                                                      call_path):
    from orchestrator.engine import fmpy_calls

    if call_path == "public":
        monkeypatch.setattr(fmpy_calls, "private_functions", lambda fmu, names=None: None)
    master = Master(load_scenario(stop_system(request_)))
    assert master.fmus["fault"].fmi3 and not master.fmus["plant"].fmi3
    with pytest.raises(FmuTerminated, match=r"component 'fault' \(rel_stop\.fmu\): fmi3DoStep from t = 0\.005 s "
                                            r"over 0\.001 s " + MESSAGES[request_]) as info:
        master.run(tmp_path / "out", progress=False)
    assert master.fmus["fault"].call_path == call_path
    assert (info.value.component, info.value.time) == ("fault", 0.005)
    _, summary = check_results_complete(tmp_path / "out", expected_rows=6)
    assert (summary["status"], summary["error_type"], summary["component"]) == ("failed", "FmuTerminated", "fault")
