"""Streaming results: one CSV row per macro step, written as it is produced, and a run summary.

``results.csv`` columns: ``time`` [s], then ``<component>.<port>`` in the
port's unit. Row ``k`` holds, at ``t_k = k h``, the plant and scenario
outputs at ``t_k`` and the observer and controller outputs they produced from
them, i.e. the values applied over ``[t_k, t_k + h)``. ``summary.json``
records status, time reached and error.

What survives a failure: every row reaches the operating system in one
``write(2)`` of whole lines before the next step starts (``flush_every = 1``),
so a crash, Ctrl-C or SIGKILL of the process loses no completed step and
leaves no partial line (a kill cannot split a single write to a regular file).
If a write fails (disk full, I/O error), the file is truncated back to the
last complete line before the error is raised, so a partial row can never be
mistaken for data. Only a power loss can cut the last line; a reader should
drop a last line that does not end with a newline.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

from .errors import OutputError


class CsvRecorder:
    """Write ``header`` once, then :meth:`row` per step; ``flush_every`` rows per OS write (1 = every row).

    ``rows`` counts the data rows that reached the file.
    """

    def __init__(self, path: Path, header, flush_every: int = 1) -> None:
        self.path = Path(path)
        self._fd = None
        self.committed = 0  # bytes of complete lines in the file
        self.rows = 0
        self._pending = []
        self.flush_every = max(1, int(flush_every))
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            self._write((",".join(header) + "\n").encode("ascii"), 0)
        except OSError as exc:
            self.close()
            raise OutputError(f"cannot write results to {self.path}: {exc.strerror or exc}; choose a writable "
                              "folder with --out (and free space)") from None

    def row(self, values) -> None:
        pending = self._pending
        pending.append(",".join(map(repr, values)) + "\n")
        if len(pending) >= self.flush_every:
            self.flush()

    def flush(self) -> None:
        """Write the pending rows in one ``os.write`` (looping only on a short write)."""
        pending = self._pending
        if pending:
            n = len(pending)
            data = "".join(pending).encode("ascii")
            pending.clear()
            self._write(data, n)

    def _write(self, data: bytes, n_rows: int) -> None:
        fd = self._fd
        view = memoryview(data)
        try:
            while view:
                view = view[os.write(fd, view):]
        except OSError:
            try:  # drop the partial line so the file ends with the last complete row
                os.ftruncate(fd, self.committed)
                os.lseek(fd, self.committed, os.SEEK_SET)
            except OSError:
                pass
            raise
        self.committed += len(data)
        self.rows += n_rows

    def close(self) -> None:
        """Write what is pending (errors ignored: the file keeps its complete rows), sync and close."""
        if self._fd is None:
            return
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
