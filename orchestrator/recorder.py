"""Streaming results: one CSV row per macro step, flushed as it is written, and a run summary.

``results.csv`` columns: ``time`` [s], then ``<component>.<port>`` in the
port's unit. Row ``k`` holds, at ``t_k = k h``, the plant and scenario
outputs at ``t_k`` and the observer and controller outputs they produced from
them, i.e. the values applied over ``[t_k, t_k + h)``. Every row reaches the
operating system before the next step starts, so a crash or a kill loses no
completed step. ``summary.json`` records status, time reached and error.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

from .errors import OutputError


class CsvRecorder:
    """Write ``header`` once, then :meth:`row` per step; ``flush_every`` rows per OS write (1 = every row)."""

    def __init__(self, path: Path, header, flush_every: int = 1) -> None:
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._f = open(self.path, "w", encoding="ascii", newline="\n", buffering=1 << 16)
            self._f.write(",".join(header) + "\n")
            self._f.flush()
        except OSError as exc:
            raise OutputError(f"cannot write results to {self.path}: {exc.strerror or exc}; choose a writable "
                              "folder with --out") from None
        self.flush_every = max(1, int(flush_every))
        self._pending = 0
        self.rows = 0

    def row(self, values) -> None:
        f = self._f
        f.write(",".join(map(repr, values)))
        f.write("\n")
        self.rows += 1
        self._pending += 1
        if self._pending >= self.flush_every:
            f.flush()
            self._pending = 0

    def close(self) -> None:
        f, self._f = self._f, None
        if f is not None:
            try:
                f.flush()
                os.fsync(f.fileno())
            except OSError:
                pass
            f.close()


def write_summary(path: Path, summary: dict) -> None:
    """Write ``summary.json`` atomically (a temporary file renamed over the old one)."""
    path = Path(path)
    tmp = path.with_suffix(".json.tmp")
    try:
        tmp.write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        pass
