"""The master's FMI 3.0 specifics: ``fmi3DoStep`` ending the run, and ``--fmi 3`` choosing the FMI 3.0 builds.

An FMI 3.0 FMU that ends the run from ``fmi3DoStep``: terminateSimulation (the FMU's own end), and an early
return not allowed (an error).

The master instantiates FMI 3.0 FMUs with ``eventModeUsed = false`` and
``earlyReturnAllowed = false`` (fmpy's defaults). The test-only C FMU
``rel_stop`` (tests/fixtures/stop_fmu3.c) drives the Python MACCEPA plant's
interaction torque (a mixed FMI 2.0/3.0 system) and, in the step from
``stop_at`` = 5 ms, returns ``fmi3OK`` with ``terminateSimulation`` set
(``request`` = 0) or with ``earlyReturn`` set (``request`` = 1).
``terminateSimulation`` ends the run normally, as fmpy does: the step to 6 ms
completes for every component, its row is kept (7 rows, t = 0 ... 6 ms), and
the summary says "completed" and who ended it, with the FMU's message. An
early return stops the run at t = 5 ms with :class:`FmuTerminated` naming the
component, the FMU file, the flag and the time, the FMU's own message, and
results.csv holds the six rows t = 0 ... 5 ms completed before. Both through
fmpy's loaded entry points and its public methods.

``--fmi 3`` (orchestrator/system/fmi_version.py) swaps each component for its
build in build/fmus3/ (after ``--native``), keeps an explicit ``--fmu`` swap and
names a missing build with the command that makes it.
"""
from pathlib import Path

import numpy as np
import pandas as pd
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


EARLY_RETURN = (r"returned early at lastSuccessfulTime = 0\.005 s \(earlyReturn = true\) although the master "
                r"instantiated it with earlyReturnAllowed = false; the FMU reports: rel_stop: returning early at "
                r"t = 0\.005 s; the run stops at t = 0\.005 s, its results up to then are kept; the FMU does not "
                r"follow the FMI 3\.0 standard here")


@pytest.mark.parametrize("call_path", ["direct", "public"])
def test_an_fmi3_step_that_returns_early_stops_the_run_with_the_fmus_reason(stop_system, tmp_path, monkeypatch,
                                                                            call_path):
    from orchestrator.engine import fmpy_calls

    if call_path == "public":
        monkeypatch.setattr(fmpy_calls, "private_functions", lambda fmu, names=None: None)
    master = Master(load_scenario(stop_system(1)))
    assert master.fmus["fault"].fmi3 and not master.fmus["plant"].fmi3
    with pytest.raises(FmuTerminated, match=r"component 'fault' \(rel_stop\.fmu\): fmi3DoStep from t = 0\.005 s "
                                            r"over 0\.001 s " + EARLY_RETURN) as info:
        master.run(tmp_path / "out", progress=False)
    assert master.fmus["fault"].call_path == call_path
    assert (info.value.component, info.value.time) == ("fault", 0.005)
    _, summary = check_results_complete(tmp_path / "out", expected_rows=6)
    assert (summary["status"], summary["error_type"], summary["component"]) == ("failed", "FmuTerminated", "fault")


@pytest.mark.parametrize("call_path", ["direct", "public"])
def test_an_fmi3_step_that_sets_terminate_simulation_ends_the_run_normally_with_its_row(stop_system, tmp_path,
                                                                                       monkeypatch, call_path):
    """The step from 5 ms completes for every component; the rows t = 0 ... 6 ms, every output read at 6 ms among
    them, equal bit for bit those of a plain run to 6 ms with the end moved away (stop_at = 1 s)."""
    from orchestrator.engine import fmpy_calls

    if call_path == "public":
        monkeypatch.setattr(fmpy_calls, "private_functions", lambda fmu, names=None: None)
    master = Master(load_scenario(stop_system(0)))
    result = master.run(tmp_path / "out", progress=False)
    assert master.fmus["fault"].call_path == call_path
    df, summary = check_results_complete(tmp_path / "out", expected_rows=7)  # t = 0 ... 6 ms
    assert (summary["status"], summary["steps"], summary["time_reached"]) == ("completed", 6, 0.006)
    assert summary["end"] == "ended by fault at t = 0.006 s: rel_stop: the end of the experiment at t = 0.005 s"
    assert summary["ended_by"] == {"component": "fault", "time": 0.006,
                                   "message": "rel_stop: the end of the experiment at t = 0.005 s"}
    plain = Master(load_scenario(stop_system(0), ["fault.stop_at=1.0"], stop_time=0.006)).run(tmp_path / "plain",
                                                                                             progress=False)
    assert plain.summary["status"] == "completed" and "end" not in plain.summary
    assert list(df.columns) == list(pd.read_csv(plain.results).columns)
    assert np.array_equal(df.to_numpy(), pd.read_csv(plain.results).to_numpy())
    assert result.results == tmp_path / "out" / "results.csv"


def test_run_native_fmi3_runs_every_component_as_its_fmi3_build_and_equals_the_fmi2_run(root, built_fmus,
                                                                                        built_fmus3, tmp_path):
    """``run --native --fmi 3`` takes each component's native twin from build/fmus3/ (the summary names each FMU
    and its FMI version) and equals ``run --native`` bit for bit (the same C code: see tests/interop/test_fmi3.py)."""
    import json

    from conftest import results_table
    from orchestrator.cli import main

    fig5 = str(root / "scenarios" / "maccepa_fig5.toml")
    for name, flags in (("fmi2", []), ("fmi3", ["--fmi", "3"])):
        assert main(["run", fig5, "--native", *flags, "--stop-time", "0.2", "--quiet", "--out",
                     str(tmp_path / name)]) == 0
    fmus = json.loads((tmp_path / "fmi3" / "summary.json").read_text())["fmus"]
    assert {c: (f["path"], f["fmi_version"]) for c, f in fmus.items()} == {
        c: (str(built_fmus3[m].resolve()), "3.0") for c, m in
        (("plant", "plant_maccepa_c"), ("observer", "observer_maccepa_c"), ("controller", "controller_maccepa_c"),
         ("scenario", "scenario_maccepa_c"))}
    (columns2, values2), (columns3, values3) = (results_table(tmp_path / n / "results.csv") for n in ("fmi2", "fmi3"))
    assert columns3 == columns2 and values2.shape == (201, len(columns2))
    assert np.array_equal(values3, values2)


def test_fmi3_keeps_an_explicit_fmu_swap_and_names_a_missing_fmi3_build(root, built_fmus, built_fmus3,
                                                                        monkeypatch):
    from orchestrator.errors import ScenarioError
    from orchestrator.system import fmi_version
    from orchestrator.system.fmi_version import fmi3_build, use_fmi3_fmus

    assert fmi3_build(Path("build/fmus/plant_maccepa.fmu")) == Path("build/fmus3/plant_maccepa.fmu")
    fig5 = root / "scenarios" / "maccepa_fig5.toml"
    python_plant = built_fmus["plant_maccepa"]
    sc = load_scenario(fig5, fmus=[f"plant={python_plant}"])
    from orchestrator.system.native import use_native_fmus

    use_native_fmus(sc)
    swaps = use_fmi3_fmus(sc)
    assert sorted(swaps) == ["controller", "observer", "scenario"]  # the --fmu plant stays the FMI 2.0 Python plant
    assert sc.fmus["plant"] == python_plant and sc.fmu_origins["controller"] == "--fmi 3"
    monkeypatch.setattr(fmi_version, "FOLDER_SUFFIX", "_without_fmi3")  # a folder that holds no FMI 3.0 build
    with pytest.raises(ScenarioError, match=r"--fmi 3: maccepa\.ssd has no FMI 3\.0 build for component 'plant': "
                                            r".*build/fmus_without_fmi3/plant_maccepa\.fmu is not there; .*Build them with "
                                            r"`python3 build_fmus\.py --fmi 3`"):
        use_fmi3_fmus(load_scenario(fig5))


def test_sweep_fmi3_passes_each_run_the_fmi3_builds_and_keeps_a_campaigns_own_swap(root, built_fmus, built_fmus3):
    from orchestrator.system.fmi_version import fmi3_run_overrides

    fig5 = root / "scenarios" / "maccepa_fig5.toml"
    names = {"plant": "plant_maccepa", "observer": "observer_maccepa", "controller": "controller_maccepa",
             "scenario": "scenario_maccepa"}
    assert fmi3_run_overrides(fig5, native=True) == [f"{c}={built_fmus3[m + '_c']}" for c, m in names.items()]
    assert fmi3_run_overrides(fig5) == [f"{c}={built_fmus3[m]}" for c, m in names.items()]
    own = f"plant={built_fmus['plant_maccepa']}"
    assert fmi3_run_overrides(fig5, [own], native=True) == [own] + [
        f"{c}={built_fmus3[m + '_c']}" for c, m in names.items() if c != "plant"]


@pytest.mark.long
def test_a_sweep_through_the_fmi3_builds_gives_the_fmi2_sweeps_table(root, built_fmus, built_fmus3, tmp_path):
    """``sweep --native --fmi 3`` against ``sweep --native``: the 4-run campaign of tests/campaigns/test_sweep.py on Dask,
    every metric of every run equal (each run is bit-identical, tests/interop/test_fmi3.py), the failed run failing
    alike; each run's summary names FMI 3.0 FMUs."""
    import json

    import pandas as pd

    from orchestrator.campaigns.sweep import run_sweep
    from test_sweep import FOUR_RUNS, _campaign, _check_table

    campaign = _campaign(tmp_path, root, FOUR_RUNS)
    tables = {}
    for fmi in (2, 3):
        res = run_sweep(campaign, tmp_path / f"fmi{fmi}", workers=2, progress=False, native=True, fmi=fmi, plot=False)
        tables[fmi] = _check_table(res)
    summary = json.loads((tmp_path / "fmi3" / "runs" / "run_0000" / "summary.json").read_text())
    assert {f["fmi_version"] for f in summary["fmus"].values()} == {"3.0"}
    pd.testing.assert_frame_equal(tables[3].drop(columns="wall_time"), tables[2].drop(columns="wall_time"))
