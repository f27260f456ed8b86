"""What one run of the master writes about itself: ``summary.json``, the results file, its clocks and how it ended.

:class:`RunRecord` opens the recorder and writes the first ``summary.json``
(status ``running``) before any FMU is instantiated; the master's stepping
loops leave the step count and time they reached in it (once, when they
end); :meth:`RunRecord.close` writes the final summary whatever happened. A
failure is recorded by :meth:`~RunRecord.failed`, :meth:`~RunRecord.interrupted`
or :meth:`~RunRecord.output_failed` with the time reached.
"""
from __future__ import annotations

import hashlib
import operator
import os
import platform
import time as _time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from ..errors import Interrupted, OutputError
from . import breadcrumb
from .profiling import StepProfile
from .recorder import RESULT_FILES, batch_rows, make_recorder, text_columns
from .run_folder import results_folder, write_summary  # noqa: F401  (results_folder: the master's import)


@dataclass
class RunResult:
    """Where a run wrote its results and how it went."""

    out_dir: Path
    results: Path
    summary: dict

    @property
    def real_time_factor(self) -> float:
        return self.summary["real_time_factor"]


def _unit(v) -> str:
    """A Real variable's unit (its own or its declared type's), '' for others."""
    declared = getattr(v, "declaredType", None)
    return (v.unit or (declared.unit if declared is not None else None) or "") if v.type == "Real" else ""


PACKAGES = ("sftc-cosim", "numpy", "scipy", "filterpy", "fmpy", "pythonfmu", "lxml")
_HASHES: dict = {}  # (path, size, mtime_ns) -> SHA-256: a sweep hashes each FMU file once per process


def _sha256(path: Path) -> str:
    st = path.stat()
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _HASHES:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        _HASHES[key] = h.hexdigest()
    return _HASHES[key]


def _json_value(v):
    return v if isinstance(v, (bool, int, float, str)) or v is None else str(v)


def provenance(master) -> dict:
    """What makes a run reproducible, for ``summary.json``: every parameter the scenario sets (value in the
    port's SI unit, where it came from), the ``--set`` overrides as given, every FMU file with its
    SHA-256, and the versions of Python and the packages that ran."""
    sc = master.scenario
    parameters, overrides = {}, []
    for component, table in sc.parameters.items():
        for name, pv in table.items():
            if name not in master.parameters.get(component, {}):
                continue  # left out: a --fmu swap that does not declare it (summary["notes"] says so)
            value = master.parameters[component][name]
            parameters.setdefault(component, {})[name] = {"value": _json_value(value), "origin": pv.origin}
            if pv.origin.startswith("--set "):
                overrides.append(pv.origin[len("--set "):])
    fmus = {}
    for c in master.components:
        path = Path(master.fmus[c].path)
        fmus[c] = {"path": str(path.resolve()), "sha256": _sha256(path) if path.is_file() else None,
                   "model": master.fmus[c].md.modelName, "fmi_version": str(master.fmus[c].md.fmiVersion)}
    packages = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = None
    return {"overrides": overrides, "parameters": parameters, "fmus": fmus, "packages": packages,
            "seed": sc.seed}


class RunRecord:
    """The results file, ``summary.json``, the profile and the clocks of one run of ``master``."""

    def __init__(self, master, out_dir: Path, columns, record_idx, flush_every: int, profile: bool) -> None:
        sc = master.scenario
        self.out_dir = out_dir
        self.results = out_dir / RESULT_FILES[sc.record_format]
        self.summary = {
            "scenario": str(sc.path), "system": str(master.system.path), "algorithm": sc.algorithm,
            "step": sc.step, "start_time": sc.start_time, "stop_time": sc.stop_time, "status": "running",
            "pid": os.getpid(), "supervised": bool(os.environ.get(breadcrumb.ENV)),
            "time_reached": sc.start_time, "steps": 0, "results": str(self.results),
            "record_every": sc.record_every, "record_format": sc.record_format,
            "order": list(master.samplers) + list(master.others) if sc.algorithm == "gauss-seidel" else list(master.components),
            **provenance(master),
        }
        write_summary(out_dir / "summary.json", self.summary)
        recorded = list(master.recorded)
        types = ["Real"] + [v.type for _, v in recorded]
        units = ["s"] + [_unit(v) for _, v in recorded]
        self._recorder_args = (out_dir, sc.record_format, columns, flush_every, types, units,
                               batch_rows(sc.step, sc.record_every), getattr(sc, "csv_units", False))
        #: the results file's recorder, from :meth:`open_results` on (inside the run's ``try``)
        self.recorder = None
        #: the recorded values of a signal buffer, as a tuple
        self.record = (operator.itemgetter(*record_idx) if len(record_idx) > 1 else
                       (lambda b: (b[record_idx[0]],)) if record_idx else (lambda b: ()))  # none: the time alone
        texts = text_columns(types[1:], sc.record_format)
        if texts:  # String and Binary columns (FMI 3.0 FMUs of other tools): converted for the file
            plain = self.record
            self.record = lambda b: tuple(texts[j](x) if j in texts else x for j, x in enumerate(plain(b)))
        self.timer = StepProfile(master.components) if profile else None
        self.bar = None
        self.t0 = sc.start_time
        #: steps done and time reached [s], set by the stepping loops when they end
        self.k = 0
        self.t = sc.start_time
        self.wall0 = self.loop0 = _time.perf_counter()  # reset by start_clock and start_stepping

    def open_results(self) -> None:
        """Create the results file (an :class:`OutputError` is then recorded like any failure of the run)."""
        self.recorder = make_recorder(*self._recorder_args)

    def start_clock(self) -> None:
        """Wall time from here (instantiation included)."""
        self.wall0 = self.loop0 = _time.perf_counter()

    def start_stepping(self, progress: bool, n_steps: int, desc: str) -> None:
        """The stepping loop's clock from here; a progress bar if ``progress``."""
        if progress:
            from tqdm import tqdm

            self.bar = tqdm(total=n_steps, unit="step", mininterval=0.5, desc=desc, leave=False)
        breadcrumb.current().stepping(self.t0, self.summary["step"])
        self.loop0 = _time.perf_counter()

    def completed(self, n_steps: int, h: float) -> None:
        self.k = n_steps
        self.t = self.t0 + n_steps * h
        self.summary["status"] = "completed"

    def failed(self, exc) -> None:
        """A :class:`SimulationError`: the summary names it; the error carries the results file."""
        exc.results = self.results
        self.summary.update(status="failed", error=str(exc), error_type=type(exc).__name__,
                            component=exc.component, signal=exc.signal, failure_time=exc.time)

    def interrupted(self) -> Interrupted:
        """Mark the summary interrupted; the :class:`Interrupted` error to raise (time ``t`` [s] reached)."""
        from ..early_interrupt import reason, signal_name

        t = self.t
        self.summary.update(status="interrupted", error=reason())
        by = "" if signal_name() == "Ctrl-C" else f" ({signal_name()})"
        err = Interrupted(f"interrupted{by} at t = {t:.6g} s; results up to then are in {self.results}", time=t)
        err.results = self.results
        return err

    def output_failed(self, exc: OSError) -> OutputError:
        """Writing the results failed: the summary says so; the :class:`OutputError` to raise."""
        t = self.t
        rows = self.recorder.rows if self.recorder is not None else 0
        msg = (f"writing {self.results} failed at t = {t:.6g} s: {exc.strerror or exc}; the {rows} rows "
               "written before are kept (no partial row); free space or choose another folder with --out")
        self.summary.update(status="failed", error=msg, error_type="OutputError", failure_time=t)
        return OutputError(msg)

    def close(self, fmus) -> None:
        """Stop the clocks, close bar and results file, close every FMU, write the final ``summary.json``."""
        summary = self.summary
        wall_end = _time.perf_counter()
        wall = wall_end - self.wall0
        summary["loop_time"] = wall_end - self.loop0  # the stepping alone (wall_time includes instantiation)
        if self.timer is not None:
            summary["profile"] = self.timer.summary(wall_end - self.loop0, self.k)
        if self.bar is not None:
            self.bar.close()
        if self.recorder is not None:
            self.recorder.close()
        for inst in fmus:
            inst.close()
        t = self.t
        rows = self.recorder.rows if self.recorder is not None else 0
        summary.update(time_reached=t, steps=self.k, rows=rows, wall_time=wall,
                       real_time_factor=wall / max(t - self.t0, 1e-12))
        write_summary(self.out_dir / "summary.json", summary)
