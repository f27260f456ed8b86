"""Reading results in bounded memory: steps, edges, window sums and a decimated copy, one chunk at a time.

Every analysis of a run (metrics, figures, campaigns, reports) goes through
:func:`si_chunks` (:func:`orchestrator.engine.results_io.iter_chunks` in SI units), so its memory is that of
one chunk (65,536 rows), whatever the length of the run. The helpers here
carry what they need across chunk boundaries (the last value, the open
bucket) so that the results equal those of the whole array at once.
"""
from __future__ import annotations

import math

import numpy as np

from ..engine.results_io import CHUNK_ROWS, count_rows, iter_chunks
from ..system.units import block_in_si, to_si_of

MAX_SAMPLES = 1 << 18  # values kept by a Sample (2 MiB of float64)


def si_chunks(path, names, rows: int = CHUNK_ROWS):
    """:func:`iter_chunks` of ``names`` in SI base units: a third-party FMU's ``deg``, ``rpm``, ``mm`` columns
    (``to_si`` of the run's ``summary.json``, beside the file) scaled chunk by chunk."""
    from pathlib import Path

    to_si = to_si_of(Path(path).parent)
    for block in iter_chunks(path, names, rows=rows):
        yield block_in_si(block, names, to_si)


class Steps:
    """Where a piecewise-constant signal changes: ``events`` = [(time, before, after), ...]; ``first`` value."""

    def __init__(self) -> None:
        self.events = []
        self.first = None
        self._last = None

    def add(self, t, x) -> None:
        if not len(x):
            return
        if self.first is None:
            self.first = float(x[0])
        prev = np.concatenate(([x[0] if self._last is None else self._last], x[:-1]))
        for i in np.nonzero(x != prev)[0]:
            self.events.append((float(t[i]), float(prev[i]), float(x[i])))
        self._last = x[-1]

    @property
    def times(self) -> list:
        return [e[0] for e in self.events]


class Edges:
    """Rising edges of ``x > threshold`` (of ``|x|`` if ``absolute``): ``times``; a signal on at the first row
    counts as an edge there if ``count_first``."""

    def __init__(self, threshold: float = 0.5, absolute: bool = False, count_first: bool = True) -> None:
        self.threshold, self.absolute = threshold, absolute
        self.times = []
        self._last = None
        self._count_first = count_first

    def add(self, t, x) -> None:
        if not len(x):
            return
        on = (np.abs(x) if self.absolute else x) > self.threshold
        if self._last is None:  # the first row: an edge only if counted
            first = False if self._count_first else bool(on[0])
        else:
            first = self._last
        prev = np.concatenate(([first], on[:-1]))
        self.times += [float(t[i]) for i in np.nonzero(on & ~prev)[0]]
        self._last = on[-1]


class Rms:
    """Root mean square of the values added inside ``[start, end)``; :attr:`value` is None when none was."""

    def __init__(self, start: float, end: float = math.inf) -> None:
        self.start, self.end = start, end
        self.sum = 0.0
        self.n = 0

    def add(self, t, x) -> None:
        m = (t >= self.start) & (t < self.end)
        if m.any():
            v = x[m]
            self.sum += float(np.dot(v, v))
            self.n += int(m.sum())

    @property
    def value(self):
        return math.sqrt(self.sum / self.n) if self.n else None


class Sample:
    """At most :data:`MAX_SAMPLES` evenly spaced values of a stream (every value while fewer): its median."""

    def __init__(self, cap: int = MAX_SAMPLES) -> None:
        self.cap = cap
        self.stride = 1
        self.seen = 0
        self.kept = []
        self.n_kept = 0

    def add(self, values) -> None:
        values = np.asarray(values, dtype=float)
        first = (-self.seen) % self.stride  # index in ``values`` of the next value on the stride's grid
        take = values[first::self.stride]
        self.seen += values.size
        if take.size:
            self.kept.append(take)
            self.n_kept += take.size
        while self.n_kept > self.cap:  # every other one, and the stride doubles
            allv = np.concatenate(self.kept)[::2]
            self.kept, self.n_kept, self.stride = [allv], allv.size, self.stride * 2

    def median(self):
        return float(np.median(np.concatenate(self.kept))) if self.n_kept else None


def chunks(path, columns):
    """``(t, {name: column})`` per chunk of ``path`` for the named columns (``time`` first)."""
    names = ["time", *[c for c in columns if c != "time"]]
    for block in si_chunks(path, names):
        yield block[:, 0], {n: block[:, i] for i, n in enumerate(names)}


def decimated(path, columns, target: int = 2000, derived=None) -> dict:
    """``{column: (t, y)}``: every row when the run has at most ``2 target`` rows, else per bucket of rows its
    minimum and its maximum in time order (what a figure of ``target`` pixels can show, peaks kept).

    ``derived`` maps more names to ``(input columns, function of those columns)``, e.g. a difference.
    """
    derived = dict(derived or {})
    n = count_rows(path)
    bucket = max(1, math.ceil(n / target)) if n > 2 * target else 1
    inputs = [c for c in columns if c != "time"]
    for needs, _ in derived.values():
        inputs += [c for c in needs if c not in inputs]
    names = ["time", *inputs]
    signals = {c: ((c,), None) for c in columns if c != "time"}
    signals.update(derived)
    parts = {c: ([], []) for c in signals}
    rows = bucket * max(1, 65536 // bucket)  # whole buckets per chunk
    for block in si_chunks(path, names, rows=rows):
        t = block[:, 0]
        for c, (needs, fn) in signals.items():
            args = [block[:, names.index(x)] for x in needs]
            x, y = _envelope(t, args[0] if fn is None else fn(*args), bucket)
            parts[c][0].append(x)
            parts[c][1].append(y)
    return {c: (np.concatenate(xs) if xs else np.empty(0), np.concatenate(ys) if ys else np.empty(0))
            for c, (xs, ys) in parts.items()}


def _envelope(t, y, bucket: int):
    if bucket == 1:
        return t, y
    n_full = (len(y) // bucket) * bucket
    out_t, out_y = [], []
    if n_full:
        yb = y[:n_full].reshape(-1, bucket)
        tb = t[:n_full].reshape(-1, bucket)
        lo, hi = yb.argmin(axis=1), yb.argmax(axis=1)
        first, second = np.minimum(lo, hi), np.maximum(lo, hi)
        rows = np.arange(yb.shape[0])
        out_t.append(np.column_stack((tb[rows, first], tb[rows, second])).ravel())
        out_y.append(np.column_stack((yb[rows, first], yb[rows, second])).ravel())
    if n_full < len(y):
        rest_t, rest_y = t[n_full:], y[n_full:]
        idx = sorted({int(rest_y.argmin()), int(rest_y.argmax())})
        out_t.append(rest_t[idx])
        out_y.append(rest_y[idx])
    return np.concatenate(out_t), np.concatenate(out_y)


def strided(path, columns, max_points: int = 20000) -> tuple:
    """``(t, {column: values})`` of every k-th row, ``k`` the smallest that keeps at most ``max_points`` rows
    (for scatter plots of one signal against another, where a min/max envelope would mismatch the pairs)."""
    n = count_rows(path)
    k = max(1, math.ceil(n / max_points))
    ts, parts, seen = [], {c: [] for c in columns}, 0
    for t, cols in chunks(path, columns):
        first = (-seen) % k
        ts.append(t[first::k])
        for c in columns:
            parts[c].append(cols[c][first::k])
        seen += len(t)
    return (np.concatenate(ts) if ts else np.empty(0)), {c: (np.concatenate(v) if v else np.empty(0))
                                                         for c, v in parts.items()}
