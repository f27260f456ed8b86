"""Evaluating a run's :mod:`expectations <.expectations>` from its results folder, in bounded memory.

One pass over the results (:func:`~.streaming.chunks`, SI units) feeds every expectation's accumulator;
the detection delays and false alarms come from ``metrics.json`` (:mod:`.run_metrics`). Fault times,
push windows and the estimate windows between faults come from the run's scenario
(:class:`~.scenario_facts.Run` over its :func:`~.scenario_facts.scenario_values`), never from constants.

An expectation needs the run to reach a time (the end of its window, the last fault plus its bound); a
run stopped before it (``--stop-time``, ``report --quick``) marks it not evaluated (``met`` None), and so does
an estimate window the run's fault schedule does not have (faults removed with ``--set``).

Metric definitions (the project's claims, written once in the shipped scenarios' ``[expect]``):

* ``tracking_rms``: RMS of ``scenario.phi_o_d - phi_o`` (``plant.phi_o_true`` when recorded) over
  ``[from, to)``, ``from`` 5 s by default; ``exclude_pushes = X`` leaves out every push and X s after it.
* ``estimate_rms``: RMS of ``(estimate - truth) / truth`` per window between faults, from
  :data:`ESTIMATE_SKIP` s after each fault (or the start) to the next fault (``windows`` selects them;
  ``from``/``to``/``last`` give one window instead); a last window needs :data:`ESTIMATE_MIN_WINDOW` s.
* ``detection_delay``: per scheduled fault, the delay of its observer's alarm (a missed fault fails).
* ``false_alarms``: alarms outside 20 s after a fault of the observed parameter (``metrics.json``).
* ``recovery_time``: per push, the time after its end from which a :data:`SETTLE_WINDOW` s window has
  tracking RMS <= :data:`RECOVERY_TRACKING_DEG` deg and estimate RMS <= :data:`RECOVERY_ESTIMATE` (every
  estimated parameter; the slowest counts), searched in steps of :data:`RESOLUTION` s before the next event.
* ``convergence_time``: per fault of the estimated parameter, the time after it from which
  ``|estimate / truth - 1|`` stays within ``within`` until its next fault (never: fails).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .expectations import Outcome
from .streaming import Rms, chunks

TRACKING_FROM = 5.0          # s: default start of a tracking window (the start transient left out)
ESTIMATE_SKIP = 2.0          # s after a fault before an estimate window starts
ESTIMATE_MIN_WINDOW = 10.0   # s: the shortest last estimate window judged
SETTLE_WINDOW = 1.0          # s: recovery is judged over windows this long
RESOLUTION = 0.1             # s: recovery windows start every RESOLUTION s
RECOVERY_TRACKING_DEG = 0.5  # deg RMS over a settle window
RECOVERY_ESTIMATE = 0.03     # relative RMS over a settle window
RECOVERY_DEFAULT_S = 5.0     # s: what a recovery without an upper bound needs after the last push


def _s(x: float) -> str:
    return f"{x:g} s"


class _Check:
    """An accumulator: ``names`` (columns read), ``needs`` (time the run must reach), ``add``, ``result``."""

    names: tuple = ()
    needs = 0.0

    def add(self, t, cols) -> None:
        pass

    def result(self) -> tuple:  # (SI value or None, text, met)
        raise NotImplementedError


class _Signal(_Check):
    def __init__(self, e, start_time: float, reached: float) -> None:
        self.e, self.b = e, e.bound
        self.names = (e.what,)
        a = reached - e.last if e.last is not None else (e.start if e.start is not None else -math.inf)
        self.a, self.z = a, e.end if e.end is not None else math.inf
        if e.kind in ("value", "settles"):
            self.needs = e.at if e.kind == "value" else e.by
        else:  # a window's end; with last = S, a run at least S long
            self.needs = e.end if e.end is not None else (start_time + e.last if e.last is not None else max(a, 0.0))
        self.v = None
        self.prev = None  # (t, x) of the last row: value-at-t interpolates across chunks
        self.rms = Rms(self.a, self.z)
        self.last_out = None
        self.t0 = start_time

    def add(self, t, cols) -> None:
        x = cols[self.e.what]
        k = self.e.kind
        if k in ("max", "min", "max_abs"):
            m = (t >= self.a) & (t < self.z)
            if m.any():
                y = np.abs(x[m]) if k == "max_abs" else x[m]
                v = float(y.min() if k == "min" else y.max())
                self.v = v if self.v is None else (min(self.v, v) if k == "min" else max(self.v, v))
        elif k == "final":
            self.v = float(x[-1])
        elif k == "value" and self.v is None:
            tt = t if self.prev is None else np.concatenate(([self.prev[0]], t))
            xx = x if self.prev is None else np.concatenate(([self.prev[1]], x))
            if tt[0] <= self.e.at <= tt[-1]:
                self.v = float(np.interp(self.e.at, tt, xx))
        elif k == "rms":
            self.rms.add(t, x)
        elif k == "settles":
            m = t >= self.e.by
            if m.any():
                dev = np.abs(x[m] - self.e.target.si)
                self.v = max(self.v or 0.0, float(dev.max()))
                out = np.nonzero(dev > self.b.hi)[0]
                if out.size:
                    self.last_out = float(t[m][out[-1]])
        self.prev = (float(t[-1]), float(x[-1]))

    def _window(self) -> str:
        a = self.t0 if self.a == -math.inf else self.a
        return f"[{a:g} s, {'end' if self.z == math.inf else _s(self.z)})"

    def result(self) -> tuple:
        k, b = self.e.kind, self.b
        if k == "rms":
            self.v = self.rms.value
        if self.v is None:
            return None, f"no sample of {self.e.what} in {self._window()}", False
        if k == "settles":
            text = (f"max |{self.e.what} - {self.e.target.text}| = {b.show(self.v)} from {_s(self.e.by)} to the end"
                    + (f" (last outside at {self.last_out:.3f} s)" if self.last_out is not None else ""))
            return self.v, text + f" (bound {b.text})", b.holds(self.v)
        where = "at the end" if k == "final" else (f"at {_s(self.e.at)}" if k == "value" else f"over {self._window()}")
        what = {"max": "max", "min": "min", "max_abs": "max |x|", "final": "", "value": "", "rms": "RMS"}[k]
        return self.v, f"{b.show(self.v)} {what + ' ' if what else ''}{where} (bound {b.text})", b.holds(self.v)


def _truth_of(estimate: str) -> str:
    comp = estimate.split(".", 1)[0]
    return "scenario.P" if comp == "observer" else f"scenario.k_{comp.split('_', 1)[1]}"


def _estimates(facts, columns) -> list:
    """``(truth, estimate)`` of every estimated parameter recorded (MACCEPA P; +SPEA each k_j)."""
    pairs = [(f"scenario.k_{j}", f"observer_{j}.k_hat") for j in facts.units] or [("scenario.P", "observer.P_hat")]
    return [p for p in pairs if p[0] in columns and p[1] in columns] or pairs


class _Tracking(_Check):
    def __init__(self, e, facts, reached, columns) -> None:
        self.e, self.out = e, facts.output()
        self.names = ("scenario.phi_o_d", self.out)
        a = reached - e.last if e.last is not None else (e.start if e.start is not None else TRACKING_FROM)
        self.rms = Rms(a, e.end if e.end is not None else math.inf)
        self.needs = e.end if e.end is not None else (e.last if e.last is not None else a)
        self.pushes = [(s, x + e.exclude_pushes) for s, x in facts.pushes()] if e.exclude_pushes is not None else []

    def add(self, t, cols) -> None:
        err = cols["scenario.phi_o_d"] - cols[self.out]
        keep = np.ones(t.shape, dtype=bool)
        for s, x in self.pushes:
            keep &= ~((t >= s) & (t < x))
        self.rms.add(t[keep], err[keep])

    def result(self) -> tuple:
        v, b = self.rms.value, self.e.bound
        z = "end" if self.rms.end == math.inf else _s(self.rms.end)
        text = f"{b.show(v)} RMS over [{self.rms.start:g} s, {z})"
        if self.e.exclude_pushes is not None:
            text += f" outside pushes and {self.e.exclude_pushes:g} s after each"
        return v, text + f" (bound {b.text})", b.holds(v) if v is not None else False


class _EstimateRms(_Check):
    def __init__(self, e, facts, start_time, reached, columns) -> None:
        self.e = e
        est = e.estimate or _estimates(facts, columns)[0][1]
        self.truth, self.est = _truth_of(est), est
        self.names = (self.truth, self.est)
        if e.start is not None or e.end is not None or e.last is not None:
            a = reached - e.last if e.last is not None else (e.start or start_time)
            z = e.end if e.end is not None else facts.stop_time
            wins = [(a, z, z if e.end is not None else (start_time + e.last if e.last is not None else a))]
        else:
            faults = [f.time for f in facts.faults() if f.truth == self.truth]
            starts = [start_time + ESTIMATE_SKIP] + [f + ESTIMATE_SKIP for f in faults]
            ends = faults + [facts.stop_time]  # a window before a fault needs the run to reach that fault
            wins = [(a, min(z, facts.stop_time), z if i < len(faults) else a + ESTIMATE_MIN_WINDOW)
                    for i, (a, z) in enumerate(zip(starts, ends))]
            if e.windows is not None:
                missing = [w for w in e.windows if w >= len(wins)]
                if missing:
                    self.missing = (f"the run's fault schedule gives estimate windows 0..{len(wins) - 1}, not "
                                    f"{missing[0]} (were its faults changed?)")
                wins = [wins[w] for w in e.windows if w < len(wins)]
        self.wins = [(a, z, Rms(a, z)) for a, z, _ in wins if a < z]
        self.needs = max([n for _, _, n in wins] or [0.0])

    def add(self, t, cols) -> None:
        x = cols[self.truth]
        rel = (cols[self.est] - x) / x
        for _, _, r in self.wins:
            r.add(t, rel)

    def result(self) -> tuple:
        if getattr(self, "missing", None):
            return None, f"not evaluated: {self.missing}", None
        b = self.e.bound
        vals = [r.value for _, _, r in self.wins]
        text = ", ".join(f"{b.show(v)} over [{a:g}, {z:g}) s" for (a, z, _), v in zip(self.wins, vals))
        v = b.worst(vals)
        return v, f"RMS of ({self.est} - {self.truth})/{self.truth.split('.')[1]}: {text} (bound {b.text})", \
            bool(vals) and all(x is not None and b.holds(x) for x in vals)


class _Detection(_Check):
    def __init__(self, e, facts, step, metrics) -> None:
        self.e, self.faults, self.step, self.metrics = e, facts.faults(), step, metrics
        self.needs = max([f.time for f in self.faults] or [0.0]) + (e.bound.hi or 0.0)

    def result(self) -> tuple:
        b = self.e.bound
        if not self.faults:
            return None, "not evaluated: the run's fault schedule has no fault (were its faults changed?)", None
        recorded = self.metrics.get("faults", [])
        delays = []
        for f in self.faults:  # the metrics' fault of the same signal within two steps of the scheduled time
            hit = [m for m in recorded if m["signal"] == f.truth and abs(m["time"] - f.time) <= 2 * self.step + 1e-9]
            delays.append(hit[0]["detection_delay"] if hit else None)
        text = ", ".join(b.show(d) if d is not None else "missed" for d in delays)
        text += " after the faults at " + ", ".join(f"{f.time:g} s ({f.observer})" for f in self.faults)
        return b.worst(delays), text + f" (bound {b.text})", all(d is not None and b.holds(d) for d in delays)


class _FalseAlarms(_Check):
    def __init__(self, e, facts, metrics) -> None:
        self.e, self.metrics = e, metrics
        self.needs = min([f.time for f in facts.faults()] or [facts.stop_time])

    def result(self) -> tuple:
        n = self.metrics.get("false_alarms", 0)
        when = ", ".join(f"{a['component']} at {a['time']:.2f} s" for a in self.metrics.get("false_alarm_times", [])[:3])
        return float(n), f"{n} false alarm(s)" + (f" ({when})" if when else "") + f" (bound {self.e.bound.text})", \
            self.e.bound.holds(float(n))


class _Recovery(_Check):
    """Per push, per estimated parameter: sums over RESOLUTION-s bins from the push's end to the next event."""

    def __init__(self, e, facts, columns) -> None:
        self.e = e
        self.pairs = _estimates(facts, columns)
        self.names = ("scenario.phi_o_d", "plant.phi_o", *[n for p in self.pairs for n in p])
        events = facts.events() + [facts.stop_time]
        self.pushes = []
        for s, x in facts.pushes():
            nxt = min((v for v in events if v > s), default=x)  # a push after the run's end: no window
            n = max(0, int(math.floor((nxt - x) / RESOLUTION + 1e-9)))
            self.pushes.append(((s, x), nxt, np.zeros(n), np.zeros(n), np.zeros((len(self.pairs), n))))
        ends = [x for (_, x), *_ in self.pushes]
        self.needs = max(ends or [0.0]) + (e.bound.hi if e.bound.hi is not None else RECOVERY_DEFAULT_S) + SETTLE_WINDOW

    def add(self, t, cols) -> None:
        err = cols["scenario.phi_o_d"] - cols["plant.phi_o"]
        rel = [(cols[est] - cols[tr]) / cols[tr] for tr, est in self.pairs]
        for (_, x), nxt, track, count, est in self.pushes:
            m = (t >= x) & (t < nxt)
            if not m.any():
                continue
            k = np.floor((t[m] - x) / RESOLUTION + 1e-9).astype(int)
            ok = k < track.size
            k = k[ok]
            np.add.at(track, k, err[m][ok] ** 2)
            np.add.at(count, k, 1.0)
            for i, r in enumerate(rel):
                np.add.at(est[i], k, r[m][ok] ** 2)

    def _settled(self, x, nxt, track, count, est_row):
        w = int(round(SETTLE_WINDOW / RESOLUTION))
        i = 0
        while i * RESOLUTION + SETTLE_WINDOW <= nxt - x + 1e-9 and i + w <= track.size:
            n = count[i:i + w].sum()
            if n and (math.degrees(math.sqrt(track[i:i + w].sum() / n)) <= RECOVERY_TRACKING_DEG
                      and math.sqrt(est_row[i:i + w].sum() / n) <= RECOVERY_ESTIMATE):
                return i * RESOLUTION
            i += 1
        return None

    def result(self) -> tuple:
        b = self.e.bound
        if not self.pushes:
            return None, "the scenario has no push", False
        per_push = []
        for (s, x), nxt, track, count, est in self.pushes:
            times = [self._settled(x, nxt, track, count, est[i]) for i in range(len(self.pairs))]
            per_push.append(None if any(v is None for v in times) else max(times))
        text = ", ".join("not settled" if v is None else b.show(v) for v in per_push)
        text += " after the pushes at " + ", ".join(f"{s:g}-{x:g} s" for (s, x), *_ in self.pushes) + " end"
        return b.worst(per_push), text + f" (bound {b.text})", all(v is not None and b.holds(v) for v in per_push)


class _Convergence(_Check):
    def __init__(self, e, facts, columns) -> None:
        self.e = e
        faults = facts.faults()
        est = e.estimate or (faults[0].estimate if faults else _estimates(facts, columns)[0][1])
        self.truth, self.est = _truth_of(est), est
        self.names = (self.truth, self.est)
        times = [f.time for f in faults if f.truth == self.truth]
        ends = times[1:] + [math.inf]
        self.wins = [[a, z, None, None] for a, z in zip(times, ends)]  # fault, end, last outside, first inside after
        self.needs = max(times or [0.0]) + (e.bound.hi or 0.0)

    def add(self, t, cols) -> None:
        rel = np.abs(cols[self.est] / cols[self.truth] - 1.0)
        for w in self.wins:
            m = (t >= w[0]) & (t < w[1])
            if not m.any():
                continue
            tw = t[m]
            out = np.nonzero(rel[m] > self.e.within.si)[0]
            if out.size:
                w[2] = float(tw[out[-1]])
                w[3] = float(tw[out[-1] + 1]) if out[-1] + 1 < tw.size else None
            elif w[2] is not None and w[3] is None:
                w[3] = float(tw[0])

    def result(self) -> tuple:
        b = self.e.bound
        if not self.wins:
            return None, f"not evaluated: the run's fault schedule has no fault of {self.truth}", None
        vals = [0.0 if last is None else (None if nxt is None else nxt - a) for a, _, last, nxt in self.wins]
        text = ", ".join("never" if v is None else b.show(v) for v in vals)
        text = (f"{self.est} within {self.e.within.text} of {self.truth} {text} after the faults at "
                + ", ".join(f"{a:g} s" for a, *_ in self.wins))
        return b.worst(vals), text + f" (bound {b.text})", all(v is not None and b.holds(v) for v in vals)


def _check(e, facts, summary, metrics, columns) -> _Check:
    start, reached = float(summary.get("start_time", 0.0)), float(summary.get("time_reached", 0.0))
    if e.kind != "metric":
        return _Signal(e, start, reached)
    return {"tracking_rms": lambda: _Tracking(e, facts, reached, columns),
            "estimate_rms": lambda: _EstimateRms(e, facts, start, reached, columns),
            "detection_delay": lambda: _Detection(e, facts, float(summary.get("step", 0.0)), metrics),
            "false_alarms": lambda: _FalseAlarms(e, facts, metrics),
            "recovery_time": lambda: _Recovery(e, facts, columns),
            "convergence_time": lambda: _Convergence(e, facts, columns)}[e.what]()


def evaluate_run(expectations, run_dir, values=None) -> list:
    """The :class:`~.expectations.Outcome` of each expectation on the finished run in ``run_dir``; ``values``:
    :func:`~.scenario_facts.scenario_values` of its scenario (fault and push times; None: none known)."""
    from ..engine.results_io import columns_of, results_in
    from .run_metrics import metrics_of_file
    from .scenario_facts import Run

    if not expectations:
        return []
    run_dir = Path(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    path = results_in(run_dir, purpose="no expectations evaluated")
    columns = columns_of(path)
    mpath = run_dir / "metrics.json"
    metrics = json.loads(mpath.read_text(encoding="utf-8")) if mpath.is_file() else metrics_of_file(path)
    facts = Run(columns, np.zeros((0, len(columns))), metrics, values or {}, summary.get("stop_time"))
    reached = float(summary.get("time_reached", 0.0))
    checks, out = {}, {}
    for e in expectations:
        try:
            c = _check(e, facts, summary, metrics, columns)
        except (KeyError, ValueError, IndexError) as exc:
            out[e.name] = (None, f"could not evaluate: {exc}", False)
            continue
        missing = [n for n in c.names if n not in columns]
        if missing:
            out[e.name] = (None, f"could not evaluate: {missing[0]} is not recorded (the run records "
                                 f"{len(columns) - 1} signals; add it to [experiment] record)", False)
        elif reached + 1e-9 < c.needs:
            out[e.name] = (None, f"not evaluated: needs {c.needs:g} s, the run stopped at {reached:g} s", None)
        else:
            checks[e.name] = c
    names = sorted({n for c in checks.values() for n in c.names})
    if names:
        for t, cols in chunks(path, names):
            if len(t):
                for c in checks.values():
                    if c.names:
                        c.add(t, cols)
    for name, c in checks.items():
        out[name] = c.result()
    outcomes = []
    for e in expectations:
        value, text, met = out[e.name]
        outcomes.append(Outcome(e.name, None if met is None else bool(met), value, text, e.bound.text, e.paper, e.label))
    return outcomes


def record_outcomes(run_dir, outcomes) -> None:
    """Add the outcomes to the run's ``summary.json`` (``expectations``: one record each, and their counts)."""
    from ..engine.run_folder import read_summary, write_summary

    summary = read_summary(run_dir) or {}
    summary["expectations"] = [o.record() for o in outcomes]
    summary["expectations_met"] = sum(o.met is True for o in outcomes)
    summary["expectations_not_met"] = sum(o.met is False for o in outcomes)
    summary["expectations_not_evaluated"] = sum(o.met is None for o in outcomes)
    write_summary(Path(run_dir) / "summary.json", summary)
