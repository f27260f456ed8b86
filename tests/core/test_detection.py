"""Fault detector: the CUSUM core on known inputs, then the observers' alarms in co-simulations of the paper's scenarios."""
import json
import math

import numpy as np
import pytest

from sftc_core.detection import PRETENSION_TUNING, STIFFNESS_TUNING, CusumDetector, normalised_update
from sftc_core.errors import ParameterError

H = 1e-3


def _feed(det, z, estimate=3.8e-3, std=1e-5, t0=0.0):
    alarms = []
    for k, zk in enumerate(z):
        t = t0 + k * H
        before = det.alarm
        if det.update(t, estimate, std, float(zk)) and not before:
            alarms.append(t)
    return alarms


def test_normalised_update_of_a_scalar_measurement_is_the_signed_normalised_innovation():
    # K = Pxz / S with Pxz = -2e-4, S = 0.9, nu = 1.5: z = sign(K) nu / sqrt(S) = -1.5 / sqrt(0.9)
    K = np.array([-2e-4 / 0.9])
    z = normalised_update(K, np.array([1.5]), np.array([[0.9]]))
    assert z == pytest.approx(-1.5 / math.sqrt(0.9), rel=1e-12)
    assert normalised_update(np.zeros(1), np.array([1.5]), np.array([[0.9]])) == 0.0


def test_white_noise_gives_no_alarm_and_a_mean_shift_is_caught_within_its_transient():
    # 200 s of N(0, 1) at 1 ms for each tuning: the CUSUM's false-alarm period is of the order of
    # exp(2 delta (h + 1.17)) / (2 delta^2) samples, 8e6 (UKF tuning), 1e18 (EKF tuning).
    rng = np.random.default_rng(3)
    for tuning in (PRETENSION_TUNING, STIFFNESS_TUNING):
        det = CusumDetector(*tuning, arm_time=0.0)
        assert _feed(det, rng.standard_normal(200_000)) == []
    # Fig. 5's first fault: z has mean -1.5 over the 50 ms the UKF needs to converge (measured): the
    # CUSUM gains about 1 per sample and crosses h = 14 within the transient.
    z = rng.standard_normal(2000)
    z[1000:1050] -= 1.5
    det = CusumDetector(*PRETENSION_TUNING, arm_time=0.0)
    alarms = _feed(det, z)
    assert len(alarms) == 1 and 1.0 <= alarms[0] <= 1.05


def test_arming_waits_for_the_settle_time_and_the_converged_variance():
    det = CusumDetector(threshold=5.0, drift=0.5, arm_time=2.0, arm_rel_std=0.05)
    # before 2 s nothing accumulates, even a huge shift
    assert _feed(det, np.full(1000, -3.0), t0=0.0) == [] and not det.armed
    # after 2 s but with std 10 % of the estimate: still disarmed (the UKF is converging from P-hat = 0)
    assert _feed(det, np.full(100, -3.0), std=3.8e-4, t0=2.0) == [] and not det.armed
    assert det.update(2.2, 3.8e-3, 1e-5, 0.0) is False and det.armed and det.healthy == 3.8e-3


def test_alarm_holds_while_crossing_then_clears_and_rearms_and_reports_the_severity():
    det = CusumDetector(threshold=5.0, drift=0.5, clip=3.0, arm_time=0.0, hold_time=1.0)
    det.update(0.0, 3.8e-3, 1e-5, 0.0)
    # a clipped shift of -3 adds 2.5 per sample: crossing on the 3rd sample, then every 3rd while it lasts
    alarms = _feed(det, np.full(500, -3.0), estimate=2.8e-3, t0=H)
    assert alarms == [pytest.approx(3 * H)]
    assert det.alarm and det.severity == pytest.approx(1 - 2.8 / 3.8)
    # quiet for 1 s after the last crossing (at ~0.5 s): the alarm clears at 1.5 s, a new fault alarms again
    quiet = _feed(det, np.zeros(1100), estimate=2.8e-3, t0=0.501)
    assert quiet == [] and not det.alarm
    assert _feed(det, np.full(10, 3.0), estimate=2.8e-3, t0=1.7) != []
    assert det.alarms == 2


@pytest.mark.parametrize("kwargs, match", [
    ({"threshold": 0.0}, "CUSUM threshold h"), ({"drift": -1.0}, "CUSUM drift delta"),
    ({"clip": 0.0}, "CUSUM clip"), ({"arm_time": -1.0}, "arm time"), ({"hold_time": math.nan}, "alarm hold time"),
])
def test_bad_detector_parameters_are_refused_by_name(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        CusumDetector(**kwargs)


def _run(root, built_fmus, tmp_path, scenario, sets, stop):
    from orchestrator.engine.master import Master
    from orchestrator.analyses.run_metrics import write_metrics
    from orchestrator.system.scenario import load_scenario

    sc = load_scenario(root / "scenarios" / scenario, sets, stop)
    Master(sc).run(tmp_path, progress=False)
    return json.loads(write_metrics(tmp_path).read_text())


def _check_detected(metrics, n_faults):
    faults = metrics["faults"]
    assert len(faults) == n_faults
    for f in faults:
        assert f["detected"], f
        assert 0.0 <= f["detection_delay"] <= 0.5, f
    assert metrics["false_alarms"] == 0, metrics["false_alarm_times"]


def test_fig5_faults_moved_early_are_detected_within_half_a_second(root, built_fmus, tmp_path):
    # Fig. 5 (P-hat from 0, noise on) with its two faults at 7 s and 10 s instead of 33 s and 68 s; the alarm
    # of the first must clear before the second can be told apart, so it is held 1 s instead of 5 s.
    m = _run(root, built_fmus, tmp_path, "maccepa_fig5.toml",
             ["scenario.P_step_times=[7.0, 10.0]", "observer.alarm_hold_time=1.0"], 11.0)
    _check_detected(m, 2)
    assert m["faults"][0]["true_severity"] == pytest.approx(1 - 2.8 / 3.8)


def test_fig8_fault_moved_early_is_detected_by_unit_1_only(root, built_fmus, tmp_path):
    m = _run(root, built_fmus, tmp_path, "spea_fig8.toml", ["scenario.k_1_step_times=[7.0]"], 8.0)
    _check_detected(m, 1)
    assert m["faults"][0]["component"] == "observer_1"


@pytest.mark.long
@pytest.mark.parametrize("scenario, n_faults", [("maccepa_fig5.toml", 2), ("spea_fig8.toml", 1)])
def test_paper_scenario_faults_are_detected_within_half_a_second(root, built_fmus, tmp_path, scenario, n_faults):
    # Fig. 5: faults at 33 s and 68 s (measured delays 6 and 4 ms); Fig. 8: at 45 s (measured 213 ms).
    _check_detected(_run(root, built_fmus, tmp_path, scenario, [], 70.0 if n_faults == 2 else 50.0), n_faults)


@pytest.mark.long
@pytest.mark.parametrize("scenario, sets", [
    ("maccepa_fig5.toml", ["scenario.P_step_times=[]", "scenario.P_step_values=[]"]),
    ("spea_fig8.toml", ["scenario.k_1_step_times=[]", "scenario.k_1_step_values=[]"]),
])
def test_no_false_alarm_in_100_s_fault_free_runs_with_noise(root, built_fmus, tmp_path, scenario, sets):
    m = _run(root, built_fmus, tmp_path, scenario, sets, 100.0)
    assert m["faults"] == [] and m["false_alarms"] == 0, m["false_alarm_times"]
