"""Streaming results: rows written as the run goes, as CSV (default) or as an Apache Arrow IPC stream.

``results.csv`` columns: ``time`` [s], then ``<component>.<port>`` in the
port's unit (with ``csv_units``, a second header row names each column's unit). Row ``k`` holds, at ``t_k = k h``, the plant and scenario
outputs at ``t_k`` and the observer and controller outputs they produced from
them, i.e. the values applied over ``[t_k, t_k + h)``. ``summary.json``
records status, time reached and error.

What survives a failure: every row reaches the operating system in one
``write(2)`` of whole rows before the next step starts (``flush_every = 1``),
so a crash, Ctrl-C or SIGKILL of the process loses no completed step and
leaves no partial row (a kill cannot split a single write to a regular file).
If a write fails (disk full, I/O error), the file is truncated back to the
last complete row before the error is raised, so a partial row can never be
mistaken for data. Only a power loss can cut the last row; the readers
(:mod:`.results_io`) drop a partial last row.

``record_format = "arrow"`` writes ``results.arrows``, an Arrow IPC stream
(typed columns: Real float64, Integer int32, Boolean bool; each field's
metadata holds its unit) that pandas, polars, DuckDB and MATLAB read. Rows
are gathered into record batches of at most 100 ms of simulated time
(:func:`batch_rows`), each written with one ``write(2)`` like a CSV row, so a
kill loses at most the last 100 ms and never leaves half a batch; the
end-of-stream marker is written at close. Formatting a CSV row costs about as
much as the MACCEPA plant's step; an Arrow batch costs a fraction of that
per row (``benchmarks/bench_recording.py``). ``record_every = N`` writes a row
every N steps in either format.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

from ..errors import OutputError
from .run_folder import write_summary  # noqa: F401  (kept importable from here)

RECORD_FORMATS = ("csv", "arrow")
RESULT_FILES = {"csv": "results.csv", "arrow": "results.arrows"}
#: the longest span of simulated time [s] a kill may lose from an Arrow stream
ARROW_BATCH_SPAN = 0.1
_ARROW_EOS = b"\xff\xff\xff\xff\x00\x00\x00\x00"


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

    def _trailer(self) -> bytes:
        return b""

    def close(self) -> None:
        """Write what is pending and the trailer (errors ignored: the file keeps its complete rows), sync, close."""
        if self._fd is None:
            return
        self._settle_inflight()
        try:
            self.flush()
            trailer = self._trailer()
            if trailer:
                self._write_all(trailer, 0)
        except OSError:
            pass
        fd, self._fd = self._fd, None
        try:
            os.fsync(fd)
        except OSError:
            pass
        os.close(fd)


class CsvText(str):
    """A String (or a Binary's hex) in a CSV row: its ``repr`` is the text, quoted as CSV quotes it where needed."""

    def __repr__(self) -> str:
        return '"' + self.replace('"', '""') + '"' if any(ch in self for ch in ',"\n\r') else str(self)


def text_columns(types, record_format: str) -> dict:
    """{column index (after time): converter} for the String and Binary columns of ``types`` (one per recorded
    column): CSV gets :class:`CsvText` (a Binary as hex), Arrow the str and the bytes as they are."""
    if record_format == "arrow":
        return {}
    return {j: (lambda x: CsvText(x.hex())) if t == "Binary" else CsvText
            for j, t in enumerate(types) if t in ("String", "Binary")}


class CsvRecorder(_Recorder):
    """Write ``header`` once (and ``units``, if given, as a second header row: ``1`` for none), then :meth:`row`
    per step as comma-separated ``repr`` values (UTF-8)."""

    def __init__(self, path: Path, header, flush_every: int = 1, units=None) -> None:
        # a name with a comma or a quote (a Modelica array element such as ``plant.x[1,2]``) quoted as RFC 4180
        head = (",".join(repr(CsvText(name)) for name in header) + "\n").encode("utf-8")
        if units is not None:
            head += (",".join(repr(CsvText(u or "1")) for u in units) + "\n").encode("utf-8")
        super().__init__(path, head, flush_every)

    def row(self, values) -> None:
        self._write((",".join(map(repr, values)) + "\n").encode("utf-8"))

    def room(self) -> int:
        """Rows the stepping core may gather before this recorder writes (:mod:`.core`)."""
        return self.flush_every - len(self._pending)

    def add_block(self, block, int_columns) -> None:
        """The stepping core's rows (a 2-D float64 array), each as :meth:`row` writes it (``int_columns``: the
        Integer and Boolean columns, written as integers)."""
        for values in block.tolist():
            for j in int_columns:
                values[j] = int(values[j])
            self.row(values)


def arrow_schema(header, types=None, units=None):
    """The Arrow schema of the results: ``time`` float64, then each column by its FMI type, its unit in the metadata."""
    import pyarrow as pa

    kinds = {"Real": pa.float64(), "Integer": pa.int32(), "Boolean": pa.bool_(), "Float32": pa.float32(),
             "Int8": pa.int8(), "UInt8": pa.uint8(), "Int16": pa.int16(), "UInt16": pa.uint16(), "UInt32": pa.uint32(),
             "Int64": pa.int64(), "UInt64": pa.uint64(), "Enumeration": pa.int64(), "String": pa.string(),
             "Binary": pa.binary()}
    types = types or ["Real"] * len(header)
    units = units or [""] * len(header)
    fields = [pa.field(name, kinds[t], nullable=False, metadata={"unit": u or ""})
              for name, t, u in zip(header, types, units)]
    return pa.schema(fields, metadata={"format": "sftc-cosim results", "version": "1"})


class ArrowRecorder(_Recorder):
    """Rows gathered into record batches of ``batch`` rows, each batch written as one IPC message, one write."""

    def __init__(self, path: Path, header, types=None, units=None, batch: int = 100) -> None:
        import numpy as np
        import pyarrow as pa

        self._np, self._pa = np, pa
        self.schema = arrow_schema(header, types, units)
        self._casts = [None if f.type == pa.float64() else (np.int32 if f.type == pa.int32() else np.bool_)
                       for f in self.schema]
        #: every column exact as a float64 (Real, Integer, Boolean): the fast path; else column by column
        self._floats = all(f.type in (pa.float64(), pa.int32(), pa.bool_()) for f in self.schema)
        self.batch = max(1, int(batch))
        self._rows = []
        #: the IPC metadata of a full batch, once checked (:meth:`_write_batch`)
        self._metadata = None
        #: ``(first, end, cast)``: the columns in runs of float64 ones (cast None) and single others
        self._runs = []
        for j, cast in enumerate(self._casts):
            if cast is None and self._runs and self._runs[-1][2] is None and self._runs[-1][1] == j:
                self._runs[-1] = (self._runs[-1][0], j + 1, None)
            else:
                self._runs.append((j, j + 1, cast))
        super().__init__(path, self.schema.serialize().to_pybytes(), 1)

    def row(self, values) -> None:
        rows = self._rows
        rows.append(values)
        if len(rows) >= self.batch:
            self.flush()

    def room(self) -> int:
        """Rows the stepping core may gather before this recorder writes a batch (:mod:`.core`)."""
        return self.batch - len(self._rows)

    def add_block(self, block, int_columns=()) -> None:
        """The stepping core's rows (a 2-D float64 array): the batches :meth:`row` would write."""
        if not self._rows and len(block) == self.batch:
            self._write_batch(block.T.copy(), len(block))
            return
        self._rows.extend(block.tolist())
        if len(self._rows) >= self.batch:
            self.flush()

    def flush(self) -> None:
        """Write the gathered rows as one record batch (one ``os.write``)."""
        rows = self._rows
        if not rows:
            return
        np, pa = self._np, self._pa
        n = len(rows)
        if self._floats:
            table = np.array(rows, dtype=np.float64).T.copy()
            rows.clear()
            self._write_batch(table, n)
            return
        # FMI 3.0's other types: each column as its Arrow type (64-bit integers exact, text, bytes)
        arrays = [pa.array([bool(x) for x in col] if f.type == pa.bool_() else list(col), type=f.type)
                  for col, f in zip(zip(*rows), self.schema)]
        rows.clear()
        self._write_all(pa.record_batch(arrays, schema=self.schema).serialize().to_pybytes(), n)

    def _write_batch(self, table, n: int) -> None:
        """``table``: one float64 row per column (every column Real, Integer or Boolean). A full batch after the
        first is written as the first one's IPC metadata (the same for every batch of ``batch`` rows) and its
        columns' bytes (:meth:`_body`), checked once to be the bytes pyarrow writes; other batches through pyarrow,
        each column from its buffer (``pa.array``'s first call imports pandas, a second)."""
        body = self._body(table)
        if n == self.batch and self._metadata is not None:
            self._write_all(self._metadata + body, n)
            return
        np, pa = self._np, self._pa
        arrays = []
        for col, cast, field in zip(table, self._casts, self.schema):
            if cast is np.bool_:
                data = np.packbits(col != 0.0, bitorder="little")
            else:
                data = np.ascontiguousarray(col if cast is None else col.astype(cast))
            arrays.append(pa.Array.from_buffers(field.type, n, [None, pa.py_buffer(data)]))
        data = pa.record_batch(arrays, schema=self.schema).serialize().to_pybytes()
        if n == self.batch and self._metadata is None and data.endswith(body):
            self._metadata = data[:len(data) - len(body)]
        self._write_all(data, n)

    def _body(self, table) -> bytes:
        """The IPC body of ``table``'s columns: each column's values (Boolean bit-packed), padded to 8 bytes."""
        np = self._np
        parts = []
        for first, end, cast in self._runs:  # consecutive float64 columns: one slice of the table's bytes
            if cast is None:
                data = table[first:end].tobytes()
            elif cast is np.bool_:
                data = np.packbits(table[first] != 0.0, bitorder="little").tobytes()
            else:
                data = table[first].astype(cast).tobytes()
            parts.append(data + bytes(-len(data) % 8))
        return b"".join(parts)

    def _trailer(self) -> bytes:
        return _ARROW_EOS


def batch_rows(step: float, record_every: int = 1, span: float = ARROW_BATCH_SPAN) -> int:
    """Rows per Arrow batch so that a batch spans at most ``span`` [s] of simulated time (at least one row)."""
    return max(1, int(math.floor(span / (step * record_every) + 1e-9)))


def make_recorder(out_dir: Path, record_format: str, header, flush_every: int = 1, types=None, units=None,
                  batch: int = 100, csv_units: bool = False):
    """The recorder for ``record_format`` ("csv" or "arrow") writing ``out_dir/results.{csv,arrows}``; a CSV
    carries a second header row of ``units`` with ``csv_units``."""
    path = Path(out_dir) / RESULT_FILES[record_format]
    if record_format == "arrow":
        return ArrowRecorder(path, header, types, units, batch)
    return CsvRecorder(path, header, flush_every, units if csv_units else None)
