"""Reading a run's results, whole or in bounded chunks: ``results.csv`` and ``results.arrows``; Parquet export.

:func:`results_in` finds the file a run folder's own run wrote (its
``summary.json`` names it). :func:`iter_chunks` yields the rows in blocks of at
most ``rows`` rows, so metrics, figures, campaigns and reports read a 10-hour
log in the memory of a few seconds of it. :func:`read_results` reads a whole
file (small runs, tests). A partial last row (CSV) or batch (Arrow stream of a
killed run) is dropped. :func:`export_parquet` converts either format to
Parquet chunk by chunk (one row group per chunk).

The retired binary format ``results.bin`` is refused with the way to the
replacement (``--record-format arrow``).
"""
from __future__ import annotations

import contextlib
import csv
import json
import struct
from pathlib import Path

from ..errors import OutputError

CHUNK_ROWS = 65536
CSV_BLOCK = 1 << 19  # bytes read per CSV block (512 KiB: parsing one costs a few MiB, not tens)
_FILES = ("results.csv", "results.arrows")
_RETIRED = ("results.bin is the retired binary format, which this version no longer reads; run the scenario again "
            "with --record-format arrow (results.arrows, read by pandas, polars and DuckDB) or csv")


def _no_results(path) -> OutputError:
    return OutputError(f"{path}: no results here; run a scenario first (python -m orchestrator run SCENARIO --out DIR)")


def results_in(run_dir, min_rows: int = 2, purpose: str = "no metrics") -> Path:
    """The results file the run in ``run_dir`` wrote; :class:`OutputError` (ending with ``purpose``) if it holds
    fewer than ``min_rows`` rows or the folder has none."""
    run_dir = Path(run_dir)
    path = _results_file(run_dir)
    if path is None:
        if (run_dir / "results.bin").is_file():
            raise OutputError(f"{run_dir / 'results.bin'}: {_RETIRED}")
        raise _no_results(run_dir)
    if count_rows(path, stop_at=min_rows) < min_rows:
        raise OutputError(f"{path}: fewer than {'two' if min_rows == 2 else min_rows} rows; {purpose}")
    return path


def _results_file(run_dir: Path) -> Path | None:
    """The results file the summary names (in ``run_dir``), else the first of the folder's; None if none."""
    try:
        named = json.loads((run_dir / "summary.json").read_text(encoding="utf-8")).get("results")
    except (OSError, ValueError, AttributeError):
        named = None
    if named and Path(named).name in _FILES:
        return run_dir / Path(named).name  # the folder may have moved since the run: its own copy
    return next((run_dir / f for f in _FILES if (run_dir / f).is_file()), None)


@contextlib.contextmanager
def readable(run_dir):
    """Reading the results of ``run_dir`` inside the block: a file that is not what it says (random bytes, a text
    cell, an Arrow stream cut short) raises one :class:`OutputError` naming it, not the reader's own error."""
    try:
        yield
    except (ValueError, EOFError, KeyError, struct.error) as exc:  # UnicodeDecodeError, ArrowInvalid: ValueErrors
        path = _results_file(Path(run_dir)) or run_dir
        reason = " ".join(str(exc.args[0] if isinstance(exc, KeyError) and exc.args else exc).split())
        reason = reason.encode("ascii", "backslashreplace").decode()[:200]  # a header of random bytes, printable
        raise OutputError(f"{path}: not readable as a results file ({type(exc).__name__}: {reason}); it is damaged "
                          "or not written by a run: run the scenario again into this folder with --overwrite") from None


def _kind(path: Path) -> str:
    if not path.is_file():
        raise _no_results(path)
    with open(path, "rb") as f:
        head = f.read(8)
    if path.suffix == ".bin" or head.startswith(b"sftc-res"):
        raise OutputError(f"{path}: {_RETIRED}")
    if head[:4] == b"\xff\xff\xff\xff":
        return "arrow"
    return "csv"


def columns_of(path) -> list:
    """The column names of a results file."""
    path = Path(path)
    if _kind(path) == "arrow":
        import pyarrow.ipc as ipc

        with open(path, "rb") as f:
            return list(ipc.open_stream(f).schema.names)
    with open(path, "rb") as f:
        return _header(f.readline())


def _header(line: bytes) -> list:
    """The column names of a CSV header line (UTF-8; a name holding a comma or a quote is quoted, RFC 4180)."""
    return next(csv.reader([line.decode("utf-8").rstrip("\r\n")]))


def _is_units_row(line: bytes) -> bool:
    """Whether the CSV's second line is a row of units (``--csv-units``: ``s,rad,...``), not the first data row."""
    first = line.split(b",", 1)[0].strip()
    try:
        float(first)
    except ValueError:
        return bool(first) and line.endswith(b"\n")
    return False


def _csv_blocks(path: Path):
    """The CSV's header columns, then blocks of complete lines (bytes); a second header row of units is skipped."""
    with open(path, "rb") as f:
        yield _header(f.readline())
        rest = f.readline()
        if _is_units_row(rest):
            rest = b""
        while True:
            block = f.read(CSV_BLOCK)
            if not block:
                break
            block = rest + block
            cut = block.rfind(b"\n") + 1
            rest = block[cut:]
            if cut:
                yield block[:cut]
        # rest: a partial last line (a killed run or a power loss): dropped


def _arrow_batches(path: Path):
    """The stream's column names, then its record batches; a cut last batch (killed run) ends the stream."""
    import pyarrow.ipc as ipc

    with open(path, "rb") as f:
        reader = ipc.open_stream(f)
        yield list(reader.schema.names)
        while True:
            try:
                batch = reader.read_next_batch()
            except StopIteration:
                return
            except OSError:  # "Expected to be able to read N bytes": the batch a kill cut short
                return
            yield batch


def iter_chunks(path, columns=None, rows: int = CHUNK_ROWS):
    """Blocks of at most ``rows`` rows of ``columns`` (default all) as float64 arrays ``(n, len(columns))``."""
    import numpy as np

    path = Path(path)
    kind = _kind(path)
    source = _arrow_batches(path) if kind == "arrow" else _csv_blocks(path)
    names = next(source)
    wanted = list(names) if columns is None else list(columns)
    missing = [c for c in wanted if c not in names]
    if missing:
        raise KeyError(f"{path}: column(s) {', '.join(missing)} not recorded; recorded: {', '.join(names)}")
    idx = [names.index(c) for c in wanted]
    pending, n_pending = [], 0
    for part in source:
        if kind == "arrow":
            block = np.column_stack([part.column(i).to_numpy(zero_copy_only=False).astype(np.float64, copy=False)
                                     for i in idx]) \
                if part.num_rows else np.empty((0, len(idx)))
        else:
            lines = part.decode("ascii").splitlines()
            block = np.loadtxt(lines, delimiter=",", ndmin=2, usecols=idx) if lines else np.empty((0, len(idx)))
        while block.shape[0]:
            take = block[: rows - n_pending]
            block = block[take.shape[0]:]
            pending.append(take)
            n_pending += take.shape[0]
            if n_pending == rows:
                yield np.concatenate(pending) if len(pending) > 1 else pending[0]
                pending, n_pending = [], 0
    if n_pending:
        yield np.concatenate(pending) if len(pending) > 1 else pending[0]


def count_rows(path, stop_at: int | None = None) -> int:
    """Rows in a results file (reading stops once ``stop_at`` are counted)."""
    path = Path(path)
    n = 0
    if _kind(path) == "arrow":
        source = _arrow_batches(path)
        next(source)
        for batch in source:
            n += batch.num_rows
            if stop_at is not None and n >= stop_at:
                break
        return n
    source = _csv_blocks(path)
    next(source)
    for block in source:
        n += block.count(b"\n")
        if stop_at is not None and n >= stop_at:
            break
    return n


def read_results(path) -> tuple:
    """``(columns, array)`` of a whole ``results.csv`` or ``results.arrows`` (for runs that fit in memory)."""
    import numpy as np

    path = Path(path)
    columns = columns_of(path)
    chunks = list(iter_chunks(path))
    data = np.concatenate(chunks) if chunks else np.empty((0, len(columns)))
    return columns, data


def _arrow_tables(path: Path, rows: int):
    """The stream's schema, then tables of about ``rows`` rows made of its batches."""
    import pyarrow as pa

    source = _arrow_batches(path)
    next(source)
    import pyarrow.ipc as ipc

    with open(path, "rb") as f:
        schema = ipc.open_stream(f).schema
    yield schema
    gathered, n = [], 0
    for batch in source:
        gathered.append(batch)
        n += batch.num_rows
        if n >= rows:
            yield pa.Table.from_batches(gathered, schema=schema)
            gathered, n = [], 0
    if gathered:
        yield pa.Table.from_batches(gathered, schema=schema)


def export_parquet(path, out=None, rows: int = CHUNK_ROWS) -> Path:
    """Write the results file ``path`` as Parquet (``out``, default ``results.parquet`` beside it), one row group
    of at most about ``rows`` rows at a time (the memory of one chunk)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    out = Path(out) if out is not None else path.with_name("results.parquet")
    if _kind(path) == "arrow":
        tables = _arrow_tables(path, rows)
        schema = next(tables)
    else:
        names = columns_of(path)
        schema = pa.schema([pa.field(n, pa.float64()) for n in names])
        tables = (pa.Table.from_arrays([pa.array(block[:, i]) for i in range(len(names))], schema=schema)
                  for block in iter_chunks(path, rows=rows))
    try:
        with pq.ParquetWriter(out, schema) as writer:
            for table in tables:
                writer.write_table(table)
    except OSError as exc:
        raise OutputError(f"cannot write {out}: {exc}; choose a writable folder") from None
    return out
