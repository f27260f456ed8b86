"""Tier 1/2: the speed-ups change no bits, or, for the EKF's update, only the last ones.

Each fast path (the plants' optimised integrators against their readable
form in sftc_core/maccepa.py and spea.py, the UKF's scalar sigma points and
random-walk prediction, the EKF's preallocated Jacobian, the FMU's batched
get/set) is compared with the plain formulation it replaces, and must agree
exactly (``==``, not a tolerance): the 1e-9 FMU-vs-in-process tests and the
paper numbers then hold by construction. The one exception is the EKF's
closed-form 2x2 inverse (and its float Eq. (D1)): pinned against filterpy's
stock ``ExtendedKalmanFilter`` to 1e-12 relative, with its update otherwise
shown to be that filter's operations bit for bit.
"""
import math
import random

import numpy as np
import pytest
from filterpy.kalman import MerweScaledSigmaPoints

from sftc_core.detection import normalised_update
from sftc_core.ekf_stiffness import StiffnessEKF
from sftc_core.loads import GravityLoad
from sftc_core.friction import StribeckFriction
from sftc_core.maccepa import InputFriction, MaccepaGeometry, MaccepaParams, MaccepaPlant, integrate
from sftc_core.spea import SpeaParams, SpeaPlant
from sftc_core.ukf_pretension import PretensionUKF, ScalarSigmaPoints


@pytest.mark.parametrize("kind", ["pendulum", "lever"])
def test_optimised_maccepa_step_is_the_readable_one_bit_for_bit(kind):
    """500 steps of random held inputs (torques +-5 N m, P 0..5 mm): the optimised RK4 of Eq. (6) equals
    :func:`sftc_core.maccepa.integrate` (``derivatives`` through ``rk4``) in every state component."""
    params = MaccepaParams(load=GravityLoad(kind))
    fast = MaccepaPlant(params, (0.1, 0.25, 0.0, 0.0))
    plain = MaccepaPlant(params, (0.1, 0.25, 0.0, 0.0), optimised=False)
    assert fast.optimised and not plain.optimised
    rng = random.Random(7)
    for _ in range(500):
        u = (rng.uniform(-5, 5), rng.uniform(-3, 3), rng.uniform(0.0, 5e-3))
        assert fast.step(1e-3, *u) == plain.step(1e-3, *u)


def test_unmodelled_friction_takes_the_readable_step():
    """With the plant-only Stribeck friction the plant integrates :func:`sftc_core.maccepa.derivatives` as written."""
    params = MaccepaParams(unmodelled_friction=StribeckFriction())
    plant = MaccepaPlant(params, (0.1, 0.25, 0.0, 0.3))
    assert not plant.optimised
    state = plant.state
    assert plant.step(1e-3, 1.0, 0.5, 3.8e-3) == integrate(params, state, 1e-3, plant.substeps, 1.0, 0.5, 3.8e-3)


def test_optimised_spea_integrator_is_the_readable_one_bit_for_bit():
    """q = 3: 1000 steps of the scalar integrator equal :func:`sftc_core.spea.integrate` in every output.

    Random currents, stiffnesses and moving references (the setpoint speeds enter the drive loops
    and the stage times), encoder noise on (the same generator stream)."""
    fast = SpeaPlant(SpeaParams(), 3, encoder_noise_variance=1e-6, seed=3)
    plain = SpeaPlant(SpeaParams(), 3, encoder_noise_variance=1e-6, seed=3, optimised=False)
    assert fast.optimised and not plain.optimised
    rng = random.Random(11)
    for k in range(1000):
        refs = [0.5 * math.sin(1.2e-3 * k) + rng.uniform(-0.01, 0.01) for _ in range(2)]
        stiff = [7.4 + rng.uniform(-1, 1), 7.8 + rng.uniform(-1, 1)]
        u = (rng.uniform(-5, 5), refs, rng.uniform(-3, 3), stiff)
        fast.step(1e-3, *u)
        plain.step(1e-3, *u)
        for name in ("phi_o", "dphi_o", "phi", "dphi", "currents", "tau_o", "meas_phi_o", "meas_phi", "meas_dphi"):
            assert getattr(fast, name) == getattr(plain, name), name


def test_scalar_sigma_points_equal_filterpys():
    """x, x + U, x - U and the weights, exactly as MerweScaledSigmaPoints(1, 1e-3, 2, 0) gives them."""
    ours, theirs = ScalarSigmaPoints(1e-3, 2.0, 0.0), MerweScaledSigmaPoints(1, 1e-3, 2.0, 0.0)
    assert np.array_equal(ours.Wm, theirs.Wm) and np.array_equal(ours.Wc, theirs.Wc)
    rng = random.Random(5)
    for _ in range(2000):
        x = np.array([rng.uniform(-1, 1) * 10.0 ** rng.randint(-6, 0)])
        P = np.array([[abs(rng.gauss(0, 1)) * 10.0 ** rng.randint(-14, -4)]])
        assert np.array_equal(ours.sigma_points(x, P), theirs.sigma_points(x, P))


def test_pretension_ukf_equals_filterpy_defaults():
    """2000 noisy samples: P-hat, its variance and z of Eq. (D1) equal a filter with filterpy's default hooks.

    The plain filter (still the project's ``RandomWalkUKF`` subclass) has filterpy's
    Cholesky sigma points, ``np.linalg.inv``, ``unscented_transform``,
    ``cross_variance``, an array ``z`` and ``hx`` through
    ``MaccepaGeometry.elastic_torque`` per sigma point; the fast one its hooks.
    The stock ``UnscentedKalmanFilter`` itself is compared in
    ``test_pretension_ukf_equals_stock_filterpy_ukf`` below.
    """
    geo, fric = MaccepaGeometry(), InputFriction()
    fast = PretensionUKF(geo, fric)
    plain = PretensionUKF(geo, fric)
    plain.filter.points_fn = MerweScaledSigmaPoints(1, 1e-3, 2.0, 0.0)
    plain.filter.inv = np.linalg.inv
    del plain.filter.cross_variance  # back to filterpy's method
    plain.filter.hx = lambda x, deflection: np.array([geo.elastic_torque(deflection, x[0])])
    rng = random.Random(2)
    for k in range(2000):
        alpha, dphi = 0.05 * math.sin(1e-3 * k), 0.3 * math.cos(1e-3 * k)
        tau = geo.elastic_torque(alpha, 3.8e-3) + fric.torque(dphi) + rng.gauss(0, 0.8)
        fast.step(alpha, dphi, tau)
        f = plain.filter
        f.predict()
        f.update(np.array([tau - fric.torque(dphi)]), deflection=alpha)
        assert float(f.x[0]) == fast.p_hat
        assert math.sqrt(float(f.P[0, 0])) == fast.p_std
        assert normalised_update(f.K[0], f.y, f.S) == fast.z_update


def test_stiffness_ekf_jacobian_matches_its_definition():
    """The preallocated Jacobian equals dF/dx of Eq. (48) built afresh, at 200 random states."""
    ekf = StiffnessEKF(SpeaParams(), 7.4)
    rng = random.Random(4)
    for _ in range(200):
        x = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3), rng.uniform(5, 9)])
        c = ekf._c_eta(x)
        dt, ak = ekf.dt, ekf._a_k / c
        expected = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, dt, 0.0],
                             [dt * ak * x[3], -dt * ak * x[3], 1.0 - dt * ekf._a_v, -dt * ak * (x[1] - x[0])],
                             [0.0, 0.0, 0.0, 1.0]])
        assert np.array_equal(ekf.jacobian(x), expected)


def _spea_encoder_samples(n, seed, k_true=7.4):
    """``n`` samples (I_j [A], phi_o [rad], phi_j [rad]) of one elastic unit following the EKF's own model, Eq. (48).

    True stiffness ``k_true`` [N m/rad], a 1 Hz current of 0.5 A amplitude,
    the output swinging 0.5 rad at 0.2 Hz, encoder noise of 1e-3 rad.
    """
    rng = random.Random(seed)
    model = StiffnessEKF(SpeaParams(), k_true)
    x = np.array([0.0, 0.0, 0.0, k_true])
    out = []
    for k in range(n):
        current = 0.5 * math.sin(2e-3 * math.pi * k)
        x = model._predict(x, [current])
        x[0] = 0.5 * math.sin(2e-3 * math.pi * 0.2 * k)
        out.append((current, x[0] + rng.gauss(0, 1e-3), x[1] + rng.gauss(0, 1e-3)))
    return out


def _stock_ekf(ekf):
    """filterpy's ExtendedKalmanFilter with Eq. (48) as ``predict_x``, the state of ``ekf``'s filter (the path before)."""
    from filterpy.kalman import ExtendedKalmanFilter

    class EulerEKF(ExtendedKalmanFilter):
        def predict_x(self, u=0):
            self.x = ekf._predict(self.x, u)

    f = EulerEKF(dim_x=4, dim_z=2, dim_u=1)
    f.x, f.P, f.Q, f.R = ekf.filter.x.copy(), ekf.filter.P.copy(), ekf.filter.Q.copy(), ekf.filter.R.copy()
    return f


def _stock_ekf_step(f, ekf, current, phi_o, phi_j):
    h = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    f.update(np.array([phi_o, phi_j]), lambda x: h, lambda x: h @ x)  # Eq. (49) through the Jacobian and h(x)
    z = normalised_update(f.K[3], f.y, f.S)
    f.F = ekf.jacobian(f.x).copy()
    f.predict(np.array([current]))
    return z


def test_stiffness_ekf_update_is_filterpys_ekf_update_with_the_same_inverse():
    """3000 steps: with scipy's inverse as the ``inv`` hook, filterpy's linear update equals its EKF update bit for bit.

    The measurement of Eq. (49) is linear, so ``KalmanFilter.update`` (H given) and
    ``ExtendedKalmanFilter.update`` (Jacobian H, h(x) = H x) do the same
    operations: x, P, K and the innovation y are equal (``==``), and so is z of
    Eq. (D1) from them. Only the inverse is then left to differ (next test).
    """
    from scipy import linalg

    ekf = StiffnessEKF(SpeaParams(), 7.4)
    ekf.filter.inv = linalg.inv
    stock = _stock_ekf(ekf)
    for current, phi_o, phi_j in _spea_encoder_samples(3000, 8):
        ekf.step(current, phi_o, phi_j)
        z = _stock_ekf_step(stock, ekf, current, phi_o, phi_j)
        f = ekf.filter
        assert np.array_equal(f.x, stock.x) and np.array_equal(f.P, stock.P)
        assert np.array_equal(f.K, stock.K) and np.array_equal(f.y, stock.y)
        assert ekf.z_update == pytest.approx(z, rel=1e-13, abs=1e-13)  # floats vs numpy's fused 2-term dots


def test_stiffness_ekf_equals_filterpys_stock_ekf_to_rounding():
    """3000 steps from k-hat(0) = 6 to the true 7.4 N m/rad: the fast EKF against filterpy's stock EKF.

    Fast: closed-form 2x2 inverse, z of Eq. (D1) in floats; stock: ``scipy.linalg.inv``,
    numpy dots. The two inverses of the innovation covariance (conditioned by
    R = 1e-6 I) differ in the last bits; the filter contracts such differences,
    so k-hat and its standard deviation stay within 1e-12 relative (measured
    4e-16 and 4e-15), x within 1e-12 relative per entry (measured 1e-13), P
    within 1e-12 of its largest entry (measured 8e-15), and the O(1) z within
    1e-9 (measured 5e-12). The estimate must reach 7.4 +- 0.1 (measured 7.36):
    the comparison runs on a filter that is learning, not on a frozen one.
    """
    ekf = StiffnessEKF(SpeaParams(), 6.0)
    stock = _stock_ekf(ekf)
    for current, phi_o, phi_j in _spea_encoder_samples(3000, 9):
        ekf.step(current, phi_o, phi_j)
        z = _stock_ekf_step(stock, ekf, current, phi_o, phi_j)
        assert ekf.k_hat == pytest.approx(float(stock.x_post[3]), rel=1e-12)
        assert ekf.k_std == pytest.approx(math.sqrt(stock.P_post[3, 3]), rel=1e-12)
        assert ekf.z_update == pytest.approx(z, abs=1e-9)
        np.testing.assert_allclose(ekf.filter.x, stock.x, rtol=1e-12, atol=0.0)
        assert np.max(np.abs(ekf.filter.P - stock.P)) <= 1e-12 * np.max(np.abs(stock.P))
    assert ekf.k_hat == pytest.approx(7.4, abs=0.1)


def test_inv_2x2_and_float_z_agree_with_numpy_to_rounding():
    """2000 random innovation covariances S = A A^T + R: closed-form inverse vs scipy's, float vs numpy Eq. (D1).

    ``S^-1`` entries within 1e-13 of the largest (both are within a few ulp of
    the exact inverse for these conditions; measured 1.2e-15); z within 1e-12
    relative (2-term sums with and without fused multiply-adds; measured 1.4e-13).
    """
    from scipy import linalg

    from sftc_core.detection import normalised_update_2
    from sftc_core.ekf_stiffness import inv_2x2

    rng = np.random.default_rng(6)
    for _ in range(2000):
        a = rng.normal(0.0, 1e-3, (2, 2))
        s = a @ a.T + 1e-6 * np.eye(2)
        ref = linalg.inv(s)
        assert np.max(np.abs(inv_2x2(s) - ref)) <= 1e-13 * np.max(np.abs(ref))
        k, y = rng.normal(0.0, 1.0, 2), rng.normal(0.0, 1e-3, 2)
        assert normalised_update_2(k.tolist(), y.tolist(), s.tolist()) == pytest.approx(normalised_update(k, y, s), rel=1e-12)


def test_pretension_ukf_equals_stock_filterpy_ukf():
    """3000 noisy samples with a 3.8 -> 2.8 mm fault: P-hat, its std and z equal filterpy's stock UKF exactly.

    Stock: ``UnscentedKalmanFilter`` itself (fx the identity of Eq. (41) per sigma
    point, ``hx`` through ``MaccepaGeometry.elastic_torque``, Cholesky sigma points,
    ``unscented_transform``, ``cross_variance``, ``np.linalg.inv``). The fast
    filter's hooks and its ``compute_process_sigmas`` keep the same operations
    (the alpha = 1e-3 weights of +-1e6 would turn any other rounding into 1e-9
    of P-hat), so ``==``. P-hat must end within 0.05 mm of 2.8 mm.
    """
    from filterpy.kalman import UnscentedKalmanFilter

    geo, fric = MaccepaGeometry(), InputFriction()
    fast = PretensionUKF(geo, fric)
    stock = UnscentedKalmanFilter(dim_x=1, dim_z=1, dt=1e-3, fx=lambda x, dt: x,
                                  hx=lambda x, deflection: np.array([geo.elastic_torque(deflection, x[0])]),
                                  points=MerweScaledSigmaPoints(1, 1e-3, 2.0, 0.0))
    stock.x, stock.P = np.array([0.0]), np.array([[1e-6]])
    stock.Q, stock.R = np.array([[1e-10]]), np.array([[0.7]])
    rng = random.Random(12)
    for k in range(3000):
        alpha, dphi = 0.05 * math.sin(2e-3 * k), 0.3 * math.cos(2e-3 * k)
        tau = geo.elastic_torque(alpha, 3.8e-3 if k < 1500 else 2.8e-3) + fric.torque(dphi) + rng.gauss(0, 0.8)
        fast.step(alpha, dphi, tau)
        stock.predict()
        stock.update(np.array([tau - fric.torque(dphi)]), deflection=alpha)
        assert float(stock.x[0]) == fast.p_hat
        assert math.sqrt(float(stock.P[0, 0])) == fast.p_std
        assert normalised_update(stock.K[0], stock.y, stock.S) == fast.z_update
    assert fast.p_hat == pytest.approx(2.8e-3, abs=5e-5)
