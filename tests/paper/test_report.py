"""metrics.json after `run`, the claims table, and the report builder."""
import json
import re

import numpy as np
import pytest

from orchestrator.analyses.claims import CLAIMS
from orchestrator.analyses.run_metrics import compute_metrics

pytest.importorskip("distributed")


def _synthetic():
    """10 s at 1 ms: P steps 3.8 -> 2.8 mm at 4 s, the alarm rises at 4.2 s and once more (false) at 2 s."""
    t = np.arange(10_000) * 1e-3
    P = np.where(t < 4.0, 3.8e-3, 2.8e-3)
    P_hat = P * 1.01
    alarm = ((t >= 4.2) & (t < 6.0)) | ((t >= 2.0) & (t < 2.1))
    ref = 0.5 * np.sin(2 * np.pi * 0.2 * t)
    phi = ref - np.radians(0.2)  # a constant 0.2 deg tracking error
    tau = 10 * np.sin(t)
    cols = ["time", "scenario.phi_o_d", "plant.phi_o", "scenario.P", "observer.P_hat", "observer.fault_alarm",
            "observer.fault_severity", "controller.tau_i"]
    return cols, np.column_stack([t, ref, phi, P, P_hat, alarm, 1 - P_hat / 3.838e-3, tau])


def test_metrics_of_a_known_run():
    cols, data = _synthetic()
    m = compute_metrics(cols, data)
    assert m["tracking_rms_deg"] == pytest.approx(0.2, rel=1e-9)
    assert m["estimate_rms"]["observer.P_hat"][0]["relative_rms"] == pytest.approx(0.01, rel=1e-9)
    (f,) = m["faults"]
    assert f["time"] == pytest.approx(4.0) and f["true_severity"] == pytest.approx(1 - 2.8 / 3.8) == pytest.approx(f["true_loss"])
    assert f["detection_delay"] == pytest.approx(0.2, abs=1e-9)
    # the alarm at 2 s precedes the fault: a false alarm; the one at 4.2 s is the detection
    assert m["false_alarms"] == 1 and m["false_alarm_times"][0]["time"] == pytest.approx(2.0)
    assert m["peak_motor_torque"] == pytest.approx(10 * np.max(np.abs(np.sin(data[:, 0]))))
    assert m["static_interaction_stiffness"] is None


def test_fig5_claims_are_read_from_its_expect_table_and_every_claim_names_a_scenario_file(root, tmp_path):
    """The synthetic run written as a run folder: Fig. 5's [expect] detection delay (0.2 s after the 4 s fault,
    within 0.5 s) is met and its false alarms (the alarm at 2 s, before any fault) is not."""
    from cosim_runs import stated

    from orchestrator.analyses.expectations_eval import evaluate_run

    cols, data = _synthetic()
    np.savetxt(tmp_path / "results.csv", data, delimiter=",", header=",".join(cols), comments="")
    (tmp_path / "summary.json").write_text(json.dumps({"start_time": 0.0, "stop_time": 10.0, "step": 1e-3,
                                                       "time_reached": float(data[-1, 0])}))
    (tmp_path / "metrics.json").write_text(json.dumps(compute_metrics(cols, data)))
    values = {"scenario": {"P_initial": 3.8e-3, "P_step_times": "4.0", "P_step_values": "0.0028"}, "observer": {}}
    fig5 = stated("maccepa_fig5")
    detect, false = evaluate_run([fig5["detection_delay"], fig5["false_alarms"]], tmp_path, values)
    assert detect.text == "0.2 s after the faults at 4 s (observer) (bound <= 0.5 s)" and detect.met is True
    assert detect.value == pytest.approx(0.2, abs=1e-9)
    assert (false.text, false.met) == ("1 false alarm(s) (observer at 2.00 s) (bound == 0)", False)
    stems = {p.stem for p in (root / "scenarios").glob("*.toml")}
    assert {c.scenario for c in CLAIMS} <= stems


def test_run_writes_metrics_json(root, built_fmus, tmp_path, capsys):
    from orchestrator.cli import main

    assert main(["run", str(root / "scenarios" / "maccepa_fig5.toml"), "--out", str(tmp_path), "--stop-time", "2",
                 "--quiet"]) == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["end_time"] == 2.0 and m["faults"] == [] and m["false_alarms"] == 0  # the last row is t_stop
    assert m["tracking_rms_deg"] > 0 and m["peak_motor_torque"] > 0
    assert "metrics: tracking RMS" in capsys.readouterr().out


def test_quick_report_of_one_scenario_per_actuator(root, built_fmus, tmp_path, capsys):
    """The report's pipeline on Fig. 5 and Fig. 8 (10 s each): sections, figures, the claims table printed met or
    not, and a claim that needs the faults marked not evaluated with the time it needs. Every scenario: the long
    tier's test below."""
    from orchestrator.cli import main

    from junitparser import JUnitXml, Skipped

    junit = tmp_path / "report.xml"
    assert main(["report", str(tmp_path), "--quick", "--quiet", "--scenario", str(root / "scenarios" / "maccepa_fig5.toml"),
                 "--scenario", str(root / "scenarios" / "spea_fig8.toml"), "--junit", str(junit)]) == 0
    text = (tmp_path / "report.md").read_text()
    printed = capsys.readouterr().out
    assert "quick: this checks the pipeline" in printed and "not the claims; 0 run(s) failed" in printed
    # JUnit: a suite per scenario, a case per claim ([expect] first, then the claims of claims.py); the claims a
    # 10 s run cannot judge are skipped
    suites = {s.name: {c.name: c for c in s} for s in JUnitXml.fromfile(str(junit))}
    assert list(suites["maccepa_fig5"]) == [f"maccepa_fig5::{n}" for n in (
        "tracking", "pretension_estimate", "pretension_estimate_soft_spring", "detection_delay", "false_alarms")]
    assert list(suites["spea_fig8"])[-1] == "spea_fig8::unit 2 deflection"
    (skip,) = suites["maccepa_fig5"]["maccepa_fig5::detection_delay"].result
    assert isinstance(skip, Skipped) and "not evaluated: needs 68.5 s" in skip.message
    assert re.search(r"^(met    |NOT MET) maccepa_fig5 \[matched\] tracking: ", printed, flags=re.M)
    assert re.search(r"^n/a     spea_fig8 \[matched\] k-hat_1 approaching the true value: not evaluated", printed, flags=re.M)
    for stem in ("maccepa_fig5", "spea_fig8"):
        assert f"## {stem}" in text and f"![{stem}]({stem}/figure.png)" in text
        assert (tmp_path / stem / "figure.png").stat().st_size > 10_000
    assert "## maccepa_fig6" not in text
    rows = [line for line in text.splitlines() if line.startswith("| maccepa_fig5 | matched | tracking")]
    assert len(rows) == 1 and ("**met**" in rows[0] or "**not met**" in rows[0])
    assert "| maccepa_fig5 | matched | detection_delay |" in text and "not evaluated: needs 68.5 s" in text
    # the header names the commit; `report --docs` copies header, count and table into the docs page unchanged
    import subprocess

    from orchestrator.docs import CLAIMS_BEGIN, CLAIMS_END, CLAIMS_PAGE, write_claims

    head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    if head.returncode == 0:
        assert f"UTC, commit {head.stdout.strip()}" in text
    page = tmp_path / "results-vs-paper.md"
    page.write_text(CLAIMS_PAGE.read_text())
    section = write_claims(tmp_path / "report.md", page).read_text().split(CLAIMS_BEGIN, 1)[1].split(CLAIMS_END, 1)[0]
    table = next(part for part in text.split("\n\n") if part.startswith("| experiment | model |"))
    assert table.count("\n") > 10 and table in section and text.split("\n\n")[1] in section


def test_report_docs_refuses_a_quick_run(tmp_path, capsys):
    """``report --docs`` writes the claims of a full run into the docs: with --quick it is refused before any run
    (exit 2, one line naming the page and the fix) and nothing is written."""
    from orchestrator.cli import main

    assert main(["report", str(tmp_path / "r"), "--quick", "--docs", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "report --docs writes the claims of a full run" in err and "drop --quick" in err
    assert not (tmp_path / "r").exists()


@pytest.mark.long
def test_report_quick_runs_every_scenario(root, built_fmus, tmp_path, capsys):
    from orchestrator.cli import main

    assert main(["report", str(tmp_path), "--quick", "--quiet"]) == 0
    text = (tmp_path / "report.md").read_text()
    # the claims table is printed, met or not, one line per claim
    printed = capsys.readouterr().out
    assert re.search(r"^(met    |NOT MET) maccepa_fig5 \[matched\] tracking: ", printed, flags=re.M)
    assert re.search(r"^n/a     spea_fig8 \[matched\] k-hat_1 approaching the true value: not evaluated", printed, flags=re.M)
    assert "| maccepa_fig11_shaping_off | mismatched" not in text  # no claims there; its section carries the label
    assert "Model: mismatched (plant.unmodelled_friction = True (not modelled))." in text
    for stem in (p.stem for p in (root / "scenarios").glob("*.toml")):
        assert f"## {stem}" in text and f"![{stem}]({stem}/figure.png)" in text
        assert (tmp_path / stem / "figure.png").stat().st_size > 10_000
    # 10 s runs: the tracking claims are evaluated (met or not), those that need the faults are not
    rows = [line for line in text.splitlines() if line.startswith("| maccepa_fig5 | matched | tracking")]
    assert len(rows) == 1 and ("**met**" in rows[0] or "**not met**" in rows[0])
    # the detection claim needs the last fault (68 s) + 0.5 s, read from the scenario
    assert "| maccepa_fig5 | matched | detection_delay |" in text and "not evaluated: needs 68.5 s" in text


@pytest.mark.long
def test_quick_report_with_the_campaign(root, built_fmus, tmp_path):
    from orchestrator.analyses.report import build_report

    path, code = build_report(tmp_path, quick=True, campaign=True, progress=False,
                              scenarios=[root / "scenarios" / "maccepa_fig5.toml"])
    assert code == 0  # quick: exit 1 only when a run failed; every run of the scenario and the campaign completed
    text = path.read_text()
    assert "## Campaign: fault size" in text and "Where fault tolerance ends" in text
    # 15 runs (5 losses x 3 k_int,d), each a row of the campaign table
    assert len(re.findall(r"^\| \d+ % \| (50|100|150) \| ", text, flags=re.M)) == 15
