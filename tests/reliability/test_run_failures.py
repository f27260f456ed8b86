"""Failures during a run: the error names component, signal and time, and results.csv keeps every step before.

The failing parts are the test-only FMU ``rel_fault`` (tests/fixtures/fault_fmu.py)
driving the plant's interaction torque, and the paper's own diverging 1 ms loop.
"""
import json
import math

import pandas as pd
import pytest

from orchestrator.errors import DivergenceError, FmuStepError
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario

H = 1e-3


def _run(path, out):
    return Master(load_scenario(path)).run(out, progress=False)


def check_results_complete(out_dir, expected_rows=None):
    """results.csv ends with a newline, every row is complete and the times are t_k = k h without a gap.

    Returns (data frame, summary). ``rows`` of the summary must equal the rows in the file.
    """
    raw = (out_dir / "results.csv").read_bytes()
    assert raw.endswith(b"\n"), "a partial last line"
    df = pd.read_csv(out_dir / "results.csv")
    summary = json.loads((out_dir / "summary.json").read_text())
    assert not df.isna().any().any(), "a row with missing fields"
    assert list(df["time"]) == [k * H for k in range(len(df))]  # the master writes t_0 + k h, here t_0 = 0
    if "rows" in summary:
        assert summary["rows"] == len(df)
    if expected_rows is not None:
        assert len(df) == expected_rows
    return df, summary


def test_fmu_returning_discard_stops_the_run(fault_system, tmp_path):
    with pytest.raises(FmuStepError, match=r"component 'fault' \(rel_fault\.fmu\): fmi2DoStep from t = 0\.005 s over "
                                           r"0\.001 s failed at t = 0\.005 s \(discard: the FMU refused the step\); the "
                                           r"FMU reports: rel_fault: discarding the step at t = 0\.005 s on purpose; the "
                                           r"master does not retry a refused step with a shorter one; check the FMU's "
                                           r"inputs and parameters") as info:
        _run(fault_system("discard"), tmp_path / "out")
    assert (info.value.time, info.value.component) == (0.005, "fault")
    # rows t = 0 .. 5 ms: the row of t_5 is written before the plant and the fault step from t_5
    _, summary = check_results_complete(tmp_path / "out", expected_rows=6)
    assert (summary["status"], summary["error_type"], summary["failure_time"]) == ("failed", "FmuStepError", 0.005)


def test_fmu_warnings_are_shown_once_per_component_and_message_with_a_count(fault_system, tmp_path, capsys):
    """rel_fault in mode "warn" logs fmi2Warning at every step from 5 ms: "output clipped at t = <t> s". The
    steps k = 5 ... 19 of a 20 ms run are 15 warnings, one message (the time masked), shown once, counted 15."""
    from orchestrator.cli.parser import main

    assert main(["run", str(fault_system("warn")), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    err = capsys.readouterr().err.splitlines()
    shown = [line for line in err if line.startswith("warning: component 'fault' (rel_fault.fmu) reports: ")]
    assert shown == ["warning: component 'fault' (rel_fault.fmu) reports: rel_fault: output clipped at t = 0.005 s"]
    assert "warning: component 'fault' (rel_fault.fmu) reported 'rel_fault: output clipped at t = 0.005 s' 15 times " \
           "(numbers in the message may differ)" in err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["fmu_warnings"] == [{"component": "fault", "fmu": "rel_fault.fmu", "count": 15,
                                        "message": "rel_fault: output clipped at t = 0.005 s"}]


def test_python_exception_in_an_fmu_step_is_reported_and_the_process_survives(fault_system, tmp_path):
    """The FMUs' binary turns an escaping exception into fmi2Error with the exception and its traceback.

    fmi2Error, not fmi2Fatal: the exception ended one instance's call cleanly and corrupted nothing else
    (FMI 2.0, 2.1.3), so the master frees the instance; pythonfmu's binary used to crash the process there.
    """
    with pytest.raises(FmuStepError, match=r"component 'fault' \(rel_fault\.fmu\): fmi2DoStep .* failed at t = 0\.005 s "
                                           r"\(error: the FMU instance failed\); the FMU reports: fmi2DoStep: the "
                                           r"slave's do_step raised RuntimeError: rel_fault: exception raised on purpose "
                                           r"at t = 0\.005 s\nTraceback \(most recent call last\):\n  File "
                                           r"\"[^\"]*sftc_rel_fault_\w+\.py\", line \d+, in do_step"):
        _run(fault_system("raise"), tmp_path / "out")
    check_results_complete(tmp_path / "out", expected_rows=6)
    # the same process runs the next simulation to its end (20 steps of 1 ms: rows t = 0 ... 20 ms)
    result = _run(fault_system("none"), tmp_path / "again")
    assert result.summary["status"] == "completed"
    check_results_complete(tmp_path / "again", expected_rows=21)


def test_fmu_returning_error_stops_the_run(error_system, tmp_path):
    """fmi2Error from a C FMU: reported with its log message; fmi2Terminate is skipped (FMI 2.0 forbids it there)."""
    with pytest.raises(FmuStepError, match=r"component 'fault' \(rel_error\.fmu\): fmi2DoStep from t = 0\.005 s over "
                                           r"0\.001 s failed at t = 0\.005 s \(error: the FMU instance failed\); the FMU "
                                           r"reports: rel_error: doStep failed on purpose at t = 0\.005 s; check the "
                                           r"FMU's inputs and parameters at that time"):
        _run(error_system, tmp_path / "out")
    _, summary = check_results_complete(tmp_path / "out", expected_rows=6)
    assert (summary["status"], summary["error_type"], summary["component"]) == ("failed", "FmuStepError", "fault")


@pytest.mark.parametrize("mode, shown", [("nan", "nan"), ("inf", "inf")])
def test_non_finite_value_on_a_connection_stops_the_run(fault_system, tmp_path, mode, shown):
    """The fault's output at t_5 + h = 6 ms is non-finite: the master stops before it reaches plant.tau_int."""
    with pytest.raises(DivergenceError, match=rf"divergence at t = 0\.006 s: fault\.y is {shown}, an output of "
                                              r"rel_fault\.fmu; the closed loop is unstable or an input or parameter "
                                              r"of that FMU was invalid") as info:
        _run(fault_system(mode), tmp_path / "out")
    assert (info.value.component, info.value.signal, info.value.time) == ("fault", "y", 0.006)
    df, summary = check_results_complete(tmp_path / "out", expected_rows=6)
    assert (summary["status"], summary["signal"]) == ("failed", "y")
    assert df["plant.phi_o"].map(math.isfinite).all()


def test_diverging_loop_keeps_every_step_before_the_failure(built_fmus, root, tmp_path):
    """The paper's J_i,d = J_i at 1 ms is unstable (docs/theory/one-ms-configuration.md): it diverges within 5 ms."""
    path = tmp_path / "diverge.toml"
    path.write_text(f'system = "{root}/systems/maccepa.ssd"\n[experiment]\nstop_time = 0.05\n'
                    '[parameters.controller]\nJ_i_d = 1.9e-4\n[parameters.scenario]\nreference = "constant"\n'
                    'ref_offset = 0.3\n')
    with pytest.raises(DivergenceError, match=r"divergence at t = [0-9.e-]+ s: plant\.\w+ = [-0-9.e+]+ rad(/s)? left its "
                                              r"physical range .* declared by plant_maccepa\.fmu; the closed loop is "
                                              r"unstable \(see docs/theory/one-ms-configuration\.md\)") as info:
        _run(path, tmp_path / "out")
    t_fail = info.value.time
    assert 0.0 < t_fail <= 0.005
    df, summary = check_results_complete(tmp_path / "out")
    # the plant's outputs at t_fail were out of range; rows 0 .. t_fail - h are in the file
    assert len(df) == round(t_fail / H)
    assert (summary["status"], summary["error_type"], summary["failure_time"]) == ("failed", "DivergenceError", t_fail)


def test_nan_in_the_outputs_of_a_block_is_refused_by_the_next_block(fault_system, tmp_path):
    """Below the master: every block checks its own inputs; a NaN torque reaching plant_maccepa names the port."""
    from sftc_core.blocks.plant_maccepa import MaccepaPlantBlock
    from sftc_core.errors import ParameterError

    plant = MaccepaPlantBlock()
    plant.initialize(0.0)
    plant.tau_int = math.nan
    with pytest.raises(ParameterError, match=r"plant_maccepa input tau_int is not finite at t = 0\.25 s"):
        plant.do_step(0.25, H)


def test_finite_outputs_whose_sum_overflows_are_not_a_divergence(fault_system, tmp_path):
    """rel_fault's two outputs are 1e308 each: finite, but their sum (the master's quick non-finite check) is inf.
    The master used to look for the non-finite one, found none and crashed with IndexError, leaving the summary
    "running"; now the values pass, and the run fails where something really diverges: the plant, driven by
    1e308 N m."""
    from orchestrator.errors import SimulationError

    path = fault_system("none", "amplitude = 1e308\nlength_before = 1e308\nlength_after = 1e308\n")
    with pytest.raises(SimulationError) as info:
        _run(path, tmp_path / "out")
    assert info.value.component == "plant", info.value
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["error_type"] in ("DivergenceError", "FmuStepError")
