"""Tier 1: control law, trajectory generation, observer, stimuli and stability against closed forms."""
import math

import numpy as np
import pytest

from sftc_core.controller_sea import MaccepaController, SeaControlSettings
from sftc_core.errors import EstimatorError, ParameterError
from sftc_core.impedance import adapt_pea, adapt_sea, control_input, impedance_torque, interaction_stiffness_sea
from sftc_core.maccepa import MaccepaGeometry, MaccepaParams
from sftc_core.newton import solve_increasing
from sftc_core.stimuli import Interaction, Reference, StepSchedule
from sftc_core.ukf_pretension import PretensionUKF

GEO = MaccepaGeometry()


def test_newton_solves_eq3_and_handles_zero_slope():
    # P = 0 and alpha = 0: h'(0) = 0, where plain Eq. (33) divides by zero; the safeguard bisects.
    for p in (0.0, 1.7e-3, 3.8e-3):
        for target in (-25.0, -1.0, 0.5, 13.7, 27.0):
            r = solve_increasing(lambda a: GEO.elastic_torque(a, p), lambda a: GEO.stiffness(a, p), target, 0.0, -1.4, 1.4)
            assert r.converged and abs(GEO.elastic_torque(r.root, p) - target) <= 1e-9


def test_newton_warm_start_converges_in_few_iterations():
    p = 2.8e-3
    r0 = solve_increasing(lambda a: GEO.elastic_torque(a, p), lambda a: GEO.stiffness(a, p), 20.0, 0.0, -1.4, 1.4)
    r1 = solve_increasing(lambda a: GEO.elastic_torque(a, p), lambda a: GEO.stiffness(a, p), 20.01, r0.root, -1.4, 1.4)
    assert r1.converged and r1.iterations <= 2


def test_newton_reports_an_unreachable_target():
    r = solve_increasing(lambda a: GEO.elastic_torque(a, 1e-3), lambda a: GEO.stiffness(a, 1e-3), 1e4, 0.0, -1.4, 1.4)
    assert not r.converged and r.root == 1.4


def test_impedance_law_closed_forms():
    # Eq. (2)
    assert control_input(2.0, 3.0, 4.0, 5.0, 6.0, 1.0, 0.5, 0.2, 0.1) == pytest.approx(2 * 3 + 4 + 5 * 0.5 + 6 * 0.1)
    # Eq. (1) without inertia shaping: tau_i = u + friction
    assert impedance_torque(1.0, 1.0, 7.0, 100.0, 0.3) == pytest.approx(7.3)
    # with J_i,d = 2 J_i: half of u and half of tau_c
    assert impedance_torque(1.0, 2.0, 8.0, 4.0, 0.0, 1.0) == pytest.approx(4.0 + 2.0 + 1.0)


@pytest.mark.parametrize("k_s", [62.6, 85.0, 141.0, 191.0, 390.0])
def test_sea_adaptation_restores_the_interaction_stiffness(k_s):
    # Eq. (17) inverts Eq. (16): the series combination of k_s and k_c is k_int,d.
    a = adapt_sea(k_s, 50.0)
    assert not a.saturated
    assert interaction_stiffness_sea(k_s, a.k_c) == pytest.approx(50.0, rel=1e-12)


def test_sea_adaptation_saturates_below_the_eq12_bound():
    a = adapt_sea(55.0, 50.0, min_ratio=1.25)
    assert a.saturated and a.k_s_used == 62.5 and a.k_c == pytest.approx(250.0)
    a = adapt_sea(0.0, 50.0)
    assert a.saturated and math.isfinite(a.k_c)


def test_pea_adaptation():
    assert adapt_pea(15.2, 100.0).k_c == pytest.approx(84.8)
    assert adapt_pea(120.0, 100.0).saturated


def test_trajectory_generation_meets_eq3_and_its_derivative():
    params = MaccepaParams()
    ctrl = MaccepaController(params, SeaControlSettings(desired_inertia=5 * params.input_inertia))
    ref = Reference()
    h = 1e-5
    for t in (0.3, 1.1, 2.0):
        r = ref.evaluate(t)
        o = ctrl.compute(*r, r[0], r[0], r[1], r[1], 2.8e-3, 141.0)
        target = params.load.inertia * r[2] + params.load.torque(r[0])
        assert GEO.elastic_torque(o.alpha_d, 2.8e-3) == pytest.approx(target, abs=1e-9)  # Eq. (3)
        a0 = o.alpha_d
        o1 = ctrl.compute(*ref.evaluate(t + h), r[0], r[0], r[1], r[1], 2.8e-3, 141.0)
        # d alpha_d / dt from implicit differentiation vs a finite difference in time
        assert (o1.alpha_d - a0) / h == pytest.approx(o.dphi_i_d - r[1], rel=1e-3, abs=1e-6)


def test_controller_at_rest_on_target_commands_the_static_torque():
    params = MaccepaParams()
    ctrl = MaccepaController(params, SeaControlSettings(desired_inertia=params.input_inertia))
    phi = math.radians(30.0)
    o = ctrl.compute(phi, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.8e-3, 191.0)
    # pendulum held at 30 deg: alpha_d carries m g l sin 30 deg; with phi_i = 0 the PD term pulls towards phi_i,d
    assert GEO.elastic_torque(o.alpha_d, 3.8e-3) == pytest.approx(params.load.torque(phi), abs=1e-9)
    on_target = ctrl.compute(phi, 0.0, 0.0, 0.0, 0.0, phi, phi + o.alpha_d, 0.0, 0.0, 3.8e-3, 191.0)
    assert on_target.tau_i == pytest.approx(params.load.torque(phi), abs=1e-9)


def test_settings_refuse_invalid_values():
    with pytest.raises(ParameterError, match="interaction stiffness k_int,d = -1.0 N m/rad must be > 0"):
        SeaControlSettings(interaction_stiffness=-1.0)
    with pytest.raises(ParameterError, match="min_stiffness_ratio must be > 1"):
        SeaControlSettings(min_stiffness_ratio=1.0)


def test_ukf_recovers_the_pretension_from_noisy_torque():
    """Exact deflections, torque noise of variance 0.7: the paper's tuning converges to a few percent."""
    params = MaccepaParams()
    ukf = PretensionUKF(params.geometry, params.friction, initial_estimate=0.0)
    rng = np.random.default_rng(1)
    p_true = 2.8e-3
    est = []
    for k in range(20000):
        alpha = 0.07 * math.sin(2 * math.pi * 0.2 * k * 1e-3)
        tau = GEO.elastic_torque(alpha, p_true) + rng.normal(0.0, math.sqrt(0.7))
        est.append(ukf.step(alpha, 0.0, tau))
    est = np.array(est[5000:])
    assert np.sqrt(np.mean(((est - p_true) / p_true) ** 2)) < 0.03
    assert ukf.k_s_hat == pytest.approx(GEO.stiffness(alpha, ukf.p_hat))


def test_ukf_refuses_nonfinite_measurement():
    params = MaccepaParams()
    ukf = PretensionUKF(params.geometry, params.friction)
    with pytest.raises(EstimatorError, match="lost its covariance"):
        ukf.step(0.1, 0.0, float("nan"))


@pytest.mark.parametrize("ref", [Reference("sine", 0.1, 0.5, 0.2, 0.3), Reference("sigmoid", start=0.5, end=1.0, center=20.0, time_constant=1.5)])
def test_reference_derivatives_match_finite_differences(ref):
    h = 1e-4
    for t in (0.0, 3.3, 18.7, 20.0, 23.1):
        d = ref.evaluate(t)
        plus, minus = ref.evaluate(t + h), ref.evaluate(t - h)
        for n in range(4):
            assert d[n + 1] == pytest.approx((plus[n] - minus[n]) / (2 * h), rel=1e-5, abs=1e-7)


def test_schedules_and_interaction():
    s = StepSchedule(3.8e-3, (33.0, 68.0), (2.8e-3, 1.7e-3))
    assert [s.value(t) for t in (0.0, 32.999, 33.0, 67.9, 68.0, 100.0)] == [3.8e-3, 3.8e-3, 2.8e-3, 2.8e-3, 1.7e-3, 1.7e-3]
    i = Interaction((16.0,), (8.0,), 2.0)
    assert i.torque(15.9) == 0.0 and i.torque(17.0) == pytest.approx(8.0) and i.torque(18.0) == 0.0
    sine = Interaction(sine_amplitude=5.0, sine_frequency=0.4, sine_start=10.0, sine_stop=20.0)
    assert sine.torque(10.625) == pytest.approx(5.0) and sine.torque(20.0) == 0.0
    with pytest.raises(ParameterError, match="2 step times but 1 step values"):
        StepSchedule(1.0, (1.0, 2.0), (0.5,))


def test_stability_check_separates_the_paper_configuration_from_ours():
    """Eigenvalues over the Fig. 5 operating points (k_s 85-250 N m/rad at rest, 0-0.66 rad/s input speed)."""
    from sftc_core.stability import sweep, worst

    params = MaccepaParams()
    angles = np.radians(np.linspace(-30, 30, 7))
    pretensions = (3.8e-3, 2.8e-3, 1.7e-3)
    speeds = (0.0, 0.66)
    paper = sweep(params, SeaControlSettings(desired_inertia=params.input_inertia), angles, pretensions, speeds)
    ours = sweep(params, SeaControlSettings(desired_inertia=5 * params.input_inertia), angles, pretensions, speeds)
    # continuous time (Eq. 7): both stable, as the paper proves
    assert max(s.max_real for s in paper) < 0 and max(s.max_real for s in ours) < 0
    # sampled at 1 ms: the paper's J_i,d = J_i is far outside the unit circle, 5 J_i inside
    assert worst(paper).spectral_radius > 5.0
    assert worst(ours).spectral_radius < 1.0
    jacobi = sweep(params, SeaControlSettings(desired_inertia=5 * params.input_inertia), angles, pretensions, speeds,
                   delay_steps=1)
    assert worst(jacobi).spectral_radius < 1.0
