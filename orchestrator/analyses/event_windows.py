"""Scheduled faults and pushes against the run's window: warn when the run ends before them.

A run that ends before its faults has nothing to measure after them: every
"after the fault" metric would be empty. The events are read from the
parameters the scenario sets (or the FMU's start values): a fault channel's
``<name>_step_times`` and the interaction's ``push_times`` (String parameters
of numbers in s, see :mod:`sftc_core.blocks.scenario`).
"""
from __future__ import annotations

from dataclasses import dataclass

KINDS = (("_step_times", "fault"), ("push_times", "push"))


@dataclass(frozen=True)
class Event:
    """A scheduled event: ``time`` [s], ``kind`` ("fault" or "push") and the parameter that schedules it."""

    time: float
    kind: str
    parameter: str


def _numbers(text) -> list:
    out = []
    for piece in str(text or "").replace(",", " ").split():
        try:
            out.append(float(piece))
        except ValueError:
            return []
    return out


def scheduled_events(master) -> list:
    """Every fault step and push the run's components are set to make, in time order."""
    events = []
    for component, fmu in master.fmus.items():
        given = master.parameters.get(component, {})
        for v in fmu.md.modelVariables:
            if v.causality != "parameter" or v.type != "String":
                continue
            kind = next((k for suffix, k in KINDS if v.name.endswith(suffix)), None)
            if kind is None:
                continue
            events += [Event(t, kind, f"{component}.{v.name}") for t in _numbers(given.get(v.name, v.start))]
    return sorted(events, key=lambda e: e.time)


def missed_events(master) -> list:
    """The scheduled events at or after the run's stop time."""
    stop = master.scenario.stop_time
    return [e for e in scheduled_events(master) if e.time >= stop]


def describe_missed(events, stop_time: float) -> str:
    """One line: which faults and pushes a run that ends at ``stop_time`` misses."""
    parts = []
    for kind in ("fault", "push"):
        these = [e for e in events if e.kind == kind]
        if these:
            params = ", ".join(dict.fromkeys(e.parameter for e in these))
            parts.append(f"the {kind}{'s' if len(these) > 1 else ''} at {', '.join(f'{e.time:g}' for e in these)} s "
                         f"({params})")
    return (f"the run ends at {stop_time:g} s, before {' and '.join(parts)}; nothing after "
            f"{'them' if len(events) > 1 else 'it'} is simulated, so the metrics after a fault are empty "
            "(lengthen --stop-time or move the events)")


def warn_missed_events(master, log) -> list:
    """Call ``log`` with the warning if the run misses scheduled events; return the missed events."""
    missed = missed_events(master)
    if missed:
        log(describe_missed(missed, master.scenario.stop_time))
    return missed
