"""Figures in the style of the paper's Figs. 5-9 from a run's results.

Panels, top to bottom (a panel whose signals were not recorded, or are zero throughout, is left out):

* output angle [deg]: the reference ``phi_o,d`` as a wide light-grey band beneath, the output on top;
* tracking error ``phi_o,d - phi_o`` [deg];
* MACCEPA (Figs. 5-7): deflection ``phi_i - phi_o`` over its reference ``alpha_d`` [deg]; true
  pretension (thin black dashed, drawn over the estimate's noise) and its estimate [mm];
* +SPEA (Figs. 8-9): one panel per elastic unit, its position ``phi_j`` in the unit's colour over
  its reference ``phi_d,j`` [deg]; true stiffnesses (black dashed) and each unit's estimate in the
  unit's colour [N m/rad];
* interaction torque ``tau_int`` [N m].

Fault steps are grey dash-dotted lines and interaction onsets grey dotted lines, as in the paper,
each labelled above the top panel. Legends sit to the right of their panel. The title is the
scenario's description (its first sentence), read from the run's ``summary.json``.
"""
from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

import numpy as np

from ..errors import OutputError
from ..engine.recorder import read_results as _read, results_in

#: line styles: a reference (a band beneath the signal), a true value (thin dashed over its estimate), a signal
REFERENCE = dict(color="0.72", lw=3.2, solid_capstyle="butt", zorder=1)
TRUTH = dict(color="k", ls="--", lw=1.2, zorder=3)  # thin, over the estimate's noise
SIGNAL = dict(lw=0.9, zorder=2)
FAULT_LINE = dict(color="0.45", ls="-.", lw=0.9, zorder=0)
PUSH_LINE = dict(color="0.45", ls=":", lw=1.0, zorder=0)
FONT = 9          # pt: tick labels, legends, event labels
LABEL_FONT = 10   # pt: axis labels
UNIT_COLOURS = ("C1", "C2", "C4", "C5", "C6", "C8")  # elastic unit j: UNIT_COLOURS[j - 1]; C0 output, C3 error
TITLE_FONT = 10.5
PANEL_HEIGHT = 1.55  # in
WIDTH = 9.5       # in, legends included
TITLE_CHARS = 260  # a longer first sentence of the description is cut at its first "; "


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


def scenario_title(run_dir, fallback: str = "") -> str:
    """The first sentence of the description of the scenario the run in ``run_dir`` ran (its ``summary.json``)."""
    try:
        summary = json.loads((Path(run_dir) / "summary.json").read_text(encoding="utf-8"))
        from ..system.scenario import load_scenario

        text = " ".join(load_scenario(summary["scenario"]).description.split())
    except Exception:  # no summary, an archive without a description, a moved scenario: the folder's name
        return fallback or Path(run_dir).name
    if not text:
        return fallback or Path(run_dir).name
    end = re.search(r"\.\s+(?=[A-Z])", text)  # "Fig. 5 of ..." is not a sentence's end
    text = text if end is None else text[:end.start() + 1]
    if len(text) > TITLE_CHARS:  # a long sentence: up to its first clause outside parentheses
        depth = 0
        for i, ch in enumerate(text):
            depth += (ch == "(") - (ch == ")")
            if depth == 0 and text.startswith("; ", i):
                return text[:i]
    return text


def fault_events(columns, data) -> list:
    """``(time, label)`` of every step of a true parameter (``scenario.P``, ``scenario.k_j``)."""
    t = data[:, 0]
    out = []
    for c in columns:
        name = c.split(".", 1)[1] if c.startswith("scenario.") else ""
        if name == "P" or (name.startswith("k_") and name[2:].isdigit()):
            x = _col(columns, data, c)
            for ts in event_times(t, x):
                k = int(np.searchsorted(t, ts))
                if name == "P":
                    out.append((ts, f"fault {ts:g} s: P {1e3 * x[k - 1]:.3g}$\\to${1e3 * x[k]:.3g} mm"))
                else:
                    out.append((ts, f"fault {ts:g} s: $k_{name[2:]}$ {x[k - 1]:.3g}$\\to${x[k]:.3g} N m/rad"))
    return sorted(out)


def push_events(columns, data) -> list:
    """``(time, label)`` of every interaction onset (pushes and torque levels, not a continuous sine)."""
    tau = _col(columns, data, "scenario.tau_int")
    if tau is None:
        return []
    times = event_times(data[:, 0], tau, threshold=1e-6)
    return [(x, "push") for x in times] if len(times) <= 12 else []


def mark_events(axes, faults, pushes, label_axis=None) -> None:
    """Vertical lines at the fault and push times on every axis; their labels above ``label_axis``."""
    for ax in axes:
        for x, _ in faults:
            ax.axvline(x, **FAULT_LINE)
        for x, _ in pushes:
            ax.axvline(x, **PUSH_LINE)
    if label_axis is None:
        return
    tr = label_axis.get_xaxis_transform()
    for x, text in [*faults, *pushes]:
        label_axis.text(x, 1.03, text, transform=tr, rotation=0, ha="center", va="bottom", fontsize=FONT - 0.5,
                        color="0.25", clip_on=False)


def legend_outside(ax) -> None:
    """The legend to the right of the panel, outside the data."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=FONT, frameon=False,
                  borderaxespad=0.0, handlelength=2.2)


def style_axis(ax, ylabel: str) -> None:
    ax.set_ylabel(ylabel, fontsize=LABEL_FONT)
    ax.tick_params(labelsize=FONT)
    ax.grid(alpha=0.3)
    legend_outside(ax)


def _unit_colour(j: int) -> str:
    return UNIT_COLOURS[(j - 1) % len(UNIT_COLOURS)]


def _nonzero(x) -> bool:
    return x is not None and bool(np.any(x != 0.0))


def _panels(columns, data) -> list:
    """``(y label, [(y, label, style), ...])`` of every panel with something to show."""
    deg = np.degrees
    panels = []
    ref = _col(columns, data, "scenario.phi_o_d")
    out = _col(columns, data, "plant.phi_o_true")
    out = _col(columns, data, "plant.phi_o") if out is None else out
    if out is not None:
        lines = [(deg(ref), "reference $\\varphi_{o,d}$", REFERENCE)] if ref is not None else []
        panels.append(("output [deg]", lines + [(deg(out), "output $\\varphi_o$", dict(SIGNAL, color="C0"))]))
        if ref is not None:
            panels.append(("tracking error [deg]", [(deg(ref - out), "$\\varphi_{o,d}-\\varphi_o$", dict(SIGNAL, color="C3"))]))
    phi_i = _col(columns, data, "plant.phi_i")
    if phi_i is not None and out is not None:
        alpha_d = _col(columns, data, "controller.alpha_d")
        lines = [(deg(alpha_d), "reference $\\alpha_d$", REFERENCE)] if alpha_d is not None else []
        panels.append(("deflection [deg]", lines + [(deg(phi_i - out), "$\\varphi_i-\\varphi_o$", dict(SIGNAL, color="C0"))]))
    p_true, p_hat = _col(columns, data, "scenario.P"), _col(columns, data, "observer.P_hat")
    if p_true is not None or p_hat is not None:
        lines = [(p_true * 1e3, "true $P$", TRUTH)] if p_true is not None else []
        if p_hat is not None:
            lines.append((p_hat * 1e3, "estimate $\\hat P$", dict(SIGNAL, color="C1")))
        panels.append(("pretension [mm]", lines))
    units = sorted(int(c.rsplit("_", 1)[1]) for c in columns if c.startswith("plant.phi_") and c.rsplit("_", 1)[1].isdigit())
    for j in units:
        pd = _col(columns, data, f"controller.phi_d_{j}")
        lines = [(deg(pd), f"reference $\\varphi_{{d,{j}}}$", REFERENCE)] if pd is not None else []
        lines.append((deg(_col(columns, data, f"plant.phi_{j}")), f"unit {j} $\\varphi_{j}$", dict(SIGNAL, color=_unit_colour(j))))
        panels.append((f"unit {j} [deg]", lines))
    lines = []
    for j in units:
        kt = _col(columns, data, f"scenario.k_{j}")
        if kt is not None:
            lines.append((kt, "true $k_j$" if j == units[0] else None, TRUTH))
    for j in units:
        kh = _col(columns, data, f"observer_{j}.k_hat")
        if kh is not None:
            lines.append((kh, f"estimate $\\hat k_{j}$", dict(SIGNAL, color=_unit_colour(j))))
    if lines:
        panels.append(("stiffness [N m/rad]", lines))
    tau_int = _col(columns, data, "scenario.tau_int")
    if _nonzero(tau_int):
        panels.append(("interaction [N m]", [(tau_int, "$\\tau_{int}$", dict(SIGNAL, color="C9"))]))
    return panels


def plot_run(run_dir, out_file=None, title: str | None = None) -> Path:
    """Write ``run_dir/figure.png`` (or ``out_file``) and return its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    _, columns, data = results_in(run_dir, purpose="nothing to plot")
    t = data[:, 0]
    panels = _panels(columns, data)
    if not panels:
        raise OutputError(f"{run_dir / 'results.csv'}: none of the signals the figure shows were recorded")
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(WIDTH, PANEL_HEIGHT * len(panels) + 1.3),
                             layout="constrained")
    axes = np.atleast_1d(axes)
    for ax, (label, lines) in zip(axes, panels):
        for y, name, style in lines:
            ax.plot(t, y, label=name, **style)
        style_axis(ax, label)
    faults, pushes = fault_events(columns, data), push_events(columns, data)
    mark_events(axes, faults, pushes, label_axis=axes[0])
    axes[-1].set_xlabel("time [s]", fontsize=LABEL_FONT)
    axes[-1].set_xlim(t[0], t[-1])
    text = title if title is not None else scenario_title(run_dir)
    fig.suptitle("\n".join(textwrap.wrap(text, 105)), fontsize=TITLE_FONT)
    out_file = Path(out_file) if out_file else run_dir / "figure.png"
    fig.savefig(out_file, dpi=110)
    plt.close(fig)
    return out_file
