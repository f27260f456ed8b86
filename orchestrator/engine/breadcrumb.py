"""The breadcrumb: which FMI call of which component the master is in, and at which time, in shared memory.

Every FMI call of :class:`~orchestrator.engine.fmu.FmuInstance` writes the
call's code (a small integer naming component and FMI function, from
:meth:`Breadcrumb.code`) before it calls the FMU; ``fmi2DoStep`` writes its
time first. A get or set of the step loop writes no time: it is always at the
end of the last step begun, ``t + h`` of the last ``fmi2DoStep`` (the
samplers' first calls at ``t_0`` included: :meth:`Breadcrumb.stepping` starts
the time at ``t_0 - h``). The calls outside the loop (instantiation,
initialisation, parameters, terminate) write their own time (nan: before the
start) and mark it exact. Nothing is written after a call returns: the next
call overwrites the crumb, and the master writes :data:`OUTSIDE` where it
leaves the FMUs for a while (:meth:`Breadcrumb.leave`: after the last call).

Under ``run``'s supervisor (:mod:`orchestrator.engine.supervisor`) the
doubles live in a file mapped by both processes (``SFTC_BREADCRUMB`` names it;
in ``/dev/shm`` where there is one),
so when the master's process dies inside an FMU -- a segfault, ``exit()``,
``abort()`` -- or hangs there, the supervisor reads where. Without a supervisor
(``Master.run``, ``run --no-supervisor``) they go to a private buffer: the
same writes, read by nobody. A write into a ``memoryview`` costs about 25 ns
(``benchmarks/bench_supervisor.py`` measures them per FMI call and per step).

Layout of the mapping: doubles ``[0]`` the code, ``[1]`` the time [s], ``[2]``
the length of the names table, ``[3]`` the step ``h`` a get or set adds to the
time (0 outside the step loop); the names table follows from byte
:data:`NAMES_AT` as JSON: ``[[component, call], ...]``, code ``i`` its
``i - 1``-th entry.
"""
from __future__ import annotations

import json
import mmap
import os

#: the code written when the master is in none of the FMUs
OUTSIDE = 0.0
ENV = "SFTC_BREADCRUMB"
SIZE = 1 << 16
NAMES_AT = 64


class Breadcrumb:
    """The two doubles (:attr:`view`) and the names of the codes, over a shared mapping or a private buffer."""

    def __init__(self, path: str | None = None) -> None:
        self.path = path
        if path is None:
            self._buffer = bytearray(SIZE)
        else:
            with open(path, "r+b") as f:
                self._buffer = mmap.mmap(f.fileno(), SIZE)
        #: ``view[0] = code`` and ``view[1] = time``, the writes of every FMI call
        self.view = memoryview(self._buffer).cast("d")
        #: the code and the time as 16 bytes (for comparing two looks)
        self.raw = memoryview(self._buffer)[:16]
        self._names = []
        self._codes = {}

    def code(self, component: str, call: str) -> float:
        """The code of ``call`` (an FMI function name) of ``component``, registered in the names table once."""
        key = (component, call)
        if key not in self._codes:
            self._names.append(list(key))
            text = json.dumps(self._names).encode("utf-8")
            if NAMES_AT + len(text) <= SIZE:  # past that, later codes name no call (a system of ~1000 components)
                self._buffer[NAMES_AT:NAMES_AT + len(text)] = text
                self.view[2] = float(len(text))
            self._codes[key] = float(len(self._names))
        return self._codes[key]

    def enter(self, component: str, call: str, time: float = float("nan")) -> None:
        """Mark a call outside the step loop (instantiation, initialisation, terminate) at its exact ``time``."""
        view = self.view
        view[1] = time
        view[3] = 0.0
        view[0] = self.code(component, call)

    def stepping(self, t0: float, h: float) -> None:
        """The step loop starts at ``t0`` with steps of ``h``: a get or set is at the last step's time + ``h``."""
        view = self.view
        view[1] = t0 - h
        view[3] = h

    def leave(self) -> None:
        """The master is in none of the FMUs (its own work from here on)."""
        self.view[0] = OUTSIDE
        self.view[3] = 0.0

    def where(self) -> tuple | None:
        """``(component, call, time)`` of the call the crumb names (time nan: before the start), or None if the
        master is in none (never raises; the supervisor reads what its child's process wrote)."""
        code, time, length, h = int(self.view[0]), self.view[1], int(self.view[2]), self.view[3]
        if code <= 0:
            return None
        try:
            names = json.loads(bytes(self._buffer[NAMES_AT:NAMES_AT + length]).decode("utf-8"))
            component, call = names[code - 1]
        except (ValueError, IndexError, TypeError):
            return None
        if call[4:7] in ("Get", "Set"):  # fmi2GetReal ...: at the end of the last step begun
            time += h
        return component, call, time


def create(path) -> None:
    """The file a supervisor maps and its child opens (zeros: outside every FMU)."""
    with open(path, "wb") as f:
        f.truncate(SIZE)


_current = None


def current() -> Breadcrumb:
    """This process's breadcrumb: the supervisor's shared one if ``SFTC_BREADCRUMB`` names it, else a private one."""
    global _current
    if _current is None:
        path = os.environ.get(ENV)
        try:
            _current = Breadcrumb(path) if path else Breadcrumb()
        except (OSError, ValueError):
            _current = Breadcrumb()
    return _current
