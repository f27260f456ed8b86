"""Passivity-based impedance law and stiffness adaptation (Sections 2.1 and 3.4).

These functions are topology-agnostic: the SEA (MACCEPA) and PEA (+SPEA)
controllers differ only in what they pass as the coupling torque ``tau_c`` and
the compensation term ``tau_comp,i`` (Section 3.1: ``tau_c = f_s(phi_i - phi_o)``,
``tau_comp,i = 0``; Section 3.2: ``tau_c = f_s(phi_o) + tau_int``,
``tau_comp,i = tau_g,o``) and in which branch of Eq. (17) they use.
"""
from __future__ import annotations

from typing import NamedTuple


def control_input(
    input_inertia: float,
    ddphi_i_d: float,
    tau_s_d: float,
    k_c: float,
    d_c: float,
    phi_i_d: float,
    phi_i: float,
    dphi_i_d: float,
    dphi_i: float,
) -> float:
    """Control input ``u`` [N m], Eq. (2).

    ``u = J_i ddphi_i,d + tau_s,d + k_c (phi_i,d - phi_i) + d_c (dphi_i,d - dphi_i)``
    with ``J_i`` [kg m^2], angles [rad], speeds [rad/s], ``k_c`` [N m/rad],
    ``d_c`` [N m s/rad].
    """
    return input_inertia * ddphi_i_d + tau_s_d + k_c * (phi_i_d - phi_i) + d_c * (dphi_i_d - dphi_i)  # Eq. (2)


def impedance_torque(
    input_inertia: float,
    desired_inertia: float,
    u: float,
    tau_c: float,
    tau_fric_i: float,
    tau_comp_i: float = 0.0,
) -> float:
    """Input torque ``tau_i`` [N m], Eq. (1).

    ``tau_i = (J_i/J_i,d) u + (1 - J_i/J_i,d) tau_c + tau_fric,i + tau_comp,i``.
    ``desired_inertia`` ``J_i,d`` [kg m^2] shapes the input inertia;
    ``J_i,d = J_i`` switches inertia shaping off.
    """
    ratio = input_inertia / desired_inertia
    return ratio * u + (1.0 - ratio) * tau_c + tau_fric_i + tau_comp_i  # Eq. (1)


class Adaptation(NamedTuple):
    """Result of the stiffness adaptation law, Eq. (17).

    k_c : virtual stiffness to use [N m/rad]
    k_s_used : the inherent stiffness the law was evaluated with [N m/rad]
    saturated : True when the Eq. (12) bound was violated and ``k_s_used`` was limited
    """

    k_c: float
    k_s_used: float
    saturated: bool


def adapt_sea(k_s: float, k_int_d: float, min_ratio: float = 1.25) -> Adaptation:
    """SEA branch of Eq. (17): ``k_c = k_s k_int,d / (k_s - k_int,d)``.

    Eq. (12) requires ``0 < k_int,d < k_s``; the law is singular at
    ``k_s = k_int,d``. Below ``k_s = min_ratio * k_int,d`` the law is evaluated at
    that floor instead (``k_c`` then equals ``k_int,d min_ratio/(min_ratio - 1)``,
    5 k_int,d for the default 1.25) and ``saturated`` is set: the interaction
    then feels softer than ``k_int,d``, and the flag tells the user that the
    actuator has lost too much stiffness for the requested interaction.
    """
    floor = min_ratio * k_int_d
    if k_s >= floor:
        return Adaptation(k_s * k_int_d / (k_s - k_int_d), k_s, False)  # Eq. (17), SEA
    return Adaptation(floor * k_int_d / (floor - k_int_d), floor, True)


def adapt_pea(k_s: float, k_int_d: float, min_k_c: float = 0.0) -> Adaptation:
    """PEA branch of Eq. (17): ``k_c = k_int,d - k_s``.

    Eq. (12) requires ``k_int,d > k_s``. When ``k_int,d - k_s`` falls below
    ``min_k_c`` [N m/rad], ``k_c`` is held at ``min_k_c`` and ``saturated`` is set.
    """
    k_c = k_int_d - k_s  # Eq. (17), PEA
    if k_c > min_k_c:
        return Adaptation(k_c, k_s, False)
    return Adaptation(min_k_c, k_s, True)


def interaction_stiffness_sea(k_s: float, k_c: float) -> float:
    """Series combination ``k_int,SEA = k_s k_c / (k_s + k_c)`` [N m/rad], Eq. (16)."""
    return k_s * k_c / (k_s + k_c)


def interaction_stiffness_pea(k_s: float, k_c: float) -> float:
    """Parallel combination ``k_int,PEA = k_s + k_c`` [N m/rad], Eq. (16)."""
    return k_s + k_c
