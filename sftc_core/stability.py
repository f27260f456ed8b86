"""Linearised closed loop of the MACCEPA under the SEA impedance controller.

The paper proves stability of the continuous-time closed loop, Eq. (7). The
co-simulation runs the controller as a sampled-data system: the torque is
computed from the measurements at ``t_k`` and held over ``[t_k, t_k + h)``. This
module linearises plant Eq. (6) and controller Eqs. (1), (2), (17), (21) about an
operating point and returns

* the continuous-time closed-loop eigenvalues (control applied continuously), and
* the spectral radius of the sampled-data loop: plant discretised exactly with a
  zero-order hold at ``h``, controller evaluated once per sample, optionally with
  the one-step delay that Jacobi co-simulation adds between plant and controller.

Operating point: output angle ``phi_o``, pretension ``P`` (taken as exactly known
by the controller: the estimate's slow dynamics are not part of this check),
input speed ``dphi_i`` (it sets the slope of the tanh friction, Eq. (21), that the
controller compensates at the sampled speed), a steady interaction torque
``tau_int`` (0 unless the scenario pushes continuously, Section 5.3), and the
static deflection solving ``f_s(alpha) = tau_g,o(phi_o) + tau_int``.

The linearisation is taken numerically from the functions the co-simulation
runs (:mod:`sftc_core.linearise`): plant :func:`sftc_core.maccepa.derivatives`
and :meth:`~sftc_core.controller_sea.MaccepaController.compute`. Its closed form,
which the tests check it against (``r = J_i / J_i,d``, ``c_f = d tau_fric,i / d dphi_i``):
``d tau_i = (1 - r) k_s (d phi_i - d phi_o) - r k_c d phi_i + (c_f - r d_c) d dphi_i``;
the plant's input damping is ``c_f + c_u`` with ``c_u`` the slope of its
unmodelled friction (:mod:`sftc_core.friction`; 0 when off), which the
controller does not compensate.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from .controller_sea import MaccepaController, SeaControlSettings
from .impedance import adapt_sea
from .linearise import jacobian
from .maccepa import MaccepaParams, derivatives
from .newton import solve_increasing


@dataclass(frozen=True)
class OperatingPoint:
    """Where the loop is linearised: ``phi_o`` [rad], ``pretension`` [m], ``dphi_i`` [rad/s], ``tau_int`` [N m]."""

    phi_o: float
    pretension: float
    dphi_i: float = 0.0
    tau_int: float = 0.0

    def describe(self) -> str:
        return f"P = {self.pretension * 1e3:.2f} mm, phi_o = {math.degrees(self.phi_o):.1f} deg, dphi_i = {self.dphi_i:.2f} rad/s"


@dataclass(frozen=True)
class LoopSpectrum:
    """Eigen-analysis of the linearised loop at one operating point.

    deflection [rad], k_s [N m/rad] and k_c [N m/rad] at the point;
    continuous : closed-loop eigenvalues with continuous control [1/s];
    max_real : largest real part of ``continuous`` [1/s];
    spectral_radius : of the sampled-data loop at the step ``h``.
    """

    point: OperatingPoint
    deflection: float
    k_s: float
    k_c: float
    continuous: np.ndarray
    max_real: float
    spectral_radius: float
    paper: np.ndarray = None

    @property
    def stable(self) -> bool:
        """Sampled-data loop is asymptotically stable (spectral radius < 1)."""
        return self.spectral_radius < 1.0


def eq7_eigenvalues(output_inertia: float, desired_inertia: float, d_c: float, k_s: float, k_c: float) -> np.ndarray:
    """Eigenvalues [1/s] of the paper's SEA closed loop, Eq. (7): ``M x'' + D x' + K x = 0`` with
    ``M = diag(J_o, J_i,d)``, ``D = diag(0, d_c)``, ``K = [[k_s, -k_s], [-k_s, k_s + k_c]]``."""
    m_inv = np.diag([1.0 / output_inertia, 1.0 / desired_inertia])
    k = np.array([[k_s, -k_s], [-k_s, k_s + k_c]])
    d = np.diag([0.0, d_c])
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-m_inv @ k, -m_inv @ d]])
    return np.linalg.eigvals(a)


def linear_loop(params: MaccepaParams, settings: SeaControlSettings, point: OperatingPoint):
    """Return ``(A, B, G, info)``: plant ``dx = A x + B d_tau``, controller ``d_tau = G x``.

    State ``x = (d phi_o, d phi_i, d dphi_o, d dphi_i)`` about ``(phi_o, phi_o + alpha, 0, dphi_i)``;
    ``info`` holds the deflection, ``k_s`` and ``k_c`` at the point. ``A`` and ``B`` are the
    Jacobians of :func:`sftc_core.maccepa.derivatives` (Eq. 6), ``G`` that of
    :meth:`MaccepaController.compute` in the measurements, with the reference at the point
    (``phi_o,d = phi_o``, its derivatives 0), ``P-hat = P`` and ``k_s-hat = k_s`` (Eq. 44),
    and the Newton-Raphson warm start the same for every evaluation.
    """
    geo = params.geometry
    load = params.load
    p = point.pretension
    target = load.torque(point.phi_o) + point.tau_int
    alpha = solve_increasing(
        lambda a: geo.elastic_torque(a, p), lambda a: geo.stiffness(a, p), target, 0.0,
        -settings.max_deflection, settings.max_deflection,
    ).root
    k_s = geo.stiffness(alpha, p)
    k_c = adapt_sea(k_s, settings.interaction_stiffness, settings.min_stiffness_ratio).k_c
    x0 = (point.phi_o, point.phi_o + alpha, 0.0, point.dphi_i)
    speed_scale = 1.0 / params.friction.shape  # the tanh of Eq. (21) bends on 1/S [rad/s]
    if params.unmodelled_friction is not None:
        speed_scale = min(speed_scale, 1.0 / params.unmodelled_friction.shape, params.unmodelled_friction.stribeck_speed)
    # Eq. (18) bends on the deflection |L_D - L_C| / sqrt(L_C L_D) (0.14 rad for Table 1: where L_CD
    # grows from its minimum), gravity on 1 rad; the output speed enters linearly
    angle_scale = min(1.0, geo.offset / math.sqrt(geo.lever_arm * geo.output_link))
    scales = (angle_scale, angle_scale, 1.0, speed_scale)

    tau_0 = point.tau_int
    a = jacobian(lambda x: derivatives(params, tuple(x), 0.0, tau_0, p), x0, scales)
    b = jacobian(lambda u: derivatives(params, x0, u[0], tau_0, p), (0.0,), (1.0,))  # linear in tau_i
    controller = MaccepaController(params, dataclasses.replace(settings, use_estimates=True))
    guess = controller.save_state()

    def torque(x):
        controller.restore_state(guess)
        return (controller.compute(point.phi_o, 0.0, 0.0, 0.0, 0.0, *x, p, k_s).tau_i,)

    g = jacobian(torque, x0, scales)
    return a, b, g, {"deflection": alpha, "k_s": k_s, "k_c": k_c}


def zoh(a: np.ndarray, b: np.ndarray, h: float):
    """Exact zero-order-hold discretisation ``(Phi, Gamma)`` of ``dx = A x + B u`` at step ``h`` [s]."""
    n, m = a.shape[0], b.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a
    aug[:n, n:] = b
    e = expm(aug * h)
    return e[:n, :n], e[:n, n:]


def analyse(params: MaccepaParams, settings: SeaControlSettings, point: OperatingPoint, step: float = 1e-3,
            delay_steps: int = 0) -> LoopSpectrum:
    """Eigen-analysis at one operating point; ``delay_steps`` is 0 (Gauss-Seidel) or 1 (Jacobi)."""
    a, b, g, info = linear_loop(params, settings, point)
    continuous = np.linalg.eigvals(a + b @ g)
    phi, gam = zoh(a, b, step)
    if delay_steps == 0:
        closed = phi + gam @ g
    elif delay_steps == 1:
        n = a.shape[0]
        closed = np.zeros((n + 1, n + 1))
        closed[:n, :n] = phi
        closed[:n, n:] = gam
        closed[n:, :n] = g
    else:
        raise ValueError("delay_steps must be 0 (Gauss-Seidel) or 1 (Jacobi)")
    radius = float(np.max(np.abs(np.linalg.eigvals(closed))))
    j_id = params.input_inertia if settings.desired_inertia is None else settings.desired_inertia
    paper = eq7_eigenvalues(params.load.inertia, j_id, settings.damping, info["k_s"], info["k_c"])
    return LoopSpectrum(point, info["deflection"], info["k_s"], info["k_c"], continuous,
                        float(np.max(continuous.real)), radius, paper)


def sweep(
    params: MaccepaParams,
    settings: SeaControlSettings,
    angles,
    pretensions,
    speeds=(0.0,),
    step: float = 1e-3,
    delay_steps: int = 0,
    interaction_torques=None,
) -> list:
    """Analyse every combination of output angle [rad], pretension [m] and input speed [rad/s].

    ``interaction_torques`` [N m], if given, pairs one steady ``tau_int`` with each angle
    (same length as ``angles``: the output deviates as ``tau_int = k_int (phi_o,d - phi_o)``).
    """
    torques = [0.0] * len(angles) if interaction_torques is None else list(interaction_torques)
    if len(torques) != len(angles):
        raise ValueError(f"{len(torques)} interaction torques for {len(angles)} angles; give one per angle")
    return [
        analyse(params, settings, OperatingPoint(phi, p, w, tau), step, delay_steps)
        for p in pretensions
        for phi, tau in zip(angles, torques)
        for w in speeds
    ]


def worst(spectra: list) -> LoopSpectrum:
    """The operating point with the largest sampled-data spectral radius."""
    return max(spectra, key=lambda s: s.spectral_radius)
