"""Sampled-data stability check of a MACCEPA scenario (``python -m orchestrator stability``).

Linearises plant and controller (:mod:`sftc_core.stability`) over the operating
points the scenario visits -- output angles over the reference's range, every
pretension of the fault schedule, input speeds from rest to the reference's
peak speed, and, when the scenario applies a sinusoidal interaction torque
(Section 5.3), the steady deviations it causes, ``phi_o = phi_o,d - tau_int / k_int,d``
with the deflection carrying ``tau_g,o + tau_int`` -- and reports the worst spectral radius of the loop as the
co-simulation runs it: zero-order hold at the scenario's step, controller
evaluated once per step, plus one step of delay under Jacobi.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sftc_core.blocks.controller_maccepa import MaccepaControllerBlock
from sftc_core.blocks.plant_maccepa import MaccepaPlantBlock, plant_params_from
from sftc_core.blocks.scenario import ScenarioBlock
from sftc_core.controller_sea import SeaControlSettings
from sftc_core.stability import sweep, worst
from sftc_core.stimuli import parse_numbers


@dataclass
class StabilityReport:
    """Result of :func:`check_scenario`; ``spectra`` holds every analysed operating point."""

    scenario: str
    step: float
    delay_steps: int
    spectra: list

    @property
    def worst(self):
        return worst(self.spectra)

    @property
    def stable(self) -> bool:
        return self.worst.spectral_radius < 1.0

    def summary_line(self) -> str:
        w = self.worst
        verdict = "stable" if self.stable else "UNSTABLE"
        return (f"{self.scenario}: sampled-data loop {verdict} at {self.step * 1e3:g} ms "
                f"({'Jacobi, 1-step delay' if self.delay_steps else 'Gauss-Seidel'}): spectral radius {w.spectral_radius:.6f} "
                f"(margin {1.0 - w.spectral_radius:+.2e}; slowest decay {math.log(w.spectral_radius) / self.step:+.3f} 1/s) at P = {w.point.pretension * 1e3:.2f} mm, "
                f"phi_o = {math.degrees(w.point.phi_o):.1f} deg, dphi_i = {w.point.dphi_i:.2f} rad/s, k_s = {w.k_s:.0f} N m/rad")

    def text(self) -> str:
        lines = [self.summary_line(), "",
                 f"{'P [mm]':>7} {'phi_o [deg]':>11} {'tau_int':>7} {'dphi_i':>7} {'k_s':>7} {'k_c':>7} {'max Re(s)':>10} {'rho(h)':>10}"]
        for s in self.spectra:
            lines.append(f"{s.point.pretension * 1e3:7.2f} {math.degrees(s.point.phi_o):11.1f} {s.point.tau_int:7.2f} "
                         f"{s.point.dphi_i:7.2f} {s.k_s:7.1f} {s.k_c:7.1f} {s.max_real:10.4f} {s.spectral_radius:10.6f}")
        return "\n".join(lines)


def _block_with(block, values: dict):
    for name, value in values.items():
        setattr(block, name, value)
    return block


def check_scenario(master, n_angles: int = 9) -> StabilityReport | None:
    """Stability report for a prepared :class:`~orchestrator.master.Master`; None if it is not a MACCEPA loop."""
    models = {c: master.fmus[c].md.modelName for c in master.components}
    by_model = {m: c for c, m in models.items()}
    if "controller_maccepa" not in by_model:
        return None
    params = master.parameters
    plant = _block_with(MaccepaPlantBlock(), params.get(by_model.get("plant_maccepa"), {}))
    ctrl = _block_with(MaccepaControllerBlock(), params.get(by_model["controller_maccepa"], {}))
    scen = _block_with(ScenarioBlock(), params.get(by_model.get("scenario_maccepa"), {}))
    plant_params = plant_params_from(plant)
    settings = SeaControlSettings(desired_inertia=ctrl.J_i_d, damping=ctrl.d_c, interaction_stiffness=ctrl.k_int_d,
                                  min_stiffness_ratio=ctrl.k_s_min_ratio, max_deflection=ctrl.alpha_max)
    if scen.reference == "sine":
        lo, hi = scen.ref_offset - abs(scen.ref_amplitude), scen.ref_offset + abs(scen.ref_amplitude)
        peak_speed = abs(scen.ref_amplitude) * 2.0 * math.pi * scen.ref_frequency
    elif scen.reference == "sigmoid":
        lo, hi = sorted((scen.ref_start, scen.ref_end))
        peak_speed = abs(scen.ref_end - scen.ref_start) / (4.0 * scen.ref_time_constant)
    else:
        lo = hi = scen.ref_offset
        peak_speed = 0.0
    angles = np.linspace(lo, hi, n_angles) if hi > lo else np.array([lo])
    torques = None
    amp = abs(scen.tau_sine_amplitude)
    if amp > 0.0 and scen.tau_sine_stop > scen.tau_sine_start and hi == lo:
        # constant reference under a continuous push (Section 5.3): sweep the deviation it causes
        torques = np.linspace(-amp, amp, n_angles)
        angles = lo - torques / ctrl.k_int_d
        peak_speed = amp / ctrl.k_int_d * 2.0 * math.pi * scen.tau_sine_frequency
    pretensions = sorted({scen.P_initial, *parse_numbers("P_step_values", scen.P_step_values)})
    speeds = (0.0, 0.5 * peak_speed, peak_speed) if peak_speed > 0 else (0.0,)
    if plant_params.unmodelled_friction is not None and peak_speed > 0:
        speeds = (-peak_speed, -0.5 * peak_speed, *speeds)  # the unmodelled friction is direction-dependent
    delay = 1 if master.scenario.algorithm == "jacobi" else 0
    spectra = sweep(plant_params, settings, angles, pretensions, speeds, master.scenario.step, delay, torques)
    return StabilityReport(master.scenario.path.name, master.scenario.step, delay, spectra)
