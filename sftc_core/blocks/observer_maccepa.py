"""Block ``observer_maccepa``: UKF pretension observer, Section 4.4.1."""
from __future__ import annotations

import math

from ..errors import ParameterError
from ..ports import FeedthroughBlock, parameter, real
from ..ukf_pretension import PretensionUKF
from .fault_ports import detector_from, fault_detector_ports, publish_detector
from .common import friction_from, geometry_from, input_friction_ports, maccepa_geometry_ports


class PretensionObserverBlock(FeedthroughBlock):
    """UKF observer. Its outputs at ``t`` are the estimate after the measurement at ``t``.

    An evaluation is the filter's predict and update (Eq. 41, Eq. 42) from the
    committed posterior and the detector's update; ``do_step(t, h)`` commits
    them (the random walk of Eq. 41 has nothing to integrate over the step).
    """
    ports = (
        real("phi_o", "input", 0.0, "rad", "measured output angle"),
        real("phi_i", "input", 0.0, "rad", "measured input angle"),
        real("dphi_i", "input", 0.0, "rad/s", "measured input speed (for the friction term of Eq. 40)"),
        real("tau_i_meas", "input", 0.0, "N.m", "strain-gauge torque tau_i, Eq. (40)"),
        *maccepa_geometry_ports(),
        *input_friction_ports(),
        parameter("P_hat_0", 0.0, "m", "initial pretension estimate P-hat(0)"),
        parameter("P_var_0", 1e-6, "m2", "variance of the initial estimate", min=0.0),
        parameter("Q", 1e-10, "m2", "process noise covariance Q of the pretension random walk, Eq. (41)", min=0.0),
        parameter("R", 0.7, "N2.m2", "measurement noise covariance R of the elastic torque", min=0.0),
        parameter("ukf_alpha", 1e-3, "", "sigma-point spread alpha (Merwe scaled)", min=0.0),
        parameter("ukf_beta", 2.0, "", "sigma-point prior parameter beta (Merwe scaled)"),
        parameter("ukf_kappa", 0.0, "", "sigma-point secondary scaling kappa (Merwe scaled)"),
        real("P_hat", "output", 0.0, "m", "estimated pretension P-hat, Eq. (43)"),
        real("P_hat_std", "output", 0.0, "m", "standard deviation of P-hat (square root of the filter covariance)"),
        real("k_s_hat", "output", 0.0, "N.m/rad", "estimated instantaneous stiffness k_s-hat at the measured deflection, Eq. (44)"),
        *fault_detector_ports("P", "m"),
    )

    def initialize(self, start_time: float) -> None:
        self.ukf = PretensionUKF(
            geometry_from(self), friction_from(self), self.P_hat_0, self.P_var_0, self.Q, self.R,
            self.ukf_alpha, self.ukf_beta, self.ukf_kappa,
        )
        self.detector = detector_from(self, "P", start_time)
        self._publish(self.phi_i - self.phi_o)
        publish_detector(self, self.detector)

    def _publish(self, deflection: float) -> None:
        u = self.ukf
        self.P_hat = u.p_hat
        self.P_hat_std = u.p_std
        self.k_s_hat = u.geometry.stiffness(deflection, u.p_hat)  # Eq. (44)

    def save_state(self):
        return self.ukf.save_state(), self.detector.save_state()

    def restore_state(self, token) -> None:
        self.ukf.restore_state(token[0])
        self.detector.restore_state(token[1])

    def sample(self, t: float) -> None:
        if not math.isfinite(self.phi_o + self.phi_i + self.dphi_i + self.tau_i_meas):
            bad = [n for n in ("phi_o", "phi_i", "dphi_i", "tau_i_meas") if not math.isfinite(getattr(self, n))]
            raise ParameterError(f"observer_maccepa input {', '.join(bad)} is not finite at t = {t:.6g} s")
        u = self.ukf
        u.step(self.phi_i - self.phi_o, self.dphi_i, self.tau_i_meas)
        self.P_hat = u.p_hat
        self.P_hat_std = u.p_std
        self.k_s_hat = u.k_s_hat  # Eq. (44) at the measured deflection, computed by the filter step
        self.detector.update(t, u.p_hat, u.p_std, u.z_update)
        publish_detector(self, self.detector)
