"""A Ctrl-C before the command line took over (its own imports, parsing the arguments): end ``run``'s summary;
and which signal ended a command: SIGINT (Ctrl-C), SIGTERM or SIGHUP.

SIGTERM (``timeout``, ``docker stop``, Slurm) and SIGHUP (a closed terminal)
end a command as Ctrl-C does: :func:`handle_termination`, installed first
thing by ``python -m orchestrator``, turns them into a KeyboardInterrupt and
records which signal it was (:func:`reason`, :func:`exit_code`: 130, 143, 129).

Standard library only, so it works whatever was imported when the
KeyboardInterrupt came. For ``run ... --out DIR`` it leaves ``DIR/summary.json``
saying ``interrupted`` (unless a final one is already there), so that a run
stopped at any moment ends with a final summary.
"""
from __future__ import annotations

import json
import os
import signal
import threading

FINAL = ("completed", "failed", "interrupted")
#: the signals that end a command like Ctrl-C: how the messages name each, and its exit code (128 + number)
SIGNALS = {signal.SIGINT: ("Ctrl-C", 130), signal.SIGTERM: ("SIGTERM", 143), signal.SIGHUP: ("SIGHUP", 129)}
_received = [signal.SIGINT]


def on_signal(signum, frame) -> None:
    """The handler of SIGTERM and SIGHUP: remember the signal, then stop as Ctrl-C does."""
    record(signum)
    raise KeyboardInterrupt


def record(signum) -> None:
    """``signum`` is the signal that ends this command (what :func:`reason` and :func:`exit_code` say)."""
    _received[0] = signum


def handle_termination() -> None:
    """SIGTERM and SIGHUP raise KeyboardInterrupt (:func:`on_signal`) where they still have the default action
    (main thread only; a signal the caller set to "ignore" stays ignored)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for signum in (signal.SIGTERM, signal.SIGHUP):
        if signal.getsignal(signum) == signal.SIG_DFL:
            signal.signal(signum, on_signal)


def signal_name() -> str:
    """``Ctrl-C``, ``SIGTERM`` or ``SIGHUP``: the signal that ended the command."""
    return SIGNALS[_received[0]][0]


def reason() -> str:
    """The summary's ``error`` of an interrupted run: "interrupted by the user (Ctrl-C)", "interrupted (SIGTERM)"."""
    name = signal_name()
    return "interrupted by the user (Ctrl-C)" if name == "Ctrl-C" else f"interrupted ({name})"


def exit_code() -> int:
    """130 (SIGINT), 143 (SIGTERM) or 129 (SIGHUP)."""
    return SIGNALS[_received[0]][1]


def _out_dir(argv):
    """``--out`` of a ``run`` command line (``--out DIR`` or ``--out=DIR``), or None."""
    if "run" not in argv:
        return None
    for i, arg in enumerate(argv):
        if arg == "--out" and i + 1 < len(argv):
            return argv[i + 1]
        if arg.startswith("--out="):
            return arg.split("=", 1)[1]
    return None


def end_summary(argv) -> None:
    """Write or end ``--out``'s ``summary.json`` as interrupted (never raises)."""
    out = _out_dir(list(argv))
    if out is None:
        return
    path = os.path.join(out, "summary.json")
    try:
        with open(path, encoding="utf-8") as f:
            summary = json.load(f)
    except (OSError, ValueError):
        summary = {"steps": 0, "rows": 0, "results": None}
    if summary.get("status") in FINAL:
        return
    summary.update(status="interrupted", error=f"{reason()} before the run started", error_type="Interrupted")
    summary.pop("phase", None)
    try:
        os.makedirs(out, exist_ok=True)
        with open(path + ".tmp", "w", encoding="utf-8") as f:
            f.write(json.dumps(summary, indent=2, sort_keys=True) + "\n")
        os.replace(path + ".tmp", path)
    except OSError:
        pass
