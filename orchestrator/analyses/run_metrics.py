"""``DIR/metrics.json`` after every run: tracking, estimation, fault detection, torque, interaction stiffness.

Everything is derived from ``results.csv`` alone, so any scenario (ours or a
user's) gets it. Faults are the steps of the true parameter signals the
scenario FMU emits (``scenario.P``, ``scenario.k_j``); the observer watching
each is ``observer`` (MACCEPA) or ``observer_j`` (+SPEA).

Definitions (times in s, angles in deg, relative errors as fractions):

* ``tracking_rms_deg``: RMS of ``phi_o,d - phi_o`` over ``[settle, end]``,
  ``settle = min(5 s, half the run)``; ``tracking_rms_deg_windows``: the same
  over each window between faults (from 2 s after a fault, or from ``settle``).
* ``estimate_rms``: per estimated parameter, RMS of ``(estimate - truth) / truth``
  over each window between faults, starting 2 s after the window's fault
  (the README's Fig. 5 windows [2, 33), [35, 68), [70, 100) s).
* ``faults``: one entry per step of a true parameter: time, component, values
  before/after, ``true_severity`` (this step's relative loss ``1 - after/before``),
  ``true_loss`` (loss from the run's initial value, what the detector's severity
  estimates), the detector's first alarm in ``[t_f, next step of that parameter)``,
  ``detection_delay`` (None: missed; a fault while the previous alarm is still
  on is missed) and the estimated severity at the end of the window.
* ``false_alarms``: rising edges of any ``fault_alarm`` that are not within
  ``ATTRIBUTION_WINDOW`` after a fault of the component that observer watches
  (an alarm before the first fault, or the wrong unit's observer, is false).
* ``peak_motor_torque``: max ``|controller.tau_i|`` [N m] (MACCEPA motor; +SPEA
  rigid unit) and, for the +SPEA, ``peak_elastic_current`` max ``|I_j|`` [A].
* ``static_interaction_stiffness``: median of ``tau_int / (phi_o,d - phi_o)``
  [N m/rad] over samples at rest under a load (``|tau_int| > 0.5 N m``,
  ``|dphi_o|, |dphi_o,d| < 0.01 rad/s``); None when the run has none.
* ``adaptation_saturated_fraction``, ``..._first_time`` and ``..._fraction_after_fault``
  (from the first fault on): the Eq. (12) floor.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..errors import OutputError
from .metrics import relative_estimate_rms, tracking_rms_deg
from .plotting import event_times
from ..engine.recorder import results_in
from ..system.units import results_in_si

ATTRIBUTION_WINDOW = 20.0  # s after a fault in which a (re-)alarm of its observer is not false
ESTIMATE_SKIP = 2.0        # s after a fault before its estimate window starts
STATIC_TAU_MIN = 0.5       # N m
STATIC_SPEED_MAX = 0.01    # rad/s


def _truth_signals(columns) -> list:
    """``(truth column, estimate column, observer component)`` for every estimated parameter recorded."""
    out = []
    if "scenario.P" in columns and "observer.P_hat" in columns:
        out.append(("scenario.P", "observer.P_hat", "observer"))
    for c in columns:
        if c.startswith("scenario.k_") and c[len("scenario.k_"):].isdigit():
            j = c[len("scenario.k_"):]
            if f"observer_{j}.k_hat" in columns:
                out.append((c, f"observer_{j}.k_hat", f"observer_{j}"))
    return out


def _rising_edges(t, x) -> list:
    on = np.asarray(x) > 0.5
    idx = np.nonzero(on[1:] & ~on[:-1])[0] + 1
    return [float(t[i]) for i in idx] + ([float(t[0])] if on.size and on[0] else [])


def _col(columns, data, name):
    return data[:, columns.index(name)] if name in columns else None


def _finite(x):
    return None if x is None or not math.isfinite(x) else float(x)


def compute_metrics(columns, data) -> dict:
    """The metrics of one run from its ``(columns, data)``."""
    t = data[:, 0]
    start, end = float(t[0]), float(t[-1])
    settle = start + min(5.0, 0.5 * (end - start))
    m: dict = {"start_time": start, "end_time": end}
    signals = _truth_signals(columns)
    fault_times = sorted({ft for truth, _, _ in signals for ft in event_times(t, _col(columns, data, truth))})
    if "scenario.phi_o_d" in columns and "plant.phi_o" in columns:
        out = "plant.phi_o_true" if "plant.phi_o_true" in columns else "plant.phi_o"
        m["tracking_rms_deg"] = _finite(tracking_rms_deg(columns, data, settle, output=out))
        bounds = [settle, *[ft + ESTIMATE_SKIP for ft in fault_times]]
        ends = [*fault_times, math.inf]
        m["tracking_rms_deg_windows"] = [
            {"start": a, "end": min(b, end), "rms_deg": _finite(tracking_rms_deg(columns, data, a, b, output=out))}
            for a, b in zip(bounds, ends) if a < min(b, end)]
    m["estimate_rms"] = {}
    m["faults"] = []
    attributed = {}
    for truth, estimate, observer in signals:
        x = _col(columns, data, truth)
        steps = event_times(t, x)
        starts, stops = [start + ESTIMATE_SKIP, *[s + ESTIMATE_SKIP for s in steps]], [*steps, end]
        m["estimate_rms"][estimate] = [
            {"start": a, "end": b, "relative_rms": _finite(relative_estimate_rms(columns, data, a, b, truth, estimate))}
            for a, b in zip(starts, stops) if a < b]
        alarm = _col(columns, data, f"{observer}.fault_alarm")
        edges = _rising_edges(t, alarm) if alarm is not None else []
        severity = _col(columns, data, f"{observer}.fault_severity")
        attributed[observer] = (steps, edges)
        for i, ts in enumerate(steps):
            nxt = steps[i + 1] if i + 1 < len(steps) else math.inf
            k = int(np.searchsorted(t, ts))
            before, after = float(x[k - 1]), float(x[k])
            hits = [e for e in edges if ts <= e < nxt]
            win = (t >= ts) & (t < nxt)
            m["faults"].append({
                "component": observer, "signal": truth, "time": ts, "before": before, "after": after,
                "true_severity": 1.0 - after / before if before else None,
                "true_loss": 1.0 - after / float(x[0]) if x[0] else None,
                "detected": bool(hits) if alarm is not None else None,
                "detection_time": hits[0] if hits else None,
                "detection_delay": hits[0] - ts if hits else None,
                "estimated_severity_at_end": float(severity[win][-1]) if severity is not None and win.any() else None,
            })
    false = []
    for c in columns:
        if c.endswith(".fault_alarm"):
            observer = c.rsplit(".", 1)[0]
            steps, edges = attributed.get(observer, ([], _rising_edges(t, _col(columns, data, c))))
            false += [{"component": observer, "time": e} for e in edges
                      if not any(s <= e <= s + ATTRIBUTION_WINDOW for s in steps)]
    m["alarm_columns"] = [c for c in columns if c.endswith(".fault_alarm")]
    m["false_alarms"] = len(false)
    m["false_alarm_times"] = sorted(false, key=lambda f: f["time"])
    delays = [f["detection_delay"] for f in m["faults"] if f["detection_delay"] is not None]
    m["max_detection_delay"] = max(delays) if delays else None
    m["missed_faults"] = sum(1 for f in m["faults"] if f["detected"] is False)
    tau_i = _col(columns, data, "controller.tau_i")
    m["peak_motor_torque"] = float(np.max(np.abs(tau_i))) if tau_i is not None else None
    currents = [c for c in columns if c.startswith("plant.I_") and c[len("plant.I_"):].isdigit()]
    if currents:
        m["peak_elastic_current"] = max(float(np.max(np.abs(_col(columns, data, c)))) for c in currents)
    m["static_interaction_stiffness"] = _static_stiffness(columns, data)
    sat = _col(columns, data, "controller.adaptation_saturated")
    if sat is not None:
        on = sat > 0.5
        m["adaptation_saturated_fraction"] = float(np.mean(on))
        m["adaptation_saturated_first_time"] = float(t[np.argmax(on)]) if on.any() else None
        after = t >= fault_times[0] if fault_times else None
        m["adaptation_saturated_fraction_after_fault"] = float(np.mean(on[after])) if after is not None and after.any() else None
    return m


def _static_stiffness(columns, data):
    names = ("scenario.tau_int", "scenario.phi_o_d", "scenario.dphi_o_d", "plant.phi_o", "plant.dphi_o")
    if not all(n in columns for n in names):
        return None
    tau, ref, dref, phi, dphi = (_col(columns, data, n) for n in names)
    dev = ref - phi
    rest = (np.abs(tau) > STATIC_TAU_MIN) & (np.abs(dphi) < STATIC_SPEED_MAX) & (np.abs(dref) < STATIC_SPEED_MAX) \
        & (np.abs(dev) > 1e-6)
    return float(np.median(tau[rest] / dev[rest])) if rest.any() else None


def write_metrics(out_dir) -> Path:
    """Compute the metrics of the run in ``out_dir`` and write ``out_dir/metrics.json``; return its path."""
    out_dir = Path(out_dir)
    _, columns, data = results_in(out_dir, purpose="no metrics")
    metrics = compute_metrics(columns, results_in_si(out_dir, columns, data))
    path = out_dir / "metrics.json"
    try:
        path.write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}; choose a writable folder with --out") from None
    return path


def summary_line(path) -> str:
    """One line for the terminal from a ``metrics.json``."""
    m = json.loads(Path(path).read_text(encoding="utf-8"))
    parts = []
    if m.get("tracking_rms_deg") is not None:
        parts.append(f"tracking RMS {m['tracking_rms_deg']:.3f} deg")
    delays = [f"{f['detection_delay']:.3f} s" if f["detection_delay"] is not None else "missed"
              for f in m.get("faults", []) if f["detected"] is not None]
    if delays:
        parts.append(f"detection delay {', '.join(delays)}")
    if any(c.endswith("fault_alarm") for c in m.get("alarm_columns", ())) or delays or m.get("false_alarms"):
        parts.append(f"{m['false_alarms']} false alarm(s)")
    return ", ".join(parts) or "no tracking or fault signals recorded"
