"""Input signals from a file, set at every communication point (:mod:`orchestrator.system.input_file` reads them).

The values at ``t`` follow FMPy's ``Input`` (``fmpy.simulation.Input.interpolate``
with ``after_event=True``, as its co-simulation loop applies them), formula for
formula, so that a run equals fmpy's with ``input=`` bit for bit:

* a continuous Real (variability not ``discrete``/``tunable``): linear between
  the samples ``t0 <= t < t1``, ``w0 = (t1 - t) / (t1 - t0)``, ``w1 = 1 - w0``,
  ``v = w0 v0 + w1 v1``; at a repeated time stamp (an event) the last value
  given for that time;
* a continuous Float32 likewise, from its samples rounded to Float32 (the set rounds the result);
* a discrete Real, an integer of any width, an Enumeration or a Boolean: the last sample at or before ``t``
  (the second of a repeated time stamp from that time on);
* before the first sample the first value holds, after the last the last.

An event between two communication points takes effect at the next one (the
master keeps its fixed step; fmpy would shorten the step to it).
"""
from __future__ import annotations

import bisect
from math import isclose

from ..system.input_file import InputTable
from .fmi3 import INTEGER_RANGES, to_float32


def _continuous(v) -> bool:
    return v.type in ("Real", "Float32") and v.variability not in ("discrete", "tunable")


def value_at(time: float, t: list, values: list, discrete: bool):
    """FMPy's ``Input.interpolate(time, t, table, discrete, after_event=True)`` for one column."""
    if len(t) < 2:
        return values[0]
    i0 = bisect.bisect_left(t, time)
    if i0 == 0:
        return values[0]
    if i0 == len(t):
        return values[-1]
    if discrete:
        i = i0 - 1
        while i + 1 < len(t) and (t[i + 1] < time or isclose(time, t[i + 1])):
            i += 1
        return values[i]
    if isclose(time, t[i0]) and i0 < len(t) - 1 and isclose(t[i0], t[i0 + 1]):
        while i0 < len(t) - 1 and isclose(t[i0], t[i0 + 1]):
            i0 += 1
        return values[i0]
    i0 -= 1
    t0, t1 = t[i0], t[i0 + 1]
    w0 = (t1 - time) / (t1 - t0)
    w1 = 1 - w0
    return w0 * values[i0] + w1 * values[i0 + 1]


class InputSignals:
    """The file's columns as batches per component and type; ``apply(t)`` sets every one of them at ``t``."""

    #: the file's values as the FMU's type holds them (fmpy casts its table so; a Float32 to the nearest one)
    CAST = {"Real": float, "Integer": int, "Boolean": int, "Float32": to_float32, "Enumeration": int,
            **{t: int for t in INTEGER_RANGES}}

    def __init__(self, table: InputTable, fmus: dict) -> None:
        self.time = table.time
        groups = {}  # (component, type) -> [(variable name, column values, discrete)]
        for column in table.columns:
            for c, name in column.targets:
                v = fmus[c].variables[name]
                kind = "Integer" if v.type == "Enumeration" and not fmus[c].fmi3 else v.type
                cast = self.CAST[kind]
                groups.setdefault((c, kind), []).append((name, [cast(x) for x in column.values], not _continuous(v)))
        #: (instance, batch, [(values, discrete)]) per component and type
        self.batches = [(fmus[c], fmus[c].batch(kind, [n for n, _, _ in entries]),
                         [(values, discrete) for _, values, discrete in entries])
                        for (c, kind), entries in groups.items()]

    def apply(self, t: float) -> None:
        """Set every input of the file to its value at ``t``."""
        time = self.time
        for inst, batch, columns in self.batches:
            batch.values[:] = [value_at(t, time, values, discrete) for values, discrete in columns]
            inst.set(batch, t)


def input_types(table: InputTable, fmus: dict) -> None:
    """Refuse (:class:`~orchestrator.errors.WiringError`) a column whose input the master cannot set at every step."""
    from ..errors import WiringError

    for column in table.columns:
        for c, name in column.targets:
            v = fmus[c].variables[name]
            if v.type not in InputSignals.CAST:
                raise WiringError(f"{table.path}: column {column.name!r} drives {c}.{name}, of type {v.type}; the "
                                  "master sets numbers and Booleans from a file (String and Binary inputs take "
                                  "their start value or --set)")
