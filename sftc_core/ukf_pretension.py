"""Unscented Kalman filter for the MACCEPA pretension (Section 4.4.1).

Model, Eqs. (37)-(42): state ``x = P`` [m] (a random walk, Eq. 41), input the
measured deflection ``u = alpha`` [rad], output the elastic torque ``y = tau_s``
[N m] predicted by Eq. (42) (= Eq. 18). The measured ``tau_s`` is formed from the
strain-gauge torque by removing friction and neglecting the tiny input inertia,
Eq. (40) with its misprint fixed (the last term is viscous, ``mu_v dphi_i``):

``tau_s = tau_i - mu_c tanh(S dphi_i) - mu_v dphi_i``.

Filter: :class:`ScalarUKF`, the unscented Kalman filter of filterpy's
``UnscentedKalmanFilter`` (Merwe scaled sigma points, the same predict and
update equations) written out for a scalar state and measurement, with
alpha = 1e-3, beta = 2, kappa = 0, ``Q = 1e-10`` m^2, ``R = 0.7`` N^2 m^2 (the
paper's tuning). Outputs ``P-hat`` and ``k_s-hat`` of Eq. (44).
"""
from __future__ import annotations

import math

from .detection import normalised_update_scalar
from .errors import EstimatorError, require_finite, require_invertible, require_nonnegative, require_positive
from .maccepa import InputFriction, MaccepaGeometry


class ScalarUKF:
    """Unscented Kalman filter for one scalar state and one scalar measurement, in Python floats.

    The algorithm of filterpy's ``UnscentedKalmanFilter`` with
    ``MerweScaledSigmaPoints`` (Van der Merwe's scaled sigma points, Wan and van
    der Merwe 2000), for ``n = 1``:

    * sigma points ``x``, ``x + U``, ``x - U`` with ``U = sqrt((n + lambda) P)``,
      ``lambda = alpha^2 (n + kappa) - n``; weights ``Wm = (lambda / (n + lambda),
      1 / (2 (n + lambda)), 1 / (2 (n + lambda)))``, ``Wc_0 = Wm_0 + 1 - alpha^2 + beta``;
    * ``predict(**fx_args)``: the sigma points of ``(x, P)`` through
      ``fx(s, **fx_args)``, then ``x = sum Wm_i f_i``, ``P = sum Wc_i (f_i - x)^2 + Q``,
      and the sigma points ``f_i`` of this prior ``(x, P)``;
    * ``update(z, **hx_args)``: the prior's sigma points ``f_i`` through
      ``hx(f_i, **hx_args)``, ``z_hat = sum Wm_i h_i``, ``S = sum Wc_i (h_i - z_hat)^2 + R``,
      ``Pxz = sum Wc_i (f_i - x)(h_i - z_hat)``, ``K = Pxz / S``, ``y = z - z_hat``,
      ``x += K y``, ``P -= K S K``.

    Why not filterpy's filter itself: for one state it costs ~85 us per step
    against ~7 us for this class (``benchmarks/bench_filters.py``, side by side,
    ``benchmarks/latest_filters.txt``), nearly all of it array overhead on 1x1
    matrices (Cholesky, ``np.linalg.inv``, ``np.dot``) -- more than a tenth of a
    MACCEPA co-simulation step. ``tests/core/test_filters.py`` compares this class
    with the stock ``UnscentedKalmanFilter`` on the same inputs.

    ``x`` [state unit], ``P`` [unit^2], ``Q``, ``R`` are public attributes, as in
    filterpy; after :meth:`update`, ``K``, ``y`` and ``S`` are the gain, the
    innovation and its variance.
    """

    def __init__(self, fx, hx, x: float, P: float, Q: float, R: float, alpha: float, beta: float, kappa: float) -> None:
        self.fx, self.hx = fx, hx
        self.x, self.P, self.Q, self.R = float(x), float(P), float(Q), float(R)
        lam = alpha * alpha * (1.0 + kappa) - 1.0
        self.scale = 1.0 + lam  # n + lambda
        w = 0.5 / self.scale
        self.Wm = (lam / self.scale, w, w)
        self.Wc = (lam / self.scale + (1.0 - alpha * alpha + beta), w, w)
        self.sigmas_f = (self.x, self.x, self.x)
        self.K = self.y = 0.0
        self.S = self.R

    def sigma_points(self, x: float, P: float) -> tuple:
        """``(x, x + U, x - U)``, ``U = sqrt((n + lambda) P)``; ``ValueError`` if ``P`` is negative or NaN."""
        v = self.scale * P
        if not v >= 0.0:
            raise ValueError("the variance is not positive definite")
        u = math.sqrt(v)
        return x, x + u, x - u

    def _transform(self, values: tuple, noise: float) -> tuple:
        """The unscented transform of three sigma-point values: weighted mean and variance plus ``noise``."""
        (m0, m1, m2), (c0, c1, c2) = self.Wm, self.Wc
        v0, v1, v2 = values
        mean = m0 * v0 + m1 * v1 + m2 * v2
        d0, d1, d2 = v0 - mean, v1 - mean, v2 - mean
        return mean, c0 * d0 * d0 + c1 * d1 * d1 + c2 * d2 * d2 + noise

    def predict(self, **fx_args) -> None:
        fx = self.fx
        self.x, self.P = self._transform(tuple(fx(s, **fx_args) for s in self.sigma_points(self.x, self.P)), self.Q)
        self.sigmas_f = self.sigma_points(self.x, self.P)  # of the prior, for the update (as filterpy 2.0 draws them)

    def update(self, z: float, **hx_args) -> None:
        hx, f, x = self.hx, self.sigmas_f, self.x
        h = tuple(hx(s, **hx_args) for s in f)
        z_hat, S = self._transform(h, self.R)
        c0, c1, c2 = self.Wc
        pxz = c0 * (f[0] - x) * (h[0] - z_hat) + c1 * (f[1] - x) * (h[1] - z_hat) + c2 * (f[2] - x) * (h[2] - z_hat)
        K = pxz / S
        y = z - z_hat
        self.x = x + K * y
        self.P = self.P - K * S * K
        self.K, self.y, self.S = K, y, S


def random_walk(p: float) -> float:
    """Eq. (41): ``F(x, u) = x`` [m]."""
    return p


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
        require_positive("dt", dt, "s")
        alpha = require_positive("UKF alpha", alpha)
        kappa = require_finite("UKF kappa", kappa)
        require_invertible("UKF n + lambda = alpha^2 (n + kappa) (sigma-point weights)", alpha**2 * (1.0 + kappa))
        self.filter = ScalarUKF(
            random_walk, self._hx,
            x=require_finite("initial pretension estimate", initial_estimate),
            P=require_positive("initial estimate variance", initial_variance, "m^2"),
            Q=require_nonnegative("process noise Q", process_noise, "m^2"),
            R=require_positive("measurement noise R", measurement_noise, "N^2 m^2"),
            alpha=alpha, beta=require_finite("UKF beta", beta), kappa=kappa,
        )
        self.p_hat = float(initial_estimate)
        self.p_std = math.sqrt(initial_variance)
        self.k_s_hat = geometry.stiffness(0.0, self.p_hat)
        self.z_update = 0.0  # normalised update of P-hat, Eq. (D1) of sftc_core.detection

    def _hx(self, p: float, deflection: float) -> float:
        return self.geometry.elastic_torque(deflection, p)  # Eq. (42) = Eq. (18)

    def step(self, deflection: float, dphi_i: float, tau_i_meas: float) -> float:
        """One predict/update with the measurements of this sample; returns P-hat [m].

        ``deflection`` alpha [rad], ``dphi_i`` [rad/s], ``tau_i_meas`` [N m].
        Raises :class:`EstimatorError` if the covariance stops being positive or
        the estimate becomes non-finite.
        """
        f = self.filter
        variance = f.P
        try:
            f.predict()  # Eq. (41)
            f.update(measured_elastic_torque(self.friction, tau_i_meas, dphi_i), deflection=deflection)  # Eq. (42)
        except (ValueError, OverflowError, ZeroDivisionError) as exc:
            raise EstimatorError(
                f"pretension UKF lost its covariance ({exc}; variance was {variance!r} m^2) with "
                f"deflection = {deflection!r} rad, dphi_i = {dphi_i!r} rad/s, tau_i_meas = {tau_i_meas!r} N m; "
                "check that the measurements are finite and that Q and R are positive") from None
        p_hat, var = f.x, f.P
        if not (math.isfinite(p_hat) and math.isfinite(var) and var > 0.0):
            raise EstimatorError(
                f"pretension UKF lost its covariance (P-hat = {p_hat!r} m, variance = {var!r} m^2); "
                "check that the measurements are finite and that Q and R are positive"
            )
        self.p_hat = p_hat
        self.p_std = math.sqrt(var)
        self.z_update = normalised_update_scalar(f.K, f.y, f.S)  # = nu / sqrt(S) signed by dtau_s/dP
        self.k_s_hat = self.geometry.stiffness(deflection, p_hat)  # Eq. (44)
        return p_hat

    def save_state(self) -> tuple:
        """What :meth:`step` changes: the filter's ``x`` and ``P`` and the published estimate (all floats)."""
        f = self.filter
        return f.x, f.P, self.p_hat, self.p_std, self.k_s_hat, self.z_update

    def restore_state(self, state: tuple) -> None:
        f = self.filter
        f.x, f.P, self.p_hat, self.p_std, self.k_s_hat, self.z_update = state
