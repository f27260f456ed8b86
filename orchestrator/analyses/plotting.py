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

The results (``results.csv`` or ``results.arrows``) are read in chunks: each line keeps every row up to
``2 PLOT_POINTS`` rows, else the minimum and the maximum of each of ``PLOT_POINTS`` buckets (peaks stay
visible); differences (tracking error, deflection) are taken at full rate before that, and the event times
come from every row, so a figure of a 10-hour run needs the memory of a short one.
"""
from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

import numpy as np

from ..errors import OutputError
from ..engine.results_io import columns_of, read_results as _read, results_in
from .streaming import Edges, Steps, chunks, decimated

#: points per line in a figure: every row up to twice this, else a min/max envelope of this many buckets
PLOT_POINTS = 2000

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
    """``(columns, array)`` of a whole ``results.csv`` or ``results.arrows``."""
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


def _is_truth(c: str) -> bool:
    name = c.split(".", 1)[1] if c.startswith("scenario.") else ""
    return name == "P" or (name.startswith("k_") and name[2:].isdigit())


def _fault_labels(steps: dict) -> list:
    """``(time, label)`` of every step in ``{column: Steps}`` of the true parameters."""
    out = []
    for c, s in steps.items():
        name = c.split(".", 1)[1]
        for ts, before, after in s.events:
            if name == "P":
                out.append((ts, f"fault {ts:g} s: P {1e3 * before:.3g}$\\to${1e3 * after:.3g} mm"))
            else:
                out.append((ts, f"fault {ts:g} s: $k_{name[2:]}$ {before:.3g}$\\to${after:.3g} N m/rad"))
    return sorted(out)


def _push_labels(times) -> list:
    """Interaction onsets labelled "push" (pushes and torque levels; a continuous sine's crossings are not)."""
    return [(x, "push") for x in times] if len(times) <= 12 else []


def fault_events(columns, data) -> list:
    """``(time, label)`` of every step of a true parameter (``scenario.P``, ``scenario.k_j``) in a whole table."""
    steps = {c: Steps() for c in columns if _is_truth(c)}
    for c, s in steps.items():
        s.add(data[:, 0], _col(columns, data, c))
    return _fault_labels(steps)


def push_events(columns, data) -> list:
    """``(time, label)`` of every interaction onset in a whole table."""
    tau = _col(columns, data, "scenario.tau_int")
    return [] if tau is None else _push_labels(event_times(data[:, 0], tau, threshold=1e-6))


def events_of(path, columns) -> tuple:
    """``(faults, pushes)`` as :func:`fault_events` and :func:`push_events`, from every row of ``path`` in chunks."""
    steps = {c: Steps() for c in columns if _is_truth(c)}
    pushes = Edges(1e-6, absolute=True, count_first=False) if "scenario.tau_int" in columns else None
    for t, cols in chunks(path, [*steps, *(["scenario.tau_int"] if pushes else [])]):
        for c, s in steps.items():
            s.add(t, cols[c])
        if pushes is not None:
            pushes.add(t, cols["scenario.tau_int"])
    return _fault_labels(steps), _push_labels(pushes.times if pushes is not None else [])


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


def _shown(columns) -> tuple:
    """The columns a figure draws and the differences it derives at full rate: ``(names, {name: (inputs, fn)})``."""
    shown = [c for c in columns if c in ("scenario.phi_o_d", "plant.phi_o_true", "plant.phi_o", "plant.phi_i",
                                         "controller.alpha_d", "scenario.P", "observer.P_hat", "scenario.tau_int")
             or (c.startswith(("plant.phi_", "controller.phi_d_", "scenario.k_")) and c.rsplit("_", 1)[1].isdigit())
             or (c.startswith("observer_") and c.endswith(".k_hat"))]
    out = "plant.phi_o_true" if "plant.phi_o_true" in columns else "plant.phi_o"
    derived = {}
    if out in columns and "scenario.phi_o_d" in columns:
        derived["tracking error"] = (("scenario.phi_o_d", out), lambda ref, phi_o: ref - phi_o)
    if out in columns and "plant.phi_i" in columns:
        derived["deflection"] = (("plant.phi_i", out), lambda phi_i, phi_o: phi_i - phi_o)
    return shown, derived


def _panels(col) -> list:
    """``(y label, [((t, y), label, style), ...])`` of every panel with something to show; ``col(name)`` is a
    recorded or derived line ``(t, y)``, or None."""
    def scaled(line, f):
        return None if line is None else (line[0], f(line[1]))

    deg = np.degrees
    panels = []
    ref = col("scenario.phi_o_d")
    out = col("plant.phi_o_true") or col("plant.phi_o")
    if out is not None:
        lines = [(scaled(ref, deg), "reference $\\varphi_{o,d}$", REFERENCE)] if ref is not None else []
        panels.append(("output [deg]", lines + [(scaled(out, deg), "output $\\varphi_o$", dict(SIGNAL, color="C0"))]))
        if ref is not None:
            panels.append(("tracking error [deg]", [(scaled(col("tracking error"), deg), "$\\varphi_{o,d}-\\varphi_o$",
                                                     dict(SIGNAL, color="C3"))]))
    if col("deflection") is not None:
        alpha_d = col("controller.alpha_d")
        lines = [(scaled(alpha_d, deg), "reference $\\alpha_d$", REFERENCE)] if alpha_d is not None else []
        panels.append(("deflection [deg]", lines + [(scaled(col("deflection"), deg), "$\\varphi_i-\\varphi_o$",
                                                     dict(SIGNAL, color="C0"))]))
    p_true, p_hat = col("scenario.P"), col("observer.P_hat")
    if p_true is not None or p_hat is not None:
        lines = [(scaled(p_true, lambda y: y * 1e3), "true $P$", TRUTH)] if p_true is not None else []
        if p_hat is not None:
            lines.append((scaled(p_hat, lambda y: y * 1e3), "estimate $\\hat P$", dict(SIGNAL, color="C1")))
        panels.append(("pretension [mm]", lines))
    units = []
    j = 1
    while col(f"plant.phi_{j}") is not None:
        units.append(j)
        j += 1
    for j in units:
        pd = col(f"controller.phi_d_{j}")
        lines = [(scaled(pd, deg), f"reference $\\varphi_{{d,{j}}}$", REFERENCE)] if pd is not None else []
        lines.append((scaled(col(f"plant.phi_{j}"), deg), f"unit {j} $\\varphi_{j}$", dict(SIGNAL, color=_unit_colour(j))))
        panels.append((f"unit {j} [deg]", lines))
    lines = []
    for j in units:
        kt = col(f"scenario.k_{j}")
        if kt is not None:
            lines.append((kt, "true $k_j$" if j == units[0] else None, TRUTH))
    for j in units:
        kh = col(f"observer_{j}.k_hat")
        if kh is not None:
            lines.append((kh, f"estimate $\\hat k_{j}$", dict(SIGNAL, color=_unit_colour(j))))
    if lines:
        panels.append(("stiffness [N m/rad]", lines))
    tau_int = col("scenario.tau_int")
    if tau_int is not None and _nonzero(tau_int[1]):
        panels.append(("interaction [N m]", [(tau_int, "$\\tau_{int}$", dict(SIGNAL, color="C9"))]))
    return panels


def plot_run(run_dir, out_file=None, title: str | None = None) -> Path:
    """Write ``run_dir/figure.png`` (or ``out_file``) and return its path (bounded memory: decimated lines)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    path = results_in(run_dir, purpose="nothing to plot")  # read in SI (a third-party deg as rad): si_chunks
    columns = columns_of(path)
    shown, derived = _shown(columns)
    lines_of = decimated(path, shown, PLOT_POINTS, derived)
    panels = _panels(lines_of.get)
    if not panels:
        raise OutputError(f"{path}: none of the signals the figure shows were recorded")
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(WIDTH, PANEL_HEIGHT * len(panels) + 1.3),
                             layout="constrained")
    axes = np.atleast_1d(axes)
    for ax, (label, lines) in zip(axes, panels):
        for (x, y), name, style in lines:
            ax.plot(x, y, label=name, **style)
        style_axis(ax, label)
    faults, pushes = events_of(path, columns)
    mark_events(axes, faults, pushes, label_axis=axes[0])
    axes[-1].set_xlabel("time [s]", fontsize=LABEL_FONT)
    t_all = lines_of[shown[0]][0] if shown else np.empty(0)
    if len(t_all):
        axes[-1].set_xlim(t_all[0], t_all[-1])
    text = title if title is not None else scenario_title(run_dir)
    fig.suptitle("\n".join(textwrap.wrap(text, 105)), fontsize=TITLE_FONT)
    out_file = Path(out_file) if out_file else run_dir / "figure.png"
    fig.savefig(out_file, dpi=110)
    plt.close(fig)
    return out_file
