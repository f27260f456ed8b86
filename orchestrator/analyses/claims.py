"""The paper's claims, each beside the number we measure, for ``python -m orchestrator report`` and the tests.

A :class:`Claim` belongs to a scenario (``scenarios/<stem>.toml``), quotes the paper (``paper``),
states the bound the project holds it to (``bound``: ours, where the paper gives no number), and
evaluates a finished :class:`~.scenario_facts.Run`: ``evaluate(run) -> (text, met)``. Fault times,
faulted units, true values, push windows and evaluation windows come from the run's scenario
(:mod:`.scenario_facts`), never from constants. ``needs(run)`` is the simulated time [s] the claim
needs; a shorter run (``report --quick``) marks it "not evaluated". The co-simulation tests assert
these same claims, so the report and the tests cannot disagree.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .metrics import relative_estimate_rms, settling_time, tracking_rms_deg

TRACKING_DEG = 0.5     # deg RMS: our reading of "accurately tracked"
TRACKING_FROM = 5.0    # s: the start transient (P-hat from 0 in Fig. 5) is left out
PROMPT_S = 5.0         # s: our reading of "promptly corrected" after a push ends
SETTLE_WINDOW = 1.0    # s: the window over which "settled" is judged
ESTIMATE_REL = 0.03    # relative RMS: our bound on an estimate
ESTIMATE_REL_SOFT = 0.04  # below P = 2 mm (a softer spring: the torque depends less on P)
ESTIMATE_SKIP = 2.0    # s after a fault before an estimate window starts
ESTIMATE_MIN_WINDOW = 10.0  # s: the shortest estimate window a claim is judged on
DETECTION_DELAY_MAX = 0.5  # s: our bound on the detector
PAPER_K1 = 5.8         # N m/rad: the paper's k-hat_1 after the fault (Section 5.2.1)
PAPER_K1_REL = 0.03    # our tolerance on it (issue 3's acceptance)
PAPER_K1_AFTER = 55.0  # s after the fault: the end of the paper's Fig. 8
APPROACH_FINAL_S = 5.0  # s: the end of the run, over which k-hat_1's error must have fallen further
APPROACH_RATIO = 0.9    # ... below this fraction of its error at PAPER_K1_AFTER
FAST_CONVERGED = 0.03  # relative: "converged" once |k-hat - k| / k stays below this
FAST_CONVERGE_S = 10.0  # s: our bound on the fast tuning's convergence time
FAST_FINAL_REL = 0.01  # relative RMS over the last FAST_FINAL_S: our bound on its final error
FAST_FINAL_S = 20.0


@dataclass(frozen=True)
class Claim:
    scenario: str
    what: str
    paper: str
    bound: str
    needs: Callable
    evaluate: Callable


def _tracking(run):
    v = tracking_rms_deg(run.columns, run.data, TRACKING_FROM, output=run.output())
    return f"{v:.3f} deg RMS over [{TRACKING_FROM:g} s, {run.end:.0f} s]", v <= TRACKING_DEG


def _tracking_free(run, after_push=3.0):
    """Tracking RMS from 5 s over the samples outside every push and the ``after_push`` s that follow it."""
    m = run.t >= TRACKING_FROM
    for s, e in run.pushes():
        m &= ~((run.t >= s) & (run.t < e + after_push))
    err = run.col("scenario.phi_o_d")[m] - run.col(run.output())[m]
    v = math.degrees(float(np.sqrt(np.mean(err * err))))
    return f"{v:.3f} deg RMS without interaction (from 5 s, {after_push:g} s after each push)", v <= TRACKING_DEG


def _estimate_windows(run):
    """``(start, end, fault or None)`` between faults: from 2 s after the start (or a fault) to the next fault."""
    faults = run.faults()
    starts = [float(run.t[0]) + ESTIMATE_SKIP] + [f.time + ESTIMATE_SKIP for f in faults]
    ends = [min(f.time, run.stop_time) for f in faults] + [run.stop_time]
    return [(a, b) for a, b in zip(starts, ends) if a < b]


def _p_windows(run):
    vals, bounds, names = [], [], []
    for a, b in _estimate_windows(run):
        p = float(np.median(run.col("scenario.P")[(run.t >= a) & (run.t < b)]))
        vals.append(relative_estimate_rms(run.columns, run.data, a, b, "scenario.P", "observer.P_hat"))
        bounds.append(ESTIMATE_REL_SOFT if p < 2e-3 else ESTIMATE_REL)
        names.append(f"[{a:g}, {b:g}) s at P = {1e3 * p:.2g} mm")
    text = ", ".join(f"{100 * v:.2f} % (bound {100 * c:g} %) over {n}" for v, c, n in zip(vals, bounds, names))
    return text, all(v <= c for v, c in zip(vals, bounds))


def _detection(run):
    faults = run.faults()
    if not faults:
        return "the scenario has no fault", False
    recorded = run.metrics.get("faults", [])
    delays = []
    for f in faults:  # the metrics' fault of the same signal within two steps of the scheduled time
        hit = [m for m in recorded if m["signal"] == f.truth and abs(m["time"] - f.time) <= 2 * run.step + 1e-9]
        delays.append(hit[0]["detection_delay"] if hit else None)
    text = ", ".join(f"{d * 1e3:.0f} ms" if d is not None else "missed" for d in delays)
    text += " after the faults at " + ", ".join(f"{f.time:g} s ({f.observer})" for f in faults)
    return text, all(d is not None and d <= DETECTION_DELAY_MAX for d in delays)


def _false_alarms(run):
    n = run.metrics.get("false_alarms", 0)
    when = ", ".join(f"{a['component']} at {a['time']:.2f} s" for a in run.metrics.get("false_alarm_times", [])[:3])
    return f"{n} false alarm(s)" + (f" ({when})" if when else ""), n == 0


def recovery_times(run, truth=None, estimate=None):
    """Settling time [s] after the end of each push (None: not settled before the next event), with the pushes."""
    faults = run.faults()
    truth = truth or (faults[0].truth if faults else "scenario.P")
    estimate = estimate or (faults[0].estimate if faults else "observer.P_hat")
    events = run.events() + [run.stop_time]
    out = []
    for s, e in run.pushes():
        nxt = min(x for x in events if x > s)
        out.append(((s, e), settling_time(run.columns, run.data, e, nxt, window=SETTLE_WINDOW, truth=truth,
                                          estimate=estimate, estimate_rel=ESTIMATE_REL)))
    return out


def _recovery(run):
    times = []
    for truth, est in _estimated(run):
        times.append(recovery_times(run, truth, est))
    per_push = [max((r[i][1] for r in times), key=lambda v: math.inf if v is None else v) for i in range(len(times[0]))]
    pushes = [p for p, _ in times[0]]
    text = ", ".join("not settled" if v is None else f"{v:.1f} s" for v in per_push)
    text += " after the pushes at " + ", ".join(f"{s:g}-{e:g} s" for s, e in pushes) + " end"
    return text, bool(per_push) and all(v is not None and v <= PROMPT_S for v in per_push)


def _estimated(run):
    """``(truth, estimate)`` columns of every estimated parameter."""
    if run.units:
        return [(f"scenario.k_{j}", f"observer_{j}.k_hat") for j in run.units]
    return [("scenario.P", "observer.P_hat")]


def _first_k_fault(run):
    faults = [f for f in run.faults() if f.truth.startswith("scenario.k_")]
    if not faults:
        raise ValueError("the scenario has no stiffness fault")
    return faults[0]


def _k1_paper(run):
    f = _first_k_fault(run)
    t_eval = f.time + PAPER_K1_AFTER
    k = float(run.col(f.estimate)[min(int(np.searchsorted(run.t, t_eval - 1e-9)), len(run.t) - 1)])
    return (f"{f.estimate.split('.')[0].replace('observer_', 'k-hat_')} = {k:.3f} N m/rad at {t_eval:g} s "
            f"({100 * (1 - k / f.before):.1f} % below {f.before:g}; true {f.after:g})"), abs(k / PAPER_K1 - 1) <= PAPER_K1_REL


def approach_errors(run, windows: int = 4, skip: float = 5.0) -> list:
    """Mean ``|k-hat - k|`` [N m/rad] of the faulted unit in ``windows`` equal windows from fault + ``skip`` to the end."""
    f = _first_k_fault(run)
    edges = np.linspace(f.time + skip, run.stop_time, windows + 1)
    err = np.abs(run.col(f.estimate) - run.col(f.truth))
    return [float(np.mean(err[(run.t >= a) & (run.t < b)])) for a, b in zip(edges[:-1], edges[1:])]


def _k1_approaching(run):
    """Still approaching the true value: the mean error falls in each of four windows from fault + 5 s to the end,
    and over the last APPROACH_FINAL_S it is below APPROACH_RATIO of the error at the paper's evaluation time
    (an estimate that stops at the paper's 5.8 keeps the error it had there)."""
    f = _first_k_fault(run)
    errs = approach_errors(run)
    err = np.abs(run.col(f.estimate) - run.col(f.truth))
    at_paper = float(err[min(int(np.searchsorted(run.t, f.time + PAPER_K1_AFTER - 1e-9)), len(run.t) - 1)])
    final = float(np.mean(err[run.t >= run.stop_time - APPROACH_FINAL_S]))
    text = (f"mean |k-hat - {f.after:g}| over four windows from {f.time + 5:g} s: "
            + ", ".join(f"{e:.3f}" for e in errs) + f" N m/rad; over the last {APPROACH_FINAL_S:g} s {final:.3f}, "
            f"{final / at_paper:.2f} of the {at_paper:.3f} at {f.time + PAPER_K1_AFTER:g} s")
    return text, all(b < a for a, b in zip(errs, errs[1:])) and final <= APPROACH_RATIO * at_paper


def convergence(run):
    """``(time after the fault [s] from which |k-hat - k|/k stays below FAST_CONVERGED, or None; final RMS)``."""
    f = _first_k_fault(run)
    after = run.t >= f.time
    rel = np.abs(run.col(f.estimate) / run.col(f.truth) - 1.0)
    outside = np.nonzero(after & (rel > FAST_CONVERGED))[0]
    t_conv = None
    if not outside.size:
        t_conv = 0.0
    elif outside[-1] + 1 < len(run.t):
        t_conv = float(run.t[outside[-1] + 1]) - f.time
    final = relative_estimate_rms(run.columns, run.data, run.stop_time - FAST_FINAL_S, math.inf, f.truth, f.estimate)
    return t_conv, final


def _fast_tuning(run):
    f = _first_k_fault(run)
    t_conv, final = convergence(run)
    text = (f"within {100 * FAST_CONVERGED:g} % of the true {f.after:g} N m/rad "
            + ("never" if t_conv is None else f"{t_conv:.1f} s after the fault")
            + f"; RMS error over the last {FAST_FINAL_S:g} s {100 * final:.2f} %")
    return text, t_conv is not None and t_conv <= FAST_CONVERGE_S and final <= FAST_FINAL_REL


def _unit2_deflection(run, span=20.0):
    f = _first_k_fault(run)
    healthy = [j for j in run.units if f"observer_{j}" != f.observer]
    if not healthy:
        raise ValueError(f"the system has no elastic unit besides the faulted {f.observer} (q = {len(run.units) + 1})")
    other = healthy[0]
    d = run.col(f"plant.phi_{other}") - run.col("plant.phi_o")
    before = float(np.sqrt(np.mean(d[(run.t >= f.time - span) & (run.t < f.time)] ** 2)))
    after = float(np.sqrt(np.mean(d[run.t >= run.stop_time - span] ** 2)))
    return (f"RMS deflection of unit {other}, last {span:g} s / {span:g} s before the fault: {after / before:.3f}"), after > before


# --- what each claim needs of a run, from its scenario -------------------------------------------
def _at(seconds):
    return lambda run: seconds


def _estimate_needs(run):
    """The last fault's estimate window needs ESTIMATE_MIN_WINDOW s after its ESTIMATE_SKIP."""
    return max([f.time for f in run.faults()] or [0.0]) + ESTIMATE_SKIP + ESTIMATE_MIN_WINDOW


def _after_k_fault(seconds):
    return lambda run: _first_k_fault(run).time + seconds


def _last_fault(extra):
    return lambda run: max([f.time for f in run.faults()] or [run.stop_time]) + extra


def _first_fault(run):
    return min([f.time for f in run.faults()] or [run.stop_time])


def _after_pushes(run):
    return max([e for _, e in run.pushes()] or [0.0]) + PROMPT_S + SETTLE_WINDOW


def _k1_eval(run):
    return _first_k_fault(run).time + PAPER_K1_AFTER


_TRACK = ('"accurately tracked"', f"RMS <= {TRACKING_DEG:g} deg from {TRACKING_FROM:g} s")
_TRACK_FREE = ('"accurately tracked when no interaction was present"',
               f"RMS <= {TRACKING_DEG:g} deg from {TRACKING_FROM:g} s, outside pushes and 3 s after each")
_DETECT = ("faults detected (Section 1)", f"alarm within {DETECTION_DELAY_MAX:g} s of each fault")
_FALSE = ("(no number in the paper)", "no alarm outside 20 s after a fault of the observed parameter")
_PROMPT = ('"promptly corrected once the interaction was removed"',
           f"tracking < {TRACKING_DEG:g} deg and estimate < {100 * ESTIMATE_REL:g} % RMS over {SETTLE_WINDOW:g} s "
           f"within {PROMPT_S:g} s of each push's end")
_P_EST = ('"accurately estimated"', f"RMS of (P-hat - P)/P <= {100 * ESTIMATE_REL:g} % per window from "
          f"{ESTIMATE_SKIP:g} s after each fault ({100 * ESTIMATE_REL_SOFT:g} % below P = 2 mm)")

CLAIMS = (
    Claim("maccepa_fig5", "tracking", *_TRACK, _at(10.0), _tracking),
    Claim("maccepa_fig5", "pretension estimate", *_P_EST, _estimate_needs, _p_windows),
    Claim("maccepa_fig5", "fault detection delay", *_DETECT, _last_fault(DETECTION_DELAY_MAX), _detection),
    Claim("maccepa_fig5", "false alarms", *_FALSE, _first_fault, _false_alarms),
    Claim("maccepa_fig6", "tracking", *_TRACK_FREE, _at(10.0), _tracking_free),
    Claim("maccepa_fig6", "recovery after pushes", *_PROMPT, _after_pushes, _recovery),
    Claim("maccepa_fig6", "fault detection delay", *_DETECT, _last_fault(DETECTION_DELAY_MAX), _detection),
    Claim("maccepa_fig6", "false alarms", *_FALSE, _first_fault, _false_alarms),
    Claim("maccepa_fig7", "recovery after pushes", *_PROMPT, _after_pushes, _recovery),
    Claim("maccepa_fig7", "fault detection delay", *_DETECT, _last_fault(DETECTION_DELAY_MAX), _detection),
    Claim("maccepa_fig7", "false alarms", *_FALSE, _first_fault, _false_alarms),
    Claim("spea_fig8", "tracking", *_TRACK, _at(10.0), _tracking),
    Claim("spea_fig8", "k-hat_1 at the end of the paper's run",
          '"lowered approximately 22 %: k-hat_1 = 5.8 N m/rad"',
          f"within {100 * PAPER_K1_REL:g} % of 5.8 N m/rad {PAPER_K1_AFTER:g} s after the fault", _k1_eval, _k1_paper),
    Claim("spea_fig8", "k-hat_1 approaching the true value", "(the paper's 5.8 is 4.5 % above the true 5.55)",
          f"mean error falls in each of four windows from fault + 5 s to the end, and over the last "
          f"{APPROACH_FINAL_S:g} s to <= {APPROACH_RATIO:g} of its value at fault + {PAPER_K1_AFTER:g} s",
          _after_k_fault(PAPER_K1_AFTER + APPROACH_FINAL_S), _k1_approaching),
    Claim("spea_fig8", "unit 2 deflection", '"trajectory of both elastic units were affected by fault occurrence"',
          "the healthy unit deflects more after the fault", _after_k_fault(40.0), _unit2_deflection),
    Claim("spea_fig8", "fault detection delay", *_DETECT, _last_fault(DETECTION_DELAY_MAX), _detection),
    Claim("spea_fig8", "false alarms", *_FALSE, _first_fault, _false_alarms),
    Claim("spea_fig8_fast", "k-hat_1 against the true value", '"coincided with expected values"',
          f"within {100 * FAST_CONVERGED:g} % within {FAST_CONVERGE_S:g} s of the fault; RMS <= "
          f"{100 * FAST_FINAL_REL:g} % over the last {FAST_FINAL_S:g} s", _after_k_fault(FAST_CONVERGE_S + FAST_FINAL_S),
          _fast_tuning),
    Claim("spea_fig8_fast", "tracking", *_TRACK, _at(10.0), _tracking),
    Claim("spea_fig8_fast", "fault detection delay", *_DETECT, _last_fault(DETECTION_DELAY_MAX), _detection),
    Claim("spea_fig8_fast", "false alarms", *_FALSE, _first_fault, _false_alarms),
    Claim("spea_fig9", "tracking", *_TRACK_FREE, _at(10.0), _tracking_free),
    Claim("spea_fig9", "recovery after pushes", *_PROMPT, _after_pushes, _recovery),
    Claim("spea_fig9", "fault detection delay", *_DETECT, _last_fault(DETECTION_DELAY_MAX), _detection),
    Claim("spea_fig9", "false alarms", *_FALSE, _first_fault, _false_alarms),
)


def claims_for(stem: str) -> list:
    return [c for c in CLAIMS if c.scenario == stem]


def claim(stem: str, what: str) -> Claim:
    """The claim ``what`` of scenario ``stem`` (KeyError naming the claims there)."""
    for c in claims_for(stem):
        if c.what == what:
            return c
    raise KeyError(f"{stem} has no claim {what!r}; it has {', '.join(c.what for c in claims_for(stem))}")


def evaluate(c: Claim, run, reached: float | None = None) -> tuple:
    """``(text, met)`` of claim ``c`` on ``run``; ``met`` is None if the run is too short for it."""
    reached = run.end if reached is None else reached  # the last row is the state at t_stop
    try:
        needs = c.needs(run)
        if reached + 1e-9 < needs:
            return f"not evaluated: needs {needs:g} s, the run stopped at {reached:g} s", None
        text, met = c.evaluate(run)
    except (KeyError, ValueError, IndexError) as exc:
        return f"could not evaluate: {exc}", False
    return text, bool(met)
