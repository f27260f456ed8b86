"""Eq. (15) along a free-motion run: the storage of Eqs. (10)/(11) does not grow."""
import math

import numpy as np
import pytest

from sftc_core.passivity import dissipation, power_balance, storage_pea, storage_sea


def test_storage_closed_forms_and_eq15_on_the_linear_loop():
    """On Eq. (7) itself (integrated finely), dV/dt = -d_c de_i^2 to the integrator's accuracy."""
    from scipy.integrate import solve_ivp

    j_o, j_id, d_c, k_s, k_c = 1.12, 9.5e-4, 2.0, 191.0, 67.7
    m = np.diag([j_o, j_id])
    k = np.array([[k_s, -k_s], [-k_s, k_s + k_c]])
    dm = np.diag([0.0, d_c])

    def f(t, x):
        return np.concatenate([x[2:], np.linalg.solve(m, -k @ x[:2] - dm @ x[2:])])

    t = np.linspace(0.0, 0.5, 50001)  # 10 us: the fast input mode (-1960 1/s) is resolved
    sol = solve_ivp(f, (0.0, 0.5), [0.05, 0.0, 0.0, 0.0], t_eval=t, rtol=1e-11, atol=1e-13, method="DOP853")
    e_o, e_i, de_o, de_i = sol.y
    v = storage_sea(j_o, j_id, k_s, k_c, e_o, e_i, de_o, de_i)
    assert v[0] == pytest.approx(0.5 * k_s * 0.05 ** 2)
    tm, vdot, diss = power_balance(t, v, dissipation(d_c, de_i))
    # central difference error ~ (h lambda)^2 / 6 = (1e-5 x 1960)^2 / 6 = 6e-5 of the fastest term
    assert np.max(np.abs(vdot + diss)) <= 1e-3 * np.max(diss)
    assert storage_pea(2.0, 3.0, 4.0, 0.1, 0.2) == pytest.approx(0.5 * 2.0 * 0.04 + 0.5 * 7.0 * 0.01)


def _free_motion(j_id_factor, h, duration, offset_deg=3.0):
    """MACCEPA loop of the core classes (the blocks' step order), P known exactly, no noise, no interaction:
    fixed reference 0 deg, started at rest 3 deg off it. Returns t and the storage/dissipation inputs."""
    from sftc_core.controller_sea import MaccepaController, SeaControlSettings
    from sftc_core.maccepa import MaccepaParams, MaccepaPlant

    p = MaccepaParams()
    geo, pre = p.geometry, 3.8e-3
    j_id = j_id_factor * p.input_inertia
    ctrl = MaccepaController(p, SeaControlSettings(desired_inertia=j_id, damping=2.0, interaction_stiffness=50.0))
    x0 = math.radians(offset_deg)
    plant = MaccepaPlant(p, (x0, x0, 0.0, 0.0), substeps=20)
    rows = []
    for k in range(int(round(duration / h))):
        po, pi, vo, vi = plant.state
        o = ctrl.compute(0.0, 0.0, 0.0, 0.0, 0.0, po, pi, vo, vi, pre, geo.stiffness(pi - po, pre))
        rows.append((k * h, -po, o.phi_i_d - pi, -vo, o.dphi_i_d - vi, o.k_s, o.k_c))
        plant.step(h, o.tau_i, 0.0, pre)
    r = np.array(rows)
    return p, j_id, r


def test_storage_never_grows_along_a_free_motion_run_at_1ms():
    """The project's 1 ms configuration (J_i,d = 5 J_i, d_c = 2, k_int,d = 50): dV/dt <= 0 at every sample.

    V is Eq. (10) with the recorded k_s, k_c plus the pendulum's potential U(k_g, e_o) (Eq. 7 leaves
    gravity out; without it dV/dt reaches +0.24 W here). Tolerance 1e-12 W: the round-off of a central
    difference of V (2.2e-16 x 0.13 J / 1 ms = 3e-14 W), nothing else; measured max dV/dt = -2.5e-6 W.
    Eq. (15)'s equality dV/dt = -d_c de_i^2 holds only up to the sampling (|dV/dt + D| <= 1.2 W at 1 ms,
    0.12 W at 0.1 ms against a peak dissipation of 3.7 W), so the check is the inequality.
    """
    p, j_id, r = _free_motion(5.0, 1e-3, 3.0)
    t, e_o, e_i, de_o, de_i, k_s, k_c = r.T
    k_g = p.load.torque_slope(0.0)
    v = storage_sea(p.load.inertia, j_id, k_s, k_c, e_o, e_i, de_o, de_i, k_g)
    tm, vdot, diss = power_balance(t, v, dissipation(2.0, de_i))
    assert np.max(vdot) <= 1e-12
    assert v[-1] < 0.1 * v[0]  # and it is dissipated: 0.0076 J left of 0.130 J after 3 s
    without_gravity = storage_sea(p.load.inertia, j_id, k_s, k_c, e_o, e_i, de_o, de_i)
    _, vdot0, _ = power_balance(t, without_gravity, diss)
    assert np.max(vdot0) > 0.1  # Eq. (10) as printed is not a storage of the loop with a pendulum


def test_paper_configuration_at_1ms_gains_energy():
    """J_i,d = J_i at 1 ms (spectral radius 5.5): the sampled loop is not passive, V grows within 10 ms."""
    p, j_id, r = _free_motion(1.0, 1e-3, 0.01, offset_deg=0.5)
    t, e_o, e_i, de_o, de_i, k_s, k_c = r.T
    v = storage_sea(p.load.inertia, j_id, k_s, k_c, e_o, e_i, de_o, de_i, p.load.torque_slope(0.0))
    assert v[-1] > 10.0 * v[0]


def _spea_free_motion(eta, desired_inertia=None, duration=4.0):
    """+SPEA loop of the core classes (q = 3, k-hat = k, no noise, no interaction), k_int,d = 100, d_c = 1:
    fixed reference 0 deg, output started at rest 3 deg off it, springs at their equilibria.
    With inertia shaping, tau_int comes from the transducer as in the controller block."""
    from sftc_core.controller_pea import PeaControlSettings, SpeaController
    from sftc_core.spea import SpeaParams, SpeaPlant

    p = SpeaParams(efficiency=eta)
    k = [7.4, 7.8]
    ctrl = SpeaController(p, PeaControlSettings(desired_inertia=desired_inertia, damping=1.0, interaction_stiffness=100.0))
    plant = SpeaPlant(p, 3, initial_phi_o=math.radians(3.0), initial_phi=[0.0, 0.0], substeps=10)
    h = 1e-3
    rows = []
    for n in range(int(round(duration / h))):
        tau_int = 0.0
        if desired_inertia is not None:
            f_s = sum(kj * (plant.meas_phi_o - pj) for kj, pj in zip(k, plant.meas_phi))
            tau_int = plant.tau_o - p.load.torque(plant.meas_phi_o) - f_s
        o = ctrl.compute(0.0, 0.0, 0.0, plant.meas_phi_o, plant.meas_dphi_o, plant.meas_phi, plant.tau_o, k, tau_int)
        j_id = p.rigid_inertia(o.c_eta) if desired_inertia is None else desired_inertia
        rows.append((n * h, -plant.phi_o, -plant.dphi_o, o.k_s, o.k_c, j_id, o.c_eta))
        plant.step(h, o.current_q, o.phi_d, 0.0, k)
    return np.array(rows).T


def test_spea_storage_never_grows_with_a_lossless_gear():
    """Eq. (11) along the +SPEA's free motion, eta = 1 (J_i constant): dV/dt <= 0 at every sample.

    Tolerance 1e-12 W, the central difference's round-off (2.2e-16 x 0.137 J / 1 ms); measured max
    dV/dt = -1.2e-7 W. The loop includes the elastic drives and the 50 Hz speed filter that Eq. (9)
    idealises away, which is why |dV/dt + d_c e'^2| is 0.01 W rather than 0 (peak dissipation 0.28 W).
    """
    t, e, de, k_s, k_c, j_id, c = _spea_free_motion(1.0)
    v = storage_pea(j_id, k_s, k_c, e, de)
    _, vdot, diss = power_balance(t, v, dissipation(1.0, de))
    assert np.max(vdot) <= 1e-12
    assert np.max(np.abs(vdot + diss)) <= 0.05 * np.max(diss)
    assert v[-1] < 0.02 * v[0]


def test_spea_efficiency_switch_breaks_the_storage_function():
    """eta = 0.64 with J_i,d fixed (inertia shaping): the Eq. (28) branch the controller takes from the filtered
    speed lags the plant's near zero speed, and V rises at some samples (measured up to +5.3e-3 W, 2.4 % of the
    peak dissipation). Without shaping J_i,d = J_i jumps by 1/eta^2 at each switch and V jumps with it."""
    from sftc_core.spea import SpeaParams

    j_fixed = SpeaParams().rigid_inertia(1.0 / 0.64)
    t, e, de, k_s, k_c, j_id, c = _spea_free_motion(0.64, j_fixed)
    v = storage_pea(j_id, k_s, k_c, e, de)
    _, vdot, diss = power_balance(t, v, dissipation(1.0, de))
    assert np.count_nonzero(np.diff(c)) > 10  # the power flow reverses as the output rings
    assert np.max(vdot) > 1e-3
    assert v[-1] < 0.05 * v[0]  # still stable: the energy that leaks in is small
