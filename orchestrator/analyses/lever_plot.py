"""The lever figures (Figs. 11, 12): inertia shaping off (a) and on (b) side by side.

Rows, each with the reference beneath the measured signal (styles of :mod:`.plotting`):

1. lever angle over its constant reference [deg];
2. deflection ``phi_i - phi_o`` over ``alpha_d`` [deg];
3. true pretension (dashed) and its estimate [mm];
4. ``tau_int`` over the expected ``k_int,d phi~_o`` [N m];
5. the deviation ``tau_int - k_int,d phi~_o`` [N m] with the unmodelled friction on (colour) and off (grey):
   the figure of merit of Section 5.3;
6. ``tau_int`` against ``k_int,d phi~_o`` (friction on and off) with the ideal line.

The fault is a labelled dash-dotted line; legends sit to the right of the right-hand column; the
title is the scenario's description.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .metrics import column
from ..engine.results_io import results_in
from .plotting import (FONT, LABEL_FONT, REFERENCE, SIGNAL, TITLE_FONT, TRUTH, fault_events, legend_outside,
                       mark_events, read_results, scenario_title)

SETTLE = 2.0  # s left out of the scatter after the start


def _rms(x) -> str:
    """An RMS [N m] to 3 decimals, or "n/a" where its window is empty (a run that ends before the fault)."""
    return "n/a" if x is None else f"{x:.3f}"


def _title(run) -> str:
    """The shaping-off scenario's first sentence, worded for both columns."""
    text = scenario_title(run.out_dir, fallback=f"{run.out_dir.name}")
    text = re.sub(r"Fig\. (\d+)\(a\)", r"Fig. \1", text)
    return re.sub(r" and no\s+inertia shaping \(J_i,d = J_i\)", "; (a) without and (b) with inertia shaping", text)


def plot_lever(out_dir, figure: str, runs) -> Path:
    """``out_dir/<figure>.png`` from the runs of one figure (shaping off/on, friction on/off)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import textwrap

    by = {(r.shaping, r.friction): r for r in runs}
    fig, axes = plt.subplots(6, 2, figsize=(12, 13.5), layout="constrained",
                             gridspec_kw={"height_ratios": [1, 1, 1, 1, 1, 1.6]})
    for col in range(2):  # the time rows share their axis; the scatter below has its own
        for row in range(1, 5):
            axes[row, col].sharex(axes[0, col])
        for row in range(4):
            axes[row, col].tick_params(labelbottom=False)
    deg = np.degrees
    title = None
    for col, shaping in enumerate(("off", "on")):
        run = by.get((shaping, True)) or by.get((shaping, False))
        if run is None:
            for ax in axes[:, col]:
                ax.set_visible(False)
            continue
        title = title or _title(run)
        c, d = read_results(results_in(run.out_dir, purpose="nothing to plot"))
        t = d[:, 0]
        k = run.k_int_d
        phi_o, phi_d = column(c, d, "plant.phi_o"), column(c, d, "scenario.phi_o_d")
        rows = [
            ("lever [deg]", [(deg(phi_d), "reference $\\varphi_{o,d}$", REFERENCE),
                             (deg(phi_o), "lever $\\varphi_o$", dict(SIGNAL, color="C0"))]),
            ("deflection [deg]", [(deg(column(c, d, "controller.alpha_d")), "reference $\\alpha_d$", REFERENCE),
                                  (deg(column(c, d, "plant.alpha")), "$\\varphi_i-\\varphi_o$", dict(SIGNAL, color="C0"))]),
            ("pretension [mm]", [(column(c, d, "scenario.P") * 1e3, "true $P$", TRUTH),
                                 (column(c, d, "observer.P_hat") * 1e3, "estimate $\\hat P$", dict(SIGNAL, color="C1"))]),
            ("torque [N m]", [(k * (phi_d - phi_o), "expected $k_{int,d}\\tilde\\varphi_o$", REFERENCE),
                              (column(c, d, "scenario.tau_int"), "$\\tau_{int}$", dict(SIGNAL, color="C2"))]),
        ]
        for row, (label, lines) in enumerate(rows):
            ax = axes[row, col]
            for y, name, style in lines:
                ax.plot(t, y, label=name, **style)
            ax.set_ylabel(label, fontsize=LABEL_FONT)
        ax = axes[4, col]
        for friction, style in ((False, dict(color="0.6", lw=0.7)), (True, dict(color="C3", lw=0.8))):
            r = by.get((shaping, friction))
            if r is None:
                continue
            c2, d2 = read_results(results_in(r.out_dir, purpose="nothing to plot"))
            dev = column(c2, d2, "scenario.tau_int") - k * (column(c2, d2, "scenario.phi_o_d") - column(c2, d2, "plant.phi_o"))
            ax.plot(d2[:, 0], dev, label=f"unmodelled friction {'on' if friction else 'off'}", **style)
        rms = [f"friction {'on' if f else 'off'} {_rms(by[(shaping, f)].rms_before)} / {_rms(by[(shaping, f)].rms_after)}"
               for f in (True, False) if (shaping, f) in by]
        ax.set_title("RMS before / after the fault [N m]:\n" + ", ".join(rms), fontsize=FONT, loc="left")
        ax.set_ylabel("$\\tau_{int}-k_{int,d}\\tilde\\varphi_o$ [N m]", fontsize=LABEL_FONT)
        ax.set_xlabel("time [s]", fontsize=LABEL_FONT)
        ax.set_xlim(t[0], t[-1])
        faults = fault_events(c, d)
        mark_events(axes[:5, col], faults, [], label_axis=axes[0, col])
        axes[0, col].set_title(f"({'ab'[col]}) inertia shaping {shaping}: $J_{{i,d}}$ = "
                               f"{'$J_i$' if shaping == 'off' else '0.5 $J_i$'}", fontsize=LABEL_FONT, pad=16)
        step = run.step
        _scatter(axes[5, col], by, shaping, k)
        for row in range(6):
            axes[row, col].grid(alpha=0.3)
            axes[row, col].tick_params(labelsize=FONT)
            if col == 1 or by.get(("on", True)) is None and by.get(("on", False)) is None:
                legend_outside(axes[row, col])
    if title:
        fig.suptitle("\n".join(textwrap.wrap(f"{title} Step {step * 1e3:g} ms.", 130)), fontsize=TITLE_FONT)
    path = Path(out_dir) / f"{figure}.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _scatter(ax, by, shaping, k) -> None:
    """``tau_int`` against ``k_int,d phi~_o`` after the start, friction off (grey) and on (colour), ideal line."""
    for friction, style in ((False, dict(color="0.6", lw=0.6)), (True, dict(color="C3", lw=0.6))):
        r = by.get((shaping, friction))
        if r is None:
            continue
        c, d = read_results(results_in(r.out_dir, purpose="nothing to plot"))
        m = d[:, 0] >= SETTLE
        x = k * (column(c, d, "scenario.phi_o_d") - column(c, d, "plant.phi_o"))[m]
        ax.plot(x, column(c, d, "scenario.tau_int")[m], label=f"unmodelled friction {'on' if friction else 'off'}", **style)
    lim = 1.1 * max(abs(v) for v in ax.get_xlim() + ax.get_ylim())
    ax.plot([-lim, lim], [-lim, lim], label="$\\tau_{int} = k_{int,d}\\tilde\\varphi_o$", **dict(TRUTH, zorder=3))
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("$k_{int,d}\\tilde\\varphi_o$ [N m]", fontsize=LABEL_FONT)
    ax.set_ylabel("$\\tau_{int}$ [N m]", fontsize=LABEL_FONT)
