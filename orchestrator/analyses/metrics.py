"""Figures of merit computed from a run's results (tracking, estimation, settling).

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


def settling_time(columns, data, after: float, before: float, window: float = 2.0,
                  tracking_deg: float = 0.5, estimate_rel: float = 0.03,
                  truth: str = "scenario.P", estimate: str = "observer.P_hat", resolution: float = 0.1):
    """First time ``s >= after`` from which a ``window``-long span has tracking RMS and estimate RMS within bounds.

    Returns ``s - after`` [s], or None if no such span fits before ``before``.
    """
    s = after
    while s + window <= before + 1e-9:
        if (tracking_rms_deg(columns, data, s, s + window) <= tracking_deg
                and relative_estimate_rms(columns, data, s, s + window, truth, estimate) <= estimate_rel):
            return s - after
        s += resolution
    return None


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
