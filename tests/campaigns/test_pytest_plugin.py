"""The pytest plugin (``orchestrator.pytest_plugin``, the ``pytest11`` entry point) in pytester's own pytest runs:
a user's folder of two scenarios with one met and one unmet expectation each (0.2 s of Fig. 5: |phi_o| stays
below 90 deg from rest; the motor torque holding the pendulum exceeds 1 mN m), and a scenario without [expect]."""
import os

import pytest

pytest_plugins = ["pytester"]
PLUGIN = ("-p", "orchestrator.pytest_plugin")  # also when not installed (an installed copy is not loaded twice)
EXPECT = ('[expect]\nangle = { max_abs = "plant.phi_o", bound = "<= 90 deg" }\n'
          'torque = { max_abs = "controller.tau_i", bound = "<= 0.001 N.m" }\n')


@pytest.fixture
def user_repo(pytester, root, built_fmus, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(root), os.environ.get("PYTHONPATH")])))
    text = (root / "scenarios" / "maccepa_fig5.toml").read_text().replace('"../systems/', f'"{root.as_posix()}/systems/')
    text = text[:text.index("[expect]")].replace("stop_time = 100.0", "stop_time = 0.2")
    folder = pytester.mkdir("scenarios")
    for name in ("fig_a", "fig_b"):
        (folder / f"{name}.toml").write_text(text + EXPECT)
    (folder / "no_expect.toml").write_text(text)
    return pytester


def test_plugin_collects_one_item_per_expectation_runs_each_scenario_once_and_reports_value_bound_folder(user_repo):
    result = user_repo.runpytest_subprocess(*PLUGIN, "--sftc-scenarios", "scenarios", "-p", "no:cacheprovider")
    result.assert_outcomes(passed=2, failed=2)
    out = result.stdout.str()
    runs = user_repo.path / "sftc-runs"
    # the failure names the scenario, the expectation, the value against the bound, and the run folder
    result.stdout.re_match_lines([r".*fig_a::torque: \d+(\.\d+)? N\.m max \|x\| over \[0 s, end\) \(bound <= 0\.001 N\.m\); "
                                  rf"run folder {runs / 'fig_a'}"])
    assert sorted(p.name for p in runs.iterdir()) == ["fig_a", "fig_b"]  # one run folder per scenario
    assert "no_expect" not in out
    # -k selects a scenario; without --sftc-scenarios nothing is collected from the scenarios
    picked = user_repo.runpytest_subprocess(*PLUGIN, "--sftc-scenarios", "scenarios", "-k", "fig_b", "--collect-only",
                                            "-q")
    picked.stdout.fnmatch_lines(["scenarios/fig_b.toml::angle", "scenarios/fig_b.toml::torque",
                                 "2/4 tests collected (2 deselected)*"])
    idle = user_repo.runpytest_subprocess(*PLUGIN, "scenarios", "--collect-only", "-q")
    assert idle.ret == pytest.ExitCode.NO_TESTS_COLLECTED
    # a bound that cannot be read is a collection error that says what to fix
    (user_repo.path / "scenarios" / "fig_b.toml").write_text(
        (user_repo.path / "scenarios" / "fig_b.toml").read_text().replace('"<= 90 deg"', '"90 deg"'))
    broken = user_repo.runpytest_subprocess(*PLUGIN, "--sftc-scenarios", "scenarios", "--collect-only", "-q")
    broken.stdout.fnmatch_lines(["*fig_b.toml: [[]expect[]] angle bound: bound = '90 deg': say how it compares*"])
    assert broken.ret == pytest.ExitCode.INTERRUPTED


def test_plugin_with_two_xdist_workers_keeps_a_scenarios_items_on_one(user_repo):
    pytest.importorskip("xdist")
    result = user_repo.runpytest_subprocess(*PLUGIN, "--sftc-scenarios", "scenarios", "-n", "2", "-v",
                                            "-p", "no:cacheprovider")
    result.assert_outcomes(passed=2, failed=2)
    lines = [x for x in result.stdout.lines if x.startswith("[gw") and "scenarios/fig_" in x]
    workers = {}
    for x in lines:  # "[gw0] [ 25%] PASSED scenarios/fig_a.toml::angle"
        workers.setdefault(x.split("fig_")[1][0], set()).add(x.split("]")[0].strip("["))
    assert set(workers) == {"a", "b"} and all(len(w) == 1 for w in workers.values()), lines


def test_cosim_fixture_returns_the_metrics_and_a_dataframe(user_repo):
    user_repo.makepyfile(test_mine="""
        def test_step(cosim):
            run = cosim("scenarios/fig_a.toml", "controller.d_c=1.5", stop_time=0.1)
            assert run.returncode == 1  # the scenario's torque bound is not met
            assert [e["name"] for e in run.expectations] == ["angle", "torque"]
            assert run.metrics["end_time"] == 0.1 and run.metrics["peak_motor_torque"] > 0.001
            df = run.results
            assert list(df.columns[:2]) == ["time", "plant.phi_o"] and len(df) == 101  # t = 0 ... 0.1 s at 1 ms
            assert df["controller.tau_i"].abs().max() == run.metrics["peak_motor_torque"]
    """)
    user_repo.runpytest_subprocess(*PLUGIN, "-p", "no:cacheprovider").assert_outcomes(passed=1)
