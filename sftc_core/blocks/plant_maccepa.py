"""Block ``plant_maccepa``: the MACCEPA on its pendulum (or lever) test bench, Eq. (6)."""
from __future__ import annotations

import dataclasses
import math

from ..errors import ParameterError, require_integrated
from ..friction import StribeckFriction
from ..maccepa import MaccepaParams, MaccepaPlant
from ..ports import Block, parameter, real
from .common import input_friction_ports, load_ports, maccepa_geometry_ports, maccepa_params_from

_P = MaccepaParams()
_U = StribeckFriction()
ANGLE_LIMIT = 2.0 * math.pi
SPEED_LIMIT = 200.0


def plant_params_from(block) -> MaccepaParams:
    """The plant's :class:`MaccepaParams` from its parameters, with the unmodelled friction when switched on."""
    params = maccepa_params_from(block)
    if not block.unmodelled_friction:
        return params
    return dataclasses.replace(params, unmodelled_friction=StribeckFriction(
        block.stribeck_pos, block.stribeck_neg, block.stribeck_speed, block.stribeck_shape, block.stribeck_viscous))


class MaccepaPlantBlock(Block):
    """MACCEPA plant. Outputs after ``do_step(t, h)`` are the state at ``t + h`` (no direct feedthrough)."""

    direct_feedthrough = False
    ports = (
        real("tau_i", "input", 0.0, "N.m", "motor torque at the rotation point R, positive along phi_i, Eq. (6b)"),
        real("tau_int", "input", 0.0, "N.m", "interaction torque on the output; positive drives phi_o below the reference, Eq. (6a)"),
        real("P", "input", 3.8e-3, "m", "true spring pretension P (fault port), Eq. (18)", min=0.0, max=0.05),
        parameter("J_i", _P.input_inertia, "kg.m2", "input-side inertia J_i (Table 1)", min=0.0),
        *maccepa_geometry_ports(),
        *input_friction_ports(),
        *load_ports(),
        parameter("unmodelled_friction", False, "", "add the direction-dependent Stribeck friction of sftc_core/friction.py to the plant only (the controller does not compensate it; Section 5.3)"),
        parameter("stribeck_pos", _U.excess_positive, "N.m", "unmodelled Stribeck excess F_+ for dphi_i >= 0", min=0.0),
        parameter("stribeck_neg", _U.excess_negative, "N.m", "unmodelled Stribeck excess F_- for dphi_i < 0", min=0.0),
        parameter("stribeck_speed", _U.stribeck_speed, "rad/s", "Stribeck speed v_s of the unmodelled friction", min=0.0),
        parameter("stribeck_shape", _U.shape, "s/rad", "tanh shape factor S_u of the unmodelled friction", min=0.0),
        parameter("stribeck_viscous", _U.viscous, "N.m.s/rad", "viscous excess sigma_u of the unmodelled friction over Eq. (21)'s mu_v", min=0.0),
        parameter("noise_variance", 0.0, "N2.m2", "variance of the Gaussian noise on tau_i_meas (0.7 matches the UKF's R)", min=0.0),
        parameter("seed", 0, "", "seed of the measurement-noise generator"),
        parameter("substeps", 20, "", "RK4 sub-steps per communication step", min=1),
        parameter("phi_o_0", 0.0, "rad", "initial output angle"),
        parameter("phi_i_0", 0.0, "rad", "initial input angle"),
        parameter("dphi_o_0", 0.0, "rad/s", "initial output speed"),
        parameter("dphi_i_0", 0.0, "rad/s", "initial input speed"),
        real("phi_o", "output", 0.0, "rad", "output (pendulum) angle, 0 hanging down", -ANGLE_LIMIT, ANGLE_LIMIT),
        real("phi_i", "output", 0.0, "rad", "input (lever arm) angle", -ANGLE_LIMIT, ANGLE_LIMIT),
        real("dphi_o", "output", 0.0, "rad/s", "output speed", -SPEED_LIMIT, SPEED_LIMIT),
        real("dphi_i", "output", 0.0, "rad/s", "input speed", -SPEED_LIMIT, SPEED_LIMIT),
        real("alpha", "output", 0.0, "rad", "deflection alpha = phi_i - phi_o, Eq. (4)"),
        real("tau_i_meas", "output", 0.0, "N.m", "strain-gauge measurement of the torque applied over the last step, with bias and noise"),
        # last, so that every other value reference stays as the native plant numbers it
        parameter("tau_meas_bias", 0.0, "N.m", "constant bias of the torque sensor, added to tau_i_meas (a model mismatch the observer does not know)"),
    )

    def initialize(self, start_time: float) -> None:
        self.plant = MaccepaPlant(
            plant_params_from(self),
            (self.phi_o_0, self.phi_i_0, self.dphi_o_0, self.dphi_i_0),
            self.substeps,
            self.noise_variance,
            self.seed,
            self.tau_meas_bias,
        )
        self._publish()

    def _publish(self) -> None:
        pl = self.plant
        self.phi_o, self.phi_i, self.dphi_o, self.dphi_i = pl.state
        self.alpha = self.phi_i - self.phi_o
        self.tau_i_meas = pl.tau_i_meas

    def do_step(self, t: float, h: float) -> None:
        if not math.isfinite(self.tau_i + self.tau_int + self.P):
            bad = [n for n in ("tau_i", "tau_int", "P") if not math.isfinite(getattr(self, n))]
            raise ParameterError(f"plant_maccepa input {', '.join(bad)} is not finite at t = {t:.6g} s")
        if self.P < 0.0:  # P = 0 (a slack spring) is allowed: importers that start connections at 0 send it
            raise ParameterError(f"plant_maccepa input P = {self.P!r} m at t = {t:.6g} s: the spring pretension must "
                                 "be >= 0 (Eq. 18); check what drives the plant's P input")
        try:
            state = self.plant.step(h, self.tau_i, self.tau_int, self.P)
        except (ArithmeticError, ValueError) as exc:  # overflow, or cos/sin of an infinite angle
            state = (exc,)
        require_integrated("plant_maccepa", t, state, self.substeps, "J_i, mu_v, mu_c, S and k")
        self._publish()
