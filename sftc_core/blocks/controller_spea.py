"""Block ``controller_spea``: PEA impedance controller with control allocation (Sections 3.2, 4.3.2)."""
from __future__ import annotations

import math

from ..controller_pea import ALLOCATIONS, PeaControlSettings, SpeaController
from ..spea import unit_count
from ..errors import ParameterError
from ..ports import FeedthroughBlock, Port, parameter, real
from .common import desired_inertia_from, desired_inertia_port
from .plant_spea import nominal_stiffness
from .spea_common import spea_load_ports, spea_motor_ports, spea_params_from

_S = PeaControlSettings()


class SpeaControllerBlock(FeedthroughBlock):
    """Controller. Its outputs at ``t`` are computed from the inputs at ``t`` and held over ``[t, t + h)``.

    The control law has no memory (the power-flow direction of Eq. 28 is
    measured through ``tau_o`` every sample): nothing to save or commit.
    """

    def __init__(self, q: int = 3) -> None:
        self.q = unit_count(q)
        units = range(1, self.q)
        self.ports = (
            real("phi_o_d", "input", 0.0, "rad", "output reference phi_o,d"),
            real("dphi_o_d", "input", 0.0, "rad/s", "first time derivative of the reference"),
            real("ddphi_o_d", "input", 0.0, "rad/s2", "second time derivative of the reference (Eq. 34)"),
            real("phi_o", "input", 0.0, "rad", "measured output angle"),
            real("dphi_o", "input", 0.0, "rad/s", "measured output speed"),
            *(real(f"phi_{j}", "input", 0.0, "rad", f"measured angle of elastic unit {j}") for j in units),
            real("tau_o", "input", 0.0, "N.m", "transducer torque, Eq. (29): sets the power-flow direction of Eq. (28)"),
            *(real(f"k_hat_{j}", "input", nominal_stiffness(j), "N.m/rad", f"estimated stiffness of spring {j}") for j in units),
            *spea_motor_ports(),
            *spea_load_ports(),
            desired_inertia_port(0.0),
            parameter("d_c", _S.damping, "N.m.s/rad", "virtual damping d_c, Eq. (2)", min=0.0),
            parameter("k_int_d", _S.interaction_stiffness, "N.m/rad", "desired interaction stiffness k_int,d; Eq. (12) needs k_int,d > sum k_j", min=0.0),
            parameter("allocation", _S.allocation, "", f"control allocation: {', '.join(repr(a) for a in ALLOCATIONS)} (least-squares: Eq. 34 with the load-carrying sign; printed: Eq. 34's printed sign)"),
            parameter("use_estimates", True, "", "feed k-hat_j back (fault tolerance on); false uses k_nominal_j"),
            *(parameter(f"k_nominal_{j}", nominal_stiffness(j), "N.m/rad", f"stiffness of spring {j} used when use_estimates is false", min=0.0) for j in units),
            parameter("k_c_min", _S.min_virtual_stiffness, "N.m/rad", "floor of k_c = k_int,d - k_s when Eq. (12) is violated", min=0.0),
            real("I_q", "output", 0.0, "A", "current command of the rigid motor M_q, Eq. (27) inverted"),
            *(real(f"phi_d_{j}", "output", 0.0, "rad", f"position reference of elastic unit {j}, Eq. (34)") for j in units),
            real("tau_i", "output", 0.0, "N.m", "torque commanded from the rigid unit, Eq. (1)"),
            real("k_c", "output", 0.0, "N.m/rad", "virtual stiffness k_c = k_int,d - k_s, Eq. (17)"),
            real("k_s", "output", 0.0, "N.m/rad", "combined spring stiffness used, Eq. (23)"),
            Port("adaptation_saturated", "output", "Boolean", False, "", "Eq. (12) bound k_int,d > k_s violated: k_c held at k_c_min"),
        )
        super().__init__()

    def initialize(self, start_time: float) -> None:
        units = range(1, self.q)
        settings = PeaControlSettings(
            desired_inertia=desired_inertia_from(self), damping=self.d_c,
            interaction_stiffness=self.k_int_d, allocation=self.allocation,
            nominal_stiffness=tuple(getattr(self, f"k_nominal_{j}") for j in units),
            use_estimates=bool(self.use_estimates), min_virtual_stiffness=self.k_c_min,
        )
        self.params = spea_params_from(self)
        self.controller = SpeaController(self.params, settings)
        self._phi_names = [f"phi_{j}" for j in units]
        self._k_names = [f"k_hat_{j}" for j in units]
        self._out_names = [f"phi_d_{j}" for j in units]
        for name in self._out_names:
            setattr(self, name, getattr(self, "phi_o"))

    def save_state(self):
        return None

    def restore_state(self, token) -> None:
        pass

    def sample(self, t: float) -> None:
        phi = [getattr(self, n) for n in self._phi_names]
        k_hat = [getattr(self, n) for n in self._k_names]
        vals = (self.phi_o_d, self.dphi_o_d, self.ddphi_o_d, self.phi_o, self.dphi_o, self.tau_o, *phi, *k_hat)
        if not math.isfinite(sum(vals)):
            names = ("phi_o_d", "dphi_o_d", "ddphi_o_d", "phi_o", "dphi_o", "tau_o", *self._phi_names, *self._k_names)
            bad = [n for n, v in zip(names, vals) if not math.isfinite(v)]
            raise ParameterError(f"controller_spea input {', '.join(bad)} is not finite at t = {t:.6g} s")
        tau_int = 0.0
        if self.controller.settings.desired_inertia is not None:
            # inertia shaping needs tau_int: from the transducer, Eq. (29)
            stiffness = k_hat if self.controller.settings.use_estimates else list(self.controller.settings.nominal_stiffness)
            f_s = sum(k * (self.phi_o - p) for k, p in zip(stiffness, phi))
            tau_int = self.tau_o - self.params.load.torque(self.phi_o) - f_s
        o = self.controller.compute(self.phi_o_d, self.dphi_o_d, self.ddphi_o_d, self.phi_o, self.dphi_o, phi,
                                    self.tau_o, k_hat, tau_int)
        self.I_q = o.current_q
        self.tau_i = o.tau_i
        for name, value in zip(self._out_names, o.phi_d):
            setattr(self, name, value)
        self.k_c = o.k_c
        self.k_s = o.k_s
        self.adaptation_saturated = o.adaptation_saturated
