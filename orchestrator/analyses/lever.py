"""The lever experiments of Section 5.3 (Figs. 11, 12): inertia shaping against unmodelled friction.

``python -m orchestrator lever`` co-simulates, for each figure (k_int,d = 20 and
50 N m/rad), both variants -- inertia shaping off (J_i,d = J_i) and on
(J_i,d = 0.5 J_i), one scenario file each -- with the plant's unmodelled
friction (``plant.unmodelled_friction``) on and off, then writes

* ``DIR/<figure>_shaping_<off|on>_friction_<on|off>/`` the runs (results.csv, summary.json);
* ``DIR/fig11.png``, ``DIR/fig12.png``: the two variants side by side in the style of
  Figs. 11-12, including ``tau_int`` against ``k_int,d phi~_o``;
* ``DIR/metrics.csv`` and ``DIR/metrics.md``: RMS of ``tau_int - k_int,d phi~_o`` per run,
  before and after the fault, and the loop's spectral radius at the run's step.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

from ..errors import ScenarioError
from ..engine.master import Master
from ..engine.results_io import results_in
from ..system.scenario import load_scenario
from .stability_check import check_scenario
from .streaming import Rms, chunks

DEVIATION_COLUMNS = ("scenario.tau_int", "scenario.phi_o_d", "plant.phi_o")

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
#: figure -> desired interaction stiffness k_int,d [N m/rad] (Section 5.3)
FIGURES = {"fig11": 20.0, "fig12": 50.0}
VARIANTS = ("off", "on")  # inertia shaping
FAULT_TIME = 15.0  # s, pretension 3.5 -> 1.8 mm in the scenario files (read from each scenario's P_step_times)
SETTLE = 2.0  # s left out after the start and after the fault


@dataclass
class LeverRun:
    """One co-simulated lever run and its figures of merit (N m, s)."""

    figure: str
    k_int_d: float
    shaping: str
    friction: bool
    out_dir: Path
    step: float
    spectral_radius: float
    rms_before: float | None  # None: not computed (the window is empty)
    rms_after: float | None
    stop_time: float | None = None

    @property
    def name(self) -> str:
        return self.out_dir.name


def scenario_path(figure: str, shaping: str) -> Path:
    """``scenarios/maccepa_<figure>_shaping_<shaping>.toml``."""
    return SCENARIOS / f"maccepa_{figure}_shaping_{shaping}.toml"


def windows(stop_time: float, fault_time: float = FAULT_TIME) -> tuple:
    """``(before, after)`` metric windows [s]: ``[2, t_f)`` and ``[t_f + 2, stop)``; ``after`` is None for short runs."""
    if stop_time <= fault_time:
        return (SETTLE, stop_time), None
    after = (fault_time + SETTLE, stop_time) if stop_time > fault_time + SETTLE else None
    return (SETTLE, fault_time), after


def fault_time_of(master) -> float:
    """The scenario's first pretension fault [s] (``scenario.P_step_times``), or the stop time without one."""
    from sftc_core.stimuli import parse_numbers

    times = parse_numbers("P_step_times", master.parameters.get("scenario", {}).get("P_step_times", ""))
    return float(times[0]) if times else master.scenario.stop_time


def run_one(figure: str, shaping: str, friction: bool, out_dir, stop_time=None, step=None, overrides=(),
            progress: bool = False) -> LeverRun:
    """Co-simulate one variant through the master and compute its metrics."""
    if figure not in FIGURES:
        raise ScenarioError(f"lever: figure {figure!r} unknown; use one of {', '.join(FIGURES)}")
    sc = load_scenario(scenario_path(figure, shaping), (*overrides, f"plant.unmodelled_friction={'true' if friction else 'false'}"),
                       stop_time, step)
    master = Master(sc)
    radius = check_scenario(master).worst.spectral_radius
    k_int_d = float(master.parameters["controller"]["k_int_d"])
    name = f"{figure}_shaping_{shaping}_friction_{'on' if friction else 'off'}"
    run = LeverRun(figure, k_int_d, shaping, friction, Path(out_dir) / name, sc.step, radius, None, None, sc.stop_time)
    master.run(run.out_dir, progress=progress)
    before, after = windows(sc.stop_time, fault_time_of(master))
    sums = [Rms(*before)] + ([Rms(*after)] if after is not None else [])
    for t, cols in chunks(results_in(run.out_dir, purpose="no lever metrics"), DEVIATION_COLUMNS):
        dev = cols["scenario.tau_int"] - k_int_d * (cols["scenario.phi_o_d"] - cols["plant.phi_o"])
        for s in sums:
            s.add(t, dev)
    run.rms_before = sums[0].value
    run.rms_after = sums[1].value if after is not None else None
    return run


def not_computed(stop_time: float) -> str:
    """Why the after-fault RMS of a run that ends at ``stop_time`` [s] is missing."""
    return (f"not computed: the run ends at {stop_time:g} s, before the fault at {FAULT_TIME:g} s and the "
            f"{SETTLE:g} s after it; run for more than {FAULT_TIME + SETTLE:g} s")


def _num(x, digits: int) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def run_lever(out_dir, figures=tuple(FIGURES), stop_time=None, step=None, overrides=(), progress: bool = False,
              log=print) -> list:
    """Run every figure x shaping x friction combination; write metrics and figures into ``out_dir``."""
    from .lever_plot import plot_lever

    out_dir = Path(out_dir)
    runs = []
    stop = load_scenario(scenario_path(figures[0], VARIANTS[0]), (), stop_time, step).stop_time if figures else None
    if stop is not None and stop <= FAULT_TIME + SETTLE:
        log(f"warning: lever: {not_computed(stop)}")
    total = len(figures) * len(VARIANTS) * 2
    for figure in figures:
        for shaping in VARIANTS:
            for friction in (True, False):
                if progress:
                    log(f"[{len(runs) + 1}/{total}] {figure}: inertia shaping {shaping}, unmodelled friction "
                        f"{'on' if friction else 'off'} ...")
                run = run_one(figure, shaping, friction, out_dir, stop_time, step, overrides, progress)
                verdict = "" if run.spectral_radius < 1.0 else " (UNSTABLE: see docs, 'Why not d_c = 0')"
                log(f"{run.name}: step {run.step * 1e3:g} ms, spectral radius {run.spectral_radius:.6f}{verdict}, "
                    f"RMS(tau_int - k_int,d phi~_o) before fault {_num(run.rms_before, 4)} N m, after "
                    + (f"{run.rms_after:.4f} N m" if run.rms_after is not None else "the fault: not computed"))
                runs.append(run)
        log(f"figure: {plot_lever(out_dir, figure, [r for r in runs if r.figure == figure])}")
    write_metrics(out_dir, runs)
    return runs


def write_metrics(out_dir, runs) -> tuple:
    """``metrics.csv`` (one row per run) and ``metrics.md`` (the table for the docs)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fields = ("figure", "k_int_d", "shaping", "friction", "step", "spectral_radius", "rms_before", "rms_after")
    with open(out_dir / "metrics.csv", "w", newline="", encoding="ascii") as f:
        w = csv.writer(f)
        w.writerow(fields)
        for r in runs:
            w.writerow((r.figure, r.k_int_d, r.shaping, "on" if r.friction else "off", r.step,
                        f"{r.spectral_radius:.6f}", _num(r.rms_before, 5), _num(r.rms_after, 5)))
    lines = ["| k_int,d [N m/rad] | unmodelled friction | step [ms] | rho, shaping off / on | RMS before fault, off / on [N m] | RMS after fault, off / on [N m] |",
             "|---|---|---|---|---|---|"]
    for figure in dict.fromkeys(r.figure for r in runs):
        for friction in (True, False):
            pair = {r.shaping: r for r in runs if r.figure == figure and r.friction == friction}
            if set(pair) != set(VARIANTS):
                continue
            off, on = pair["off"], pair["on"]
            lines.append(f"| {off.k_int_d:g} | {'on' if friction else 'off'} | {off.step * 1e3:g} / {on.step * 1e3:g} | "
                         f"{off.spectral_radius:.6f} / {on.spectral_radius:.6f} | {_num(off.rms_before, 3)} / "
                         f"{_num(on.rms_before, 3)} | {_num(off.rms_after, 3)} / {_num(on.rms_after, 3)} |")
    missing = [r for r in runs if r.rms_after is None]
    if missing:
        lines.append(f"\nn/a: {not_computed(missing[0].stop_time)}")
    (out_dir / "metrics.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out_dir / "metrics.csv", out_dir / "metrics.md"
