"""Tier 1: the observers' filters against filterpy's stock filters on the same inputs.

* The pretension UKF (Section 4.4.1) is :class:`sftc_core.ukf_pretension.ScalarUKF`,
  our scalar transcription of filterpy's ``UnscentedKalmanFilter`` (written
  out because the stock filter costs ~85 us per step against ~7 us, see its
  docstring). It is compared with the stock filter on 3000 noisy samples
  with a pretension fault, to a tolerance derived from the rounding of the
  unscented transform (below).
* The stiffness EKF (Section 4.4.2) *is* filterpy's ``ExtendedKalmanFilter``
  with ``predict_x`` overridden by Eq. (48); it is compared with the EKF
  equations written out in numpy, bit for bit.
"""
import math
import random

import numpy as np
import pytest
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter
from scipy import linalg

from sftc_core.detection import normalised_update
from sftc_core.ekf_stiffness import StiffnessEKF
from sftc_core.maccepa import InputFriction, MaccepaGeometry
from sftc_core.spea import SpeaParams
from sftc_core.ukf_pretension import PretensionUKF, ScalarUKF

EPS = float(np.finfo(float).eps)


def test_scalar_ukf_weights_and_sigma_points_are_merwes():
    """Weights equal filterpy's MerweScaledSigmaPoints(1, ...) exactly (the same three formulas); the sigma points
    x, x +- sqrt((n + lambda) P) equal filterpy's (a 1x1 Cholesky factor is the square root) exactly."""
    for alpha, beta, kappa in ((1e-3, 2.0, 0.0), (0.5, 2.0, 1.0), (1.0, 0.0, 2.0)):
        ours = ScalarUKF(None, None, 0.0, 1.0, 0.0, 1.0, alpha, beta, kappa)
        theirs = MerweScaledSigmaPoints(1, alpha, beta, kappa)
        assert ours.Wm == tuple(theirs.Wm) and ours.Wc == tuple(theirs.Wc)
        rng = random.Random(5)
        for _ in range(500):
            x = rng.uniform(-1, 1) * 10.0 ** rng.randint(-6, 0)
            P = abs(rng.gauss(0, 1)) * 10.0 ** rng.randint(-14, -4)
            assert ours.sigma_points(x, P) == tuple(theirs.sigma_points(np.array([x]), np.array([[P]])).ravel())


def test_pretension_ukf_equals_stock_filterpy_ukf_to_the_rounding_of_the_transform():
    """3000 noisy samples (R = 0.7 N^2 m^2 noise) with a 3.8 -> 2.8 mm fault: P-hat, its std and z of Eq. (D1).

    Stock: ``UnscentedKalmanFilter`` (fx the identity of Eq. (41) per sigma point, ``hx`` Eq. (42) through
    ``MaccepaGeometry.elastic_torque``, Cholesky sigma points, ``unscented_transform``, ``cross_variance``,
    ``np.linalg.inv``). The algorithm is the same; the sums are not rounded in the same order (numpy's dot
    products against our left-to-right float sums), and with alpha = 1e-3 the mean weights are
    ``Wm = (-999999, 5e5, 5e5)``, so a weighted mean of values of size ``v`` carries a rounding of up to
    ``~2 W v eps`` (``W = sum |Wm_i| = 2e6``) in each implementation. Per step that moves:

    * the prior mean by ``<= 4 W |x| eps`` (both implementations' predict),
    * the predicted torque by ``<= 4 W max|h_i| eps`` (the sums) plus ``16 W eps h_scale`` (once the sigma points
      differ in their last bits, the two evaluations of Eq. (18) at each differ by their rounding, ~8 eps of the
      magnitudes inside it, ``h_scale = k L_C L_D |sin alpha| (2 + |P|/|L_D - L_C|)``, as ``L_CD >= |L_D - L_C|``;
      Eq. (18) cancels ``1 - |L_D - L_C| / L_CD`` near zero deflection, so ``h`` itself can be far smaller),
      hence P-hat by ``|K|`` times that,
    * and the gain's other factors (no cancellation: ``Pxz``, ``S`` are sums of like-signed terms up to
      products of ``Wc_0`` with rounding-sized differences) by a few eps relative: ``8 eps |K y|``.

    The filter contracts such differences (``x <- (1 - K dh/dP) x``); without counting that, their sum over
    the steps so far bounds ``|P-hat_ours - P-hat_stock|`` (measured: 3e-14 m, the bound 3e-8 m over 3000
    steps). The variance has no cancelling sum (``d_1 = U``, ``d_2 = -U`` up to the mean's rounding, whose
    square with ``Wc_0`` is ``~1e6 (1e6 eps x)^2``, far below P): eight roundings per step relative,
    summed over the steps (measured 2e-13 relative). z = nu / sqrt(S) signed follows the innovation:
    ``|dz| <= (4 W max|h| eps + bound_x |dh/dP|) / sqrt(S)`` plus 8 eps |z|.
    P-hat must end within 0.05 mm of 2.8 mm: the comparison runs on a filter that is learning.
    """
    geo, fric = MaccepaGeometry(), InputFriction()
    ours = PretensionUKF(geo, fric)
    stock = UnscentedKalmanFilter(dim_x=1, dim_z=1, dt=1e-3, fx=lambda x, dt: x,
                                  hx=lambda x, deflection: np.array([geo.elastic_torque(deflection, x[0])]),
                                  points=MerweScaledSigmaPoints(1, 1e-3, 2.0, 0.0))
    stock.x, stock.P = np.array([0.0]), np.array([[1e-6]])
    stock.Q, stock.R = np.array([[1e-10]]), np.array([[0.7]])
    W = sum(abs(w) for w in ours.filter.Wm)
    rng = random.Random(12)
    bound_x = 0.0
    bound_std = worst = 0.0
    for k in range(3000):
        alpha, dphi = 0.05 * math.sin(2e-3 * k), 0.3 * math.cos(2e-3 * k)
        tau = geo.elastic_torque(alpha, 3.8e-3 if k < 1500 else 2.8e-3) + fric.torque(dphi) + rng.gauss(0, 0.8)
        x_before = ours.p_hat
        ours.step(alpha, dphi, tau)
        stock.predict()
        stock.update(np.array([tau - fric.torque(dphi)]), deflection=alpha)
        f = ours.filter
        h_max = max(abs(geo.elastic_torque(alpha, s)) for s in f.sigmas_f)
        h_scale = geo.spring_stiffness * geo.lever_arm * geo.output_link * abs(math.sin(alpha)) * (
            2.0 + max(abs(s) for s in f.sigmas_f) / geo.offset)
        dz_hat = 4.0 * W * h_max * EPS + 16.0 * W * h_scale * EPS
        bound_x += 4.0 * W * abs(x_before) * EPS + abs(f.K) * dz_hat + 8.0 * EPS * abs(f.K * f.y)
        bound_std += 8.0 * EPS
        worst = max(worst, abs(float(stock.x[0]) - ours.p_hat))
        assert abs(float(stock.x[0]) - ours.p_hat) <= bound_x
        stock_std = math.sqrt(float(stock.P[0, 0]))
        assert abs(stock_std - ours.p_std) <= bound_std * stock_std
        slope = geo.elastic_torque(alpha, 1.0) - geo.elastic_torque(alpha, 0.0)  # dh/dP: Eq. (18) is linear in P
        z = normalised_update(stock.K[0], stock.y, stock.S)
        assert abs(z - ours.z_update) <= (dz_hat + bound_x * abs(slope)) / math.sqrt(f.S) + 8.0 * EPS * abs(z)
    print(f"P-hat differs by at most {worst:.2g} m (bound at the end {bound_x:.2g} m)")
    assert ours.p_hat == pytest.approx(2.8e-3, abs=5e-5)


def test_scalar_ukf_is_the_kalman_filter_for_a_linear_measurement():
    """Eq. (18) is linear in P (``h = b + c P``), and the unscented transform is exact for linear maps: the UKF is
    then the Kalman filter, ``K = c P / (c^2 P + R)``, ``P <- P - K^2 (c^2 P + R)``. 200 steps at fixed b, c:
    equal to the closed form to the transform's rounding (``4 W max|h| eps`` in the predicted torque)."""
    b, c = 2.0, 300.0
    ukf = ScalarUKF(lambda p: p, lambda p: b + c * p, x=1e-3, P=1e-6, Q=1e-10, R=0.7, alpha=1e-3, beta=2.0, kappa=0.0)
    x, P = 1e-3, 1e-6
    W = sum(abs(w) for w in ukf.Wm)
    rng = random.Random(3)
    for _ in range(200):
        z = b + c * 3e-3 + rng.gauss(0, 0.8)
        ukf.predict()
        ukf.update(z)
        P = P + 1e-10
        S = c * c * P + 0.7
        K = c * P / S
        x = x + K * (z - b - c * x)
        P = P - K * S * K
        h_max = abs(b) + abs(c) * (abs(x) + math.sqrt(P))
        assert abs(ukf.x - x) <= 200 * (abs(K) * 4.0 * W * h_max * EPS + 4.0 * W * abs(x) * EPS)
        assert ukf.P == pytest.approx(P, rel=200 * 8.0 * EPS)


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
        x = model.transition(x, [current])
        x[0] = 0.5 * math.sin(2e-3 * math.pi * 0.2 * k)
        out.append((current, x[0] + rng.gauss(0, 1e-3), x[1] + rng.gauss(0, 1e-3)))
    return out


def test_stiffness_ekf_equals_the_ekf_equations_written_out():
    """3000 steps from k-hat(0) = 6 to the true 7.4 N m/rad: the EKF's x, P and z of Eq. (D1) equal (``==``) the
    textbook EKF written here in numpy with filterpy's operation order: update ``K = P H^T (H P H^T + R)^-1``
    (scipy's inverse, as filterpy's EKF), ``x += K (z - H x)``, Joseph form ``P = (I-KH) P (I-KH)^T + K R K^T``;
    prediction ``x = F(x, u)`` of Eq. (48), ``P = F P F^T + Q`` with the Jacobian ``F`` at the posterior.
    The estimate must reach 7.4 +- 0.1 (the comparison runs on a filter that is learning)."""
    ekf = StiffnessEKF(SpeaParams(), 6.0)
    f0 = ekf.filter
    x, P, Q, R = f0.x.copy(), f0.P.copy(), f0.Q.copy(), f0.R.copy()
    H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    for current, phi_o, phi_j in _spea_encoder_samples(3000, 9):
        ekf.step(current, phi_o, phi_j)
        PHT = np.dot(P, H.T)
        S = np.dot(H, PHT) + R
        K = PHT.dot(linalg.inv(S))
        y = np.array([phi_o, phi_j]) - x[:2]
        x = x + np.dot(K, y)
        I_KH = np.eye(4) - np.dot(K, H)
        P = np.dot(I_KH, P).dot(I_KH.T) + np.dot(K, R).dot(K.T)
        z = normalised_update(K[3], y, S)
        assert ekf.k_hat == x[3] and ekf.z_update == z and ekf.k_std == math.sqrt(P[3, 3])
        F = ekf.jacobian(x)
        x = ekf.transition(x, [current])
        P = np.dot(F, P).dot(F.T) + Q
        assert np.array_equal(ekf.filter.x, x) and np.array_equal(ekf.filter.P, P)
    assert ekf.k_hat == pytest.approx(7.4, abs=0.1)


def test_stiffness_ekf_jacobian_is_the_derivative_of_the_transition():
    """At 200 random states: each column of ``jacobian`` equals the central difference of ``transition`` with
    ``c_eta,j`` held (step 1e-7, truncation O(h^2) ~1e-14 relative plus rounding eps/h ~2e-9 of the entries)."""
    ekf = StiffnessEKF(SpeaParams(), 7.4)
    rng = random.Random(4)
    for _ in range(200):
        x = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3), rng.uniform(5, 9)])
        jac = ekf.jacobian(x)
        c = ekf.params.efficiency_factor(x[3] * (x[1] - x[0]), x[2])
        held = StiffnessEKF(SpeaParams(), 7.4)
        held.params = _HeldEfficiency(ekf.params, c)
        for i in range(4):
            dx = np.zeros(4)
            dx[i] = 1e-7
            fd = (held.transition(x + dx, [0.3]) - held.transition(x - dx, [0.3])) / 2e-7
            np.testing.assert_allclose(jac[:, i], fd, rtol=1e-6, atol=1e-6)


class _HeldEfficiency:
    """SpeaParams with ``efficiency_factor`` held at one value (the Jacobian's convention for c_eta,j)."""

    def __init__(self, params, c):
        self._params, self._c = params, c

    def efficiency_factor(self, tau, speed):
        return self._c

    def __getattr__(self, name):
        return getattr(self._params, name)
