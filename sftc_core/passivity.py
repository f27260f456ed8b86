"""Storage functions of Section 3.3 evaluated along recorded runs: Eqs. (10), (11), (15).

``T(J, w) = J w^2 / 2`` and ``U(k, d) = k d^2 / 2``; errors ``e_o = phi_o,d - phi_o``,
``e_i = phi_i,d - phi_i`` [rad], their rates [rad/s].

* SEA, Eq. (10): ``V = T(J_o, de_o) + T(J_i,d, de_i) + U(k_s, e_i - e_o) + U(k_c, e_i)``,
  and along Eq. (7) in free motion ``dV/dt = -d_c de_i^2`` (Eq. 15).
* PEA, Eq. (11): ``V = T(J_i,d, de_o) + U(k_s, e_o) + U(k_c, e_o)``, ``dV/dt = -d_c de_o^2``.

Eq. (7) has no gravity term: with the MACCEPA's pendulum, Eq. (3) compensates
``tau_g,o`` at the reference only, so the output error also sees the load's
gravity stiffness ``k_g = d tau_g,o / d phi_o`` at the reference. Then Eq. (10)
alone has ``dV/dt = -d_c de_i^2 - k_g e_o de_o`` (indefinite), and the storage of
the actual loop is Eq. (10) plus the load's potential ``U(k_g, e_o)``
(``gravity_stiffness``; 0 gives Eq. (10) as printed). The +SPEA compensates
gravity at the measured angle (Section 3.2), so Eq. (11) needs no such term.

``dV/dt`` of a sampled record is the central difference of ``V``; see
:func:`power_balance`.
"""
from __future__ import annotations

import numpy as np


def storage_sea(j_o, j_id, k_s, k_c, e_o, e_i, de_o, de_i, gravity_stiffness=0.0):
    """``V_SEA`` [J], Eq. (10) (+ ``U(k_g, e_o)``); arrays or scalars, stiffnesses may vary per sample."""
    e_o, e_i, de_o, de_i = (np.asarray(x, dtype=float) for x in (e_o, e_i, de_o, de_i))
    return (0.5 * j_o * de_o ** 2 + 0.5 * j_id * de_i ** 2 + 0.5 * np.asarray(k_s) * (e_i - e_o) ** 2
            + 0.5 * np.asarray(k_c) * e_i ** 2 + 0.5 * np.asarray(gravity_stiffness) * e_o ** 2)  # Eq. (10)


def storage_pea(j_id, k_s, k_c, e_o, de_o):
    """``V_PEA`` [J], Eq. (11)."""
    e_o, de_o = np.asarray(e_o, dtype=float), np.asarray(de_o, dtype=float)
    return 0.5 * np.asarray(j_id) * de_o ** 2 + 0.5 * (np.asarray(k_s) + np.asarray(k_c)) * e_o ** 2  # Eq. (11)


def dissipation(d_c, rate):
    """``d_c de^2`` [W]: minus the right-hand side of Eq. (15)."""
    return d_c * np.asarray(rate, dtype=float) ** 2


def power_balance(t, v, d):
    """``(t_mid, dV/dt, D)`` from samples ``t`` [s], storage ``v`` [J] and dissipation ``d`` [W].

    ``dV/dt`` is the central difference ``(V_{k+1} - V_{k-1}) / (t_{k+1} - t_{k-1})`` at the inner samples;
    Eq. (15) says ``dV/dt = -D <= 0``.
    """
    t, v, d = (np.asarray(x, dtype=float) for x in (t, v, d))
    vdot = (v[2:] - v[:-2]) / (t[2:] - t[:-2])
    return t[1:-1], vdot, d[1:-1]
