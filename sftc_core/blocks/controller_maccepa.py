"""Block ``controller_maccepa``: SEA impedance controller with stiffness adaptation (Sections 2, 3.1, 3.4, 4.3.1)."""
from __future__ import annotations

import math

from ..controller_sea import MaccepaController, SeaControlSettings
from ..errors import ParameterError
from ..maccepa import MaccepaParams
from ..ports import FeedthroughBlock, Port, parameter, real
from .common import (desired_inertia_from, desired_inertia_port, input_friction_ports, load_ports,
                     maccepa_geometry_ports, maccepa_params_from)

_P = MaccepaParams()
_S = SeaControlSettings()
#: Default desired inertia: 5 J_i, the 1 ms-stable configuration chosen in docs/theory/one-ms-configuration.md.
DEFAULT_DESIRED_INERTIA = 5.0 * _P.input_inertia

_REF = ("phi_o_d", "dphi_o_d", "ddphi_o_d", "d3phi_o_d", "d4phi_o_d")
_MEAS = ("phi_o", "phi_i", "dphi_o", "dphi_i")


class MaccepaControllerBlock(FeedthroughBlock):
    """Controller. Its outputs at ``t`` are computed from the inputs at ``t``; ``tau_i`` is held over ``[t, t + h)``.

    The committed state is the Newton-Raphson warm start of Eq. (33) (the last
    sample's ``alpha_d``); an evaluation solves from it, ``do_step`` commits the
    new one.
    """
    ports = (
        real("phi_o_d", "input", 0.0, "rad", "output reference phi_o,d"),
        real("dphi_o_d", "input", 0.0, "rad/s", "first time derivative of the reference"),
        real("ddphi_o_d", "input", 0.0, "rad/s2", "second time derivative of the reference (Eq. 3)"),
        real("d3phi_o_d", "input", 0.0, "rad/s3", "third time derivative of the reference"),
        real("d4phi_o_d", "input", 0.0, "rad/s4", "fourth time derivative of the reference"),
        real("phi_o", "input", 0.0, "rad", "measured output angle"),
        real("phi_i", "input", 0.0, "rad", "measured input angle"),
        real("dphi_o", "input", 0.0, "rad/s", "measured output speed"),
        real("dphi_i", "input", 0.0, "rad/s", "measured input speed"),
        real("P_hat", "input", 3.8e-3, "m", "estimated pretension from the observer, Eq. (43)"),
        real("k_s_hat", "input", 191.0, "N.m/rad", "estimated stiffness from the observer, Eq. (44)"),
        parameter("J_i", _P.input_inertia, "kg.m2", "input-side inertia J_i of the controller's model", min=0.0),
        desired_inertia_port(DEFAULT_DESIRED_INERTIA),
        parameter("d_c", _S.damping, "N.m.s/rad", "virtual damping d_c, Eq. (2)", min=0.0),
        parameter("k_int_d", _S.interaction_stiffness, "N.m/rad", "desired interaction stiffness k_int,d, Eq. (17); Eq. (12) needs 0 < k_int,d < k_s", min=0.0),
        *maccepa_geometry_ports(),
        *input_friction_ports(),
        *load_ports(),
        parameter("P_nominal", _S.nominal_pretension, "m", "pretension used when use_estimates is false", min=0.0),
        parameter("use_estimates", True, "", "feed P-hat and k_s-hat back (fault tolerance on); false uses P_nominal"),
        parameter("k_s_min_ratio", _S.min_stiffness_ratio, "", "Eq. (17) is evaluated with k_s >= k_s_min_ratio * k_int,d (saturation)", min=1.0),
        parameter("P_min", _S.min_pretension, "m", "lower clamp of the pretension used by the controller"),
        parameter("nr_tol", _S.newton_tolerance, "N.m", "Newton-Raphson tolerance on |h(alpha_d)|, Eq. (33)", min=0.0),
        parameter("nr_max_iter", _S.newton_max_iterations, "", "Newton-Raphson iteration cap, Eq. (33)", min=1),
        parameter("alpha_max", _S.max_deflection, "rad", "bound on |alpha_d| for the Newton-Raphson bracket", min=0.0, max=math.pi / 2),
        real("tau_i", "output", 0.0, "N.m", "commanded motor torque at R, Eq. (1)"),
        real("phi_i_d", "output", 0.0, "rad", "desired input angle phi_i,d = phi_o,d + alpha_d"),
        real("alpha_d", "output", 0.0, "rad", "desired deflection alpha_d solving Eq. (3)"),
        real("k_c", "output", 0.0, "N.m/rad", "virtual stiffness k_c from the adaptation law, Eq. (17)"),
        real("k_s_used", "output", 0.0, "N.m/rad", "inherent stiffness Eq. (17) was evaluated with (after saturation)"),
        Port("nr_converged", "output", "Boolean", True, "", "Newton-Raphson of Eq. (33) met its tolerance this sample"),
        Port("nr_iterations", "output", "Integer", 0, "", "Newton-Raphson iterations this sample"),
        Port("adaptation_saturated", "output", "Boolean", False, "", "Eq. (12) bound k_s > k_int,d violated: k_s held at k_s_min_ratio * k_int,d"),
    )

    def initialize(self, start_time: float) -> None:
        params = maccepa_params_from(self)
        if not 0.0 < self.k_int_d:
            raise ParameterError(f"k_int_d = {self.k_int_d!r} N.m/rad must be > 0 (Eq. 12)")
        settings = SeaControlSettings(
            desired_inertia=desired_inertia_from(self), damping=self.d_c, interaction_stiffness=self.k_int_d,
            nominal_pretension=self.P_nominal, use_estimates=bool(self.use_estimates),
            min_stiffness_ratio=self.k_s_min_ratio, min_pretension=self.P_min,
            newton_tolerance=self.nr_tol, newton_max_iterations=self.nr_max_iter, max_deflection=self.alpha_max,
        )
        self.controller = MaccepaController(params, settings)

    def save_state(self):
        return self.controller.save_state()

    def restore_state(self, token) -> None:
        self.controller.restore_state(token)

    def sample(self, t: float) -> None:
        vals = (self.phi_o_d, self.dphi_o_d, self.ddphi_o_d, self.d3phi_o_d, self.d4phi_o_d,
                self.phi_o, self.phi_i, self.dphi_o, self.dphi_i, self.P_hat, self.k_s_hat)
        if not math.isfinite(sum(vals)):
            names = _REF + _MEAS + ("P_hat", "k_s_hat")
            bad = [n for n, v in zip(names, vals) if not math.isfinite(v)]
            raise ParameterError(f"controller_maccepa input {', '.join(bad)} is not finite at t = {t:.6g} s")
        o = self.controller.compute(*vals)
        self.tau_i = o.tau_i
        self.phi_i_d = o.phi_i_d
        self.alpha_d = o.alpha_d
        self.k_c = o.k_c
        self.k_s_used = o.k_s
        self.nr_converged = o.newton_converged
        self.nr_iterations = o.newton_iterations
        self.adaptation_saturated = o.adaptation_saturated
