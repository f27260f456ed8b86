"""Figures in the style of the paper's Figs. 5-9 from a run's ``results.csv`` or ``results.arrows``.

Panels, MACCEPA (Figs. 5-7): output reference and output angle [deg];
deflection ``phi_i - phi_o`` and its reference ``alpha_d`` [deg]; true and
estimated pretension [mm]; interaction torque [N m]. +SPEA (Figs. 8-9): output
reference and output [deg]; elastic-unit positions and their references [deg];
true and estimated spring stiffnesses [N m/rad]; interaction torque [N m].
Fault steps are marked with grey dash-dotted lines, interaction onsets with
grey dotted lines, as in the paper. The results are read in chunks: each
line keeps every row up to ``2 PLOT_POINTS`` rows, else the minimum and the
maximum of each of ``PLOT_POINTS`` buckets (peaks stay visible), and the
event times come from every row, so a figure of a 10-hour run needs the
memory of a short one.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import OutputError
from ..engine.results_io import columns_of, read_results as _read, results_in
from .streaming import Edges, Steps, chunks, decimated

#: points per line in a figure: every row up to twice this, else a min/max envelope of this many buckets
PLOT_POINTS = 2000


def read_results(path) -> tuple:
    """``(columns, array)`` of a whole ``results.csv`` or ``results.arrows``."""
    return _read(path)


def event_times(time, signal, threshold: float = 0.0) -> list:
    """Times at which a piecewise-constant signal steps (or a pulse signal rises above ``threshold``)."""
    if signal is None or len(signal) < 2:
        return []
    if threshold > 0.0:
        on = np.abs(signal) > threshold
        idx = np.nonzero(on[1:] & ~on[:-1])[0] + 1
    else:
        idx = np.nonzero(np.diff(signal) != 0.0)[0] + 1
    return [float(time[i]) for i in idx]


def _events(path, columns) -> tuple:
    """Fault steps (the scenario's true parameters) and push onsets (``tau_int`` rising), from every row."""
    faults = [c for c in columns if c == "scenario.P" or c.startswith("scenario.k_")]
    steps = {c: Steps() for c in faults}
    pushes = Edges(1e-6, absolute=True, count_first=False) if "scenario.tau_int" in columns else None
    for t, cols in chunks(path, [*faults, *(["scenario.tau_int"] if pushes else [])]):
        for c, s in steps.items():
            s.add(t, cols[c])
        if pushes is not None:
            pushes.add(t, cols["scenario.tau_int"])
    return sorted({x for s in steps.values() for x in s.times}), pushes.times if pushes is not None else []


def plot_run(run_dir, out_file=None) -> Path:
    """Write ``run_dir/figure.png`` (or ``out_file``) and return its path (bounded memory: decimated lines)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    path = results_in(run_dir, purpose="nothing to plot")  # read in SI (a third-party deg as rad): si_chunks
    columns = columns_of(path)
    fault_times, push_times = _events(path, columns)
    shown = [c for c in columns if c in ("scenario.phi_o_d", "plant.phi_o_true", "plant.phi_o", "plant.phi_i",
                                         "controller.alpha_d", "scenario.P", "observer.P_hat", "scenario.tau_int")
             or (c.startswith(("plant.phi_", "controller.phi_d_", "scenario.k_")) and c.rsplit("_", 1)[1].isdigit())
             or (c.startswith("observer_") and c.endswith(".k_hat"))]
    derived = {}
    if "plant.phi_i" in columns and ("plant.phi_o_true" in columns or "plant.phi_o" in columns):
        o = "plant.phi_o_true" if "plant.phi_o_true" in columns else "plant.phi_o"
        derived["deflection"] = (("plant.phi_i", o), lambda phi_i, phi_o: np.degrees(phi_i - phi_o))
    lines_of = decimated(path, shown, PLOT_POINTS, derived)

    def col(name):
        return lines_of.get(name)

    def scaled(name, f):
        tx = col(name)
        return None if tx is None else (tx[0], f(tx[1]))

    deg = np.degrees
    panels = []
    ref = col("scenario.phi_o_d")
    out_name = "plant.phi_o_true" if col("plant.phi_o_true") is not None else "plant.phi_o"
    out = col(out_name)
    if ref is not None and out is not None:
        panels.append(("output [deg]", [(scaled("scenario.phi_o_d", deg), "reference $\\varphi_{o,d}$", "k--"),
                                        (scaled(out_name, deg), "output $\\varphi_o$", "C0-")]))
    if col("plant.phi_i") is not None and out is not None:
        lines = [(col("deflection"), "deflection $\\varphi_i-\\varphi_o$", "C0-")]
        if col("controller.alpha_d") is not None:
            lines.insert(0, (scaled("controller.alpha_d", deg), "reference $\\alpha_d$", "k--"))
        panels.append(("deflection [deg]", lines))
    if col("scenario.P") is not None:
        lines = [(scaled("scenario.P", lambda y: y * 1e3), "true $P$", "k--")]
        if col("observer.P_hat") is not None:
            lines.append((scaled("observer.P_hat", lambda y: y * 1e3), "estimate $\\hat P$", "C1-"))
        panels.append(("pretension [mm]", lines))
    units = sorted(int(c.rsplit("_", 1)[1]) for c in columns if c.startswith("plant.phi_") and c.rsplit("_", 1)[1].isdigit())
    if units:
        lines = []
        for j in units:
            if col(f"controller.phi_d_{j}") is not None:
                lines.append((scaled(f"controller.phi_d_{j}", deg), f"reference $\\varphi_{{d,{j}}}$", "k--"))
            lines.append((scaled(f"plant.phi_{j}", deg), f"unit {j} $\\varphi_{j}$", f"C{j}-"))
        panels.append(("elastic units [deg]", lines))
        lines = []
        for j in units:
            if col(f"scenario.k_{j}") is not None:
                lines.append((col(f"scenario.k_{j}"), f"true $k_{j}$", "k--"))
            if col(f"observer_{j}.k_hat") is not None:
                lines.append((col(f"observer_{j}.k_hat"), f"estimate $\\hat k_{j}$", f"C{j}-"))
        if lines:
            panels.append(("stiffness [N m/rad]", lines))
    if col("scenario.tau_int") is not None:
        panels.append(("interaction [N m]", [(col("scenario.tau_int"), "$\\tau_{int}$", "C2-")]))
    if not panels:
        raise OutputError(f"{path}: none of the signals the figure shows were recorded")
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(8, 2.0 * len(panels) + 0.6))
    axes = np.atleast_1d(axes)
    for ax, (label, lines) in zip(axes, panels):
        for (x, y), name, style in lines:
            ax.plot(x, y, style, lw=1.0, label=name, zorder=3 if style.startswith("k") else 2)
        for x in fault_times:
            ax.axvline(x, color="0.5", ls="-.", lw=0.9)
        for x in push_times:
            ax.axvline(x, color="0.5", ls=":", lw=0.9)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=min(len(lines), 4))
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(run_dir.name)
    fig.tight_layout()
    out_file = Path(out_file) if out_file else run_dir / "figure.png"
    fig.savefig(out_file, dpi=110)
    plt.close(fig)
    return out_file
