"""Friction the controller does not model: a direction-dependent Stribeck term on the input side.

Section 5.3 of the paper attributes the deviation of ``tau_int`` from
``k_int phi~_o`` without inertia shaping to friction the Coulomb + viscous model
of Eq. (21) misses, "pronounced when approaching zero speed in the negative
direction, which might suggest an unmodeled direction-dependent Stribeck
friction component". This module models that component for the plant only
(the controller and the observer keep Eq. (21)); it acts on the input side,
where the MACCEPA's screw drive and lever arm bearings are.

Stribeck friction is ``[F_c + (F_s - F_c) exp(-(v/v_s)^2)] sgn v + sigma v``: Eq. (21)
covers ``F_c`` and a viscous ``mu_v``; the unmodelled part is the breakaway excess
``F_s - F_c``, which decays with speed, and the viscous excess ``sigma_u = sigma - mu_v``.
With a different breakaway excess in each direction and the same tanh smoothing as Eq. (21):

``tau_u(v) = F_+- exp(-(v/v_s)^2) tanh(S_u v) + sigma_u v``, ``F_+- = F_+`` for ``v >= 0``, ``F_-`` for ``v < 0``.

It is continuous (``tanh`` vanishes at ``v = 0``) and has slope ``F_+- S_u + sigma_u``
at rest, which with the default values keeps the plant's input-side friction
slope within what the RK4 sub-steps integrate (:class:`sftc_core.maccepa.MaccepaPlant`).

Why a viscous excess: past its peak the Stribeck term has a negative slope (down
to about ``-0.86 F/v_s``; -0.68 N m s/rad for the defaults at -0.37 rad/s). The
controller cancels Eq. (21), so the input is damped only by ``d_c`` and by this
term's slope; a net negative slope makes the input chatter (stick-slip), a
different phenomenon from the one Figs. 11-12 show. ``sigma_u = 0.6 N m s/rad``
keeps the slope above -0.08 N m s/rad, which the lever scenarios' ``d_c`` covers
(``python -m orchestrator stability`` includes this slope in the plant).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import require_nonnegative, require_positive


@dataclass(frozen=True)
class StribeckFriction:
    """Direction-dependent Stribeck excess friction on the input, ``tau_u(dphi_i)`` [N m].

    Attributes
    ----------
    excess_positive : F_+, breakaway excess over the Coulomb level for ``dphi_i >= 0`` [N m]
    excess_negative : F_-, the same for ``dphi_i < 0`` [N m] (the paper's deviation is worse there)
    stribeck_speed : v_s, speed at which the excess has decayed to 1/e [rad/s]
    shape : S_u, tanh shape factor of the sign function [s/rad] (Eq. 21 uses S = 10)
    viscous : sigma_u, viscous excess over Eq. (21)'s mu_v [N m s/rad]
    """

    excess_positive: float = 0.1
    excess_negative: float = 0.4
    stribeck_speed: float = 0.5
    shape: float = 10.0
    viscous: float = 0.6

    def __post_init__(self) -> None:
        require_nonnegative("Stribeck excess F_+ (stribeck_pos)", self.excess_positive, "N m")
        require_nonnegative("Stribeck excess F_- (stribeck_neg)", self.excess_negative, "N m")
        require_positive("Stribeck speed v_s (stribeck_speed)", self.stribeck_speed, "rad/s")
        require_positive("Stribeck shape S_u (stribeck_shape)", self.shape, "s/rad")
        require_nonnegative("viscous excess sigma_u (stribeck_viscous)", self.viscous, "N m s/rad")

    def torque(self, speed: float) -> float:
        """Unmodelled friction torque [N m] at input speed ``speed`` [rad/s], opposing the motion."""
        f = self.excess_positive if speed >= 0.0 else self.excess_negative
        x = speed / self.stribeck_speed
        return f * math.exp(-x * x) * math.tanh(self.shape * speed) + self.viscous * speed

    def slope(self, speed: float) -> float:
        """``d tau_u / d dphi_i`` [N m s/rad] (one-sided at 0: the side of ``speed >= 0`` is F_+)."""
        f = self.excess_positive if speed >= 0.0 else self.excess_negative
        x = speed / self.stribeck_speed
        e = math.exp(-x * x)
        th = math.tanh(self.shape * speed)
        return f * e * (self.shape * (1.0 - th * th) - 2.0 * x / self.stribeck_speed * th) + self.viscous

