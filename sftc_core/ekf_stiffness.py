"""Extended Kalman filter for one +SPEA spring stiffness (Section 4.4.2).

Model, Eqs. (45)-(50): input ``u = I_j`` [A]; state
``x = [phi_o, phi_j, dphi_j, k_j]`` (rad, rad, rad/s, N m/rad); output
``y = [phi_o, phi_j]`` (encoders). Prediction is explicit Euler, Eq. (48), with
the elastic unit's dynamics Eq. (30) divided by ``J_m r`` -- the third row of
Eq. (50) with its misprint fixed (``J_m r^2 c_eta,j``, not ``J_m^2 c_eta,j``):

``ddphi_j = K_M I_j / (r J_m) - (B_m / J_m) dphi_j - k_j (phi_j - phi_o) / (J_m r^2 c_eta,j)``.

``c_eta,j`` (Eq. 32) is evaluated at the current estimate and held constant in
the Jacobian. Filter: filterpy's ``ExtendedKalmanFilter``; the paper's tuning
``Q = diag(1e-9, 1e-9, 1e-9, 5e-11)``, ``R = diag(1e-6, 1e-6)``.
"""
from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from .detection import normalised_update
from .errors import EstimatorError, require_finite, require_nonnegative, require_positive
from .spea import SpeaParams

PAPER_Q = (1e-9, 1e-9, 1e-9, 5e-11)
PAPER_R = (1e-6, 1e-6)
_H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])


def _hx(x):
    return x[:2]  # Eq. (49): H x with H = [I 0], i.e. (phi_o, phi_j), without the matrix product


def _h_jacobian(x):
    return _H


class _EulerEKF(ExtendedKalmanFilter):
    """filterpy's EKF with the nonlinear prediction of Eq. (48) instead of ``F x + B u``."""

    def __init__(self, model) -> None:
        super().__init__(dim_x=4, dim_z=2, dim_u=1)
        self._model = model

    def predict_x(self, u=0):
        self.x = self._model(self.x, u)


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
        self._u = np.zeros(1)
        self._z = np.zeros(2)
        self.k_hat = float(initial_stiffness)
        self.k_std = math.sqrt(f.P[3, 3])
        self.z_update = 0.0  # normalised update of k-hat, Eq. (D1) of sftc_core.detection

    def _c_eta(self, x) -> float:
        tau_j = x[3] * (x[1] - x[0])
        return self.params.efficiency_factor(tau_j, x[2])  # Eq. (32)

    def _predict(self, x, u):
        """Eq. (48) with Eq. (50): ``x + dt * dx``.

        In Python floats (``x.tolist()``): the same IEEE operations as on numpy
        scalars, so the same bits, at a third of the cost.
        """
        x0, x1, x2, x3 = x.tolist()
        c = self.params.efficiency_factor(x3 * (x1 - x0), x2)  # Eq. (32), as _c_eta
        ddphi = self._a_i * u[0] - self._a_v * x2 - self._a_k * x3 * (x1 - x0) / c
        dt = self.dt
        return np.array([x0, x1 + dt * x2, x2 + dt * ddphi, x3])

    def jacobian(self, x) -> np.ndarray:
        """``dF/dx`` of Eq. (48) at ``x`` (``c_eta,j`` held).

        Written into one preallocated array (only its third row depends on ``x``):
        building a new 4x4 array from nested lists each step cost more than the
        arithmetic. The returned array is overwritten by the next call.
        """
        x0, x1, x2, x3 = x.tolist()  # floats: the same bits as numpy scalars, cheaper
        c = self.params.efficiency_factor(x3 * (x1 - x0), x2)  # Eq. (32), as _c_eta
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

        ``current`` I_j [A], ``phi_o``, ``phi_j`` [rad]. Raises
        :class:`EstimatorError` if the covariance loses positive definiteness.
        """
        f = self.filter
        try:
            z = self._z  # reused: filterpy keeps a deep copy, and an array copies and subtracts faster than a tuple
            z[0] = phi_o
            z[1] = phi_j
            f.update(z, _h_jacobian, _hx)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
            raise EstimatorError(
                f"stiffness EKF lost its covariance ({exc}) with I_j = {current!r} A, phi_o = {phi_o!r} rad, "
                f"phi_j = {phi_j!r} rad; check that the measurements are finite and that Q and R are positive") from None
        k_hat = float(f.x[3])
        var = float(f.P[3, 3])
        if not (math.isfinite(k_hat) and math.isfinite(var) and var > 0.0 and np.isfinite(f.P).all()):
            raise EstimatorError(
                f"stiffness EKF lost its covariance (k-hat = {k_hat!r} N m/rad, variance = {var!r}); "
                "check that the measurements are finite and that Q and R are positive")
        self.k_hat = k_hat
        self.k_std = math.sqrt(var)
        self.z_update = normalised_update(f.K[3], f.y, f.S)  # innovation projected on the k_j correction
        self._u[0] = current
        f.F = self.jacobian(f.x)
        f.predict(self._u)
        return k_hat
