"""Tier 1: MACCEPA core equations against closed forms and finite differences."""
import math

import numpy as np
import pytest

from sftc_core.errors import ParameterError
from sftc_core.loads import GravityLoad
from sftc_core.maccepa import InputFriction, MaccepaGeometry, MaccepaParams, MaccepaPlant, derivatives

GEO = MaccepaGeometry()
ALPHAS = np.linspace(-1.2, 1.2, 25)
PRETENSIONS = (1.0e-3, 1.7e-3, 2.8e-3, 3.8e-3, 4.5e-3)


@pytest.mark.parametrize("pretension, expected", [(3.8e-3, 191.0), (2.8e-3, 141.0), (1.7e-3, 85.5), (1.0e-3, 50.3)])
def test_stiffness_at_zero_deflection_matches_closed_form(pretension, expected):
    # At alpha = 0, L_CD = |L_D - L_C| = d, so Eq. (19) reduces to k L_C L_D P / d.
    # k L_C L_D P / d with Table 1's k, L_C, L_D: 191, 141, 86 and 50 N m/rad.
    closed = GEO.spring_stiffness * GEO.lever_arm * GEO.output_link * pretension / GEO.offset
    assert GEO.stiffness(0.0, pretension) == pytest.approx(closed, rel=1e-12)
    assert GEO.stiffness(0.0, pretension) == pytest.approx(expected, rel=0.01)


def test_elastic_torque_is_odd_and_zero_at_rest():
    for p in PRETENSIONS:
        assert GEO.elastic_torque(0.0, p) == 0.0
        for a in ALPHAS:
            assert GEO.elastic_torque(-a, p) == pytest.approx(-GEO.elastic_torque(a, p), abs=1e-12)


@pytest.mark.parametrize("pretension", PRETENSIONS)
def test_stiffness_is_derivative_of_torque(pretension):
    # Eq. (19) against a central difference of Eq. (18); step 1e-6 rad gives O(1e-12) truncation.
    h = 1e-6
    for a in ALPHAS:
        fd = (GEO.elastic_torque(a + h, pretension) - GEO.elastic_torque(a - h, pretension)) / (2 * h)
        assert GEO.stiffness(a, pretension) == pytest.approx(fd, rel=1e-7, abs=1e-6)


@pytest.mark.parametrize("pretension", PRETENSIONS)
def test_stiffness_slope_is_second_derivative(pretension):
    h = 1e-6
    for a in ALPHAS:
        fd = (GEO.stiffness(a + h, pretension) - GEO.stiffness(a - h, pretension)) / (2 * h)
        assert GEO.stiffness_slope(a, pretension) == pytest.approx(fd, rel=1e-6, abs=1e-4)


def test_torque_is_linear_in_pretension():
    """Eq. (18) is linear in P with slope ``k L_C L_D sin(alpha) / L_CD(alpha)`` [N m/m] (its closed form)."""
    k, lc, ld = GEO.spring_stiffness, GEO.lever_arm, GEO.output_link
    for a in ALPHAS:
        slope = k * lc * ld * math.sin(a) / math.sqrt(lc * lc + ld * ld - 2.0 * lc * ld * math.cos(a))
        for p in PRETENSIONS:
            assert GEO.elastic_torque(a, p + 1e-3) - GEO.elastic_torque(a, p) == pytest.approx(slope * 1e-3, rel=1e-9, abs=1e-12)


def test_torque_increases_with_deflection_for_nonnegative_pretension():
    # Eq. (18) is increasing on |alpha| < pi/2 for P >= 0: the Newton bracket of Eq. (33) relies on it.
    for p in (0.0, *PRETENSIONS):
        for a in np.linspace(-1.5, 1.5, 301):
            assert GEO.stiffness(a, p) >= -1e-9


def test_input_friction_closed_form():
    f = InputFriction(coulomb=0.3, viscous=0.2, shape=10.0)
    for w in (-2.0, -0.05, 0.0, 0.01, 1.0):
        assert f.torque(w) == pytest.approx(0.3 * math.tanh(10.0 * w) + 0.2 * w, rel=1e-15)


@pytest.mark.parametrize("kind", ["pendulum", "lever"])
def test_load_derivatives(kind):
    load = GravityLoad(kind, 7.0, 0.4)
    assert load.inertia == pytest.approx(7.0 * 0.16)
    h = 1e-6
    for phi in np.linspace(-1.5, 1.5, 13):
        assert load.torque_slope(phi) == pytest.approx((load.torque(phi + h) - load.torque(phi - h)) / (2 * h), abs=1e-6)
        assert load.torque_curvature(phi) == pytest.approx(
            (load.torque_slope(phi + h) - load.torque_slope(phi - h)) / (2 * h), abs=1e-6)
    # pendulum hangs at 0 (Eq. 20), lever horizontal at 0 (Eq. 51)
    assert load.torque(0.0) == pytest.approx(0.0 if kind == "pendulum" else 7.0 * 9.81 * 0.4)


def test_invalid_parameters_are_refused_with_a_reason():
    with pytest.raises(ParameterError, match="input inertia J_i = -1.0 kg m\\^2 must be > 0"):
        MaccepaParams(input_inertia=-1.0)
    with pytest.raises(ParameterError, match="spring stiffness k = nan"):
        MaccepaGeometry(spring_stiffness=float("nan"))
    with pytest.raises(ParameterError, match="load kind 'rope' is unknown"):
        GravityLoad("rope")
    with pytest.raises(ParameterError, match="substeps"):
        MaccepaPlant(MaccepaParams(), substeps=0)


def _closed_loop_torques(params, pretension, n, h):
    """Torque sequence of the SEA controller tracking the Fig. 5 reference from rest (1 ms samples)."""
    from sftc_core.controller_sea import MaccepaController, SeaControlSettings
    from sftc_core.stimuli import Reference

    ctrl = MaccepaController(params, SeaControlSettings(desired_inertia=5 * params.input_inertia))
    ref = Reference()
    plant = MaccepaPlant(params, substeps=20)
    torques = []
    for k in range(n):
        x = plant.state
        o = ctrl.compute(*ref.evaluate(k * h), *x, pretension, params.geometry.stiffness(x[1] - x[0], pretension))
        torques.append(o.tau_i)
        plant.step(h, o.tau_i, 0.0, pretension)
    return torques


def _reference_solution(params, inputs, h):
    """DOP853 at rtol 1e-12 on each zero-order-hold interval (agrees with Radau to 5e-13 rad)."""
    from scipy.integrate import solve_ivp

    x = np.zeros(4)
    out = []
    for u in inputs:
        sol = solve_ivp(lambda t, y: derivatives(params, tuple(y), *u), (0.0, h), x,
                        method="DOP853", rtol=1e-12, atol=1e-14)
        x = sol.y[:, -1]
        out.append(x.copy())
    return np.array(out)


@pytest.mark.parametrize("pretension", [1.7e-3, 3.8e-3])
def test_plant_substepping_matches_tight_tolerance_reference(pretension):
    """20 RK4 sub-steps per 1 ms against DOP853 (rtol 1e-12) over the first 1.5 s of the Fig. 5 loop.

    The torques are those the controller commands while the pendulum starts
    from rest (the most demanding part of the run), replayed open loop through
    both integrators. Measured: 2e-8 rad on the angles (1e-9 with 40
    sub-steps, 2e-4 with 5): the bound of 1e-7 rad is the accuracy claim in README.
    """
    params = MaccepaParams()
    h = 1e-3
    inputs = [(tq, 0.0, pretension) for tq in _closed_loop_torques(params, pretension, 1500, h)]
    ref = _reference_solution(params, inputs, h)
    plant = MaccepaPlant(params, (0.0, 0.0, 0.0, 0.0), substeps=20)
    ours = np.array([plant.step(h, *u) for u in inputs])
    err_angles = np.max(np.abs(ours[:, :2] - ref[:, :2]))
    err_speeds = np.max(np.abs(ours[:, 2:] - ref[:, 2:]))
    assert err_angles < 1e-7
    assert err_speeds < 1e-4
    # the test has teeth: 5 sub-steps (|lambda h| ~ 3 on the friction mode) is far off
    coarse = MaccepaPlant(params, (0.0, 0.0, 0.0, 0.0), substeps=5)
    coarse_out = np.array([coarse.step(h, *u) for u in inputs])
    assert np.max(np.abs(coarse_out[:, :2] - ref[:, :2])) > 100 * err_angles


def test_measurement_noise_is_seeded_and_has_the_requested_variance():
    params = MaccepaParams()
    a = MaccepaPlant(params, noise_variance=0.7, seed=5)
    b = MaccepaPlant(params, noise_variance=0.7, seed=5)
    xa = [a.step(1e-3, 1.0, 0.0, 3.8e-3) and a.tau_i_meas for _ in range(4000)]
    xb = [b.step(1e-3, 1.0, 0.0, 3.8e-3) and b.tau_i_meas for _ in range(4000)]
    assert xa == xb
    noise = np.array(xa) - 1.0
    # sample variance of 4000 draws: standard error 0.7 * sqrt(2/4000) = 0.016
    assert np.var(noise) == pytest.approx(0.7, abs=0.07)
