"""Streaming results: one row per recorded macro step, written as it is made, and a run summary.

``results.csv`` columns: ``time`` [s], then ``<component>.<port>`` in the
port's unit. Row ``k`` holds, at ``t_k = k h``, the plant and scenario
outputs at ``t_k`` and the observer and controller outputs they produced from
them, i.e. the values applied over ``[t_k, t_k + h)``. Every row reaches the
operating system in one ``os.write`` before the next step starts, so a crash
or a kill loses no completed step. ``summary.json`` records status, time
reached and error.

Formatting a row of 25 floats with ``repr`` (exact round trip) costs about as
much as the MACCEPA plant's step, so two cheaper options exist:

* ``record_every = N``: a row every N steps (decimation);
* ``record_format = "binary"``: ``results.bin``, the CSV header line after a
  magic line, then each row as little-endian float64 (one ``os.write`` per
  row, so just as durable). :func:`read_results` reads both formats.
"""
from __future__ import annotations

import json
import os
import struct
from pathlib import Path

from .errors import OutputError

BINARY_MAGIC = b"sftc-results float64-le\n"
RECORD_FORMATS = ("csv", "binary")
RESULT_FILES = {"csv": "results.csv", "binary": "results.bin"}


class _Recorder:
    """Open ``path``, write the header bytes once; subclasses encode rows."""

    def __init__(self, path: Path, header_bytes: bytes, flush_every: int = 1) -> None:
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            os.write(self._fd, header_bytes)
        except OSError as exc:
            raise OutputError(f"cannot write results to {self.path}: {exc.strerror or exc}; choose a writable "
                              "folder with --out") from None
        self.flush_every = max(1, int(flush_every))
        self._pending = []
        self.rows = 0

    def _write(self, data: bytes) -> None:
        if self.flush_every == 1:
            os.write(self._fd, data)
        else:
            self._pending.append(data)
            if len(self._pending) >= self.flush_every:
                os.write(self._fd, b"".join(self._pending))
                self._pending.clear()
        self.rows += 1

    def close(self) -> None:
        fd, self._fd = self._fd, None
        if fd is not None:
            try:
                if self._pending:
                    os.write(fd, b"".join(self._pending))
                    self._pending.clear()
                os.fsync(fd)
            except OSError:
                pass
            os.close(fd)


class CsvRecorder(_Recorder):
    """Write ``header`` once, then :meth:`row` per step; ``flush_every`` rows per OS write (1 = every row)."""

    def __init__(self, path: Path, header, flush_every: int = 1) -> None:
        super().__init__(path, (",".join(header) + "\n").encode("ascii"), flush_every)

    def row(self, values) -> None:
        self._write((",".join(map(repr, values)) + "\n").encode("ascii"))


class BinaryRecorder(_Recorder):
    """Like :class:`CsvRecorder`, rows as float64 (integers and booleans are exact in float64)."""

    def __init__(self, path: Path, header, flush_every: int = 1) -> None:
        super().__init__(path, BINARY_MAGIC + (",".join(header) + "\n").encode("ascii"), flush_every)
        self._pack = struct.Struct(f"<{len(header)}d").pack

    def row(self, values) -> None:
        self._write(self._pack(*values))


def make_recorder(out_dir: Path, record_format: str, header, flush_every: int = 1):
    """The recorder for ``record_format`` ("csv" or "binary") writing ``out_dir/results.{csv,bin}``."""
    cls = BinaryRecorder if record_format == "binary" else CsvRecorder
    return cls(Path(out_dir) / RESULT_FILES[record_format], header, flush_every)


def read_results(path) -> tuple:
    """``(columns, array)`` of a ``results.csv`` or ``results.bin`` (a partial last row of a killed run is dropped)."""
    import numpy as np

    path = Path(path)
    if not path.is_file():
        raise OutputError(f"{path}: no results here; run a scenario first (python -m orchestrator run SCENARIO --out DIR)")
    with open(path, "rb") as f:
        first = f.readline()
        if first == BINARY_MAGIC:
            columns = f.readline().decode("ascii").strip().split(",")
            raw = f.read()
            n = len(raw) // (8 * len(columns))
            data = np.frombuffer(raw[:n * 8 * len(columns)], dtype="<f8").reshape(n, len(columns))
            return columns, data.copy()
    columns = first.decode("ascii").strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return columns, data


def write_summary(path: Path, summary: dict) -> None:
    """Write ``summary.json`` atomically (a temporary file renamed over the old one)."""
    path = Path(path)
    tmp = path.with_suffix(".json.tmp")
    try:
        tmp.write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        pass
