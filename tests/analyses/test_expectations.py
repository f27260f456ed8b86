"""``[expect]``: each check against its closed form on written results, the bounds' units, the refused tables,
and ``run`` exiting 1 with one line per expectation, ``summary.json`` records and a JUnit file."""
import json
import math

import numpy as np
import pytest

from orchestrator.analyses.expectations import parse_bound, parse_expectations
from orchestrator.analyses.expectations_eval import evaluate_run
from orchestrator.errors import ScenarioError

H = 1e-3


def _write_run(folder, columns, data, stop):
    folder.mkdir(parents=True, exist_ok=True)
    np.savetxt(folder / "results.csv", data, delimiter=",", header=",".join(columns), comments="")
    (folder / "summary.json").write_text(json.dumps({"status": "completed", "start_time": 0.0, "stop_time": stop,
                                                     "time_reached": float(data[-1, 0]), "step": H,
                                                     "results": str(folder / "results.csv")}))
    return folder


def _evaluate(tmp_path, table, units, stop=2.0):
    """``a.x = sin(2 pi t)`` [rad] and ``a.y = exp(-t)`` over [0, stop] at 1 ms."""
    t = np.arange(int(round(stop / H)) + 1) * H
    run = _write_run(tmp_path / "run", ["time", "a.x", "a.y"], np.column_stack([t, np.sin(2 * np.pi * t), np.exp(-t)]),
                     stop)
    return {o.name: o for o in evaluate_run(parse_expectations(table, "test.toml: [expect]", units), run)}


UNITS = {"a.x": "rad", "a.y": "1"}


def test_signal_checks_equal_their_closed_forms(tmp_path):
    out = _evaluate(tmp_path, {
        "max": {"max": "a.x", "bound": "<= 1 rad"},
        "min": {"min": "a.x", "bound": ">= -60 deg"},             # min = -1 rad = -57.3 deg: met
        "max_abs_window": {"max_abs": "a.x", "from": 0.0, "to": 0.2, "bound": "<= 0.95106 rad"},
        "final": {"final": "a.y", "bound": "0.13 .. 0.14"},
        "at": {"value": "a.x", "at": 0.2505, "bound": "> 0.999 rad"},
        "rms": {"rms": "a.x", "from": 0.0, "to": 1.0, "bound": "<= 0.7071068 rad"},
        "settles": {"settles": "a.y", "target": 0, "within": 0.05, "by": 3.0},
        "rms_last": {"rms": "a.x", "last": 1.0, "bound": "<= 1 rad"},
    }, UNITS, stop=4.0)
    assert out["max"].value == pytest.approx(1.0, abs=1e-12) and out["max"].met  # sin at t = 0.25 s (a sample)
    assert out["min"].value == pytest.approx(-1.0, abs=1e-12) and out["min"].met
    # the largest |sin| of the samples in [0, 0.2): sin(2 pi 0.199) = 0.95061 (0.2 itself is outside the window)
    assert out["max_abs_window"].value == pytest.approx(math.sin(2 * math.pi * 0.199), abs=1e-12)
    assert out["final"].value == pytest.approx(math.exp(-4.0), abs=1e-12) and out["final"].met is False
    # linear between the samples at 0.250 (1) and 0.251 (cos 2 pi 0.001 = 0.99998): their mean
    assert out["at"].value == pytest.approx(0.5 * (1 + math.cos(2 * math.pi * H)), abs=1e-12) and out["at"].met
    # a whole period sampled evenly: sum of sin^2 = N / 2, RMS 1/sqrt(2) exactly
    assert out["rms"].value == pytest.approx(1 / math.sqrt(2), abs=1e-12) and out["rms"].met
    # exp(-t) from 3 s: the largest deviation from 0 is exp(-3) = 0.0498 < 0.05
    assert out["settles"].value == pytest.approx(math.exp(-3.0), abs=1e-12) and out["settles"].met
    assert "-57.3 deg" in out["min"].text and "bound >= -60 deg" in out["min"].text
    # the last 1 s, [3, 4] s: 1001 samples, a whole period (sum of sin^2 = 500) and sin(8 pi) = 0
    assert out["rms_last"].value == pytest.approx(math.sqrt(500 / 1001), abs=1e-12)


def test_a_bound_missed_by_a_little_fails_and_a_late_one_is_not_evaluated(tmp_path):
    out = _evaluate(tmp_path, {
        "settles": {"settles": "a.y", "target": 0, "within": 0.04, "by": 3.0},  # exp(-3) = 0.0498 > 0.04
        "max": {"max": "a.x", "bound": "< 57.29 deg"},                         # 1 rad = 57.2958 deg
        "late": {"value": "a.x", "at": 5.0, "bound": ">= 0 rad"},
    }, UNITS, stop=4.0)
    assert out["settles"].met is False and "last outside at 3.218 s" in out["settles"].text
    # ... the last sample above 0.04 before -ln(0.04) = 3.2189 s
    assert out["max"].met is False and "57.3 deg" in out["max"].text
    assert out["late"].met is None and out["late"].text == "not evaluated: needs 5 s, the run stopped at 4 s"


def test_bounds_take_display_or_si_units_and_refuse_others():
    assert parse_bound("<= 0.5 deg", "rad", "w").hi == pytest.approx(math.radians(0.5))
    assert parse_bound("<= 500 ms", "s", "w").hi == pytest.approx(0.5)
    assert parse_bound("<= 3 %", "1", "w").hi == pytest.approx(0.03)
    b = parse_bound("5.6 .. 6.0 N.m/rad", "kg.m2.s-2.rad-1", "w")
    assert (b.lo, b.hi) == (5.6, 6.0)
    with pytest.raises(ScenarioError, match=r"w: 'mm' \(m\) for a quantity of rad; give a unit of rad"):
        parse_bound("<= 5 mm", "rad", "w")
    with pytest.raises(ScenarioError, match="no unit for a quantity of rad"):
        parse_bound("<= 0.5", "rad", "w")
    with pytest.raises(ScenarioError, match="say how it compares"):
        parse_bound("0.5 deg", "rad", "w")


def test_expect_tables_that_cannot_be_checked_are_refused_with_the_fix():
    where = "s.toml: [expect]"
    with pytest.raises(ScenarioError, match=r"s.toml: \[expect\] peak: max = 'plant.tau' is not recorded; recorded: a.x"):
        parse_expectations({"peak": {"max": "plant.tau", "bound": "<= 1"}}, where, {"a.x": "rad"})
    with pytest.raises(ScenarioError, match="metric = 'tracking' is not computed; metrics: tracking_rms"):
        parse_expectations({"t": {"metric": "tracking", "bound": "<= 1 deg"}}, where)
    with pytest.raises(ScenarioError, match="give exactly one of metric = NAME or max"):
        parse_expectations({"t": {"max": "a.x", "min": "a.x", "bound": "<= 1 rad"}}, where)
    with pytest.raises(ScenarioError, match="missing bound"):
        parse_expectations({"t": {"max": "a.x"}}, where)
    with pytest.raises(ScenarioError, match="value = 'a.x' needs at = TIME"):
        parse_expectations({"t": {"value": "a.x", "bound": "<= 1 rad"}}, where)


def _scenario(tmp_path, root, expect):
    text = (root / "scenarios" / "maccepa_fig5.toml").read_text().replace('"../systems/', f'"{root}/systems/')
    text = text[:text.index("[expect]")]  # the paper's claims left out: only the two below
    path = tmp_path / "fig5_expect.toml"
    path.write_text(text + "\n[expect]\n" + expect)
    return path


def test_run_exits_1_naming_the_unmet_expectation_records_each_and_writes_junit(root, built_fmus, tmp_path, capsys):
    """1 s of Fig. 5: the output starts at rest, so |phi_o| stays far below 90 deg (met), and the motor torque
    exceeds 1 mN m (not met: the controller holds the pendulum against gravity)."""
    from junitparser import JUnitXml

    from orchestrator.cli import main

    path = _scenario(tmp_path, root, 'angle = { max_abs = "plant.phi_o", bound = "<= 90 deg" }\n'
                                     'torque = { max_abs = "controller.tau_i", bound = "<= 0.001 N.m" }\n')
    out, junit = tmp_path / "run", tmp_path / "junit.xml"
    rc = main(["run", str(path), "--out", str(out), "--stop-time", "1", "--quiet", "--junit", str(junit)])
    text = capsys.readouterr().out
    assert rc == 1
    assert "met     fig5_expect::angle: " in text
    assert "NOT MET fig5_expect::torque: " in text and "(bound <= 0.001 N.m)" in text
    assert "expectations: 1 met, 1 not met, 0 not evaluated (torque)" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert [(e["name"], e["met"]) for e in summary["expectations"]] == [("angle", True), ("torque", False)]
    assert summary["expectations_not_met"] == 1 and summary["expectations"][1]["value"] > 0.001
    xml = JUnitXml.fromfile(str(junit))
    suites = list(xml)
    assert xml.tests == 2 and xml.failures == 1 and xml.errors == 0
    cases = {c.name: c for c in suites[0]}
    assert set(cases) == {"fig5_expect::angle", "fig5_expect::torque"}
    assert not cases["fig5_expect::angle"].result  # passed: no failure, error or skipped
    (failure,) = cases["fig5_expect::torque"].result
    assert "N.m max |x|" in failure.message and f"run folder {out}" in failure.message


def test_fig5_with_a_weak_interaction_stiffness_exits_1_against_its_tracking_claim(root, built_fmus, tmp_path, capsys):
    """``--set controller.k_int_d=1`` on the shipped Fig. 5, 10 s: 0.69 deg RMS from 5 s against its 0.5 deg claim
    (50 N m/rad, as shipped: 0.32 deg); the claims that need the faults are not evaluated. The 100 s run, and the
    report of a copy that carries the override: the long tier's test below."""
    from orchestrator.cli import main

    rc = main(["run", str(root / "scenarios" / "maccepa_fig5.toml"), "--set", "controller.k_int_d=1",
               "--stop-time", "10", "--out", str(tmp_path), "--quiet"])
    text = capsys.readouterr().out
    assert rc == 1
    line = next(x for x in text.splitlines() if x.startswith("NOT MET maccepa_fig5::tracking: "))
    value = float(line.split(": ")[1].split(" deg")[0])
    assert 0.5 < value < 1.0 and line.endswith("(bound <= 0.5 deg)")
    assert "expectations: 0 met, 1 not met, 4 not evaluated (tracking)" in text


@pytest.mark.long
def test_fig5_with_a_weak_interaction_stiffness_breaks_its_claim_in_the_report(root, built_fmus, tmp_path, capsys):
    """The issue's acceptance: 100 s of Fig. 5 with k_int,d = 1 N m/rad tracks to about 0.6 deg RMS (0.612 measured,
    the same from ``run --set controller.k_int_d=1``) against the 0.5 deg claim: ``report --scenario`` of a copy
    carrying the override exits 1, and its JUnit file has that one failure; every other claim of Fig. 5 is met."""
    from junitparser import JUnitXml

    from orchestrator.cli import main

    fig5 = root / "scenarios" / "maccepa_fig5.toml"
    text = fig5.read_text().replace('"../systems/', f'"{root.as_posix()}/systems/').replace("k_int_d = 50.0", "k_int_d = 1.0")
    copy = tmp_path / "fig5_k_int_1.toml"
    copy.write_text(text)
    junit = tmp_path / "report.xml"
    assert main(["report", str(tmp_path / "report"), "--scenario", str(copy), "--quiet", "--junit", str(junit)]) == 1
    assert "NOT MET fig5_k_int_1 [matched] tracking: 0.6" in capsys.readouterr().out
    summary = json.loads((tmp_path / "report" / "fig5_k_int_1" / "summary.json").read_text())
    assert {e["name"]: e["met"] for e in summary["expectations"]} == {
        "tracking": False, "pretension_estimate": True, "pretension_estimate_soft_spring": True,
        "detection_delay": True, "false_alarms": True}
    assert math.radians(0.55) < summary["expectations"][0]["value"] < math.radians(0.7)
    xml = JUnitXml.fromfile(str(junit))
    assert (xml.tests, xml.failures, xml.skipped) == (5, 1, 0)


def test_run_that_cannot_start_writes_its_junit_error_and_exits_2(root, built_fmus, tmp_path, capsys):
    """A parameter the plant does not have: exit 2, and the JUnit file holds one error case naming the reason."""
    from junitparser import Error, JUnitXml

    from orchestrator.cli import main

    junit = tmp_path / "junit.xml"
    rc = main(["run", str(root / "scenarios" / "maccepa_fig5.toml"), "--set", "plant.no_such=1", "--out",
               str(tmp_path / "run"), "--quiet", "--junit", str(junit)])
    assert rc == 2
    xml = JUnitXml.fromfile(str(junit))
    assert (xml.tests, xml.errors) == (1, 1)
    (case,) = [c for s in xml for c in s]
    (error,) = case.result
    assert case.name == "maccepa_fig5::run" and isinstance(error, Error) and "no_such" in error.message


def test_expectations_are_evaluated_in_bounded_memory_and_across_chunk_boundaries(tmp_path):
    """The synthetic run of test_bounded_memory (Arrow stream, 12 columns) at 300,000 and 1,200,000 rows: the
    peak traced memory of evaluating signal checks and a metric stays within 15 % (chunks, not the run), and a
    value between the last row of one chunk and the first of the next is their mean."""
    import tracemalloc

    from test_bounded_memory import COLUMNS, _block, _write_arrow

    from orchestrator.engine.results_io import CHUNK_ROWS

    at = (CHUNK_ROWS - 0.5) * H  # between rows CHUNK_ROWS - 1 (chunk 0) and CHUNK_ROWS (chunk 1)
    table = {"tau": {"max_abs": "controller.tau_i", "bound": "<= 10 N.m"},
             "at": {"value": "plant.phi_o", "at": at, "bound": "-1 .. 1 rad"},
             "rms": {"rms": "plant.phi_o", "from": 10.0, "bound": "<= 1 rad"},
             "tracking": {"metric": "tracking_rms", "bound": "<= 5 deg"}}
    units = {"controller.tau_i": "kg.m2.s-2", "plant.phi_o": "rad"}
    peaks = {}
    for n in (300_000, 1_200_000):
        run = tmp_path / f"run_{n}"
        run.mkdir()
        _write_arrow(run / "results.arrows", n)
        (run / "summary.json").write_text(json.dumps({"start_time": 0.0, "stop_time": (n - 1) * H, "step": H,
                                                     "time_reached": (n - 1) * H, "results": "results.arrows"}))
        (run / "metrics.json").write_text("{}")
        tracemalloc.start()
        try:
            out = {o.name: o for o in evaluate_run(parse_expectations(table, "t.toml: [expect]", units), run)}
            peaks[n] = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        assert all(o.met for o in out.values()), [o.text for o in out.values()]
    print(f"peak traced: {peaks[300_000] / 2**20:.1f} MiB (300,000 rows), {peaks[1_200_000] / 2**20:.1f} MiB "
          f"(1,200,000 rows, {1_200_000 * len(COLUMNS) * 8 / 2**20:.0f} MiB as float64)")
    assert peaks[1_200_000] <= 1.15 * peaks[300_000]
    rows = _block(CHUNK_ROWS - 1, 2)[:, COLUMNS.index("plant.phi_o")]
    assert out["at"].value == pytest.approx(0.5 * (rows[0] + rows[1]), abs=1e-15)
