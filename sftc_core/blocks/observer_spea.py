"""Block ``observer_spea_unit``: EKF for the stiffness of one +SPEA elastic unit (Section 4.4.2).

One FMU per elastic unit, instantiated q-1 times in the system: each of the
paper's observers uses only its own unit's current and angle and the output
angle, so the system structure shows that independence, one unit's observer
can be swapped or retuned alone, and the FMU does not depend on q.
"""
from __future__ import annotations

import math

from ..detection import STIFFNESS_TUNING
from ..ekf_stiffness import PAPER_Q, PAPER_R, StiffnessEKF
from ..errors import ParameterError
from ..ports import FeedthroughBlock, parameter, real
from .fault_ports import detector_from, fault_detector_ports, publish_detector
from .spea_common import spea_motor_ports, spea_params_from


class StiffnessObserverBlock(FeedthroughBlock):
    """EKF of one unit. Its outputs at ``t`` are the estimate after the measurement at ``t``.

    An evaluation is the EKF's update (Eq. 49) of the committed prediction and
    the detector's update; ``do_step(t, h)`` commits them and predicts over the
    step, Eq. (48) with ``dt = h`` and the current ``I_j`` of the evaluation.
    """
    ports = (
        real("phi_o", "input", 0.0, "rad", "measured output angle, Eq. (47)"),
        real("phi_j", "input", 0.0, "rad", "measured angle of this elastic unit, Eq. (47)"),
        real("I_j", "input", 0.0, "A", "measured current of this unit's motor, Eq. (45)"),
        *spea_motor_ports(),
        parameter("k_hat_0", 7.4, "N.m/rad", "initial stiffness estimate", min=0.0),
        parameter("phi_o_0", 0.0, "rad", "initial output angle estimate"),
        parameter("phi_j_0", 0.0, "rad", "initial unit angle estimate"),
        parameter("P0_angle", 1e-6, "rad2", "initial variance of the angle estimates", min=0.0),
        parameter("P0_speed", 1e-4, "rad2/s2", "initial variance of the unit speed estimate", min=0.0),
        parameter("P0_k", 1e-4, "N2.m2/rad2", "initial variance of the stiffness estimate", min=0.0),
        parameter("Q_phi_o", PAPER_Q[0], "rad2", "process noise of phi_o (paper: 1e-9)", min=0.0),
        parameter("Q_phi_j", PAPER_Q[1], "rad2", "process noise of phi_j (paper: 1e-9)", min=0.0),
        parameter("Q_dphi_j", PAPER_Q[2], "rad2/s2", "process noise of dphi_j (paper: 1e-9)", min=0.0),
        parameter("Q_k", PAPER_Q[3], "N2.m2/rad2", "process noise of k_j, its random-walk variance per step (paper: 5e-11)", min=0.0),
        parameter("R_phi_o", PAPER_R[0], "rad2", "measurement noise of phi_o (paper: 1e-6)", min=0.0),
        parameter("R_phi_j", PAPER_R[1], "rad2", "measurement noise of phi_j (paper: 1e-6)", min=0.0),
        real("k_hat", "output", 7.4, "N.m/rad", "estimated spring stiffness k-hat_j"),
        real("k_hat_std", "output", 0.0, "N.m/rad", "standard deviation of k-hat_j"),
        *fault_detector_ports("k", "N.m/rad", STIFFNESS_TUNING),
    )

    def initialize(self, start_time: float) -> None:
        self.ekf = StiffnessEKF(
            spea_params_from(self, with_load=False), self.k_hat_0, self.phi_o_0, self.phi_j_0,
            (self.P0_angle, self.P0_angle, self.P0_speed, self.P0_k),
            (self.Q_phi_o, self.Q_phi_j, self.Q_dphi_j, self.Q_k), (self.R_phi_o, self.R_phi_j),
        )
        self.k_hat = self.ekf.k_hat
        self.k_hat_std = self.ekf.k_std
        self.detector = detector_from(self, "k", start_time)
        publish_detector(self, self.detector)

    def save_state(self):
        return self.ekf.save_state(), self.detector.save_state()

    def restore_state(self, token) -> None:
        self.ekf.restore_state(token[0])
        self.detector.restore_state(token[1])

    def sample(self, t: float) -> None:
        if not math.isfinite(self.phi_o + self.phi_j + self.I_j):
            bad = [n for n in ("phi_o", "phi_j", "I_j") if not math.isfinite(getattr(self, n))]
            raise ParameterError(f"observer_spea_unit input {', '.join(bad)} is not finite at t = {t:.6g} s")
        e = self.ekf
        self.k_hat = e.update(self.I_j, self.phi_o, self.phi_j)
        self.k_hat_std = e.k_std
        self.detector.update(t, e.k_hat, e.k_std, e.z_update)
        publish_detector(self, self.detector)

    def advance(self, t: float, h: float) -> None:
        self.ekf.dt = h
        self.ekf.predict()  # Eq. (48) over [t, t + h) with the evaluation's I_j
