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

The handler is installed only where Python's default one is active (main
thread, SIGINT not ignored): a run started with SIGINT ignored stays immune.
"""
from __future__ import annotations

import contextlib
import signal
import threading


class InterruptGuard:
    """``install()`` before the run, ``restore()`` after; ``requested`` is True once SIGINT arrived."""

    def __init__(self) -> None:
        self.requested = False
        self._previous = None
        self._deferring = 0

    def _handler(self, signum, frame) -> None:
        self.requested = True
        if not self._deferring:
            raise KeyboardInterrupt

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self._previous = signal.signal(signal.SIGINT, self._handler)

    def restore(self) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None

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
