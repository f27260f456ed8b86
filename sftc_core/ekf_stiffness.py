"""Extended Kalman filter for one +SPEA spring stiffness (Section 4.4.2).

Model, Eqs. (45)-(50): input ``u = I_j`` [A]; state
``x = [phi_o, phi_j, dphi_j, k_j]`` (rad, rad, rad/s, N m/rad); output
``y = [phi_o, phi_j]`` (encoders). Prediction is explicit Euler, Eq. (48), with
the elastic unit's dynamics Eq. (30) divided by ``J_m r`` -- the third row of
Eq. (50) with its misprint fixed (``J_m r^2 c_eta,j``, not ``J_m^2 c_eta,j``):

``ddphi_j = K_M I_j / (r J_m) - (B_m / J_m) dphi_j - k_j (phi_j - phi_o) / (J_m r^2 c_eta,j)``.

``c_eta,j`` (Eq. 32) is evaluated at the current estimate and held constant in
the Jacobian. The paper's tuning ``Q = diag(1e-9, 1e-9, 1e-9, 5e-11)``,
``R = diag(1e-6, 1e-6)``.

Filter: filterpy. The measurement model Eq. (49) is linear (``H = [I 0]``), so
the EKF's update is the linear Kalman update: filterpy's ``KalmanFilter.update``
(the same operations as ``ExtendedKalmanFilter.update`` with a constant ``H``),
with its ``inv`` hook set to the closed-form inverse of the 2x2 innovation
covariance. The prediction is ``ExtendedKalmanFilter.predict``'s: Eq. (48) for
the state, ``F P F^T + Q`` with the Jacobian ``F`` for the covariance.
``tests/test_fast_paths.py`` pins this against filterpy's stock EKF.
"""
from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import KalmanFilter

from .detection import normalised_update_2
from .errors import EstimatorError, require_finite, require_nonnegative, require_positive
from .spea import SpeaParams

PAPER_Q = (1e-9, 1e-9, 1e-9, 5e-11)
PAPER_R = (1e-6, 1e-6)
_H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])


def inv_2x2(S):
    """Inverse of a 2x2 matrix in closed form, ``[[d, -b], [-c, a]] / (a d - b c)``.

    filterpy's ``inv`` hook for the innovation covariance ``S = H P H^T + R``
    (symmetric positive definite, conditioned by ``R``): ~1 us against ~5.5 us for
    ``scipy.linalg.inv`` (LAPACK LU, argument checks); it agrees with it to
    rounding (``tests/test_fast_paths.py``). A singular ``S`` raises
    ``ZeroDivisionError``.
    """
    (a, b), (c, d) = S.tolist()
    det = a * d - b * c
    return np.array([[d / det, -b / det], [-c / det, a / det]])


class _EulerEKF(KalmanFilter):
    """filterpy's Kalman filter with the EKF prediction of Eq. (48).

    ``update`` is filterpy's linear ``KalmanFilter.update`` with ``H = [I 0]``
    (Eq. 49) and :func:`inv_2x2` as its ``inv`` hook. ``predict`` does what
    filterpy's ``ExtendedKalmanFilter.predict`` does with ``predict_x``
    overridden: ``x = F(x, u)`` of Eq. (48) (not ``F x + B u``), then
    ``P = F P F^T + Q`` with ``F`` the Jacobian set by the caller.
    """

    def __init__(self, model) -> None:
        super().__init__(dim_x=4, dim_z=2, dim_u=1)
        self._model = model
        self.H = _H
        self.inv = inv_2x2

    def predict(self, u=0):
        self.predict_to(self._model(self.x, u))  # Eq. (48)

    def predict_to(self, x_next):
        """The prediction with the predicted state ``x_next`` already formed (``F`` set by the caller)."""
        self.x = x_next
        self.P = np.dot(self.F, self.P).dot(self.F.T) + self.Q  # as ExtendedKalmanFilter.predict
        self.x_prior = self.x.copy()
        self.P_prior = self.P.copy()


class StiffnessEKF:
    """EKF estimating the stiffness ``k_j`` of one elastic unit, Eqs. (45)-(50).

    Parameters
    ----------
    params : Table 2 motor/transmission parameters (the observer's model)
    initial_stiffness : k-hat_j(0) [N m/rad]
    initial_phi_o, initial_phi : initial angle estimates [rad]
    initial_variances : diagonal of P(0) (rad^2, rad^2, rad^2/s^2, N^2 m^2/rad^2)
    process_noise, measurement_noise : diagonals of Q and R
    dt : sample time [s]
    """

    def __init__(self, params: SpeaParams, initial_stiffness: float, initial_phi_o: float = 0.0,
                 initial_phi: float = 0.0, initial_variances=(1e-6, 1e-6, 1e-4, 1e-2),
                 process_noise=PAPER_Q, measurement_noise=PAPER_R, dt: float = 1e-3) -> None:
        self.params = params
        self.dt = require_positive("EKF sample time dt", dt, "s")
        p = params
        self._a_i = p.torque_constant / (p.ratio * p.motor_inertia)
        self._a_v = p.motor_damping / p.motor_inertia
        self._a_k = 1.0 / (p.motor_inertia * p.ratio * p.ratio)
        f = _EulerEKF(self._predict)
        f.x = np.array([require_finite("initial phi_o", initial_phi_o), require_finite("initial phi_j", initial_phi),
                        0.0, require_positive("initial stiffness estimate", initial_stiffness, "N m/rad")])
        f.P = np.diag([require_nonnegative("initial variance", v) for v in initial_variances])
        f.Q = np.diag([require_nonnegative("process noise Q", v) for v in process_noise])
        f.R = np.diag([require_positive("measurement noise R", v) for v in measurement_noise])
        self.filter = f
        self._jac = np.eye(4)
        self._z = np.zeros(2)
        self.k_hat = float(initial_stiffness)
        self.k_std = math.sqrt(f.P[3, 3])
        self.z_update = 0.0  # normalised update of k-hat, Eq. (D1) of sftc_core.detection
        self._current = 0.0  # I_j [A] of the last update, for the prediction that follows it

    def _c_eta(self, x) -> float:
        tau_j = x[3] * (x[1] - x[0])
        return self.params.efficiency_factor(tau_j, x[2])  # Eq. (32)

    def _predict(self, x, u):
        """Eq. (48) with Eq. (50): ``x + dt * dx``."""
        x0, x1, x2, x3 = x.tolist()
        return self._predicted(x0, x1, x2, x3, self.params.efficiency_factor(x3 * (x1 - x0), x2), u[0])

    def _predicted(self, x0, x1, x2, x3, c, current):
        """Eq. (48) at the state ``(x0, x1, x2, x3)`` with ``c = c_eta,j`` of Eq. (32) and the current [A].

        In Python floats (``x.tolist()``): the same IEEE operations as on numpy
        scalars, so the same bits, at a third of the cost.
        """
        ddphi = self._a_i * current - self._a_v * x2 - self._a_k * x3 * (x1 - x0) / c
        dt = self.dt
        return np.array([x0, x1 + dt * x2, x2 + dt * ddphi, x3])

    def jacobian(self, x) -> np.ndarray:
        """``dF/dx`` of Eq. (48) at ``x`` (``c_eta,j`` held). The returned array is overwritten by the next call."""
        x0, x1, x2, x3 = x.tolist()  # floats: the same bits as numpy scalars, cheaper
        return self._jacobian_at(x0, x1, x2, x3, self.params.efficiency_factor(x3 * (x1 - x0), x2))

    def _jacobian_at(self, x0, x1, x2, x3, c) -> np.ndarray:
        """:meth:`jacobian` at the state ``(x0, x1, x2, x3)`` with ``c = c_eta,j`` of Eq. (32).

        Written into one preallocated array (only its third row depends on ``x``):
        building a new 4x4 array from nested lists each step cost more than the
        arithmetic.
        """
        dt = self.dt
        ak = self._a_k / c
        jac = self._jac
        jac[1, 2] = dt
        jac[2, 0] = dt * ak * x3
        jac[2, 1] = -dt * ak * x3
        jac[2, 2] = 1.0 - dt * self._a_v
        jac[2, 3] = -dt * ak * (x1 - x0)
        return jac

    def step(self, current: float, phi_o: float, phi_j: float) -> float:
        """One update with the measurement at this sample, then the prediction to the next; returns k-hat [N m/rad].

        ``current`` I_j [A], ``phi_o``, ``phi_j`` [rad]: :meth:`update` then
        :meth:`predict`. Raises :class:`EstimatorError` if the covariance loses
        positive definiteness.
        """
        k_hat = self.update(current, phi_o, phi_j)
        self.predict()
        return k_hat

    def update(self, current: float, phi_o: float, phi_j: float) -> float:
        """The update with the measurement at this sample, Eq. (49); returns the posterior k-hat [N m/rad].

        ``current`` I_j [A] is kept for the :meth:`predict` that follows.
        """
        f = self.filter
        try:
            z = self._z  # reused: filterpy keeps a deep copy, and an array copies and subtracts faster than a tuple
            z[0] = phi_o
            z[1] = phi_j
            f.update(z, H=_H)  # Eq. (49); H given, so filterpy takes z as the (2,) vector it is, no reshape
        except (np.linalg.LinAlgError, ValueError, FloatingPointError, ZeroDivisionError) as exc:
            raise EstimatorError(
                f"stiffness EKF lost its covariance ({exc}) with I_j = {current!r} A, phi_o = {phi_o!r} rad, "
                f"phi_j = {phi_j!r} rad; check that the measurements are finite and that Q and R are positive") from None
        k_hat = float(f.x[3])
        p = f.P.ravel().tolist()
        var = p[15]
        # a finite sum means every entry is finite (an inf or NaN propagates; the entries are far below overflow)
        if not (math.isfinite(k_hat) and var > 0.0 and math.isfinite(sum(p))):
            raise EstimatorError(
                f"stiffness EKF lost its covariance (k-hat = {k_hat!r} N m/rad, variance = {var!r}) with "
                f"I_j = {current!r} A, phi_o = {phi_o!r} rad, phi_j = {phi_j!r} rad; "
                "check that the measurements are finite and that Q and R are positive")
        self.k_hat = k_hat
        self.k_std = math.sqrt(var)
        self.z_update = normalised_update_2(f.K[3].tolist(), f.y.tolist(), f.S.tolist())  # nu projected on the k_j correction
        self._current = current
        return k_hat

    def predict(self) -> None:
        """The prediction over ``dt`` from the posterior, Eq. (48), with the current of the last :meth:`update`."""
        f = self.filter
        x0, x1, x2, x3 = f.x.tolist()
        c = self.params.efficiency_factor(x3 * (x1 - x0), x2)  # Eq. (32), once for Eq. (48) and its Jacobian
        f.F = self._jacobian_at(x0, x1, x2, x3, c)
        f.predict_to(self._predicted(x0, x1, x2, x3, c, self._current))

    def save_state(self) -> tuple:
        """What :meth:`update` changes: the filter's ``x`` and ``P`` (filterpy replaces them, never writes into
        them, so references suffice), the estimate, its std, ``z_update`` and the current."""
        f = self.filter
        return f.x, f.P, self.k_hat, self.k_std, self.z_update, self._current

    def restore_state(self, state: tuple) -> None:
        f = self.filter
        f.x, f.P, self.k_hat, self.k_std, self.z_update, self._current = state
