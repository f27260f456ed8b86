"""Figures of merit computed from a run's results (tracking, estimation, interaction).

All functions take the ``(columns, data)`` pair of :func:`orchestrator.analyses.plotting.read_results`.
Times in s, angles reported in degrees, relative errors as fractions.
"""
from __future__ import annotations

import math

import numpy as np


def column(columns, data, name: str) -> np.ndarray:
    """One column by name (KeyError naming the available ones)."""
    try:
        return data[:, columns.index(name)]
    except ValueError:
        raise KeyError(f"column {name!r} not recorded; recorded: {', '.join(columns)}") from None


def _window(t, start, end):
    return (t >= start) & (t < end)


def rms(x) -> float:
    """``sqrt(x . x / n)`` (NaN for no value), the same sum as the chunked :class:`~.streaming.Rms`."""
    x = np.asarray(x, dtype=float)
    return math.sqrt(float(np.dot(x, x)) / x.size) if x.size else math.nan


def tracking_rms_deg(columns, data, start: float, end: float = math.inf,
                     reference: str = "scenario.phi_o_d", output: str = "plant.phi_o") -> float:
    """RMS of ``phi_o,d - phi_o`` over ``[start, end)`` [deg]."""
    t = data[:, 0]
    m = _window(t, start, end)
    return math.degrees(rms(column(columns, data, reference)[m] - column(columns, data, output)[m]))


def relative_estimate_rms(columns, data, start: float, end: float, truth: str, estimate: str) -> float:
    """RMS of ``(estimate - truth) / truth`` over ``[start, end)``."""
    t = data[:, 0]
    m = _window(t, start, end)
    x = column(columns, data, truth)[m]
    return rms((column(columns, data, estimate)[m] - x) / x)


def interaction_deviation(columns, data, k_int_d: float, reference: str = "scenario.phi_o_d",
                          output: str = "plant.phi_o", torque: str = "scenario.tau_int") -> np.ndarray:
    """``tau_int - k_int,d phi~_o`` [N m] at every row, with ``phi~_o = phi_o,d - phi_o`` (Section 5.3).

    ``k_int,d`` [N m/rad]. Positive ``tau_int`` pushes the output below its reference
    (sign conventions of :mod:`sftc_core.maccepa`), so the static law is ``tau_int = k_int,d phi~_o``.
    """
    phi_err = column(columns, data, reference) - column(columns, data, output)
    return column(columns, data, torque) - k_int_d * phi_err


def interaction_deviation_rms(columns, data, k_int_d: float, start: float, end: float = math.inf, **names) -> float:
    """RMS of ``tau_int - k_int,d (phi_o,d - phi_o)`` over ``[start, end)`` [N m]."""
    t = data[:, 0]
    return rms(interaction_deviation(columns, data, k_int_d, **names)[_window(t, start, end)])
