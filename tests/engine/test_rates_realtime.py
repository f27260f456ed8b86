"""Multi-rate stepping (``[rates]``) and real-time pacing (``run --realtime``).

Numbers held to, and why:

* the general loop (taken for ``--realtime`` or any rate N > 1) with every rate 1 makes the same
  calls in the same order as the ordinary loops, so its results are bit-identical to theirs;
* a component of rate N communicates at k % N == 0: a sampler's outputs change only at those
  rows; a component without feedthrough steps over N h and publishes at t_{k+N}, so its row k
  holds its value at t_{N floor(k/N)}, which the rate-1 run also computed (to the rounding of
  t + N h against t_0 + (k + N) h, 1e-12 relative);
* Fig. 8 with both EKFs at 10 ms, their process noise per step scaled by 10 (Q of a random walk
  grows with the time it walks) and their Real inputs averaged over the 10 ms: issue 3's
  fast-tuning bound, RMS of (k-hat_1 - k_1)/k_1 <= 3 % over [fault + 10 s, end], k-hat_2 within
  3 % RMS of 7.8, tracking within 0.5 deg (tests/paper/test_cosim_spea.py);
* a 2 s run paced at factor 1 cannot end before 2 s of wall time: the last step's deadline is
  2 s after the loop started.
"""
import json

import numpy as np
import pytest

from orchestrator.analyses.metrics import column, rms, tracking_rms_deg
from orchestrator.cli.parser import main
from orchestrator.engine.master import Master
from orchestrator.engine.results_io import read_results
from orchestrator.errors import RealtimeOverrun, ScenarioError
from orchestrator.system.scenario import load_scenario


def _scenario(tmp_path, root, name: str, extra: str, replace=()):
    text = (root / "scenarios" / f"{name}.toml").read_text()
    text = text.replace('system = "../systems/', f'system = "{root}/systems/')
    for old, new in replace:
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / f"{name}.toml"
    path.write_text(text + "\n" + extra)
    return path


def _results(result):
    return read_results(result.results)


def test_general_loop_with_every_rate_one_equals_the_ordinary_loops(built_fmus, root, tmp_path):
    for algorithm in ("gauss-seidel", "jacobi"):
        sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=0.3, algorithm=algorithm)
        ordinary = _results(Master(sc).run(tmp_path / f"{algorithm}_a", progress=False))
        # a factor of 1e-9 s per simulated s: every deadline already passed, nothing waits, every step an overrun
        paced = Master(sc).run(tmp_path / f"{algorithm}_b", progress=False, realtime=1e-9)
        assert paced.summary["realtime"]["overruns"] == 300
        c, d = _results(paced)
        assert c == ordinary[0] and np.array_equal(d, ordinary[1])


def test_decimated_components_hold_their_values_between_communications(built_fmus, root, tmp_path):
    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=0.1)
    c, ref = _results(Master(sc).run(tmp_path / "ref", progress=False))
    sc = load_scenario(_scenario(tmp_path, root, "maccepa_fig5", "[rates]\nobserver = 10\nscenario = 5\n"), stop_time=0.1)
    master = Master(sc)
    assert master.rates == {"plant": 1, "observer": 10, "controller": 1, "scenario": 5}
    c2, d = _results(master.run(tmp_path / "dec", progress=False))
    assert c2 == c
    k = np.arange(d.shape[0])
    p_hat = column(c, d, "observer.P_hat")
    changes = np.nonzero(np.diff(p_hat))[0] + 1
    assert changes.size > 0 and np.all(changes % 10 == 0)  # a sampler publishes at its communication steps
    ref_phi_d = column(c, ref, "scenario.phi_o_d")
    np.testing.assert_allclose(column(c, d, "scenario.phi_o_d"), ref_phi_d[5 * (k // 5)], rtol=1e-12, atol=1e-15)


def test_rates_name_components_and_take_integers(built_fmus, root, tmp_path):
    with pytest.raises(ScenarioError, match=r"\[rates\] observer = 0: give an integer N >= 1"):
        load_scenario(_scenario(tmp_path, root, "maccepa_fig5", "[rates]\nobserver = 0\n"))
    with pytest.raises(ScenarioError, match=r"\[rates\] observr = \.\.\.: the system has no component 'observr'"):
        Master(load_scenario(_scenario(tmp_path, root, "maccepa_fig5", "[rates]\nobservr = 10\n")))


@pytest.mark.long
def test_fig8_ekfs_at_10ms_meet_the_fast_tuning_bound(built_fmus, root, tmp_path):
    q = "Q_k = 5e-8\nQ_phi_o = 1e-8\nQ_phi_j = 1e-8\nQ_dphi_j = 1e-8"  # 10 x the fast tuning's per-step noise
    path = _scenario(tmp_path, root, "spea_fig8_fast", '[rates]\nobserver_1 = { every = 10, inputs = "mean" }\n'
                     'observer_2 = { every = 10, inputs = "mean" }\n', replace=[("\nQ_k = 5e-9\n", f"\n{q}\n")])
    assert path.read_text().count("\nQ_k = 5e-8\n") == 2, "both observers scaled"
    c, d = _results(Master(load_scenario(path)).run(tmp_path / "out", progress=False))
    t = d[:, 0]
    m = t >= 55.0
    k1, true = column(c, d, "observer_1.k_hat")[m], column(c, d, "scenario.k_1")[m]
    assert np.all(true == 5.55)
    e1, e2 = rms((k1 - true) / true), rms((column(c, d, "observer_2.k_hat")[t >= 2.0] - 7.8) / 7.8)
    track = tracking_rms_deg(c, d, 5.0, output="plant.phi_o_true")
    print(f"10 ms EKFs: k-hat_1 RMS error {e1:.4f}, k-hat_2 {e2:.4f}, tracking {track:.3f} deg")
    assert e1 <= 0.03 and e2 <= 0.03 and track <= 0.5


def test_realtime_run_takes_at_least_its_simulated_time(built_fmus, root, tmp_path, capsys):
    out = tmp_path / "rt"
    assert main(["run", str(root / "scenarios" / "maccepa_fig5.toml"), "--out", str(out), "--stop-time", "2",
                 "--quiet", "--realtime"]) == 0
    s = json.loads((out / "summary.json").read_text())
    rt = s["realtime"]
    print(rt)
    assert s["loop_time"] >= 2.0 and rt["achieved_factor"] >= 1.0
    assert rt["factor"] == 1.0 and rt["policy"] == "count" and rt["steps"] == 2000
    assert 0.0 <= rt["lateness_p50"] <= rt["lateness_p99"] <= rt["lateness_max"] and 0 <= rt["overruns"] <= 2000
    assert "real time: factor" in capsys.readouterr().out


def test_realtime_policy_stop_ends_a_run_that_cannot_keep_up(built_fmus, root, tmp_path):
    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=1.0)
    # 1e-6 s of wall time per simulated second: 1 ns per 1 ms step, which no step meets
    with pytest.raises(RealtimeOverrun, match=r"real-time pacing: the step to t = 0\.001 s finished [0-9.e+-]+ ms after "
                                              r"its wall-clock deadline \(--realtime 1e-06: 1e-06 ms per 1 ms step\); "
                                              r"the run cannot keep up") as info:
        Master(sc).run(tmp_path / "stop", progress=False, realtime=1e-6, realtime_policy="stop")
    assert info.value.results is not None and info.value.results.is_file()
    s = json.loads((tmp_path / "stop" / "summary.json").read_text())
    assert (s["status"], s["error_type"], s["realtime"]["overruns"]) == ("failed", "RealtimeOverrun", 1)
