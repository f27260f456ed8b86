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

Filter: filterpy's ``ExtendedKalmanFilter`` as its documentation shows it:
``predict_x`` overridden with Eq. (48) (filterpy's hook for a nonlinear
prediction), ``F`` set to the Jacobian of Eq. (48) before ``predict(u)``, and
``update(z, HJacobian, Hx)`` with the linear measurement model Eq. (49)
(``H = [I 0]``, ``h(x) = (phi_o, phi_j)``).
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


def measurement_jacobian(x) -> np.ndarray:
    """``dh/dx = [I 0]`` of Eq. (49) (the measurement is linear in the state)."""
    return _H


def measured_angles(x) -> np.ndarray:
    """``h(x) = (phi_o, phi_j)``, Eq. (49) [rad]."""
    return x[:2]


class EulerEKF(ExtendedKalmanFilter):
    """filterpy's EKF with the Euler prediction of Eq. (48): ``predict_x(u)`` is ``model(x, u)``, not ``F x + B u``."""

    def __init__(self, model) -> None:
        super().__init__(dim_x=4, dim_z=2, dim_u=1)
        self.model = model

    def predict_x(self, u=0):
        self.x = self.model(self.x, u)  # Eq. (48)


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
        f = EulerEKF(self.transition)
        f.x = np.array([require_finite("initial phi_o", initial_phi_o), require_finite("initial phi_j", initial_phi),
                        0.0, require_positive("initial stiffness estimate", initial_stiffness, "N m/rad")])
        f.P = np.diag([require_nonnegative("initial variance", v) for v in initial_variances])
        f.Q = np.diag([require_nonnegative("process noise Q", v) for v in process_noise])
        f.R = np.diag([require_positive("measurement noise R", v) for v in measurement_noise])
        self.filter = f
        self.k_hat = float(initial_stiffness)
        self.k_std = math.sqrt(f.P[3, 3])
        self.z_update = 0.0  # normalised update of k-hat, Eq. (D1) of sftc_core.detection
        self._current = 0.0  # I_j [A] of the last update, for the prediction that follows it

    def transition(self, x, u) -> np.ndarray:
        """Eq. (48) with Eq. (50): ``x + dt * dx`` at the state ``x`` with the current ``u[0]`` = I_j [A]."""
        phi_o, phi, dphi, k = x.tolist()
        c = self.params.efficiency_factor(k * (phi - phi_o), dphi)  # Eq. (32)
        ddphi = self._a_i * u[0] - self._a_v * dphi - self._a_k * k * (phi - phi_o) / c  # Eq. (50), third row
        dt = self.dt
        return np.array([phi_o, phi + dt * dphi, dphi + dt * ddphi, k])

    def jacobian(self, x) -> np.ndarray:
        """``dF/dx`` of Eq. (48) at ``x``, with ``c_eta,j`` of Eq. (32) held at its value there."""
        phi_o, phi, dphi, k = x.tolist()
        dt = self.dt
        ak = self._a_k / self.params.efficiency_factor(k * (phi - phi_o), dphi)
        return np.array([[1.0, 0.0, 0.0, 0.0],
                         [0.0, 1.0, dt, 0.0],
                         [dt * ak * k, -dt * ak * k, 1.0 - dt * self._a_v, -dt * ak * (phi - phi_o)],
                         [0.0, 0.0, 0.0, 1.0]])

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
            f.update(np.array([phi_o, phi_j]), measurement_jacobian, measured_angles)  # Eq. (49)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError, ZeroDivisionError) as exc:
            raise EstimatorError(
                f"stiffness EKF lost its covariance ({exc}) with I_j = {current!r} A, phi_o = {phi_o!r} rad, "
                f"phi_j = {phi_j!r} rad; check that the measurements are finite and that Q and R are positive") from None
        k_hat = float(f.x[3])
        var = float(f.P[3, 3])
        if not (math.isfinite(k_hat) and var > 0.0 and np.isfinite(f.P).all()):
            raise EstimatorError(
                f"stiffness EKF lost its covariance (k-hat = {k_hat!r} N m/rad, variance = {var!r}) with "
                f"I_j = {current!r} A, phi_o = {phi_o!r} rad, phi_j = {phi_j!r} rad; "
                "check that the measurements are finite and that Q and R are positive")
        self.k_hat = k_hat
        self.k_std = math.sqrt(var)
        self.z_update = normalised_update(f.K[3], f.y, f.S)  # nu projected on the k_j correction, Eq. (D1)
        self._current = current
        return k_hat

    def predict(self) -> None:
        """The prediction over ``dt`` from the posterior, Eq. (48), with the current of the last :meth:`update`."""
        f = self.filter
        f.F = self.jacobian(f.x)
        f.predict(u=(self._current,))

    def save_state(self) -> tuple:
        """What :meth:`update` and :meth:`predict` change: the filter's ``x`` and ``P`` (filterpy replaces them,
        never writes into them, so references suffice), the estimate, its std, ``z_update`` and the current."""
        f = self.filter
        return f.x, f.P, self.k_hat, self.k_std, self.z_update, self._current

    def restore_state(self, state: tuple) -> None:
        f = self.filter
        f.x, f.P, self.k_hat, self.k_std, self.z_update, self._current = state
