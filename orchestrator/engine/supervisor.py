"""``run`` under a supervisor: the master runs in a child process, so a run outlives an FMU that crashes or hangs.

The process the user started (``python -m orchestrator run ...``, ``sftc run``)
becomes the supervisor: it locks ``--out``, refuses earlier results, writes the
first ``summary.json`` and spawns the same command line with
``--supervised-by PID`` as a new process (before any FMU is loaded) with

* ``SFTC_BREADCRUMB``: the file the child's FMI calls leave their breadcrumb
  in (:mod:`.breadcrumb`: component, FMI call, time), mapped by both;
* ``TMPDIR``: a folder of the supervisor's own, so every FMU the child
  extracts lands there and is removed when the supervisor ends, whatever
  became of the child.

The supervisor then only waits, polling the breadcrumb every :data:`POLL`
seconds. The child in turn writes rows and summary as an unsupervised run
does; when it ends with a final summary, its exit code is the run's. When it
ends without one -- killed by a signal, or ``exit()`` inside an FMU -- the
supervisor ends the summary ``failed`` with what the breadcrumb says ("plant
crashed (SIGSEGV) in fmi2DoStep at t = 0.5 s") and the rows counted, prints
that one line and exits 2.

``call_timeout`` (``[experiment]`` or ``--call-timeout``, off by default):
a call whose breadcrumb stays the same for that long is ended by killing the
child (SIGKILL), named the same way. The other components then get no
``fmi2Terminate``, since their process is gone; the message says so.

Signals: the child is in its own process group, so a Ctrl-C at the terminal
reaches the supervisor only, which passes SIGINT, SIGTERM and SIGHUP on to
the child once. The child ends the run as interrupted by itself (its own
exit code 130, 143 or 129); if it is inside one FMU call that does not
return within :data:`GRACE` seconds of the signal, the supervisor kills it
and ends the summary ``interrupted``. If the supervisor itself is killed
(SIGKILL), the kernel kills the child too (Linux: ``PR_SET_PDEATHSIG``).
"""
from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..early_interrupt import SIGNALS, exit_code, reason, record
from ..errors import ScenarioError
from . import breadcrumb
from .run_folder import FINAL_STATUSES, lock_folder, read_summary, refuse_earlier_results, start_summary, write_summary

#: seconds between two looks at the child and its breadcrumb
POLL = 0.02
#: seconds a child may stay inside the same FMU call after SIGINT, SIGTERM or SIGHUP before it is killed
GRACE = 0.5
#: seconds a child outside every FMU call may take to end after such a signal before it is killed
LATE = 10.0
NO_TERMINATE = "the other components got no fmi2Terminate (their process was ended)"


def call_timeout(args) -> float | None:
    """``--call-timeout`` or the scenario's ``[experiment] call_timeout`` [s], None when neither is given; a value
    that is no positive number is a :class:`ScenarioError` naming where it came from."""
    value, where = getattr(args, "call_timeout", None), "--call-timeout"
    if value is None and Path(args.scenario).suffix.lower() == ".toml":
        import tomllib

        try:
            with open(args.scenario, "rb") as f:
                experiment = tomllib.load(f).get("experiment", {})
        except (OSError, tomllib.TOMLDecodeError):
            return None  # the child reports a missing or broken scenario file
        value = experiment.get("call_timeout") if isinstance(experiment, dict) else None
        where = f"{args.scenario}: [experiment] call_timeout"
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < math.inf:
        raise ScenarioError(f"{where} = {value!r}: give the longest time one FMI call may take, in seconds (> 0), "
                            "e.g. call_timeout = 10")
    return float(value)


def supervise(argv, args) -> int:
    """Run the ``run`` command line ``argv`` (without the program name) in a supervised child; its exit code."""
    out = Path(args.out)
    lock = lock_folder(out)
    try:
        refuse_earlier_results(out, getattr(args, "overwrite", False))
        start_summary(out, args.scenario)
        timeout = call_timeout(args)
        work = Path(tempfile.mkdtemp(prefix="sftc_run_"))
        try:
            return _Watch(argv, out, work, timeout, getattr(args, "junit", None), args.scenario).run()
        finally:
            shutil.rmtree(work, ignore_errors=True)  # every FMU the child extracted
    finally:
        if lock is not None:
            os.close(lock)


def _child_setup() -> None:  # pragma: no cover - runs in the child between fork and exec
    os.setpgid(0, 0)
    try:
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG: the child dies with its supervisor
    except (OSError, AttributeError):
        pass


class _Watch:
    """The child of one supervised run and what the supervisor saw of it."""

    def __init__(self, argv, out: Path, work: Path, timeout: float | None, junit=None, scenario=None) -> None:
        self.argv, self.out, self.work, self.timeout = list(argv), out, work, timeout
        self.junit, self.scenario = junit, scenario  # ``--junit FILE``: the error case of a run that did not end
        self.signal = None  # the first of SIGINT, SIGTERM, SIGHUP the supervisor got, and when
        self.signal_at = None
        self.killed = None  # why the supervisor killed the child: "timeout" or "signal"
        self.child = None
        self._forwarded = False

    def _on_signal(self, signum, frame) -> None:
        if self.signal is None:
            self.signal, self.signal_at = signum, time.monotonic()
            record(signum)
        self._forward()

    def _forward(self) -> None:
        """Pass the signal on to the child, once (a second one would cut its own ending short)."""
        if self.signal is not None and self.child is not None and not self._forwarded:
            self._forwarded = True
            os.kill(self.child.pid, self.signal)

    def run(self) -> int:
        shm = Path("/dev/shm")  # memory, never written back to a disk; else the supervisor's temporary folder
        fd, name = tempfile.mkstemp(prefix="sftc_breadcrumb_", dir=shm if shm.is_dir() and os.access(shm, os.W_OK)
                                    else self.work)
        os.close(fd)
        crumb_path = Path(name)
        try:
            return self._run(crumb_path)
        finally:
            crumb_path.unlink(missing_ok=True)

    def _run(self, crumb_path: Path) -> int:
        breadcrumb.create(crumb_path)
        crumb = breadcrumb.Breadcrumb(str(crumb_path))
        env = dict(os.environ, TMPDIR=str(self.work), **{breadcrumb.ENV: str(crumb_path)})
        cmd = [sys.executable, "-m", "orchestrator", *self.argv, "--supervised-by", str(os.getpid())]
        previous = {s: signal.signal(s, self._on_signal) for s in SIGNALS}
        try:
            self.child = subprocess.Popen(cmd, env=env, preexec_fn=_child_setup)
            self._forward()  # a signal that came while the child was being spawned
            rc = self._wait(crumb)
        finally:
            for s, handler in previous.items():
                signal.signal(s, signal.SIG_IGN if self.signal is not None else handler)
        return self._outcome(rc, crumb)

    def _wait(self, crumb) -> int:
        view, raw = crumb.view, crumb.raw
        seen, since = None, time.monotonic()
        while True:
            rc = self.child.poll()
            if rc is not None:
                return rc
            time.sleep(POLL)  # one wake-up per look (Popen.wait with a timeout wakes up every few ms)
            now = time.monotonic()
            where = bytes(raw)  # code and time as bytes: a time of nan (before start) equals itself
            if where != seen:
                seen, since = where, now
            inside = view[0] != breadcrumb.OUTSIDE
            if inside and self.timeout is not None and now - since > self.timeout:
                self.killed = "timeout"
            elif self.signal is not None and (now - self.signal_at > LATE or (
                    inside and now - max(since, self.signal_at) > GRACE)):
                self.killed = "signal"
            if self.killed:
                self.child.kill()
                return self.child.wait()

    def _outcome(self, rc: int, crumb) -> int:
        summary = read_summary(self.out) or {"steps": 0, "rows": 0, "results": None}
        if self.killed is None and summary.get("status") in FINAL_STATUSES:
            if rc >= 0:
                return rc
            if summary["status"] == "interrupted" and self.signal is not None:
                return exit_code()  # it said so itself, then died of the signal (Python re-raises an uncaught SIGINT)
            print(f"error: the run ended {summary['status']}, then its process was killed by "
                  f"{_signal_name(-rc)} (the results and summary.json in {self.out} are complete)", file=sys.stderr)
            return 2
        where = crumb.where()
        component, call, t = where if where is not None else (None, None, None)
        at = ("before start" if t is None or math.isnan(t) else f"at t = {t:.6g} s")
        status, code = "failed", 2
        if self.killed == "timeout":
            error_type = "FmuHung"
            what = (f"{component} did not return from {call} within call_timeout = {self.timeout:g} s {at}; it was "
                    f"stopped, and {NO_TERMINATE}")
        elif self.killed == "signal" or (self.signal is not None and where is None):
            status, code, error_type = "interrupted", exit_code(), "Interrupted"
            what = (f"{reason()} while {component} was in {call} {at}, which did not return; it was stopped, and "
                    f"{NO_TERMINATE}" if where is not None else f"{reason()} before the run started")
        elif where is None:
            error_type = "ProcessCrashed"
            how = f"was killed by {_signal_name(-rc)}" if rc < 0 else f"exited with {rc}"
            what = f"the master's process {how} outside every FMU call, before it wrote its summary"
        else:
            error_type = "FmuCrashed"
            how = f"crashed ({_signal_name(-rc)})" if rc < 0 else f"exited with {rc}"
            what = f"{component} {how} in {call} {at}; {NO_TERMINATE}"
        rows = _rows(summary.get("results"))
        results = summary.get("results")
        kept = (f"; the {rows} rows before are kept in {results}" if rows else "; no row was written") if results else ""
        summary.update(status=status, error=what, error_type=error_type, component=component, failure_time=(
            None if t is None or math.isnan(t) else t), rows=rows, supervised=True)
        if t is not None and not math.isnan(t) and "step" in summary:
            summary.update(time_reached=t, steps=round((t - summary.get("start_time", 0.0)) / summary["step"]))
        summary.pop("phase", None)
        write_summary(self.out / "summary.json", summary)
        if self.junit is not None:
            from ..analyses.junit import write_failed_run

            write_failed_run(self.junit, self.scenario, what, self.out)
        print(f"error: {what}{kept}", file=sys.stderr)
        return code


def _signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def _rows(results) -> int:
    """The complete rows in the child's results file (0 if there is none or it cannot be read)."""
    if not results or not Path(results).is_file():
        return 0
    try:
        from .results_io import count_rows

        return count_rows(results)
    except Exception:  # a file cut by the kill: its rows are what the readers can read; count none rather than fail
        return 0
