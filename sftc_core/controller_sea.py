"""SEA controller for the MACCEPA: trajectory generation (Section 4.3.1) + impedance law.

One call of :meth:`MaccepaController.compute` is one 1 ms control sample:

1. Trajectory generation, Eq. (3): solve ``f_s(alpha_d; P) = J_o ddphi_o,d + tau_g,o(phi_o,d)``
   (``tau_fric,o = 0``, Section 4.1) by the safeguarded Newton-Raphson of Eq. (33),
   warm-started from the previous sample. ``phi_i,d = phi_o,d + alpha_d``. Its time
   derivatives follow by differentiating Eq. (3) (P treated as constant):
   ``dalpha_d = dtau / k_s(alpha_d)``, ``ddalpha_d = (ddtau - f_s''(alpha_d) dalpha_d^2) / k_s(alpha_d)``.
2. Stiffness adaptation, Eq. (17), SEA branch, with ``k_s`` from Eq. (44).
3. Impedance law, Eqs. (1)-(2), with ``tau_c = f_s(phi_i - phi_o)``, ``tau_comp,i = 0``
   and ``tau_fric,i`` of Eq. (21) at the measured input speed.

With ``use_estimates = False`` the controller ignores the observer and uses the
nominal pretension: the baseline that shows what fault tolerance buys.

The PEA controller of the +SPEA shares :mod:`sftc_core.impedance` and differs in
steps 1 and 3 only (``tau_c`` and ``tau_comp,i``, Section 3.2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import ParameterError, require_finite, require_nonnegative, require_positive
from .impedance import adapt_sea, control_input, impedance_torque
from .maccepa import MaccepaParams
from .newton import solve_increasing


@dataclass(frozen=True)
class SeaControlSettings:
    """Tuning of the SEA impedance controller.

    Attributes
    ----------
    desired_inertia : J_i,d [kg m^2]; ``None`` means ``J_i`` (no inertia shaping)
    damping : d_c [N m s/rad]
    interaction_stiffness : k_int,d [N m/rad]
    nominal_pretension : P used when ``use_estimates`` is False [m]
    use_estimates : feed the observer's P-hat and k_s-hat back (fault tolerance on)
    min_stiffness_ratio : Eq. (17) is evaluated with ``k_s >= ratio * k_int,d`` (see :func:`adapt_sea`)
    min_pretension : lower clamp of the P used by the controller [m]; Eq. (18) is
        increasing in alpha only for P >= 0, so a transiently negative estimate is clamped
    newton_tolerance : stop Eq. (33) when ``|h(alpha_d)|`` is below this [N m]
    newton_max_iterations : iteration cap of Eq. (33)
    max_deflection : ``|alpha_d|`` bound of the Newton bracket [rad]
    """

    desired_inertia: float | None = None
    damping: float = 2.0
    interaction_stiffness: float = 50.0
    nominal_pretension: float = 3.8e-3
    use_estimates: bool = True
    min_stiffness_ratio: float = 1.25
    min_pretension: float = 0.0
    newton_tolerance: float = 1e-9
    newton_max_iterations: int = 30
    max_deflection: float = 1.4

    def __post_init__(self) -> None:
        if self.desired_inertia is not None:
            require_positive("desired inertia J_i,d", self.desired_inertia, "kg m^2")
        require_nonnegative("virtual damping d_c", self.damping, "N m s/rad")
        require_positive("interaction stiffness k_int,d", self.interaction_stiffness, "N m/rad")
        require_finite("nominal pretension", self.nominal_pretension)
        if require_finite("min_stiffness_ratio", self.min_stiffness_ratio) <= 1.0:
            raise ParameterError("min_stiffness_ratio must be > 1: Eq. (17) is singular at k_s = k_int,d")
        require_positive("newton tolerance", self.newton_tolerance, "N m")
        if int(self.newton_max_iterations) < 1:
            raise ParameterError("newton_max_iterations must be >= 1")
        if not 0.0 < require_finite("max_deflection", self.max_deflection) < 0.5 * math.pi:
            raise ParameterError("max_deflection must lie in (0, pi/2) rad: Eq. (18) is increasing there")


@dataclass
class SeaControlOutput:
    """One control sample's results (SI units).

    tau_i [N m], phi_i_d [rad], alpha_d [rad], dphi_i_d [rad/s], k_c [N m/rad],
    k_s [N m/rad] used in Eq. (17), newton_converged, newton_iterations,
    adaptation_saturated (Eq. (12) bound hit).
    """

    tau_i: float = 0.0
    phi_i_d: float = 0.0
    alpha_d: float = 0.0
    dphi_i_d: float = 0.0
    k_c: float = 0.0
    k_s: float = 0.0
    newton_converged: bool = True
    newton_iterations: int = 0
    adaptation_saturated: bool = False


class MaccepaController:
    """Stiffness-fault-tolerant impedance controller for the MACCEPA (SEA topology)."""

    def __init__(self, params: MaccepaParams, settings: SeaControlSettings = SeaControlSettings()) -> None:
        self.params = params
        self.settings = settings
        j_i = params.input_inertia
        self.desired_inertia = j_i if settings.desired_inertia is None else settings.desired_inertia
        self._alpha_guess = 0.0
        self._pretension = settings.nominal_pretension
        # h(alpha) of Eq. (33) and its slope, bound once (bound methods, so the controller pickles for the
        # FMU state); the pretension of the sample is set before each solve
        self._geometry = params.geometry
        self._torque = self._elastic_torque
        self._slope = self._stiffness
        self._last_torque = (math.nan, math.nan)  # (alpha, f_s(alpha)) of the last evaluation of h
        # per-sample constants of the (frozen) parameters and settings, looked up once
        self._bracket = (-settings.max_deflection, settings.max_deflection, settings.newton_tolerance,
                         settings.newton_max_iterations)
        self._floor = settings.min_stiffness_ratio * settings.interaction_stiffness  # k_s floor of Eq. (17)
        self.out = SeaControlOutput()

    def save_state(self) -> float:
        """The memory :meth:`compute` carries from one sample to the next: the Newton-Raphson warm start [rad]."""
        return self._alpha_guess

    def restore_state(self, alpha_guess: float) -> None:
        self._alpha_guess = alpha_guess

    def _elastic_torque(self, alpha: float) -> float:
        """h(alpha) of Eq. (33) at the sample's pretension [N.m]; remembers the last evaluation."""
        tau = self._geometry.elastic_torque(alpha, self._pretension)
        self._last_torque = (alpha, tau)
        return tau

    def _stiffness(self, alpha: float) -> float:
        """dh/dalpha, the stiffness at the sample's pretension [N.m/rad]."""
        return self._geometry.stiffness(alpha, self._pretension)

    def compute(
        self,
        phi_o_d: float,
        dphi_o_d: float,
        ddphi_o_d: float,
        d3phi_o_d: float,
        d4phi_o_d: float,
        phi_o: float,
        phi_i: float,
        dphi_o: float,
        dphi_i: float,
        p_hat: float,
        k_s_hat: float,
    ) -> SeaControlOutput:
        """Compute one control sample from the reference (and its 1st-4th time derivatives) and the measurements.

        Angles [rad] and their derivatives [rad/s^n]; ``p_hat`` [m] and ``k_s_hat``
        [N m/rad] from the observer (ignored when ``use_estimates`` is False). One pretension
        serves the whole sample: ``max(P-hat, min_pretension)``; ``k_s_hat`` (Eq. (44) at P-hat)
        is used while P-hat is above the clamp, Eq. (44) at the clamp below it.
        """
        p = self.params
        s = self.settings
        geo = p.geometry
        load = p.load
        j_o = load.inertia
        deflection = phi_i - phi_o
        if s.use_estimates and p_hat > s.min_pretension:
            pretension = p_hat
            k_s = k_s_hat  # Eq. (44) at P-hat, from the observer
        elif s.use_estimates:  # P-hat clamped: Eqs. (3), (17) and (1) all see the clamped pretension
            pretension = s.min_pretension
            k_s = geo.stiffness(deflection, pretension)  # Eq. (44) at the clamped P-hat
        else:
            pretension = s.nominal_pretension
            k_s = geo.stiffness(deflection, pretension)  # Eq. (19) with the nominal pretension

        # Trajectory generation, Eq. (3) solved by Eq. (33).
        target = j_o * ddphi_o_d + load.torque(phi_o_d)  # tau_fric,o = 0
        self._pretension = pretension
        res = solve_increasing(self._torque, self._slope, target, self._alpha_guess, *self._bracket)
        alpha_d = res.root
        self._alpha_guess = alpha_d
        floor = self._floor
        k_s_d = geo.stiffness(alpha_d, pretension)
        if k_s_d < floor:
            k_s_d = floor
        slope_o = load.torque_slope(phi_o_d)
        dtau = j_o * d3phi_o_d + slope_o * dphi_o_d
        ddtau = (
            j_o * d4phi_o_d
            + load.torque_curvature(phi_o_d) * dphi_o_d * dphi_o_d
            + slope_o * ddphi_o_d
        )
        dalpha_d = dtau / k_s_d
        ddalpha_d = (ddtau - geo.stiffness_slope(alpha_d, pretension) * dalpha_d * dalpha_d) / k_s_d
        phi_i_d = phi_o_d + alpha_d
        dphi_i_d = dphi_o_d + dalpha_d
        ddphi_i_d = ddphi_o_d + ddalpha_d
        last_alpha, tau_s_d = self._last_torque  # Eq. (18) at alpha_d: Newton's last evaluation when it converged
        if last_alpha != alpha_d:
            tau_s_d = geo.elastic_torque(alpha_d, pretension)

        # Stiffness adaptation, Eq. (17).
        adaptation = adapt_sea(k_s, s.interaction_stiffness, s.min_stiffness_ratio)

        # Impedance law, Eqs. (1)-(2).
        u = control_input(
            p.input_inertia, ddphi_i_d, tau_s_d, adaptation.k_c, s.damping, phi_i_d, phi_i, dphi_i_d, dphi_i
        )
        tau_c = geo.elastic_torque(deflection, pretension)
        tau_i = impedance_torque(p.input_inertia, self.desired_inertia, u, tau_c, p.friction.torque(dphi_i))

        o = self.out
        o.tau_i = tau_i
        o.phi_i_d = phi_i_d
        o.alpha_d = alpha_d
        o.dphi_i_d = dphi_i_d
        o.k_c = adaptation.k_c
        o.k_s = adaptation.k_s_used
        o.newton_converged = res.converged
        o.newton_iterations = res.iterations
        o.adaptation_saturated = adaptation.saturated
        return o
