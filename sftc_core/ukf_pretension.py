"""Unscented Kalman filter for the MACCEPA pretension (Section 4.4.1).

Model, Eqs. (37)-(42): state ``x = [P]`` [m] (a random walk, Eq. 41), input the
measured deflection ``u = alpha`` [rad], output the elastic torque ``y = tau_s``
[N m] predicted by Eq. (42) (= Eq. 18). The measured ``tau_s`` is formed from the
strain-gauge torque by removing friction and neglecting the tiny input inertia,
Eq. (40) with its misprint fixed (the last term is viscous, ``mu_v dphi_i``):

``tau_s = tau_i - mu_c tanh(S dphi_i) - mu_v dphi_i``.

Filter: filterpy's ``UnscentedKalmanFilter`` with ``MerweScaledSigmaPoints``
(alpha = 1e-3, beta = 2, kappa = 0), ``Q = [1e-10]`` m^2, ``R = [0.7]`` N^2 m^2
(the paper's tuning). Outputs ``P-hat`` and ``k_s-hat`` of Eq. (44).
"""
from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from .detection import normalised_update_scalar
from .errors import EstimatorError, require_finite, require_invertible, require_nonnegative, require_positive
from .maccepa import InputFriction, MaccepaGeometry


class ScalarSigmaPoints(MerweScaledSigmaPoints):
    """filterpy's Merwe scaled sigma points for a one-dimensional state, without array overhead.

    The filter's ``points`` object is filterpy's hook for the sigma-point
    scheme. For ``n = 1`` this computes what :class:`MerweScaledSigmaPoints`
    computes -- ``x``, ``x + U``, ``x - U`` with ``U = sqrt((lambda + n) P)``
    (Cholesky of a 1x1 matrix is its square root) and the same weights -- in the
    same floating-point operations, so the filter's results are bit-identical,
    in ~1 us instead of ~10 us (argument checks, ``scipy.linalg.cholesky``).
    """

    def __init__(self, alpha: float, beta: float, kappa: float) -> None:
        super().__init__(1, alpha=alpha, beta=beta, kappa=kappa)
        self._scale = self.alpha**2 * (1 + self.kappa) - 1 + 1  # lambda + n, as filterpy forms it

    def sigma_points(self, x, P):
        x0 = x.item()
        v = self._scale * P.item()
        if not v >= 0.0:  # negative or NaN: what filterpy's Cholesky factor refuses; PretensionUKF.step reports it
            raise np.linalg.LinAlgError("Matrix is not positive definite")
        u = math.sqrt(v)
        return np.array((x0, x0 + u, x0 - u)).reshape(3, 1)  # the 3x1 array filterpy builds, from a flat tuple (cheaper)


class ScalarUnscentedTransform:
    """filterpy's ``unscented_transform`` for one-dimensional sigma points, with fewer array operations.

    ``predict`` and ``update`` take the transform as their ``UT`` argument
    (filterpy's hook). filterpy forms ``x = Wm . sigmas``, ``y = sigmas - x`` and
    ``P = y^T (diag(Wc) y) + noise``; this keeps the two ``np.dot`` calls on the
    same shapes (numpy's fused multiply-add order, which Python floats cannot
    reproduce) and replaces ``diag(Wc) y`` -- a 3x3 product whose off-diagonal
    terms are exact zeros -- by the element-wise ``Wc * y``, which rounds the
    same products. The result is bit-identical (``tests/test_fast_paths.py``).
    """

    def __init__(self, wc) -> None:
        self._wc_column = np.array(wc, dtype=float).reshape(-1, 1)

    def __call__(self, sigmas, Wm, Wc, noise_cov=None, mean_fn=None, residual_fn=None):
        x = np.dot(Wm, sigmas)
        y = sigmas - x
        P = np.dot(y.T, self._wc_column * y)
        if noise_cov is not None:
            P += noise_cov
        return x, P


class ScalarCrossVariance:
    """filterpy's ``cross_variance`` for a 1-D state and measurement, in Python floats.

    ``Pxz = sum_i Wc_i (sigma_f,i - x)(sigma_h,i - z)``, accumulated from 0 in
    filterpy's order (``Wc_i * outer(dx, dz)`` added row by row): each product
    and sum is one IEEE operation either way, so the result is bit-identical.
    Installed as the filter's ``cross_variance`` attribute (a class, not a
    closure, so the filter still pickles for the FMU state).
    """

    def __init__(self, wc) -> None:
        self._weights = tuple(float(w) for w in wc)  # three: x, x + U, x - U (ScalarSigmaPoints)

    def __call__(self, x, z, sigmas_f, sigmas_h):
        x0 = x.item()
        z0 = z.item()
        w0, w1, w2 = self._weights
        f0, f1, f2 = sigmas_f.ravel().tolist()
        h0, h1, h2 = sigmas_h.ravel().tolist()
        # the three terms added to 0.0 in filterpy's order, written out (no loop)
        return np.array([[0.0 + w0 * ((f0 - x0) * (h0 - z0)) + w1 * ((f1 - x0) * (h1 - z0)) + w2 * ((f2 - x0) * (h2 - z0))]])


class RandomWalkUKF(UnscentedKalmanFilter):
    """filterpy's UKF for a random-walk state, Eq. (41): ``F(x, u) = x``.

    filterpy's ``compute_process_sigmas`` draws the sigma points and passes each
    row through ``fx`` into ``sigmas_f``; with the identity of Eq. (41) that
    copies every row unchanged, so this takes the sigma points as ``sigmas_f``
    directly (the same values, ~1.5 us less per step; an ``fx`` passed to
    ``predict`` is not used: the model is Eq. (41)). ``predict`` and ``update``
    are filterpy's; ``tests/test_fast_paths.py`` compares the filter with the
    stock ``UnscentedKalmanFilter`` bit for bit.
    """

    def compute_process_sigmas(self, dt, fx=None, **fx_args):
        self.sigmas_f = self.points_fn.sigma_points(self.x, self.P)  # Eq. (41): fx(s) = s for every sigma point


def _inv_1x1(a):
    """Inverse of a 1x1 innovation covariance: ``1 / a`` (filterpy's default ``np.linalg.inv`` costs ~3 us)."""
    return 1.0 / a


def measured_elastic_torque(friction: InputFriction, tau_i_meas: float, dphi_i: float) -> float:
    """Elastic torque from the strain-gauge torque, Eq. (40) (viscous term fixed) [N m]."""
    return tau_i_meas - friction.torque(dphi_i)  # Eq. (40)


class PretensionUKF:
    """UKF estimating the spring pretension P of the MACCEPA, Eqs. (37)-(44).

    Parameters
    ----------
    geometry, friction : the observer's model of the actuator
    initial_estimate : P-hat(0) [m] (Fig. 5 starts at 0)
    initial_variance : variance of P-hat(0) [m^2]
    process_noise : Q [m^2 per step]
    measurement_noise : R [N^2 m^2]
    alpha, beta, kappa : sigma-point parameters (Merwe scaled)
    dt : sample time [s] (the filter model, Eq. 41, does not depend on it)
    """

    def __init__(
        self,
        geometry: MaccepaGeometry,
        friction: InputFriction,
        initial_estimate: float = 0.0,
        initial_variance: float = 1e-6,
        process_noise: float = 1e-10,
        measurement_noise: float = 0.7,
        alpha: float = 1e-3,
        beta: float = 2.0,
        kappa: float = 0.0,
        dt: float = 1e-3,
    ) -> None:
        self.geometry = geometry
        self.friction = friction
        lam = require_positive("UKF alpha", alpha) ** 2 * (1.0 + require_finite("UKF kappa", kappa)) - 1.0
        require_invertible("UKF n + lambda = alpha^2 (n + kappa) (sigma-point weights)", 1.0 + lam)
        points = ScalarSigmaPoints(require_positive("UKF alpha", alpha), require_finite("UKF beta", beta),
                                   require_finite("UKF kappa", kappa))
        self.filter = RandomWalkUKF(
            dim_x=1, dim_z=1, dt=require_positive("dt", dt, "s"), hx=self._hx, fx=self._fx, points=points,
        )
        self.filter.inv = _inv_1x1
        self.filter.cross_variance = ScalarCrossVariance(points.Wc)
        self._ut = ScalarUnscentedTransform(points.Wc)
        self._torque_factors = (0.0, 1.0, 0.0)  # Eq. (18) at this step's deflection, set by step()
        self.filter.x = np.array([require_finite("initial pretension estimate", initial_estimate)])
        self.filter.P = np.array([[require_positive("initial estimate variance", initial_variance, "m^2")]])
        self.filter.Q = np.array([[require_nonnegative("process noise Q", process_noise, "m^2")]])
        self.filter.R = np.array([[require_positive("measurement noise R", measurement_noise, "N^2 m^2")]])
        self.p_hat = float(initial_estimate)
        self.p_std = math.sqrt(initial_variance)
        self.k_s_hat = geometry.stiffness(0.0, self.p_hat)
        self.z_update = 0.0  # normalised update of P-hat, Eq. (D1) of sftc_core.detection

    @staticmethod
    def _fx(x, dt):
        return x  # Eq. (41): F(x, u) = x

    def _hx(self, x, deflection=None):
        # Eq. (42) = Eq. (18) from the factors of this step's deflection (step() forms them once for the
        # three sigma points, so it passes no hx_args); a 1-tuple: filterpy stacks the outputs with
        # np.atleast_2d anyway
        a, l_cd, offset = self._torque_factors
        return (a * (1.0 + (x.item() - offset) / l_cd),)

    def step(self, deflection: float, dphi_i: float, tau_i_meas: float) -> float:
        """One predict/update with the measurements of this sample; returns P-hat [m].

        ``deflection`` alpha [rad], ``dphi_i`` [rad/s], ``tau_i_meas`` [N m].
        Raises :class:`EstimatorError` if the covariance stops being positive or
        the estimate becomes non-finite.
        """
        f = self.filter
        try:
            f.predict(UT=self._ut)  # sigma points from the square root of the variance: fails once it is not positive
            z = measured_elastic_torque(self.friction, tau_i_meas, dphi_i)
            self._torque_factors = self.geometry.elastic_torque_factors(deflection)
            f.update(z, UT=self._ut)  # a float: filterpy deep-copies z, cheap for a float; hx reads _torque_factors
        except (np.linalg.LinAlgError, ValueError, FloatingPointError, ZeroDivisionError) as exc:
            raise EstimatorError(
                f"pretension UKF lost its covariance ({exc}; variance was {float(f.P[0, 0])!r} m^2) with "
                f"deflection = {deflection!r} rad, dphi_i = {dphi_i!r} rad/s, tau_i_meas = {tau_i_meas!r} N m; "
                "check that the measurements are finite and that Q and R are positive") from None
        p_hat = float(f.x[0])
        var = float(f.P[0, 0])
        if not (math.isfinite(p_hat) and math.isfinite(var) and var > 0.0):
            raise EstimatorError(
                f"pretension UKF lost its covariance (P-hat = {p_hat!r} m, variance = {var!r} m^2); "
                "check that the measurements are finite and that Q and R are positive"
            )
        self.p_hat = p_hat
        self.p_std = math.sqrt(var)
        self.z_update = normalised_update_scalar(f.K.item(), f.y.item(), f.S.item())  # = nu / sqrt(S) signed by dtau_s/dP
        self.k_s_hat = self.geometry.stiffness(deflection, p_hat)  # Eq. (44)
        return p_hat

    def save_state(self) -> tuple:
        """What :meth:`step` changes: the filter's ``x`` and ``P`` (filterpy and the scalar transform above
        replace them, never write into them, so references suffice) and the published estimate."""
        f = self.filter
        return f.x, f.P, self.p_hat, self.p_std, self.k_s_hat, self.z_update

    def restore_state(self, state: tuple) -> None:
        f = self.filter
        f.x, f.P, self.p_hat, self.p_std, self.k_s_hat, self.z_update = state
