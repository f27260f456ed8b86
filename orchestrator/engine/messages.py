"""What the FMUs say during a run: ``fmi2Warning`` shown once per component and message, with a count.

Every FMU's logger callback (and every call that returns ``fmi2Warning``)
reports here. A warning is keyed by component and its text with the numbers
masked (an FMU that warns "clipped at t = 0.123 s" every step is one message),
shown the first time it arrives and counted after that. At the end of the run
:meth:`FmuMessages.summary` lists each with its count, for ``summary.json`` and
the command line; the text shown is the first occurrence's.
"""
from __future__ import annotations

import re
import sys

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _show_on_stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


class FmuMessages:
    """The warnings of the FMUs of one run; ``show(line)`` prints each new one (stderr by default)."""

    def __init__(self, show=_show_on_stderr) -> None:
        self.show = show
        self._seen = {}  # (component, masked text) -> [first text, count, FMU file name]

    def warning(self, component: str, fmu_name: str, text: str) -> None:
        key = (component, _NUMBER.sub("#", text))
        entry = self._seen.get(key)
        if entry is not None:
            entry[1] += 1
            return
        self._seen[key] = [text, 1, fmu_name]
        if self.show is not None:
            self.show(f"warning: component {component!r} ({fmu_name}) reports: {text}")

    def summary(self) -> list:
        """``[{"component", "fmu", "message", "count"}, ...]`` in the order they first came."""
        return [{"component": c, "fmu": fmu, "message": text, "count": n}
                for (c, _), (text, n, fmu) in self._seen.items()]

    def repeated_lines(self) -> list:
        """One line per warning that came more than once, for the end of the run."""
        return [f"warning: component {w['component']!r} ({w['fmu']}) reported {w['message']!r} {w['count']} times "
                "(numbers in the message may differ)" for w in self.summary() if w["count"] > 1]
