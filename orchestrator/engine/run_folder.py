"""The results folder of a run: which files a run writes, refusing or clearing earlier ones, the summary's first and last word.

A run writes only the files in :data:`RUN_FILES`. :func:`results_folder`
(called by :meth:`Master.run <orchestrator.engine.master.Master.run>`) removes
every earlier one before the run starts, so metrics and plots always come
from the file this run wrote, never from an older run in another record
format. The command line first refuses a folder that holds results unless
``--overwrite`` is given (:func:`refuse_earlier_results`).

One run per folder: :func:`lock_folder` holds an ``flock`` on the folder
itself for as long as the run's process lives (the supervisor's, under
``run``); a second run into it is refused, naming the PID in the first one's
``summary.json``. A folder with a ``summary.json`` in any state holds results
(a run refused at its input leaves one too), so a second ``run`` into it
needs ``--overwrite``.

``summary.json`` is written before anything is loaded (:func:`start_summary`,
status ``running``) and, if the master never took it over -- a Ctrl-C or an
error while the scenario, the FMUs' descriptions or the stability check load
-- ended by :func:`end_summary` with ``failed`` or ``interrupted``.
"""
from __future__ import annotations

import json
import os
import time as _time
from pathlib import Path

from ..errors import OutputError

#: every file a run (and its metrics and figure) writes into its folder; results.bin is the retired binary format
RUN_FILES = ("results.csv", "results.arrows", "results.parquet", "results.bin", "summary.json", "summary.json.tmp",
             "metrics.json", "figure.png")
FINAL_STATUSES = ("completed", "failed", "interrupted")


def earlier_results(out_dir) -> list:
    """The files of :data:`RUN_FILES` that ``out_dir`` holds (sorted names)."""
    out_dir = Path(out_dir)
    return sorted(name for name in RUN_FILES if (out_dir / name).is_file() or (out_dir / name).is_symlink())


def refuse_earlier_results(out_dir, overwrite: bool, flag: str = "--out") -> None:
    """:class:`OutputError` if ``out_dir`` holds results and not ``overwrite`` (the flag named in the message).

    A summary in any state is results, also one of a run that recorded no row (refused input, Ctrl-C while
    loading): a second run into the same folder needs ``--overwrite``, and the message says so.
    """
    found = earlier_results(out_dir)
    if found and not overwrite:
        summary = read_summary(out_dir) or {}
        said = f"; its summary says \"{summary['status']}\"" if isinstance(summary.get("status"), str) else ""
        raise OutputError(f"{flag} {out_dir}: the folder holds the results of an earlier run ({', '.join(found)}"
                          f"{said}); give a new folder, or add --overwrite to replace them (a second run into the "
                          "same folder always needs it)")


def lock_folder(out_dir, flag: str = "--out") -> int | None:
    """Create ``out_dir`` and hold an exclusive ``flock`` on it until this process ends (the descriptor is
    returned; closing it releases the lock), or :class:`OutputError` naming the PID of the run that holds it.
    Where there is no ``flock`` (Windows) the folder is only created, and None returned."""
    out_dir = Path(out_dir)
    try:
        import fcntl
    except ImportError:
        fcntl = None
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        if fcntl is None:
            return None
        fd = os.open(out_dir, os.O_RDONLY)
    except OSError as exc:
        raise OutputError(f"cannot create the results folder {out_dir}: {exc.strerror or exc}; choose a writable "
                          f"folder with {flag}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        pid = None
        for _ in range(20):  # the other run may not have written its first summary yet
            pid = (read_summary(out_dir) or {}).get("pid")
            if pid is not None:
                break
            _time.sleep(0.01)
        raise OutputError(f"{flag} {out_dir}: another run (PID {pid if pid is not None else 'unknown'}) is writing "
                          "into this folder; wait for it to end, or give another folder") from None
    return fd


def results_folder(out_dir) -> Path:
    """``out_dir`` created and cleared of earlier run files (``summary.json`` is replaced by the run's own), or
    :class:`OutputError` naming it and the fix."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        for name in earlier_results(out_dir):
            if name != "summary.json":  # replaced atomically by the run's first summary: one is always there
                (out_dir / name).unlink()
    except OSError as exc:
        raise OutputError(f"cannot create the results folder {out_dir}: {exc.strerror or exc}; choose a writable "
                          "folder with --out") from None
    return out_dir


#: the keys a shortened summary keeps when the disk is full: how the run ended and where its results are
ESSENTIAL_KEYS = ("status", "error", "error_type", "phase", "steps", "rows", "results", "time_reached", "start_time",
                  "stop_time", "step", "scenario", "algorithm")


def write_summary(path: Path, summary: dict) -> None:
    """Write ``summary.json`` atomically (a temporary file renamed over the old one).

    On a full disk the temporary file cannot be created; then the old summary is
    overwritten in place (truncating it frees its blocks first), and if the whole
    summary does not fit there, a shortened one (:data:`ESSENTIAL_KEYS`, marked
    ``"shortened"``) that still says how the run ended. Never raises.
    """
    path = Path(path)
    tmp = path.with_suffix(".json.tmp")
    text = json.dumps(summary, indent=2, sort_keys=True) + "\n"
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
        return
    except OSError:
        pass
    short = {k: summary[k] for k in ESSENTIAL_KEYS if k in summary}
    short["shortened"] = "the disk was full: the parameters, FMU files and package versions are left out"
    for body in (text, json.dumps(short, sort_keys=True) + "\n"):
        try:
            tmp.unlink(missing_ok=True)
            path.write_text(body, encoding="utf-8")
            return
        except OSError:
            continue


def start_summary(out_dir, scenario) -> Path:
    """``out_dir/summary.json`` saying ``running`` (nothing loaded yet); the folder is created and cleared."""
    out_dir = results_folder(out_dir)
    write_summary(out_dir / "summary.json", {"scenario": str(scenario), "status": "running", "phase": "loading",
                                              "steps": 0, "rows": 0, "results": None, "started": _time.time(),
                                              "pid": os.getpid()})
    return out_dir / "summary.json"


def read_summary(out_dir) -> dict | None:
    """The folder's ``summary.json``, or None if it is missing or unreadable."""
    try:
        return json.loads((Path(out_dir) / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def end_summary(out_dir, status: str, error: str, error_type: str) -> dict | None:
    """End a summary the master did not take over (still ``running``) with ``status``; return the final summary."""
    summary = read_summary(out_dir)
    if summary is not None and summary.get("status") in FINAL_STATUSES:
        return summary
    summary = summary or {"steps": 0, "rows": 0, "results": None}
    summary.update(status=status, error=error, error_type=error_type)
    summary.pop("phase", None)
    write_summary(Path(out_dir) / "summary.json", summary)
    return summary
