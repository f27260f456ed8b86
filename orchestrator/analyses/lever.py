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
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..engine.master import Master
from ..engine.results_io import results_in
from .streaming import Rms, chunks, decimated, strided

DEVIATION_COLUMNS = ("scenario.tau_int", "scenario.phi_o_d", "plant.phi_o")
from ..system.scenario import load_scenario
from .stability_check import check_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
#: figure -> desired interaction stiffness k_int,d [N m/rad] (Section 5.3)
FIGURES = {"fig11": 20.0, "fig12": 50.0}
VARIANTS = ("off", "on")  # inertia shaping
FAULT_TIME = 15.0  # s, pretension 3.5 -> 1.8 mm (the scenario files)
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


def windows(stop_time: float) -> tuple:
    """``(before, after)`` metric windows [s]: ``[2, 15)`` and ``[17, stop)``; ``after`` is None for short runs."""
    if stop_time <= FAULT_TIME:
        return (SETTLE, stop_time), None
    after = (FAULT_TIME + SETTLE, stop_time) if stop_time > FAULT_TIME + SETTLE else None
    return (SETTLE, FAULT_TIME), after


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
    before, after = windows(sc.stop_time)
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


def _scaled(line, f):
    return line[0], f(line[1])


def _num(x, digits: int) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def run_lever(out_dir, figures=tuple(FIGURES), stop_time=None, step=None, overrides=(), progress: bool = False,
              log=print) -> list:
    """Run every figure x shaping x friction combination; write metrics and figures into ``out_dir``."""
    out_dir = Path(out_dir)
    runs = []
    stop = load_scenario(scenario_path(figures[0], VARIANTS[0]), (), stop_time, step).stop_time if figures else None
    if stop is not None and stop <= FAULT_TIME + SETTLE:
        log(f"warning: lever: {not_computed(stop)}")
    for figure in figures:
        for shaping in VARIANTS:
            for friction in (True, False):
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


def plot_lever(out_dir, figure: str, runs) -> Path:
    """``out_dir/<figure>.png``: shaping off (a) and on (b) side by side, friction-on runs, with the friction-off
    runs in grey in the bottom row (``tau_int`` against ``k_int,d phi~_o``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by = {(r.shaping, r.friction): r for r in runs}
    fig, axes = plt.subplots(5, 2, figsize=(11, 12))
    deg = np.degrees
    for col, shaping in enumerate(VARIANTS):
        run = by.get((shaping, True)) or by.get((shaping, False))
        if run is None:
            continue
        k = run.k_int_d
        path = results_in(run.out_dir, purpose="nothing to plot")
        lines = decimated(path, ("scenario.phi_o_d", "plant.phi_o", "controller.alpha_d", "plant.alpha", "scenario.P",
                                 "observer.P_hat", "scenario.tau_int"), 2000,
                          {"expected": (("scenario.phi_o_d", "plant.phi_o"), lambda ref, phi: k * (ref - phi))})
        ax = axes[0, col]
        ax.plot(*_scaled(lines["scenario.phi_o_d"], deg), "k--", lw=1.0, label="reference $\\varphi_{o,d}$")
        ax.plot(*_scaled(lines["plant.phi_o"], deg), "C0-", lw=0.9, label="lever $\\varphi_o$")
        ax.set_ylabel("lever [deg]")
        ax.set_title(f"({'ab'[col]}) inertia shaping {shaping}: $J_{{i,d}}$ = {'$J_i$' if shaping == 'off' else '0.5 $J_i$'}, "
                     f"$k_{{int,d}}$ = {k:g} N m/rad, step {run.step * 1e3:g} ms", fontsize=9)
        ax = axes[1, col]
        ax.plot(*_scaled(lines["controller.alpha_d"], deg), "k--", lw=1.0, label="reference $\\alpha_d$")
        ax.plot(*_scaled(lines["plant.alpha"], deg), "C0-", lw=0.9, label="deflection $\\varphi_i-\\varphi_o$")
        ax.set_ylabel("deflection [deg]")
        ax = axes[2, col]
        ax.plot(*_scaled(lines["scenario.P"], lambda y: y * 1e3), "k--", lw=1.0, label="true $P$")
        ax.plot(*_scaled(lines["observer.P_hat"], lambda y: y * 1e3), "C1-", lw=0.9, label="estimate $\\hat P$")
        ax.set_ylabel("pretension [mm]")
        ax = axes[3, col]
        ax.plot(*lines["expected"], "k--", lw=1.0, label="expected $k_{int,d}\\tilde\\varphi_o$")
        ax.plot(*lines["scenario.tau_int"], "C2-", lw=0.9, label="$\\tau_{int}$")
        ax.set_ylabel("torque [N m]")
        ax.set_xlabel("time [s]")
        for row in range(4):
            a = axes[row, col]
            a.axvline(FAULT_TIME, color="0.5", ls="-.", lw=0.9)
            a.grid(alpha=0.3)
            a.legend(loc="upper right", fontsize=7, ncol=2)
        ax = axes[4, col]
        for friction, style in ((False, dict(color="0.6", lw=0.6)), (True, dict(color="C3", lw=0.6))):
            r = by.get((shaping, friction))
            if r is None:
                continue
            t2, cols = strided(results_in(r.out_dir, purpose="nothing to plot"), DEVIATION_COLUMNS, 20000)
            m = t2 >= SETTLE
            x = k * (cols["scenario.phi_o_d"] - cols["plant.phi_o"])[m]
            y = cols["scenario.tau_int"][m]
            ax.plot(x, y, **style, label=f"friction {'on' if friction else 'off'}: RMS dev. "
                    f"{_num(r.rms_before, 3)} / {_num(r.rms_after, 3)} N m (before / after fault)")
        lim = 1.1 * max(abs(v) for v in ax.get_xlim() + ax.get_ylim())
        ax.plot([-lim, lim], [-lim, lim], "k--", lw=1.0, label="$\\tau_{int} = k_{int,d}\\tilde\\varphi_o$")
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_xlabel("$k_{int,d}\\tilde\\varphi_o$ [N m]")
        ax.set_ylabel("$\\tau_{int}$ [N m]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    path = Path(out_dir) / f"{figure}.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path

