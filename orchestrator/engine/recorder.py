"""Streaming results: one row per recorded macro step, written as it is made, and a run summary.

``results.csv`` columns: ``time`` [s], then ``<component>.<port>`` in the
port's unit. Row ``k`` holds, at ``t_k = k h``, the plant and scenario
outputs at ``t_k`` and the observer and controller outputs they produced from
them, i.e. the values applied over ``[t_k, t_k + h)``. ``summary.json``
records status, time reached and error.

What survives a failure: every row reaches the operating system in one
``write(2)`` of whole rows before the next step starts (``flush_every = 1``),
so a crash, Ctrl-C or SIGKILL of the process loses no completed step and
leaves no partial row (a kill cannot split a single write to a regular file).
If a write fails (disk full, I/O error), the file is truncated back to the
last complete row before the error is raised, so a partial row can never be
mistaken for data. Only a power loss can cut the last row; :func:`read_results`
drops a partial last row.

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

from ..errors import OutputError

BINARY_MAGIC = b"sftc-results float64-le\n"
RECORD_FORMATS = ("csv", "binary")
RESULT_FILES = {"csv": "results.csv", "binary": "results.bin"}


class _Recorder:
    """Open ``path``, write the header bytes once; subclasses encode rows.

    ``flush_every`` rows go out per OS write (1 = every row); ``rows`` counts the
    data rows that reached the file, ``committed`` its bytes of complete rows.
    """

    def __init__(self, path: Path, header_bytes: bytes, flush_every: int = 1) -> None:
        self.path = Path(path)
        self._fd = None
        self.committed = 0
        self.rows = 0
        self._inflight = None
        self._pending = []
        self.flush_every = max(1, int(flush_every))
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            self._write_all(header_bytes, 0)
        except OSError as exc:
            self.close()
            raise OutputError(f"cannot write results to {self.path}: {exc.strerror or exc}; choose a writable "
                              "folder with --out (and free space)") from None

    def _write(self, data: bytes) -> None:
        if self.flush_every == 1:
            self._write_all(data, 1)
        else:
            self._pending.append(data)
            if len(self._pending) >= self.flush_every:
                self.flush()

    def flush(self) -> None:
        """Write the pending rows in one ``os.write`` (looping only on a short write)."""
        pending = self._pending
        if pending:
            n = len(pending)
            data = b"".join(pending)
            pending.clear()
            self._write_all(data, n)

    def _write_all(self, data: bytes, n_rows: int) -> None:
        fd = self._fd
        # a Ctrl-C can land between the write and the bookkeeping below: close() settles it from the file size
        self._inflight = (self.committed + len(data), self.rows + n_rows)  # (bytes, rows) once written
        written = os.write(fd, data)  # one system call per row in the normal case
        try:
            if written < len(data):
                view = memoryview(data)[written:]
                while view:
                    view = view[os.write(fd, view):]
        except OSError:
            self._inflight = None
            self._roll_back()
            raise
        self.committed += len(data)
        self.rows += n_rows
        self._inflight = None

    def _settle_inflight(self) -> None:
        """Count a write that reached the file but not the bookkeeping; drop a partial one."""
        inflight, self._inflight = self._inflight, None
        if inflight is None:
            return
        try:
            size = os.fstat(self._fd).st_size
        except OSError:
            return
        if size == inflight[0]:
            self.committed, self.rows = inflight
        elif size != self.committed:
            self._roll_back()

    def _roll_back(self) -> None:
        """Drop a partial row so the file ends with the last complete one."""
        try:
            os.ftruncate(self._fd, self.committed)
            os.lseek(self._fd, self.committed, os.SEEK_SET)
        except OSError:
            pass

    def close(self) -> None:
        """Write what is pending (errors ignored: the file keeps its complete rows), sync and close."""
        if self._fd is None:
            return
        self._settle_inflight()
        try:
            self.flush()
        except OSError:
            pass
        fd, self._fd = self._fd, None
        try:
            os.fsync(fd)
        except OSError:
            pass
        os.close(fd)


class CsvRecorder(_Recorder):
    """Write ``header`` once, then :meth:`row` per step as comma-separated ``repr`` values."""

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


def results_in(run_dir, min_rows: int = 2, purpose: str = "no metrics") -> tuple:
    """``(path, columns, array)`` of a run folder's ``results.csv``, or its ``results.bin`` when the run
    recorded binary; :class:`OutputError` (ending with ``purpose``) if it holds fewer than ``min_rows`` rows."""
    run_dir = Path(run_dir)
    path = run_dir / RESULT_FILES["csv"]
    if not path.is_file() and (run_dir / RESULT_FILES["binary"]).is_file():
        path = run_dir / RESULT_FILES["binary"]
    columns, data = read_results(path)
    if data.shape[0] < min_rows:
        raise OutputError(f"{path}: fewer than {'two' if min_rows == 2 else min_rows} rows; {purpose}")
    return path, columns, data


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
        body = f.read()
    columns = first.decode("ascii").strip().split(",")
    if body and not body.endswith(b"\n"):
        body = body[:body.rfind(b"\n") + 1]
    data = np.loadtxt(body.decode("ascii").splitlines(), delimiter=",", ndmin=2) if body else np.empty((0, len(columns)))
    return columns, data


def write_summary(path: Path, summary: dict) -> None:
    """Write ``summary.json`` atomically (a temporary file renamed over the old one).

    On a full disk the temporary file cannot be created; then the old summary is
    overwritten in place (truncating it frees its blocks first). Never raises.
    """
    path = Path(path)
    tmp = path.with_suffix(".json.tmp")
    text = json.dumps(summary, indent=2, sort_keys=True) + "\n"
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        try:
            tmp.unlink(missing_ok=True)
            path.write_text(text, encoding="utf-8")
        except OSError:
            pass
