"""Figures in the style of the paper's Figs. 5-9 from a run's ``results.csv``.

Panels, MACCEPA (Figs. 5-7): output reference and output angle [deg];
deflection ``phi_i - phi_o`` and its reference ``alpha_d`` [deg]; true and
estimated pretension [mm]; interaction torque [N m]. +SPEA (Figs. 8-9): output
reference and output [deg]; elastic-unit positions and their references [deg];
true and estimated spring stiffnesses [N m/rad]; interaction torque [N m].
Fault steps are marked with grey dash-dotted lines, interaction onsets with
grey dotted lines, as in the paper.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import OutputError
from ..engine.recorder import read_results as _read, results_in
from ..system.units import results_in_si


def read_results(path) -> tuple:
    """``(columns, array)`` of a ``results.csv`` or ``results.bin``."""
    return _read(path)


def _col(columns, data, name):
    return data[:, columns.index(name)] if name in columns else None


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


def plot_run(run_dir, out_file=None) -> Path:
    """Write ``run_dir/figure.png`` (or ``out_file``) and return its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    _, columns, data = results_in(run_dir, purpose="nothing to plot")
    data = results_in_si(run_dir, columns, data)  # a third-party FMU's deg, rpm, mm as rad, rad/s, m
    t = data[:, 0]
    deg = np.degrees
    faults = [c for c in columns if c.startswith("scenario.") and c.split(".", 1)[1] in ("P",) or c.startswith("scenario.k_")]
    fault_times = sorted({x for c in faults for x in event_times(t, _col(columns, data, c))})
    tau_int = _col(columns, data, "scenario.tau_int")
    push_times = event_times(t, tau_int, threshold=1e-6)
    panels = []
    ref = _col(columns, data, "scenario.phi_o_d")
    out = _col(columns, data, "plant.phi_o_true")
    if out is None:
        out = _col(columns, data, "plant.phi_o")
    if ref is not None and out is not None:
        panels.append(("output [deg]", [(deg(ref), "reference $\\varphi_{o,d}$", "k--"), (deg(out), "output $\\varphi_o$", "C0-")]))
    phi_i = _col(columns, data, "plant.phi_i")
    if phi_i is not None and out is not None:
        lines = [(deg(phi_i - out), "deflection $\\varphi_i-\\varphi_o$", "C0-")]
        alpha_d = _col(columns, data, "controller.alpha_d")
        if alpha_d is not None:
            lines.insert(0, (deg(alpha_d), "reference $\\alpha_d$", "k--"))
        panels.append(("deflection [deg]", lines))
    p_true, p_hat = _col(columns, data, "scenario.P"), _col(columns, data, "observer.P_hat")
    if p_true is not None:
        lines = [(p_true * 1e3, "true $P$", "k--")]
        if p_hat is not None:
            lines.append((p_hat * 1e3, "estimate $\\hat P$", "C1-"))
        panels.append(("pretension [mm]", lines))
    units = sorted(int(c.rsplit("_", 1)[1]) for c in columns if c.startswith("plant.phi_") and c.rsplit("_", 1)[1].isdigit())
    if units:
        lines = []
        for j in units:
            pd = _col(columns, data, f"controller.phi_d_{j}")
            if pd is not None:
                lines.append((deg(pd), f"reference $\\varphi_{{d,{j}}}$", "k--"))
            lines.append((deg(_col(columns, data, f"plant.phi_{j}")), f"unit {j} $\\varphi_{j}$", f"C{j}-"))
        panels.append(("elastic units [deg]", lines))
        lines = []
        for j in units:
            kt, kh = _col(columns, data, f"scenario.k_{j}"), _col(columns, data, f"observer_{j}.k_hat")
            if kt is not None:
                lines.append((kt, f"true $k_{j}$", "k--"))
            if kh is not None:
                lines.append((kh, f"estimate $\\hat k_{j}$", f"C{j}-"))
        if lines:
            panels.append(("stiffness [N m/rad]", lines))
    if tau_int is not None:
        panels.append(("interaction [N m]", [(tau_int, "$\\tau_{int}$", "C2-")]))
    if not panels:
        raise OutputError(f"{run_dir / 'results.csv'}: none of the signals the figure shows were recorded")
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(8, 2.0 * len(panels) + 0.6))
    axes = np.atleast_1d(axes)
    for ax, (label, lines) in zip(axes, panels):
        for y, name, style in lines:
            ax.plot(t, y, style, lw=1.0, label=name, zorder=3 if style.startswith("k") else 2)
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
