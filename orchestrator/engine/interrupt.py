"""Ctrl-C during a run: remember that it happened, whoever swallows the KeyboardInterrupt.

SIGINT usually arrives while an FMU's own Python code runs (pythonfmu FMUs run
in the master's interpreter). The KeyboardInterrupt is then raised inside the
FMU, which reports ``fmi2Fatal`` to the master, and the master would see an FMU
failure instead of the user's Ctrl-C. :class:`InterruptGuard` installs a
SIGINT handler for the duration of a run that records the request before
raising KeyboardInterrupt, so the master can report the run as interrupted
(exit code 130) whichever error the interrupt surfaced as.

The handler is installed only where Python's default one is active (main
thread, SIGINT not ignored): a run started with SIGINT ignored stays immune.
"""
from __future__ import annotations

import signal
import threading


class InterruptGuard:
    """``install()`` before the run, ``restore()`` after; ``requested`` is True once SIGINT arrived."""

    def __init__(self) -> None:
        self.requested = False
        self._previous = None

    def _handler(self, signum, frame) -> None:
        self.requested = True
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
