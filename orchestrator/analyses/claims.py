"""The paper's claims, each beside the number we measure, for ``python -m orchestrator report``.

A :class:`Claim` belongs to a scenario (``scenarios/<stem>.toml``), quotes the
paper (or names the project's acceptance bound where the paper gives no
number), and evaluates a run: ``evaluate(run) -> (text, met)`` with
``met`` True / False. ``needs`` is the simulated time the claim needs [s]; a
shorter run (``report --quick``) marks it "not evaluated". Add a claim by
appending to :data:`CLAIMS`; a scenario without claims still gets its figure
and metrics in the report.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .metrics import relative_estimate_rms, settling_time, tracking_rms_deg
from .plotting import event_times

PROMPT_S = 5.0   # s: our reading of "promptly corrected" after a push ends
DETECTION_DELAY_MAX = 0.5  # s: the project's acceptance bound for the detector


@dataclass(frozen=True)
class Claim:
    scenario: str
    what: str
    paper: str
    needs: float
    evaluate: Callable


class Run:
    """One finished scenario run: ``columns``, ``data`` (``results.csv``) and ``metrics`` (``metrics.json``)."""

    def __init__(self, columns, data, metrics: dict) -> None:
        self.columns, self.data, self.metrics = columns, data, metrics
        self.t = data[:, 0]

    def col(self, name):
        return self.data[:, self.columns.index(name)]

    @property
    def end(self) -> float:
        return float(self.t[-1])


def _tracking(run, bound=0.5):
    out = "plant.phi_o_true" if "plant.phi_o_true" in run.columns else "plant.phi_o"
    v = tracking_rms_deg(run.columns, run.data, 5.0, output=out)
    return f"{v:.3f} deg RMS over [5 s, {run.end:.0f} s]", v <= bound


def _tracking_free(run, bound=0.5, after_push=3.0):
    """Tracking RMS from 5 s over the samples without interaction (and not within ``after_push`` s of a push's end)."""
    out = "plant.phi_o_true" if "plant.phi_o_true" in run.columns else "plant.phi_o"
    free = np.abs(run.col("scenario.tau_int")) <= 0.05
    last_push = np.maximum.accumulate(np.where(~free, run.t, -np.inf))
    m = (run.t >= 5.0) & free & (run.t - last_push > after_push)
    err = run.col("scenario.phi_o_d")[m] - run.col(out)[m]
    v = math.degrees(float(np.sqrt(np.mean(err * err))))
    return f"{v:.3f} deg RMS without interaction (from 5 s, {after_push:g} s after each push)", v <= bound


def _p_windows(run):
    windows, bounds = ((2, 33), (35, 68), (70, 100)), (0.03, 0.03, 0.04)
    vals = [relative_estimate_rms(run.columns, run.data, a, b, "scenario.P", "observer.P_hat") for a, b in windows]
    text = ", ".join(f"{100 * v:.2f} %" for v in vals) + " (windows [2, 33), [35, 68), [70, 100) s)"
    return text, all(v <= b for v, b in zip(vals, bounds))


def _detection(run):
    faults = [f for f in run.metrics.get("faults", []) if f["detected"] is not None]
    if not faults:
        return "no fault_alarm recorded", False
    delays = [f["detection_delay"] for f in faults]
    text = ", ".join(f"{d * 1e3:.0f} ms" if d is not None else "missed" for d in delays)
    text += " after the faults at " + ", ".join(f"{f['time']:g} s" for f in faults)
    return text, all(d is not None and d <= DETECTION_DELAY_MAX for d in delays)


def _false_alarms(run):
    n = run.metrics.get("false_alarms", 0)
    when = ", ".join(f"{a['component']} at {a['time']:.2f} s" for a in run.metrics.get("false_alarm_times", [])[:3])
    return f"{n} false alarm(s)" + (f" ({when})" if when else ""), n == 0


def _settling(run, truth="scenario.P", estimate="observer.P_hat", rel=0.03):
    """Settling after each push (tracking < 0.5 deg and estimate < ``rel`` RMS over 1 s)."""
    tau = run.col("scenario.tau_int")
    starts = event_times(run.t, tau, threshold=0.05)
    ends = [float(run.t[np.nonzero((run.t > s) & (np.abs(tau) <= 0.05))[0][0]]) if ((run.t > s) & (np.abs(tau) <= 0.05)).any()
            else run.end for s in starts]
    vals = []
    for i, (s, e) in enumerate(zip(starts, ends)):
        before = starts[i + 1] if i + 1 < len(starts) else run.end
        vals.append(settling_time(run.columns, run.data, e, before, window=1.0, truth=truth, estimate=estimate,
                                  estimate_rel=rel))
    text = ", ".join("not settled" if v is None else f"{v:.1f} s" for v in vals)
    text += " after the pushes at " + ", ".join(f"{s:.0f} s" for s in starts) + " end"
    return text, bool(vals) and all(v is not None and v <= PROMPT_S for v in vals)


def _spea_settling(run):
    return _settling(run, truth="scenario.k_1", estimate="observer_1.k_hat")


def _k1_drop(run):
    t_eval = 100.0
    k = float(run.col("observer_1.k_hat")[np.searchsorted(run.t, t_eval)])
    drop = 1.0 - k / 7.4
    return f"k-hat_1 = {k:.2f} N m/rad at {t_eval:g} s ({100 * drop:.1f} % below 7.4)", abs(drop - 0.22) <= 0.05


def _unit2_deflection(run):
    d = run.col("plant.phi_2") - run.col("plant.phi_o")
    before = float(np.sqrt(np.mean(d[(run.t >= 25) & (run.t < 45)] ** 2)))
    after = float(np.sqrt(np.mean(d[(run.t >= 100) & (run.t < 120)] ** 2)))
    return f"RMS deflection of unit 2 after / before the fault: {after / before:.2f}", after > before


def _fast_estimate(run):
    v = relative_estimate_rms(run.columns, run.data, 55.0, math.inf, "scenario.k_1", "observer_1.k_hat")
    return f"{100 * v:.2f} % RMS of (k-hat_1 - k_1)/k_1 over [55 s, end]", v <= 0.03


_TRACK = '"accurately tracked" (our bound: 0.5 deg RMS)'
_TRACK_FREE = '"accurately tracked when no interaction was present" (our bound: 0.5 deg RMS)'
_DETECT = "faults detected (Section 1; our bound: within 0.5 s)"
_FALSE = "no false alarms (our acceptance)"
_PROMPT = f'"promptly corrected" once the interaction is removed (our reading: settled within {PROMPT_S:g} s)'

CLAIMS = (
    Claim("maccepa_fig5", "tracking", _TRACK, 10.0, _tracking),
    Claim("maccepa_fig5", "pretension estimate", '"accurately estimated" (bounds 3 %, 3 %, 4 %)', 100.0, _p_windows),
    Claim("maccepa_fig5", "fault detection delay", _DETECT, 70.0, _detection),
    Claim("maccepa_fig5", "false alarms", _FALSE, 33.0, _false_alarms),
    Claim("maccepa_fig6", "tracking", _TRACK_FREE, 10.0, _tracking_free),
    Claim("maccepa_fig6", "recovery after pushes", _PROMPT, 100.0, _settling),
    Claim("maccepa_fig6", "fault detection delay", _DETECT, 47.0, _detection),
    Claim("maccepa_fig6", "false alarms", _FALSE, 46.0, _false_alarms),
    Claim("maccepa_fig7", "recovery after pushes", _PROMPT, 120.0, _settling),
    Claim("maccepa_fig7", "fault detection delay", _DETECT, 80.0, _detection),
    Claim("maccepa_fig7", "false alarms", _FALSE, 79.0, _false_alarms),
    Claim("spea_fig8", "tracking", _TRACK, 10.0, _tracking),
    Claim("spea_fig8", "k-hat_1 after the fault", '"lowered approximately 22 %: k-hat_1 = 5.8 N m/rad" (within 5 points)',
          100.0, _k1_drop),
    Claim("spea_fig8", "unit 2 deflection", '"increase the deflection of unit 2"', 120.0, _unit2_deflection),
    Claim("spea_fig8", "fault detection delay", _DETECT, 46.0, _detection),
    Claim("spea_fig8", "false alarms", _FALSE, 45.0, _false_alarms),
    Claim("spea_fig8_fast", "k-hat_1 after the fault", "estimate coincides with the expected value (our bound: 3 % RMS)",
          120.0, _fast_estimate),
    Claim("spea_fig9", "tracking", _TRACK_FREE, 10.0, _tracking_free),
    Claim("spea_fig9", "recovery after pushes", _PROMPT, 130.0, _spea_settling),
    Claim("spea_fig9", "fault detection delay", _DETECT, 74.0, _detection),
    Claim("spea_fig9", "false alarms", _FALSE, 73.0, _false_alarms),
)


def claims_for(stem: str) -> list:
    return [c for c in CLAIMS if c.scenario == stem]
