"""PEA controller for the +SPEA: control allocation (Section 4.3.2) + impedance law (Section 3.2).

One call of :meth:`SpeaController.compute` is one control sample:

1. Compensation torque of Eq. (3): ``T = J_o ddphi_o,d + tau_g,o(phi_o,d) + tau_fric,o(dphi_o,d)``
   with ``J_o = m l^2`` (the load the springs are to carry).
2. Allocation of ``T`` to the elastic units' equilibria ``Phi_d``:

   * ``least-squares`` -- Eq. (34) with the sign that makes the springs carry the
     load: ``Phi_d = 1 phi_o,d + k^+ T`` (``f_s`` of Eq. (22) enters Eq. (8) as a torque opposing
     ``phi_o``, so with the printed minus sign the springs *add* the load);
   * ``equal`` -- each spring provides ``T/(q-1)``: ``phi_d,j = phi_o,d + T / ((q-1) k_j)``;
   * ``none`` -- springs held undeflected, ``Phi_d = 1 phi_o,d`` (the baseline);
   * ``printed`` -- Eq. (34) exactly as printed, ``Phi_d = 1 phi_o,d - k^+ T``: the springs then add
     the load to the rigid unit's instead of carrying it (kept to reproduce that comparison).

3. Stiffness adaptation, Eq. (17) PEA branch, ``k_c = k_int,d - k_s`` with ``k_s = sum k-hat_j``.
4. Impedance law, Eq. (1), with ``tau_c = f_s(phi_o) + tau_int`` and
   ``tau_comp,i = tau_g,o(phi_o)``, ``tau_s,d = f_s`` at the allocated equilibria, and
   ``J_i`` of Eq. (24) with the measured power-flow direction; the rigid-unit
   current follows from Eq. (27) inverted with the same direction.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .errors import ParameterError, require_nonnegative, require_positive
from .impedance import adapt_pea, control_input, impedance_torque
from .spea import SpeaParams

ALLOCATIONS = ("least-squares", "equal", "none", "printed")


@dataclass(frozen=True)
class PeaControlSettings:
    """Tuning of the PEA impedance controller.

    desired_inertia : J_i,d [kg m^2], ``None`` = J_i (no inertia shaping; needs no tau_int measurement)
    damping : d_c [N m s/rad]
    interaction_stiffness : k_int,d [N m/rad]; Eq. (12) needs k_int,d > k_s
    allocation : "least-squares", "equal", "none" or "printed" (Eq. 34's printed sign)
    nominal_stiffness : k_j used when ``use_estimates`` is False [N m/rad]
    use_estimates : feed k-hat_j back
    min_virtual_stiffness : k_c floor when Eq. (12) is violated [N m/rad]
    """

    desired_inertia: float | None = None
    damping: float = 1.0
    interaction_stiffness: float = 100.0
    allocation: str = "least-squares"
    nominal_stiffness: tuple = (7.4, 7.8)
    use_estimates: bool = True
    min_virtual_stiffness: float = 0.0

    def __post_init__(self) -> None:
        if self.desired_inertia is not None:
            require_positive("desired inertia J_i,d", self.desired_inertia, "kg m^2")
        require_nonnegative("virtual damping d_c", self.damping, "N m s/rad")
        require_positive("interaction stiffness k_int,d", self.interaction_stiffness, "N m/rad")
        if self.allocation not in ALLOCATIONS:
            raise ParameterError(f"allocation {self.allocation!r} is unknown; use one of {', '.join(ALLOCATIONS)}")
        for k in self.nominal_stiffness:
            require_positive("nominal stiffness k_j", k, "N m/rad")
        require_nonnegative("min_virtual_stiffness", self.min_virtual_stiffness, "N m/rad")


def allocate(method: str, stiffness, phi_o_d: float, torque: float) -> list:
    """Elastic-unit equilibria ``Phi_d`` [rad] that make ``sum k_j (phi_o,d - phi_d,j) = -torque``.

    ``torque`` [N m] is the compensation torque T of Eq. (3).
    Raises :class:`ParameterError` where the allocation is undefined: every
    ``k_j = 0`` (least-squares) or some ``k_j <= 0`` (equal shares).
    """
    n = len(stiffness)
    if method in ("least-squares", "printed"):
        sign = 1.0 if method == "least-squares" else -1.0
        kk = sum(k * k for k in stiffness)
        if kk == 0.0:  # the Moore-Penrose pseudo-inverse of k = 0 is 0: no spring takes load, the rigid unit does
            return [phi_o_d] * n
        if not math.isfinite(kk):
            raise ParameterError(f"allocation {method!r} (Eq. 34) needs finite k_j, got {list(stiffness)} "
                                 "N m/rad; the stiffness estimates (or k_nominal_j) have diverged: check the observers")
        return [phi_o_d + sign * k * torque / kk for k in stiffness]  # Eq. (34), k^+ = k^T / (k k^T)
    if method == "equal":
        if not all(k > 0.0 for k in stiffness):
            raise ParameterError(f"allocation 'equal' needs every k_j > 0, got {list(stiffness)} N m/rad; the stiffness "
                                 "estimates (or k_nominal_j) are not physical: check the observers")
        return [phi_o_d + torque / (n * k) for k in stiffness]
    return [phi_o_d] * n


@dataclass
class PeaControlOutput:
    """One control sample: rigid current I_q [A], torque tau_i [N m], equilibria phi_d [rad], k_c, k_s [N m/rad]."""

    current_q: float = 0.0
    tau_i: float = 0.0
    phi_d: list = field(default_factory=list)
    k_c: float = 0.0
    k_s: float = 0.0
    c_eta: float = 1.0
    adaptation_saturated: bool = False


class SpeaController:
    """Stiffness-fault-tolerant impedance controller for the +SPEA (PEA topology)."""

    def __init__(self, params: SpeaParams, settings: PeaControlSettings = PeaControlSettings()) -> None:
        self.params = params
        self.settings = settings
        self.out = PeaControlOutput()

    def compute(self, phi_o_d, dphi_o_d, ddphi_o_d, phi_o, dphi_o, phi, tau_o, k_hat, tau_int: float = 0.0):
        """One sample. Reference [rad, rad/s, rad/s^2]; measured ``phi_o`` [rad], ``dphi_o`` [rad/s],
        elastic angles ``phi`` [rad], transducer torque ``tau_o`` [N m]; estimates ``k_hat`` [N m/rad];
        ``tau_int`` [N m] is used only with inertia shaping.
        """
        c_eta = self.params.efficiency_factor(tau_o, dphi_o)  # measured power-flow direction, Eq. (28)
        return self.law(c_eta, phi_o_d, dphi_o_d, ddphi_o_d, phi_o, dphi_o, phi, k_hat, tau_int)

    def law(self, c_eta, phi_o_d, dphi_o_d, ddphi_o_d, phi_o, dphi_o, phi, k_hat, tau_int: float = 0.0):
        """:meth:`compute` on the efficiency branch ``c_eta`` (eta or 1/eta) of the rigid unit, Eq. (28)."""
        p = self.params
        s = self.settings
        stiffness = list(k_hat) if s.use_estimates else list(s.nominal_stiffness)
        load = p.load
        j_i = p.rigid_inertia(c_eta)  # Eq. (24)
        # 1-2: compensation torque and allocation
        torque = load.inertia * ddphi_o_d + load.torque(phi_o_d) + p.rigid_friction(dphi_o_d, c_eta)
        phi_d = allocate(s.allocation, stiffness, phi_o_d, torque)
        tau_s_d = sum(k * (phi_o_d - pd) for k, pd in zip(stiffness, phi_d))  # f_s at the references, Eq. (22)
        # 3: adaptation
        k_s = sum(stiffness)  # Eq. (23)
        adaptation = adapt_pea(k_s, s.interaction_stiffness, s.min_virtual_stiffness)
        # 4: impedance law
        u = control_input(j_i, ddphi_o_d, tau_s_d, adaptation.k_c, s.damping, phi_o_d, phi_o, dphi_o_d, dphi_o)
        f_s = sum(k * (phi_o - pj) for k, pj in zip(stiffness, phi))
        j_id = j_i if s.desired_inertia is None else s.desired_inertia
        tau_i = impedance_torque(j_i, j_id, u, f_s + tau_int, p.rigid_friction(dphi_o, c_eta), load.torque(phi_o))
        o = self.out
        o.tau_i = tau_i
        o.current_q = p.rigid_current(tau_i, c_eta)  # Eq. (27) inverted
        o.phi_d = phi_d
        o.k_c = adaptation.k_c
        o.k_s = k_s
        o.c_eta = c_eta
        o.adaptation_saturated = adaptation.saturated
        return o
