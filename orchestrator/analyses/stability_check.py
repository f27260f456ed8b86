"""Sampled-data stability check of a scenario's loop (``python -m orchestrator stability``).

Linearises plant and controller over the operating points the scenario visits
and reports, per point, the paper's continuous closed loop (Eq. 7 for the
MACCEPA, Eq. 9 for the +SPEA), the model's continuous closed loop, and the
spectral radius of the loop as the co-simulation runs it: zero-order hold at
the scenario's step, controller evaluated once per step, plus one step of
delay under Jacobi.

* MACCEPA (:mod:`sftc_core.stability`): output angles over the reference's
  range, every pretension of the fault schedule, input speeds from rest to the
  reference's peak speed (they set the slope of the tanh friction), both
  directions when the plant has unmodelled friction, and, when the scenario
  pushes continuously (Section 5.3), the steady deviations
  ``phi_o = phi_o,d - tau_int / k_int,d`` with the deflection carrying
  ``tau_g,o + tau_int``.
* +SPEA (:mod:`sftc_core.stability_pea`): output angles over the reference's
  range, every stiffness vector the fault schedules produce (k_s range of
  Eq. 23), both branches of the efficiency switch (Eq. 28) for the rigid and
  the elastic units; drive model and speed filter as in the plant.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from sftc_core.blocks.common import desired_inertia_from
from sftc_core.blocks.controller_maccepa import MaccepaControllerBlock
from sftc_core.blocks.controller_spea import SpeaControllerBlock
from sftc_core.blocks.plant_maccepa import MaccepaPlantBlock, plant_params_from
from sftc_core.blocks.plant_spea import SpeaPlantBlock
from sftc_core.blocks.scenario import ScenarioBlock
from sftc_core.blocks.registry import spea_faults
from sftc_core.blocks.spea_common import spea_params_from
from sftc_core.controller_pea import PeaControlSettings
from sftc_core.controller_sea import SeaControlSettings
from sftc_core.spea import PositionLoop
from sftc_core.stability import sweep, worst
from sftc_core.stability_pea import sweep as sweep_pea
from sftc_core.stimuli import StepSchedule, parse_numbers

from ..system.contract import components_by_contract


def _fmt_eigs(values) -> str:
    vals = sorted(np.asarray(values), key=lambda z: (z.real, abs(z.imag)))
    return ", ".join(f"{z.real:.4g}{'+' if z.imag >= 0 else '-'}{abs(z.imag):.4g}j" if abs(z.imag) > 0 else f"{z.real:.4g}"
                     for z in vals if z.imag >= 0)


@dataclass
class StabilityReport:
    """Result of :func:`check_scenario`; ``spectra`` holds every analysed operating point."""

    scenario: str
    step: float
    delay_steps: int
    spectra: list
    actuator: str = "maccepa"

    @property
    def worst(self):
        return worst(self.spectra)

    @property
    def stable(self) -> bool:
        return self.worst.spectral_radius < 1.0

    @property
    def margin(self) -> float:
        """``1 - rho`` at the worst point: > 0 stable, < 0 unstable."""
        return 1.0 - self.worst.spectral_radius

    def summary_line(self) -> str:
        w = self.worst
        verdict = "stable" if self.stable else "UNSTABLE"
        return (f"{self.scenario}: sampled-data loop {verdict} at {self.step * 1e3:g} ms "
                f"({'Jacobi, 1-step delay' if self.delay_steps else 'Gauss-Seidel'}): spectral radius {w.spectral_radius:.6f} "
                f"(margin {self.margin:+.2e}; slowest decay {math.log(w.spectral_radius) / self.step:+.3f} 1/s) at "
                f"{w.point.describe()}, k_s = {w.k_s:.4g} N m/rad, k_c = {w.k_c:.4g} N m/rad")

    def text(self) -> str:
        w = self.worst
        eq = "Eq. (7)" if self.actuator == "maccepa" else "Eq. (9)"
        lines = [self.summary_line(),
                 f"worst point, continuous eigenvalues [1/s]: {eq}: {_fmt_eigs(w.paper)}; "
                 f"model: {_fmt_eigs(w.continuous)}", ""]
        if self.actuator == "maccepa":
            lines.append(f"{'P [mm]':>7} {'phi_o [deg]':>11} {'tau_int':>7} {'dphi_i':>7} {'k_s':>7} {'k_c':>7} "
                         f"{'Re ' + eq:>13} {'max Re(s)':>10} {'rho(h)':>10}")
            for s in self.spectra:
                lines.append(f"{s.point.pretension * 1e3:7.2f} {math.degrees(s.point.phi_o):11.1f} {s.point.tau_int:7.2f} {s.point.dphi_i:7.2f} "
                             f"{s.k_s:7.1f} {s.k_c:7.1f} {np.max(s.paper.real):13.4f} {s.max_real:10.4f} {s.spectral_radius:10.6f}")
        else:
            lines.append(f"{'k_j [N m/rad]':>16} {'phi_o [deg]':>11} {'c_eta,o':>7} {'c_eta,j':>7} {'k_s':>7} {'k_c':>7} "
                         f"{'Re ' + eq:>13} {'max Re(s)':>10} {'rho(h)':>10}")
            for s in self.spectra:
                ks = ",".join(f"{k:g}" for k in s.point.stiffness)
                lines.append(f"{ks:>16} {math.degrees(s.point.phi_o):11.1f} {s.point.c_o:7.3f} {s.point.c_j:7.3f} "
                             f"{s.k_s:7.2f} {s.k_c:7.2f} {np.max(s.paper.real):13.4f} {s.max_real:10.4f} {s.spectral_radius:10.6f}")
        return "\n".join(lines)


def block_with(block, values: dict):
    """``block`` with the parameter ``values`` (name -> SI value) set on it, as the master sets them."""
    for name, value in values.items():
        setattr(block, name, value)
    return block


def _reference_range(scen, n_angles: int):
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
    return angles, peak_speed


def _stiffness_sets(scen, q: int) -> list:
    """Every stiffness vector the fault schedules produce, in time order (no duplicates)."""
    names = [f"k_{j}" for j in range(1, q)]
    schedules = [StepSchedule(getattr(scen, f"{n}_initial"), parse_numbers(f"{n}_step_times", getattr(scen, f"{n}_step_times")),
                              parse_numbers(f"{n}_step_values", getattr(scen, f"{n}_step_values"))) for n in names]
    times = sorted({0.0, *(t for s in schedules for t in s.times)})
    sets = []
    for t in times:
        k = tuple(s.value(t) for s in schedules)
        if k not in sets:
            sets.append(k)
    return sets


def _unit_count(master, component: str) -> int:
    """q of the +SPEA controller FMU: one rigid unit plus one ``phi_d_j`` output per elastic unit."""
    return 1 + sum(1 for v in master.fmus[component].md.modelVariables if re.fullmatch(r"phi_d_\d+", v.name))


def check_scenario(master, n_angles: int = 9) -> StabilityReport | None:
    """Stability report for a prepared :class:`~orchestrator.engine.master.Master`; None if the loop is neither
    the project's MACCEPA nor its +SPEA controller."""
    by_model = components_by_contract(master)
    params = master.parameters
    delay = 1 if master.scenario.algorithm == "jacobi" else 0
    step = master.scenario.step
    if "controller_maccepa" in by_model:
        plant = block_with(MaccepaPlantBlock(), params.get(by_model.get("plant_maccepa"), {}))
        ctrl = block_with(MaccepaControllerBlock(), params.get(by_model["controller_maccepa"], {}))
        scen = block_with(ScenarioBlock(), params.get(by_model.get("scenario_maccepa"), {}))
        settings = SeaControlSettings(desired_inertia=desired_inertia_from(ctrl), damping=ctrl.d_c, interaction_stiffness=ctrl.k_int_d,
                                      min_stiffness_ratio=ctrl.k_s_min_ratio, max_deflection=ctrl.alpha_max)
        plant_params = plant_params_from(plant)
        angles, peak_speed = _reference_range(scen, n_angles)
        torques = None
        amp = abs(scen.tau_sine_amplitude)
        if amp > 0.0 and scen.tau_sine_stop > scen.tau_sine_start and len(angles) == 1:
            # constant reference under a continuous push (Section 5.3): sweep the deviation it causes
            torques = np.linspace(-amp, amp, n_angles)
            angles = angles[0] - torques / ctrl.k_int_d
            peak_speed = amp / ctrl.k_int_d * 2.0 * math.pi * scen.tau_sine_frequency
        pretensions = sorted({scen.P_initial, *parse_numbers("P_step_values", scen.P_step_values)})
        speeds = (0.0, 0.5 * peak_speed, peak_speed) if peak_speed > 0 else (0.0,)
        if plant_params.unmodelled_friction is not None and peak_speed > 0:
            speeds = (-peak_speed, -0.5 * peak_speed, *speeds)  # the unmodelled friction is direction-dependent
        spectra = sweep(plant_params, settings, angles, pretensions, speeds, step, delay, torques)
        return StabilityReport(master.scenario.path.name, step, delay, spectra, "maccepa")
    if "controller_spea" in by_model:
        c_name = by_model["controller_spea"]
        q = _unit_count(master, c_name)
        plant = block_with(SpeaPlantBlock(q), params.get(by_model.get("plant_spea"), {}))
        ctrl = block_with(SpeaControllerBlock(q), params.get(c_name, {}))
        scen = block_with(ScenarioBlock(spea_faults(q)), params.get(by_model.get("scenario_spea"), {}))
        settings = PeaControlSettings(desired_inertia=desired_inertia_from(ctrl), damping=ctrl.d_c,
                                      interaction_stiffness=ctrl.k_int_d, allocation=ctrl.allocation,
                                      nominal_stiffness=tuple(getattr(ctrl, f"k_nominal_{j}") for j in range(1, q)),
                                      min_virtual_stiffness=ctrl.k_c_min)
        angles, _ = _reference_range(scen, n_angles)
        spectra = sweep_pea(spea_params_from(plant), settings, angles, _stiffness_sets(scen, q), step, delay,
                            PositionLoop(plant.kp, plant.kd, plant.I_max), plant.speed_filter_hz)
        return StabilityReport(master.scenario.path.name, step, delay, spectra, "spea")
    return None
