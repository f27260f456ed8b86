"""Campaigns: the campaign file, the run overrides, a 4-run sweep on a LocalCluster and through --scheduler."""
import os
import subprocess
import sys
import time

import pytest

from orchestrator.campaigns.campaign import base_values, load_campaign, run_overrides
from orchestrator.errors import ScenarioError

pytest.importorskip("distributed")


def _campaign(tmp_path, root, body: str, name="sweep.toml"):
    path = tmp_path / name
    path.write_text(f'scenario = "{(root / "scenarios" / "maccepa_fig5.toml").as_posix()}"\n' + body)
    return path


# A 4-run MACCEPA sweep of 3 s: fault of 20 or 40 % at 1.5 s (the detector armed from 0.5 s: the UKF has
# converged from P-hat = 0 by then), one run set with an invalid k_int,d so that it fails.
FOUR_RUNS = """
stop_time = 3.0
[fixed]
"observer.arm_time" = 0.5
"fault.time" = 1.5
[parameters]
"fault.size" = [0.2, 0.4]
"controller.k_int_d" = [50.0, -5.0]
"""


def test_grid_and_random_campaigns_expand_and_bad_files_are_refused(tmp_path, root):
    grid = load_campaign(_campaign(tmp_path, root, FOUR_RUNS))
    assert [(r["fault.size"], r["controller.k_int_d"]) for r in grid.runs] == [(0.2, 50.0), (0.2, -5.0), (0.4, 50.0), (0.4, -5.0)]
    rnd = load_campaign(_campaign(tmp_path, root, 'sampling = "random"\nruns = 7\nseed = 3\n[parameters]\n'
                                  '"fault.size" = { min = 0.1, max = 0.5 }\n"plant.noise_variance" = { values = [0.0, 0.7] }\n',
                                  "rnd.toml"))
    assert len(rnd.runs) == 7 and all(0.1 <= r["fault.size"] <= 0.5 for r in rnd.runs)
    assert {r["plant.noise_variance"] for r in rnd.runs} <= {0.0, 0.7}
    with pytest.raises(ScenarioError, match=r"'fault\.sise' is not a campaign knob; knobs are fault\.size"):
        load_campaign(_campaign(tmp_path, root, '[parameters]\n"fault.sise" = [0.1]\n', "bad.toml"))
    with pytest.raises(ScenarioError, match="random sampling needs runs = N"):
        load_campaign(_campaign(tmp_path, root, 'sampling = "random"\n[parameters]\n"fault.size" = [0.1]\n', "bad2.toml"))


def test_knobs_become_fault_schedules_and_mismatched_controller_parameters(tmp_path, root, built_fmus):
    from orchestrator.engine.master import Master
    from orchestrator.system.scenario import load_scenario

    c = load_campaign(_campaign(tmp_path, root, 'mismatch_parameters = ["m", "l"]\n[parameters]\n'
                                '"fault.size" = [0.25]\n"fault.time" = [12.0]\n"mismatch.percent" = [10.0]\n'))
    base = base_values(Master(load_scenario(c.scenario)))
    assert base["actuator"] == "maccepa" and base["P_initial"] == pytest.approx(3.8e-3) and base["fault_time"] == 33.0
    sets = run_overrides(c, c.runs[0], base)
    # P drops 25 % from 3.8 mm at 12 s; the controller's load model is 10 % off the plant's m = 7 kg, l = 0.4 m
    assert "scenario.P_step_times=[12.0]" in sets
    assert any(s.startswith("scenario.P_step_values=[0.00285") for s in sets)
    assert "controller.m=7.700000000000001" in sets and "controller.l=0.44000000000000006" in sets
    spea = load_campaign(_campaign(tmp_path, root, '[parameters]\n"fault.unit" = [2]\n"fault.size" = [0.5]\n', "s.toml"))
    spea.scenario = root / "scenarios" / "spea_fig8.toml"
    sb = base_values(Master(load_scenario(spea.scenario)))
    sets = run_overrides(spea, spea.runs[0], sb)
    assert "scenario.k_2_step_times=[45.0]" in sets and "scenario.k_2_step_values=[3.9]" in sets
    assert "scenario.k_1_step_times=[]" in sets
    with pytest.raises(ScenarioError, match="fault.unit = 3: the \\+SPEA has elastic units 1, 2"):
        run_overrides(spea, {"fault.unit": 3}, sb)


def _check_table(res, n=4):
    import pandas as pd

    df = pd.read_csv(res["table"])
    assert len(df) == n and list(df["run"]) == list(range(n))
    ok, bad = df[df["controller.k_int_d"] > 0], df[df["controller.k_int_d"] < 0]
    assert (ok["status"] == "completed").all() and (bad["status"] == "failed").all()
    # the failed runs carry their error, naming the parameter; the others their metrics
    assert bad["error"].str.contains("k_int_d").all()
    assert (ok["faults"] == 1).all() and (ok["false_alarms"] == 0).all()
    assert ((ok["max_detection_delay"] >= 0) & (ok["max_detection_delay"] <= 0.5)).all()
    assert list(ok["true_severity"].round(6)) == [0.2, 0.4]
    return df


def test_four_run_sweep_on_a_local_cluster_with_two_workers(tmp_path, root, built_fmus):
    from orchestrator.campaigns.sweep import run_sweep

    res = run_sweep(_campaign(tmp_path, root, FOUR_RUNS), tmp_path / "out", workers=2, progress=False)
    _check_table(res)
    assert (tmp_path / "out" / "sweep.png").is_file()
    assert (tmp_path / "out" / "runs" / "run_0000" / "metrics.json").is_file()
    assert not (tmp_path / "out" / "runs" / "run_0000" / "results.csv").exists()


@pytest.mark.long
def test_sweep_through_an_external_scheduler(tmp_path, root, built_fmus):
    from orchestrator.campaigns.sweep import run_sweep

    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    sched_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--port", "0",
                               "--host", "127.0.0.1", "--no-dashboard", "--scheduler-file", str(sched_file)],
                              cwd=root, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert sched_file.is_file(), "the dask scheduler did not start within 60 s"
        import json

        address = json.loads(sched_file.read_text())["address"]
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1",
                                       "--nthreads", "1", "--no-dashboard"],
                                      cwd=root, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        res = run_sweep(_campaign(tmp_path, root, FOUR_RUNS), tmp_path / "out", scheduler=address, progress=False)
        _check_table(res)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_unreachable_scheduler_is_reported_with_the_fix(tmp_path, root, built_fmus, monkeypatch):
    import orchestrator.campaigns.sweep as sweep
    from orchestrator.campaigns.sweep import run_sweep

    monkeypatch.setattr(sweep, "CONNECT_TIMEOUT", "2s")
    with pytest.raises(ScenarioError, match="--scheduler tcp://127.0.0.1:9: cannot connect"):
        run_sweep(_campaign(tmp_path, root, FOUR_RUNS), tmp_path / "out", scheduler="tcp://127.0.0.1:9", progress=False)


@pytest.mark.long
def test_mismatch_cases_run_on_dask_and_report_where_claims_stop(tmp_path, root, built_fmus):
    """``sampling = "cases"``: a matched run and the spring constant k 10 % off in the observer and the controller
    (10.5 s of Fig. 5 each: the tracking claim is evaluated, the fault claims are not); each row is labelled."""
    from orchestrator.analyses.mismatch_report import mismatch_section
    from orchestrator.campaigns.campaign import load_campaign

    fig5 = (root / "scenarios" / "maccepa_fig5.toml").as_posix()
    path = tmp_path / "mm.toml"
    path.write_text(f'description = "k off"\nsampling = "cases"\nstop_time = 10.5\n'
                    f'[[cases]]\nlabel = "matched"\nscenario = "{fig5}"\n'
                    f'[[cases]]\nscenario = "{fig5}"\nmodels = ["k"]\npercent = [-10.0, 10.0]\n')
    c = load_campaign(path)
    assert [r["case"] for r in c.runs] == ["matched", "k -10 %", "k +10 %"]
    (_, sets, _, _), = [t for r, t in zip(c.runs, c.tasks) if r["case"] == "k +10 %"]
    assert sorted(sets) == ["controller.k=130130.00000000001", "observer.k=130130.00000000001"]  # 118300 x 1.1
    lines = mismatch_section(tmp_path / "out", False, 2, False, lambda line: None, campaign=path)
    text = "\n".join(lines)
    assert "3 runs on Dask (2 workers)" in text and ", 0 failed" in text
    rows = [line for line in lines if line.startswith("| k +10 % | maccepa_fig5 |")]
    assert len(rows) == 1 and "mismatched (observer.k +10 %, controller.k +10 %)" in rows[0]
    assert "| matched | maccepa_fig5 | matched | observer.P_hat_0 -100 % |" in text
    assert "- tracking: holds with the matched model; stops holding with" in text
    with pytest.raises(ScenarioError, match="models: 'kk' is not a Real parameter of the plant"):
        path.write_text(f'sampling = "cases"\n[[cases]]\nscenario = "{fig5}"\nmodels = ["kk"]\npercent = [1.0]\n')
        load_campaign(path)


def test_sweep_checks_each_case_against_its_expect_exits_with_the_counts_and_writes_junit(tmp_path, root, built_fmus,
                                                                                         capsys):
    """Three cases of 0.5 s: the scenario's own [expect] (|phi_o| <= 90 deg: met, the pendulum starts at rest),
    a case adding a bound the controller's torque breaks (<= 1 mN m), and a case that cannot run (a parameter the
    plant does not have). Exit 2 (a run failed) with the counts; 1 without the failed run."""
    import json

    import pandas as pd
    from junitparser import JUnitXml

    from orchestrator.campaigns.sweep_outcome import sweep_counts
    from orchestrator.cli import main

    text = (root / "scenarios" / "maccepa_fig5.toml").read_text().replace('"../systems/', f'"{root.as_posix()}/systems/')
    scenario = tmp_path / "fig5_short.toml"
    scenario.write_text(text[:text.index("[expect]")] + '[expect]\nangle = { max_abs = "plant.phi_o", bound = "<= 90 deg" }\n')
    path = tmp_path / "cases.toml"
    path.write_text(f'sampling = "cases"\nstop_time = 0.5\n'
                    f'[[cases]]\nlabel = "as written"\nscenario = "{scenario.as_posix()}"\n'
                    f'[[cases]]\nlabel = "torque bound"\nscenario = "{scenario.as_posix()}"\n'
                    f'expect = {{ torque = {{ max_abs = "controller.tau_i", bound = "<= 0.001 N.m" }} }}\n'
                    f'[[cases]]\nlabel = "broken"\nscenario = "{scenario.as_posix()}"\nset = {{ "plant.no_such" = 1.0 }}\n')
    out, junit = tmp_path / "out", tmp_path / "sweep.xml"
    assert main(["sweep", str(path), "--out", str(out), "--quiet", "--junit", str(junit)]) == 2
    printed = capsys.readouterr().out
    assert "runs: 2 completed, 1 failed; expectations: 2 met, 1 not met (1 run(s)), 0 not evaluated" in printed
    assert "  run 1 torque bound [matched]: not met: torque" in printed
    xml = JUnitXml.fromfile(str(junit))
    # 3 "run" cases (one an error) + the scenario's angle in 2 runs + the case's torque = 6 cases
    assert (xml.tests, xml.failures, xml.errors) == (6, 1, 1)
    names = {s.name: [c.name for c in s] for s in xml}
    assert names["run_0001 torque bound"] == ["fig5_short::run", "fig5_short::angle", "fig5_short::torque"]
    summary = json.loads((out / "runs" / "run_0001" / "summary.json").read_text())
    assert [(e["name"], e["met"]) for e in summary["expectations"]] == [("angle", True), ("torque", False)]
    rows = pd.read_csv(out / "table.csv").to_dict("records")
    done = [{**r, "expectations": json.loads(r["expectations"])} for r in rows if r["status"] == "completed"]
    assert sweep_counts(done)[1] == 1  # without the failed run: 1, an expectation not met


def test_a_grid_campaigns_own_expect_is_checked_in_each_run_and_the_scenarios_is_not(tmp_path, root, built_fmus):
    """A grid run (in this process, as a worker runs it): the campaign's [expect] is evaluated and recorded, the
    scenario's (Fig. 5's claims) is not, and the run records the expectation's signal besides the metrics'."""
    import json

    from orchestrator.campaigns.sweep import simulate

    table = {"angle": {"max_abs": "plant.phi_o", "bound": "<= 90 deg"},
             "torque": {"max_abs": "controller.tau_i", "bound": "<= 0.001 N.m"}}
    row = simulate(0, str(root / "scenarios" / "maccepa_fig5.toml"), [], 0.3, str(tmp_path / "run"), True,
                   expect=(False, [(table, "grid.toml: [expect]")]))
    assert row["status"] == "completed", row["error"]
    assert {k: met for k, (_, met) in row["expectations"].items()} == {"angle": True, "torque": False}
    assert row["expectations_not_met"] == 1 and "model" not in row
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert [e["name"] for e in summary["expectations"]] == ["angle", "torque"]
    header = (tmp_path / "run" / "results.csv").read_text().split("\n", 1)[0].split(",")
    assert "plant.phi_o" in header and "controller.tau_i" in header and "plant.alpha" not in header
