"""Ctrl-C during a run: remember that it happened, whoever swallows the KeyboardInterrupt, and never mid-call.

SIGINT usually arrives while an FMU's own Python code runs (pythonfmu FMUs run
in the master's interpreter). The KeyboardInterrupt is then raised inside the
FMU, which reports ``fmi2Fatal`` to the master, and the master would see an FMU
failure instead of the user's Ctrl-C. :class:`InterruptGuard` installs a
SIGINT handler for the duration of a run that records the request before
raising KeyboardInterrupt, so the master can report the run as interrupted
(exit code 130) whichever error the interrupt surfaced as.

Inside :meth:`InterruptGuard.deferred` the handler only records: the FMI calls
that create, initialise and free instances are never cut in half (a
KeyboardInterrupt inside ``fmi2Instantiate`` made it return NULL, which the
master then passed to ``fmi2Terminate``), and the final ``summary.json`` is
always written. The interrupt takes effect when the deferred section ends.

SIGTERM and SIGHUP are guarded the same way (a batch system's stop, a closed
terminal): the guard records which signal came (:mod:`orchestrator.early_interrupt`),
so the run ends "interrupted (SIGTERM)" with exit code 143 (129 for SIGHUP).

The handler is installed only where Python's default one is active (main
thread, SIGINT not ignored; SIGTERM and SIGHUP at their default action or
the command line's :func:`~orchestrator.early_interrupt.on_signal`): a run
started with a signal ignored stays immune to it.
"""
from __future__ import annotations

import contextlib
import signal
import threading

from ..early_interrupt import on_signal, record

#: the signals a guard handles, and the handlers it replaces
GUARDED = {signal.SIGINT: (signal.default_int_handler,), signal.SIGTERM: (signal.SIG_DFL, on_signal),
           signal.SIGHUP: (signal.SIG_DFL, on_signal)}


class InterruptGuard:
    """``install()`` before the run, ``restore()`` after; ``requested`` is True once SIGINT (SIGTERM, SIGHUP)
    arrived."""

    def __init__(self) -> None:
        self.requested = False
        self._previous = {}
        self._deferring = 0

    def _handler(self, signum, frame) -> None:
        if not self.requested:  # the first signal is the one the run ends with
            record(signum)
        self.requested = True
        if not self._deferring:
            raise KeyboardInterrupt

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for signum, replaced in GUARDED.items():
            if signal.getsignal(signum) in replaced:
                self._previous[signum] = signal.signal(signum, self._handler)

    def restore(self) -> None:
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous = {}

    @contextlib.contextmanager
    def deferred(self, then_raise: bool = True):
        """A Ctrl-C inside the block is recorded, not raised; raised when the block ends if ``then_raise``."""
        self._deferring += 1
        try:
            yield
        finally:
            self._deferring -= 1
        if then_raise and self.requested and not self._deferring:
            raise KeyboardInterrupt
