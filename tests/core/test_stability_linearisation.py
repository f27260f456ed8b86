"""Tier 1: the stability analyses' Jacobians, taken numerically from the model functions, against closed forms.

:func:`sftc_core.stability.linear_loop` and :func:`sftc_core.stability_pea.linear_loop`
differentiate the plants' ``derivatives`` and the controllers' laws by central
differences (:mod:`sftc_core.linearise`). The closed forms below are the
linearisations written out by hand (Eqs. (6), (18), (21) with the SEA law
Eqs. (1), (2), (17); Eqs. (8), (22)-(32) with the drive loops and the PEA law).

Tolerance: the extrapolated central difference's error is about
``eps^(4/5) = 3e-13`` of ``|f| / s`` per column, where ``s`` is the length the
function bends on (module docstring of :mod:`sftc_core.linearise`). The
lengths given are estimates (0.14 rad for Eq. (18), ``1/S`` for Eq. (21)), so a
factor of ten or more either way is expected: each entry is checked to 1e-10
of its row's largest entry (measured: 5e-12 for the MACCEPA, 3e-13 for the
+SPEA). A lossless loop's eigenvalues at 1100 rad/s then stay within 1e-7 of
the imaginary axis (tests/paper/test_lever.py checks 1e-6).
"""
import math

import numpy as np
import pytest

from sftc_core.controller_pea import PeaControlSettings
from sftc_core.controller_sea import SeaControlSettings
from sftc_core.friction import StribeckFriction
from sftc_core.impedance import adapt_pea, adapt_sea
from sftc_core.linearise import STEP_PER_SCALE, central_step, jacobian
from sftc_core.loads import GravityLoad
from sftc_core.maccepa import MaccepaParams
from sftc_core.newton import solve_increasing
from sftc_core.spea import PositionLoop, SpeaParams
from sftc_core import stability, stability_pea


def _rows_close(numerical, closed, rel=1e-10):
    assert numerical.shape == closed.shape
    for row_n, row_c in zip(numerical, closed):
        scale = max(np.max(np.abs(row_c)), 1e-300)
        np.testing.assert_allclose(row_n, row_c, rtol=0.0, atol=rel * scale)


def test_central_step_and_jacobian_of_a_known_function():
    """The step is eps^(1/5) of the scale (or of |x| beyond it); d(sin x, x y^2)/d(x, y) to 1e-12.

    Error of the extrapolated central difference about eps^(4/5) = 3e-13 of the O(1) values here."""
    assert STEP_PER_SCALE == pytest.approx(7.4009e-4, rel=1e-4)
    assert central_step(0.2, 1.0) == STEP_PER_SCALE and central_step(-3.0, 1.0) == 3.0 * STEP_PER_SCALE
    x, y = 0.7, -1.3
    j = jacobian(lambda v: (math.sin(v[0]), v[0] * v[1] ** 2), (x, y), (1.0, 1.0))
    np.testing.assert_allclose(j, [[math.cos(x), 0.0], [y * y, 2 * x * y]], rtol=0.0, atol=1e-12)


def _sea_closed_form(params, settings, point):
    """A, B, G of the MACCEPA loop written out (what stability.py held before it differentiated the model)."""
    geo, load = params.geometry, params.load
    p = point.pretension
    alpha = solve_increasing(lambda a: geo.elastic_torque(a, p), lambda a: geo.stiffness(a, p),
                             load.torque(point.phi_o) + point.tau_int, 0.0,
                             -settings.max_deflection, settings.max_deflection).root
    k_s = geo.stiffness(alpha, p)  # Eq. (19)
    g_slope = load.torque_slope(point.phi_o)
    f = params.friction
    sech = 1.0 / math.cosh(f.shape * point.dphi_i)
    c_f = f.viscous + f.coulomb * f.shape * sech * sech  # d/d dphi_i of Eq. (21)
    c_u = 0.0 if params.unmodelled_friction is None else params.unmodelled_friction.slope(point.dphi_i)
    j_o, j_i = load.inertia, params.input_inertia
    r = j_i / (j_i if settings.desired_inertia is None else settings.desired_inertia)
    k_c = adapt_sea(k_s, settings.interaction_stiffness, settings.min_stiffness_ratio).k_c
    a = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0],
                  [(-k_s - g_slope) / j_o, k_s / j_o, 0.0, 0.0],
                  [k_s / j_i, -k_s / j_i, 0.0, -(c_f + c_u) / j_i]])
    b = np.array([[0.0], [0.0], [0.0], [1.0 / j_i]])
    g = np.array([[-(1.0 - r) * k_s, (1.0 - r) * k_s - r * k_c, 0.0, c_f - r * settings.damping]])
    return a, b, g, alpha, k_s, k_c


SEA_CASES = [
    # Fig. 5 bench, the 1 ms configuration (5 J_i) and the paper's J_i,d = J_i, at rest and moving
    (MaccepaParams(), SeaControlSettings(desired_inertia=9.5e-4), stability.OperatingPoint(0.3, 3.8e-3, 0.0)),
    (MaccepaParams(), SeaControlSettings(desired_inertia=9.5e-4), stability.OperatingPoint(-0.5, 1.7e-3, 0.66)),
    (MaccepaParams(), SeaControlSettings(), stability.OperatingPoint(0.1, 2.8e-3, -0.3)),
    # the lever with unmodelled friction, a steady push, shaping on; speeds off the kink at 0
    (MaccepaParams(load=GravityLoad("lever", 1.8, 0.2), unmodelled_friction=StribeckFriction()),
     SeaControlSettings(desired_inertia=0.95e-4, damping=0.2, interaction_stiffness=20.0),
     stability.OperatingPoint(math.radians(30.0), 3.5e-3, -0.37, 1.5)),
    (MaccepaParams(load=GravityLoad("lever", 1.8, 0.2), unmodelled_friction=StribeckFriction()),
     SeaControlSettings(desired_inertia=1.9e-4, damping=0.2, interaction_stiffness=20.0),
     stability.OperatingPoint(math.radians(-10.0), 2.0e-3, 0.2, -0.8)),
]


@pytest.mark.parametrize("params, settings, point", SEA_CASES)
def test_sea_linearisation_equals_the_closed_form(params, settings, point):
    a, b, g, info = stability.linear_loop(params, settings, point)
    a_c, b_c, g_c, alpha, k_s, k_c = _sea_closed_form(params, settings, point)
    assert (info["deflection"], info["k_s"], info["k_c"]) == (alpha, k_s, k_c)
    _rows_close(a, a_c)
    _rows_close(b, b_c)
    _rows_close(g, g_c)


def _pea_closed_form(params, settings, point, loop):
    """A, B, G of the +SPEA loop written out (what stability_pea.py held before it differentiated the model)."""
    k = list(point.stiffness)
    n = len(k)
    p = params
    r = p.ratio
    c_o, c_j, c_c = point.c_o, point.c_j, point.controller_branch
    j_i, j_i_ctrl = p.rigid_inertia(c_o), p.rigid_inertia(c_c)
    ratio = j_i_ctrl / (j_i_ctrl if settings.desired_inertia is None else settings.desired_inertia)
    k_s = sum(k)
    k_c = adapt_pea(k_s, settings.interaction_stiffness, settings.min_virtual_stiffness).k_c
    k_g = p.load.torque_slope(point.phi_o)
    j_u = p.motor_inertia * r
    dim = 2 + 2 * n
    a = np.zeros((dim, dim))
    a[0, 1] = 1.0
    a[1, 0] = -(k_g + k_s) / j_i
    a[1, 1] = -p.motor_damping * r * r * c_o / j_i
    for j, kj in enumerate(k):
        pj, vj = 2 + j, 2 + n + j
        a[1, pj] = kj / j_i
        a[pj, vj] = 1.0
        a[vj, pj] = (-p.torque_constant * loop.kp - kj / (r * c_j)) / j_u
        a[vj, vj] = (-p.torque_constant * loop.kd - p.motor_damping * r) / j_u
        a[vj, 0] = kj / (r * c_j) / j_u
    b = np.zeros((dim, 1))
    b[1, 0] = p.torque_constant * r * c_o / j_i
    gain = 1.0 / (p.torque_constant * r * c_c)
    g = np.zeros((1, dim + 1))
    g[0, 0] = (k_g + (1.0 - ratio) * k_s - ratio * k_c) * gain
    for j, kj in enumerate(k):
        g[0, 2 + j] = -(1.0 - ratio) * kj * gain
    g[0, dim] = (p.motor_damping * r * r * c_c - ratio * settings.damping) * gain
    return a, b, g


ETA = SpeaParams().efficiency


@pytest.mark.parametrize("stiffness", [(7.4, 7.8), (3.0,), (7.4, 0.5, 6.0)])
@pytest.mark.parametrize("c_o, c_j, c_c", [(ETA, ETA, None), (1 / ETA, ETA, ETA), (ETA, 1 / ETA, 1 / ETA)])
@pytest.mark.parametrize("desired_inertia", [None, 0.5])
def test_pea_linearisation_equals_the_closed_form(stiffness, c_o, c_j, c_c, desired_inertia):
    params, loop = SpeaParams(), PositionLoop()
    settings = PeaControlSettings(desired_inertia=desired_inertia, nominal_stiffness=stiffness)
    point = stability_pea.PeaOperatingPoint(math.radians(25.0), stiffness, c_o, c_j, c_c)
    a, b, g, _ = stability_pea.linear_loop(params, settings, point, loop)
    a_c, b_c, g_c = _pea_closed_form(params, settings, point, loop)
    _rows_close(a, a_c)
    _rows_close(b, b_c)
    _rows_close(g, g_c)


def test_at_rest_the_unmodelled_friction_kink_enters_with_the_mean_of_its_two_slopes():
    """At dphi_i = 0 the Stribeck excess switches from F_- to F_+ (a kink): the central difference takes the
    mean of the one-sided slopes ``(F_+ + F_-) S_u / 2 + sigma_u`` (0.5 * 10 / 2 + 0.6 = 3.1 N m s/rad here)."""
    u = StribeckFriction()
    params = MaccepaParams(load=GravityLoad("lever", 1.8, 0.2), unmodelled_friction=u)
    settings = SeaControlSettings(desired_inertia=0.95e-4, damping=0.2, interaction_stiffness=20.0)
    a, _, _, _ = stability.linear_loop(params, settings, stability.OperatingPoint(0.5, 3.5e-3, 0.0))
    f = params.friction
    c_f = f.viscous + f.coulomb * f.shape  # Eq. (21) at rest
    c_u = 0.5 * (u.excess_positive + u.excess_negative) * u.shape + u.viscous
    assert c_u == pytest.approx(3.1)
    assert a[3, 3] == pytest.approx(-(c_f + c_u) / params.input_inertia, rel=1e-8)
