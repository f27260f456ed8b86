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

Linearisation (``r = J_i / J_i,d``, ``c_f = d tau_fric,i / d dphi_i``):
``d tau_i = (1 - r) k_s (d phi_i - d phi_o) - r k_c d phi_i + (c_f - r d_c) d dphi_i``.
The plant's input damping is ``c_f + c_u`` with ``c_u`` the slope of its
unmodelled friction (:mod:`sftc_core.friction`; 0 when off), which the
controller does not compensate.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from .controller_sea import SeaControlSettings
from .impedance import adapt_sea
from .maccepa import MaccepaParams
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


def _friction_slope(params: MaccepaParams, speed: float) -> float:
    f = params.friction
    sech = 1.0 / math.cosh(f.shape * speed)
    return f.viscous + f.coulomb * f.shape * sech * sech


def linear_loop(params: MaccepaParams, settings: SeaControlSettings, point: OperatingPoint):
    """Return ``(A, B, G, info)``: plant ``dx = A x + B d_tau``, controller ``d_tau = G x``.

    State ``x = (d phi_o, d phi_i, d dphi_o, d dphi_i)``; ``info`` holds the
    deflection, ``k_s`` and ``k_c`` at the point.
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
    g_slope = load.torque_slope(point.phi_o)
    c_f = _friction_slope(params, point.dphi_i)
    c_u = 0.0 if params.unmodelled_friction is None else params.unmodelled_friction.slope(point.dphi_i)
    j_o = load.inertia
    j_i = params.input_inertia
    j_id = j_i if settings.desired_inertia is None else settings.desired_inertia
    r = j_i / j_id
    k_c = adapt_sea(k_s, settings.interaction_stiffness, settings.min_stiffness_ratio).k_c
    a = np.array(
        [
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [(-k_s - g_slope) / j_o, k_s / j_o, 0.0, 0.0],
            [k_s / j_i, -k_s / j_i, 0.0, -(c_f + c_u) / j_i],
        ]
    )
    b = np.array([[0.0], [0.0], [0.0], [1.0 / j_i]])
    g = np.array([[-(1.0 - r) * k_s, (1.0 - r) * k_s - r * k_c, 0.0, c_f - r * settings.damping]])
    return a, b, g, {"deflection": alpha, "k_s": k_s, "k_c": k_c}


def zoh(a: np.ndarray, b: np.ndarray, h: float):
    """Exact zero-order-hold discretisation ``(Phi, Gamma)`` of ``dx = A x + B u`` at step ``h`` [s]."""
    n, m = a.shape[0], b.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a
    aug[:n, n:] = b
    e = expm(aug * h)
    return e[:n, :n], e[:n, n:]


def analyse(
    params: MaccepaParams,
    settings: SeaControlSettings,
    point: OperatingPoint,
    step: float = 1e-3,
    delay_steps: int = 0,
) -> LoopSpectrum:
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
