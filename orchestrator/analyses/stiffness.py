"""Static interaction stiffness as a measured property (``python -m orchestrator stiffness``).

Section 3.4 defines the interaction stiffness as the static relation
``tau_int = k_int phi~_o`` (``phi~_o = phi_o,d - phi_o``; a positive ``tau_int`` pushes
``phi_o`` below the reference, see :mod:`sftc_core.maccepa`), and Eq. (17) adapts
``k_c`` so that ``k_int = k_int,d`` whatever ``k_s`` (fault or nonlinearity). This
module measures it: the loop holds a fixed reference, the scenario block applies
constant interaction torques (smoothly blended levels), and at the end of each
level the ratio ``tau_int / phi~_o`` is taken as the mean over two periods of the
loop's slowest oscillatory mode (from the linearisation at that point, so a
residual ringing averages out). The sequence runs once with the nominal
actuator and again after a fault (MACCEPA pretension, +SPEA spring 1), with the
observer in the loop.

What is measured, and gravity. The +SPEA compensates gravity at the measured
angle (``tau_comp,i = tau_g,o(phi_o)``, Section 3.2), so ``tau_int / phi~_o`` is the
interaction stiffness itself. The MACCEPA's trajectory generation, Eq. (3),
compensates ``tau_g,o`` at the *reference* only, so the pendulum's own gravity
stiffness acts in parallel with the actuator (Eq. (7) leaves it out): the user
feels ``k_int,d + [tau_g,o(phi_o,d) - tau_g,o(phi_o)] / phi~_o`` (about
``k_int,d + m g l cos phi_o,d``). The table gives both; the actuator's part,
``(tau_int - [tau_g,o(phi_o,d) - tau_g,o(phi_o)]) / phi~_o``, is compared with k_int,d.

Eq. (12) bounds are checked before anything runs (:func:`.stiffness_model.check_bounds`); what the
models predict is in :mod:`.stiffness_model`.
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sftc_core.blocks.common import maccepa_params_from
from sftc_core.errors import ParameterError

from ..engine.inprocess import run_in_process
from ..engine.master import Master
from ..system.contract import components_by_contract
from ..system.scenario import load_scenario
from .metrics import column
from .stability_check import block_with, check_scenario
from .stiffness_model import check_bounds, expected_and_period, initial_state

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = {"maccepa": ROOT / "scenarios" / "maccepa_stiffness.toml", "spea": ROOT / "scenarios" / "spea_stiffness.toml"}
SPEA_TIMELINE_ARGS = dict(hold=5.0, ramp=2.0, settle=8.0)  # the EKF (fast tuning) needs ~8 s to re-converge
FAULTS = {"maccepa": ("P", 1.7e-3), "spea": ("k_1", 5.55)}  # 3.8 -> 1.7 mm (Fig. 5's second fault); 7.4 -> 5.55 N m/rad (Fig. 8)


@dataclass(frozen=True)
class Timeline:
    """Torque levels [N m], each held ``hold`` s (blend of ``ramp`` s included); a level of 0 is inserted
    (not measured) where the sign changes, so no blend spans more than the largest torque. The
    sequence runs before the fault and again after it; the fault strikes at zero torque, ``settle`` s
    before the second sequence."""

    torques: tuple = (2.0, 4.0, -2.0, -4.0)
    hold: float = 5.0
    ramp: float = 1.5
    settle: float = 3.0
    start: float = 0.5

    def sequence(self) -> tuple:
        """Levels of one sequence [N m], zeros inserted at sign changes."""
        out = []
        for tau in self.torques:
            if out and out[-1] * tau < 0.0:
                out.append(0.0)
            out.append(float(tau))
        return tuple(out)

    def level_times(self) -> tuple:
        seq = self.sequence()
        n = len(seq)
        first = [self.start + i * self.hold for i in range(n + 1)]
        second0 = first[-1] + self.ramp + self.settle
        second = [second0 + i * self.hold for i in range(n)]
        return tuple(first + second), tuple(list(seq) + [0.0] + list(seq))

    @property
    def fault_time(self) -> float:
        return self.start + len(self.sequence()) * self.hold + self.ramp

    @property
    def stop_time(self) -> float:
        times, _ = self.level_times()
        return round((times[-1] + self.hold) / 1e-3) * 1e-3

    def plateaus(self):
        """``(phase, tau, end time)`` of every measured level, phase 'before' or 'after' the fault."""
        times, values = self.level_times()
        n = len(self.sequence())
        return [("before" if i < n else "after", tau, t0 + self.hold)
                for i, (t0, tau) in enumerate(zip(times, values)) if i != n and tau != 0.0]


SPEA_TIMELINE = Timeline(**SPEA_TIMELINE_ARGS)


@dataclass
class StiffnessRow:
    """One static point: k_int,d and expected k_int [N m/rad], phase, fault value, tau_int [N m],
    phi~_o [rad], ratio tau_int/phi~_o, gravity part and actuator part [N m/rad], saturated flag."""

    k_int_d: float
    phase: str
    fault_value: float
    tau_int: float
    phi_err: float
    ratio: float
    gravity: float
    actuator: float
    expected: float
    saturated: bool

    @property
    def error(self) -> float:
        """Relative error of the actuator's stiffness against the expected one."""
        return self.actuator / self.expected - 1.0


@dataclass
class StiffnessTable:
    """The measured rows; ``unstable`` holds the stability check's summary of every k_int,d whose loop it
    finds unstable (the run then diverges, see :mod:`orchestrator.analyses.stability_check`)."""

    actuator: str
    rows: list = field(default_factory=list)
    unstable: list = field(default_factory=list)

    def text(self) -> str:
        fault = "P [mm]" if self.actuator == "maccepa" else "k_1"
        scale = 1e3 if self.actuator == "maccepa" else 1.0
        head = (f"{'k_int,d':>7} {'fault':>6} {fault:>7} {'tau_int':>7} {'phi~_o[deg]':>11} {'tau/phi~':>9} "
                f"{'gravity':>8} {'actuator':>9} {'expected':>9} {'error':>7}")
        lines = [head]
        for r in self.rows:
            lines.append(f"{r.k_int_d:7g} {r.phase:>6} {r.fault_value * scale:7.3g} {r.tau_int:+7.2f} "
                         f"{math.degrees(r.phi_err):+11.4f} {r.ratio:9.3f} {r.gravity:8.3f} {r.actuator:9.3f} "
                         f"{r.expected:9.3f} {100 * r.error:+6.2f}%{'  saturated' if r.saturated else ''}")
        worst = max(self.rows, key=lambda r: abs(r.error))
        lines.append(f"largest error {100 * abs(worst.error):.2f} % (k_int,d = {worst.k_int_d:g}, {worst.phase} the fault, "
                     f"tau_int = {worst.tau_int:+g} N m)")
        pairs = self.central()
        if pairs:
            lines += ["", "symmetric stiffness between +tau and -tau (cancels the spring's curvature):",
                      f"{'k_int,d':>7} {'fault':>6} {'|tau|':>6} {'actuator':>9} {'error':>7}"]
            for k_int_d, phase, tau, k in pairs:
                lines.append(f"{k_int_d:7g} {phase:>6} {tau:6.2f} {k:9.3f} {100 * (k / k_int_d - 1):+6.2f}%")
        return "\n".join(lines)

    def central(self) -> list:
        """``(k_int_d, phase, |tau|, k)`` for every level measured with both signs:
        ``k = (A(+tau) - A(-tau)) / (phi~(+tau) - phi~(-tau))`` with ``A = actuator * phi~`` the actuator's torque."""
        out = []
        for r in self.rows:
            if r.tau_int <= 0.0 or r.saturated:
                continue
            neg = [m for m in self.rows if m.k_int_d == r.k_int_d and m.phase == r.phase
                   and abs(m.tau_int + r.tau_int) < 1e-9 * max(1.0, abs(r.tau_int))]
            if neg:
                m = neg[0]
                k = (r.actuator * r.phi_err - m.actuator * m.phi_err) / (r.phi_err - m.phi_err)
                out.append((r.k_int_d, r.phase, r.tau_int, k))
        return out


def _overrides(actuator: str, timeline: Timeline, k_int_d: float, fault_value: float) -> list:
    times, values = timeline.level_times()
    name = FAULTS[actuator][0]
    out = [f"controller.k_int_d={k_int_d}", f"scenario.tau_level_times={list(times)}",
           f"scenario.tau_level_values={list(values)}", f"scenario.tau_level_ramp={timeline.ramp}",
           f"scenario.{name}_step_times=[{timeline.fault_time}]", f"scenario.{name}_step_values=[{fault_value}]"]
    return out


def _eta_overrides(master, eta) -> list:
    """``eta`` for the +SPEA's plant, controller and every observer (their models all carry the gear)."""
    if eta is None:
        return []
    models = ("plant_spea", "controller_spea", "observer_spea_unit")
    return [f"{c}.eta={eta}" for c in master.components if master.fmus[c].md.modelName in models]


LOOPS = ("master", "inprocess")


def measure(actuator: str, k_int_values=(20.0, 50.0, 100.0), timeline: Timeline | None = None, overrides=(),
            allow_saturation: bool = False, eta=None, fault_value=None, loop: str = "master", out_dir=None,
            on_unstable=None, log=None) -> StiffnessTable:
    """Run the static experiment for every k_int,d and return the table.

    ``loop``: 'master' (the built FMUs co-simulated through the master; each run's results in
    ``out_dir/<actuator>_k<k_int_d>/``, a temporary folder if ``out_dir`` is None) or 'inprocess'
    (the same blocks without FMI, bit-identical to the co-simulation, faster).
    ``on_unstable(message)`` is called before a run the stability check finds unstable;
    ``log(line)`` receives a line as each run starts and ends.
    """
    if actuator not in SCENARIOS:
        raise ParameterError(f"actuator {actuator!r} is unknown; use 'maccepa' or 'spea'")
    if loop not in LOOPS:
        raise ParameterError(f"loop {loop!r} is unknown; use 'master' (the FMUs) or 'inprocess' (the blocks)")
    if loop == "master" and out_dir is None:
        import tempfile

        with tempfile.TemporaryDirectory(prefix="sftc_stiffness_") as tmp:
            return measure(actuator, k_int_values, timeline, overrides, allow_saturation, eta, fault_value, loop,
                           tmp, on_unstable, log)
    log = log or (lambda line: None)
    if timeline is None:
        timeline = Timeline() if actuator == "maccepa" else SPEA_TIMELINE
    fault_value = FAULTS[actuator][1] if fault_value is None else fault_value
    table = StiffnessTable(actuator)
    for k_int_d in k_int_values:
        base = _overrides(actuator, timeline, k_int_d, fault_value) + list(overrides)
        probe = Master(load_scenario(SCENARIOS[actuator], base, stop_time=timeline.stop_time))
        saturated = check_bounds(actuator, probe, k_int_d, timeline.torques, fault_value, allow_saturation)
        master = Master(load_scenario(SCENARIOS[actuator], initial_state(actuator, probe) + _eta_overrides(probe, eta) + base,
                                      stop_time=timeline.stop_time))
        report = check_scenario(master)
        if report is not None and not report.stable:
            table.unstable.append(report.summary_line())
            if on_unstable is not None:
                on_unstable(report.summary_line())
        i = list(k_int_values).index(k_int_d) + 1
        log(f"[{i}/{len(k_int_values)}] k_int,d = {k_int_d:g} N m/rad: {timeline.stop_time:g} s "
            + ("through the FMUs" if loop == "master" else "in-process") + " ...")
        wall0 = _time.perf_counter()
        if loop == "master":
            from ..engine.results_io import read_results, results_in

            run_dir = Path(out_dir) / f"{actuator}_k{k_int_d:g}"
            master.run(run_dir, progress=False)
            c, d = read_results(results_in(run_dir))
        else:
            c, d = run_in_process(master)
        rows = _rows(actuator, master, c, d, k_int_d, timeline, fault_value, saturated)
        table.rows += rows
        log(f"[{i}/{len(k_int_values)}] k_int,d = {k_int_d:g} N m/rad: done in {_time.perf_counter() - wall0:.0f} s, "
            f"largest error {100 * max(abs(r.error) for r in rows):.2f} %"
            + (f"; results in {run_dir}" if loop == "master" else ""))
    return table


def _rows(actuator, master, c, d, k_int_d, timeline, fault_value, saturated):
    t = d[:, 0]
    out_name = "plant.phi_o" if actuator == "maccepa" else "plant.phi_o_true"
    err = column(c, d, "scenario.phi_o_d") - column(c, d, out_name)
    tau = column(c, d, "scenario.tau_int")
    phi_o = column(c, d, out_name)
    ref = column(c, d, "scenario.phi_o_d")
    flag = column(c, d, "controller.adaptation_saturated")
    by = components_by_contract(master)
    if actuator == "maccepa":
        from sftc_core.blocks.plant_maccepa import MaccepaPlantBlock

        load = maccepa_params_from(block_with(MaccepaPlantBlock(), master.parameters.get(by["plant_maccepa"], {}))).load
    rows = []
    nominal = {}
    for phase in ("before", "after"):
        nominal[phase] = expected_and_period(actuator, master, k_int_d, fault_value, phase)
    fault_col = column(c, d, f"scenario.{FAULTS[actuator][0]}")
    for phase, level, end in timeline.plateaus():
        expected, period = nominal[phase]
        m = (t >= end - 2.0 * period) & (t < end)
        e = float(np.mean(err[m]))
        tau_mean = float(np.mean(tau[m]))
        if actuator == "maccepa":
            grav = float(np.mean([load.torque(r) - load.torque(x) for r, x in zip(ref[m], phi_o[m])])) / e
        else:
            grav = 0.0  # compensated at the measured angle, tau_comp,i = tau_g,o(phi_o)
        ratio = tau_mean / e
        rows.append(StiffnessRow(k_int_d, phase, float(np.mean(fault_col[m])), tau_mean, e, ratio, grav, ratio - grav,
                                 expected, bool(np.any(flag[m] > 0.5)) or saturated))
    return rows
