"""Linearised closed loop of the +SPEA under the PEA impedance controller (Sections 3.2, 4.2).

The counterpart of :mod:`sftc_core.stability` for the PEA topology. The paper's
closed loop, Eq. (9), ``J_i,d s^2 + d_c s + (k_s + k_c) = 0``, assumes ideal
elastic units; this module linearises what the co-simulation runs:

* plant Eqs. (8), (22)-(32) with the elastic units' drive model
  (:class:`~sftc_core.spea.PositionLoop`: PD on the unit angle) and the Eq. (28)/(32)
  efficiency factors held on one branch (``c_eta,o``, ``c_eta,j`` are each
  ``eta`` when power flows to the load, ``1/eta`` when it flows back; both
  branches are analysed as separate operating points);
* the output speed the controller sees: first-order low-pass filtered
  differentiation of the encoder angle, ``m_{k+1} = m_k + a ((phi_{k+1} - phi_k)/h - m_k)``,
  ``a = 1 - exp(-2 pi f_c h)`` (continuous counterpart ``dm/dt = 2 pi f_c (dphi_o - m)``);
* controller Eqs. (1), (2), (17) with ``tau_c = f_s(phi_o) + tau_int`` and
  ``tau_comp,i = tau_g,o(phi_o)``, evaluated once per step and held (zero-order
  hold), optionally one step late (Jacobi).

Estimates are taken as exact (``k-hat_j = k_j``; the EKFs' slow dynamics are not
part of this check), so the transducer's ``tau_int`` of the inertia-shaping branch
and the allocated setpoints ``Phi_d`` (functions of the reference only) carry no
feedback: the loop closes through ``I_q`` alone. The linearisation is taken numerically from
the functions the co-simulation runs (:mod:`sftc_core.linearise`); its closed form, which the
tests check it against, is, with ``r = J_i / J_i,d``:
``d tau_i = (k_g + (1 - r) k_s - r k_c) d phi_o - (1 - r) sum_j k_j d phi_j + (B_m r^2 c_eta,o - r d_c) d m``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .controller_pea import PeaControlSettings, SpeaController
from .errors import ParameterError
from .impedance import adapt_pea
from .linearise import jacobian
from .spea import PositionLoop, SpeaParams, derivatives
from .stability import zoh


@dataclass(frozen=True)
class PeaOperatingPoint:
    """Output angle ``phi_o`` [rad], spring stiffnesses ``stiffness`` [N m/rad] (true = estimated),
    efficiency factors ``c_o`` (rigid unit) and ``c_j`` (every elastic unit), each eta or 1/eta, and
    ``c_ctrl``, the branch the controller assumes for the rigid unit (None: the plant's ``c_o``).

    The controller takes its branch from the filtered speed and the transducer torque, the plant
    from the true speed: around a speed reversal they differ for a few steps, and the loop gain of
    ``I_q`` is then ``c_o / c_ctrl`` = eta^2 or 1/eta^2 times the designed one.
    """

    phi_o: float
    stiffness: tuple
    c_o: float
    c_j: float
    c_ctrl: float | None = None

    @property
    def controller_branch(self) -> float:
        return self.c_o if self.c_ctrl is None else self.c_ctrl

    def describe(self) -> str:
        ks = ", ".join(f"{k:g}" for k in self.stiffness)
        return (f"phi_o = {math.degrees(self.phi_o):.1f} deg, k = ({ks}) N m/rad, c_eta,o = {self.c_o:.4g} "
                f"(controller: {self.controller_branch:.4g}), c_eta,j = {self.c_j:.4g}")


@dataclass(frozen=True)
class PeaLoopSpectrum:
    """Eigen-analysis at one +SPEA operating point.

    k_s, k_c [N m/rad]; ``paper``: roots of Eq. (9) [1/s]; ``continuous``: the
    model's closed loop with continuous control [1/s]; ``max_real`` its largest
    real part; ``spectral_radius`` of the sampled-data loop.
    """

    point: PeaOperatingPoint
    k_s: float
    k_c: float
    paper: np.ndarray
    continuous: np.ndarray
    max_real: float
    spectral_radius: float

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0


def eq9_eigenvalues(desired_inertia: float, d_c: float, k_s: float, k_c: float) -> np.ndarray:
    """Roots of Eq. (9), ``J_i,d s^2 + d_c s + (k_s + k_c) = 0`` [1/s]."""
    return np.roots([desired_inertia, d_c, k_s + k_c])


def linear_loop(params: SpeaParams, settings: PeaControlSettings, point: PeaOperatingPoint,
                loop: PositionLoop = PositionLoop()):
    """Return ``(A, B, G, info)``: plant ``dx = A x + B dI_q``, controller ``dI_q = G [x; m]``.

    State ``x = (phi_o, dphi_o, phi_1..phi_n, dphi_1..dphi_n)`` about the output at ``phi_o`` at
    rest with the elastic units at their setpoints ``phi_j = phi_o``; ``m`` the filtered output
    speed; ``info`` holds ``k_s``, ``k_c``, ``J_i`` and ``J_i,d``. ``A`` and ``B`` are the
    Jacobians of :func:`sftc_core.spea.derivatives` on the point's efficiency branches, ``G``
    that of :meth:`SpeaController.law` on the controller's branch in ``(phi_o, phi_j, m)``,
    with the reference at the point, ``k-hat = k`` and ``tau_int`` held (no feedback).
    """
    k = [float(v) for v in point.stiffness]
    n = len(k)
    if n < 1:
        raise ParameterError("the +SPEA needs at least one elastic unit for the stability check")
    p = params
    c_o, c_j, c_c = point.c_o, point.c_j, point.controller_branch
    j_i = p.rigid_inertia(c_o)  # Eq. (24), the plant's
    j_i_ctrl = p.rigid_inertia(c_c)  # the controller's model of it
    j_id = j_i_ctrl if settings.desired_inertia is None else settings.desired_inertia
    k_s = sum(k)  # Eq. (23)
    k_c = adapt_pea(k_s, settings.interaction_stiffness, settings.min_virtual_stiffness).k_c  # Eq. (17)
    refs, zeros = [point.phi_o] * n, [0.0] * n
    x0 = (point.phi_o, 0.0, *refs, *zeros)
    scales = (1.0,) * len(x0)  # angles on 1 rad; the speeds enter linearly (the branches are held)

    def plant(x, current_q=0.0):
        return derivatives(p, loop, tuple(x), current_q, refs, zeros, k, 0.0, (c_o, c_j))[0]

    a = jacobian(plant, x0, scales)
    b = jacobian(lambda u: plant(x0, u[0]), (0.0,), (1.0,))  # linear in I_q, Eq. (27)
    controller = SpeaController(p, dataclasses.replace(settings, use_estimates=True))

    def current(v):  # v = (phi_o, phi_1..phi_n, m): what the controller reads
        return (controller.law(c_c, point.phi_o, 0.0, 0.0, v[0], v[-1], v[1:-1], k, 0.0).current_q,)

    g_read = jacobian(current, (point.phi_o, *refs, 0.0), (1.0,) * (n + 2))
    g = np.zeros((1, len(x0) + 1))
    g[0, 0] = g_read[0, 0]
    g[0, 2:2 + n] = g_read[0, 1:n + 1]
    g[0, -1] = g_read[0, -1]
    return a, b, g, {"k_s": k_s, "k_c": k_c, "J_i": j_i, "J_i_d": j_id}


def analyse(params: SpeaParams, settings: PeaControlSettings, point: PeaOperatingPoint, step: float = 1e-3,
            delay_steps: int = 0, loop: PositionLoop = PositionLoop(), speed_filter_hz: float = 50.0) -> PeaLoopSpectrum:
    """Eigen-analysis at one operating point; ``delay_steps`` is 0 (Gauss-Seidel) or 1 (Jacobi)."""
    a, b, g, info = linear_loop(params, settings, point, loop)
    dim = a.shape[0]
    w_f = 2.0 * math.pi * speed_filter_hz
    # continuous: plant + continuous filter dm/dt = w_f (dphi_o - m) + continuous control
    ac = np.zeros((dim + 1, dim + 1))
    ac[:dim, :dim] = a
    ac[dim, 1] = w_f
    ac[dim, dim] = -w_f
    bc = np.zeros((dim + 1, 1))
    bc[:dim] = b
    continuous = np.linalg.eigvals(ac + bc @ g)
    # sampled data: ZOH plant, discrete filter, controller once per step
    phi, gam = zoh(a, b, step)
    alpha = 1.0 - math.exp(-w_f * step)
    e_o = np.zeros((1, dim))
    e_o[0, 0] = 1.0
    gx, gm = g[:, :dim], g[:, dim:]
    if delay_steps == 0:
        top = np.hstack([phi + gam @ gx, gam @ gm])
        bottom = np.hstack([(alpha / step) * (e_o @ (phi + gam @ gx) - e_o), (1.0 - alpha) + (alpha / step) * (e_o @ gam @ gm)])
        closed = np.vstack([top, bottom])
    elif delay_steps == 1:
        closed = np.zeros((dim + 2, dim + 2))
        closed[:dim, :dim] = phi
        closed[:dim, dim + 1:] = gam
        closed[dim, :dim] = ((alpha / step) * (e_o @ phi - e_o))[0]
        closed[dim, dim] = 1.0 - alpha
        closed[dim, dim + 1] = ((alpha / step) * (e_o @ gam))[0, 0]
        closed[dim + 1, :dim + 1] = g[0]
    else:
        raise ValueError("delay_steps must be 0 (Gauss-Seidel) or 1 (Jacobi)")
    radius = float(np.max(np.abs(np.linalg.eigvals(closed))))
    paper = eq9_eigenvalues(info["J_i_d"], settings.damping, info["k_s"], info["k_c"])
    return PeaLoopSpectrum(point, info["k_s"], info["k_c"], paper, continuous, float(np.max(continuous.real)), radius)


def sweep(params: SpeaParams, settings: PeaControlSettings, angles, stiffness_sets, step: float = 1e-3,
          delay_steps: int = 0, loop: PositionLoop = PositionLoop(), speed_filter_hz: float = 50.0,
          mismatched: bool = True) -> list:
    """Analyse every output angle [rad] x stiffness vector x efficiency branch (eta, 1/eta for c_o and c_j),
    and, with ``mismatched``, every branch the controller may assume for the rigid unit."""
    eta = params.efficiency
    branches = sorted({eta, 1.0 / eta})
    return [
        analyse(params, settings, PeaOperatingPoint(phi, tuple(k), c_o, c_j, c_c), step, delay_steps, loop, speed_filter_hz)
        for k in stiffness_sets
        for phi in angles
        for c_o in branches
        for c_c in (branches if mismatched else (c_o,))
        for c_j in branches
    ]
