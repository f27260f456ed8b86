"""Input signals from a file: ``run ... --input FILE`` or ``[inputs] file = "..."`` in a scenario.

The file is a table with a ``time`` column (the first column) and one column
per input signal: CSV as FMPy reads it (a header of names, numbers in the
rows), an Arrow IPC file or stream (``.arrow``, ``.arrows``, ``.feather``) or
Parquet (``.parquet``). A column is named

* for a single FMU (``run model.fmu``): the variable's whole name (Modelica
  names hold dots);
* in a system: ``component.variable`` (a component name matches first), or the
  name of a system connector of the ``.ssd`` (a connection whose start is the
  system), which drives every input it is connected to.

Every column must drive an unconnected input: an unknown name is an error
naming it and the closest input. How the values are interpolated between the
samples is :mod:`orchestrator.engine.input_signals` (FMPy's ``Input``,
formula for formula). A run that starts before the first sample or ends after
the last one holds the first or last values there, with one warning.
"""
from __future__ import annotations

import csv
import difflib
from dataclasses import dataclass
from pathlib import Path

from ..errors import ScenarioError, WiringError

ARROW_SUFFIXES = (".arrow", ".arrows", ".feather", ".ipc")


@dataclass
class InputColumn:
    """One column of the file: its ``name``, the ``(component, variable)`` inputs it drives and its samples."""

    name: str
    targets: list
    values: list


@dataclass
class InputTable:
    """The checked input file: ``path``, the sample times and the columns."""

    path: Path
    time: list
    columns: list


def read_table(path: Path) -> tuple:
    """``(names, columns)`` of the file ``path``: the column names (the first is the time) and their values."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: input file not found; give a CSV, Arrow IPC or Parquet file with a time column")
    suffix = path.suffix.lower()
    if suffix == ".parquet" or suffix in ARROW_SUFFIXES:
        try:
            table = _read_arrow(path, suffix)
        except Exception as exc:  # pyarrow's errors name the problem
            raise ScenarioError(f"{path}: not a readable {'Parquet' if suffix == '.parquet' else 'Arrow IPC'} file: "
                                f"{exc}") from None
        return list(table.column_names), [table.column(n).to_pylist() for n in table.column_names]
    return _read_csv(path)


def _read_arrow(path: Path, suffix: str):
    import pyarrow as pa

    if suffix == ".parquet":
        import pyarrow.parquet as pq

        return pq.read_table(path)
    try:
        return pa.ipc.open_file(path).read_all()
    except pa.ArrowInvalid:
        return pa.ipc.open_stream(path).read_all()


def _read_csv(path: Path) -> tuple:
    """FMPy's CSV: a header of (optionally quoted) names, then rows of numbers (``true``/``false`` accepted)."""
    try:
        with open(path, encoding="utf-8", newline="") as f:
            rows = [row for row in csv.reader(f) if row]
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: not a UTF-8 text file; an input table is CSV, Arrow IPC or Parquet") from None
    if len(rows) < 2:
        raise ScenarioError(f"{path}: an input file needs a header line and at least one row of values")
    names = [n.strip().strip('"') for n in rows[0]]
    columns = [[] for _ in names]
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(names):
            raise ScenarioError(f"{path}: line {line}: {len(row)} values for {len(names)} columns")
        for j, text in enumerate(row):
            text = text.strip()
            low = text.lower()
            try:
                columns[j].append(1.0 if low == "true" else 0.0 if low == "false" else float(text))
            except ValueError:
                raise ScenarioError(f"{path}: line {line}: column {names[j]!r}: {text!r} is not a number") from None
    return names, columns


def _candidates(system, fmus: dict, single: bool) -> dict:
    """Column name -> the (component, variable) inputs it may drive."""
    out = {}
    for c, fmu in fmus.items():
        for v in fmu.md.modelVariables:
            if v.causality == "input":
                out[v.name if single else f"{c}.{v.name}"] = [(c, v.name)]
    for name, targets in getattr(system, "inputs", {}).items():
        out.setdefault(name, list(targets))
    return out


def _resolve(name: str, system, fmus: dict, single: bool, candidates: dict):
    """The inputs the column ``name`` drives (a component name matches first), or None."""
    if single:
        return candidates.get(name)
    component, _, variable = name.partition(".")
    if component in fmus and variable in fmus[component].variables:
        v = fmus[component].variables[variable]
        return [(component, v.name)] if v.causality == "input" else None
    return list(system.inputs[name]) if name in getattr(system, "inputs", {}) else None


def load_inputs(path: Path, origin: str, system, fmus: dict, connected: set, single: bool,
                start_time: float, stop_time: float, notes: list) -> InputTable:
    """The checked :class:`InputTable` of ``path`` (given at ``origin``) for ``system`` with ``fmus``; the inputs
    already ``connected`` cannot take a column; a run outside the file's times gets one warning in ``notes``."""
    names, columns = read_table(path)
    if not names or names[0].strip().lower() != "time":
        raise ScenarioError(f"{origin}: {path}: the first column is {names[0] if names else None!r}; an input file "
                            "starts with a 'time' column [s]")
    time = [float(t) for t in columns[0]]
    if any(b < a for a, b in zip(time, time[1:])):
        k = next(i for i, (a, b) in enumerate(zip(time, time[1:])) if b < a)
        raise ScenarioError(f"{origin}: {path}: time goes back from {time[k]} s to {time[k + 1]} s (row {k + 2}); "
                            "sort the rows by time (a repeated time is an event)")
    candidates = _candidates(system, fmus, single)
    table, driven = InputTable(Path(path), time, []), {}
    for name, values in zip(names[1:], columns[1:]):
        targets = _resolve(name, system, fmus, single, candidates)
        if not targets:
            close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.0)
            hint = f"; the closest input is {close[0]!r}" if close else "; it has no inputs"
            raise WiringError(f"{origin}: {path}: column {name!r} names no input of "
                              f"{'the FMU' if single else 'the system'} {system.path.name}{hint}")
        for c, variable in targets:
            if (c, variable) in connected:
                raise WiringError(f"{origin}: {path}: column {name!r} drives {c}.{variable}, which a connection "
                                  "drives already; remove the column or the connection")
            if (c, variable) in driven:
                raise WiringError(f"{origin}: {path}: columns {driven[(c, variable)]!r} and {name!r} both drive "
                                  f"{c}.{variable}; keep one")
            driven[(c, variable)] = name
        if any(x is None for x in values):
            raise ScenarioError(f"{origin}: {path}: column {name!r} has empty values; give a value in every row")
        table.columns.append(InputColumn(name, targets, values))
    outside = [f"starts at {time[0]:g} s, after the start time {start_time:g} s (the first values hold before)"
               if start_time < time[0] else "",
               f"ends at {time[-1]:g} s, before the stop time {stop_time:g} s (the last values hold after)"
               if stop_time > time[-1] else ""]
    outside = [text for text in outside if text]
    if outside:
        notes.append(("warning", f"{origin}: {path} {' and '.join(outside)}"))
    return table
