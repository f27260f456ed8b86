"""Block ``plant_spea``: the +SPEA with q units on its pendulum (Eqs. 8, 22-32)."""
from __future__ import annotations

import math

from ..errors import ParameterError, require_integrated
from ..ports import Block, parameter, real
from ..spea import PositionLoop, SpeaPlant, unit_count
from .spea_common import spea_load_ports, spea_motor_ports, spea_params_from

_L = PositionLoop()
NOMINAL_STIFFNESS = (7.4, 7.8)


def nominal_stiffness(j: int) -> float:
    """The paper's converged estimates 7.4, 7.8 N m/rad for units 1, 2; 7.6 for further units."""
    return NOMINAL_STIFFNESS[j - 1] if j <= len(NOMINAL_STIFFNESS) else 7.6


class SpeaPlantBlock(Block):
    """+SPEA plant. Outputs after ``do_step(t, h)`` are the measurements at ``t + h`` (no direct feedthrough)."""

    direct_feedthrough = False

    def __init__(self, q: int = 3) -> None:
        self.q = unit_count(q)
        units = range(1, self.q)
        self.ports = (
            real("I_q", "input", 0.0, "A", "current of the rigidly coupled motor M_q, Eq. (27)", -50.0, 50.0),
            *(real(f"phi_d_{j}", "input", 0.0, "rad", f"position reference of elastic unit {j} (its drive's setpoint)") for j in units),
            real("tau_int", "input", 0.0, "N.m", "interaction torque on the output; positive drives phi_o below the reference, Eq. (8)"),
            *(real(f"k_{j}", "input", nominal_stiffness(j), "N.m/rad", f"true stiffness of spring {j} (fault port), Eq. (22)", 0.0, 1000.0) for j in units),
            *spea_motor_ports(),
            *spea_load_ports(),
            parameter("kp", _L.kp, "A/rad", "elastic units' position-loop proportional gain (drive model)", min=0.0),
            parameter("kd", _L.kd, "A.s/rad", "elastic units' position-loop velocity gain (drive model)", min=0.0),
            parameter("I_max", _L.current_limit, "A", "elastic units' current limit (EPOS 4 50/5 peak: 15 A)", min=0.0),
            parameter("encoder_noise_variance", 0.0, "rad2", "variance of the Gaussian noise on every encoder angle", min=0.0),
            parameter("speed_filter_hz", 50.0, "Hz", "cut-off of the first-order filter on the differentiated encoder angles", min=0.0),
            parameter("seed", 0, "", "seed of the encoder-noise generator"),
            parameter("substeps", 10, "", "RK4 sub-steps per communication step", min=1),
            parameter("phi_o_0", 0.0, "rad", "initial output angle"),
            *(parameter(f"phi_{j}_0", 0.0, "rad", f"initial angle of elastic unit {j}") for j in units),
            real("phi_o", "output", 0.0, "rad", "encoder: output angle (pendulum hangs at 0)", -2 * math.pi, 2 * math.pi),
            *(real(f"phi_{j}", "output", 0.0, "rad", f"encoder: angle of elastic unit {j} (output side)", -2 * math.pi, 2 * math.pi) for j in units),
            real("dphi_o", "output", 0.0, "rad/s", "output speed by low-pass filtered differentiation", -100.0, 100.0),
            *(real(f"dphi_{j}", "output", 0.0, "rad/s", f"speed of elastic unit {j} by low-pass filtered differentiation", -100.0, 100.0) for j in units),
            *(real(f"I_{j}", "output", 0.0, "A", f"current of elastic motor {j}, averaged over the last step") for j in units),
            real("tau_o", "output", 0.0, "N.m", "torque transducer at the output shaft, Eq. (29)"),
            real("phi_o_true", "output", 0.0, "rad", "true output angle (not a sensor: for evaluation)"),
        )
        super().__init__()

    def _inputs(self):
        return [getattr(self, n) for n in self._phi_d_names], [getattr(self, n) for n in self._k_names]

    def initialize(self, start_time: float) -> None:
        units = range(1, self.q)
        # attribute names resolved once (do_step runs every 1 ms)
        self._phi_d_names = [f"phi_d_{j}" for j in units]
        self._k_names = [f"k_{j}" for j in units]
        self._unit_outputs = [(f"phi_{j}", f"dphi_{j}", f"I_{j}") for j in units]
        self.plant = SpeaPlant(
            spea_params_from(self), self.q, PositionLoop(self.kp, self.kd, self.I_max), self.phi_o_0,
            [getattr(self, f"phi_{j}_0") for j in units], self.substeps, self.encoder_noise_variance,
            self.speed_filter_hz, self.seed,
        )
        self._publish()

    def _publish(self) -> None:
        pl = self.plant
        self.phi_o = pl.meas_phi_o
        self.dphi_o = pl.meas_dphi_o
        self.tau_o = pl.tau_o
        self.phi_o_true = pl.phi_o
        for (phi, dphi, current), a, b, c in zip(self._unit_outputs, pl.meas_phi, pl.meas_dphi, pl.currents):
            setattr(self, phi, a)
            setattr(self, dphi, b)
            setattr(self, current, c)

    def do_step(self, t: float, h: float) -> None:
        phi_d, k = self._inputs()
        if not math.isfinite(self.I_q + self.tau_int + sum(phi_d) + sum(k)):
            names = ["I_q", "tau_int"] + [f"phi_d_{j}" for j in range(1, self.q)] + [f"k_{j}" for j in range(1, self.q)]
            bad = [n for n in names if not math.isfinite(getattr(self, n))]
            raise ParameterError(f"plant_spea input {', '.join(bad)} is not finite at t = {t:.6g} s")
        pl = self.plant
        try:
            pl.step(h, self.I_q, phi_d, self.tau_int, k)
            state = (pl.phi_o, pl.dphi_o, *pl.phi, *pl.dphi, pl.tau_o, pl.meas_dphi_o)
        except (ArithmeticError, ValueError) as exc:  # overflow, or sin of an infinite angle
            state = (exc,)
        require_integrated("plant_spea", t, state, self.substeps, "kp, kd, J_m, B_m, r and the stiffnesses")
        self._publish()
