"""``DIR/metrics.json`` after every run: tracking, estimation, fault detection, torque, interaction stiffness.

Everything is derived from the results file alone (``results.csv`` or
``results.arrows``, read in chunks of bounded size, twice: the events, then
the windows), so any scenario (ours or a user's) gets it, however long. Faults are the steps of the true parameter signals the
scenario FMU emits (``scenario.P``, ``scenario.k_j``); the observer watching
each is ``observer`` (MACCEPA) or ``observer_j`` (+SPEA).

Definitions (times in s, angles in deg, relative errors as fractions):

* ``tracking_rms_deg``: RMS of ``phi_o,d - phi_o`` over ``[settle, end]``,
  ``settle = min(5 s, half the run)``; ``tracking_rms_deg_windows``: the same
  over each window between faults (from 2 s after a fault, or from ``settle``).
* ``estimate_rms``: per estimated parameter, RMS of ``(estimate - truth) / truth``
  over each window between faults, starting 2 s after the window's fault
  (the Fig. 5 windows of docs/results-vs-paper.md: [2, 33), [35, 68), [70, 100) s).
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
  ``|dphi_o|, |dphi_o,d| < 0.01 rad/s``); None when the run has none. Past
  2^18 such samples (262 s at rest at 1 ms) the median is that of every
  2nd, 4th, ... one (:class:`~.streaming.Sample`), so memory stays bounded.
* ``adaptation_saturated_fraction``, ``..._first_time`` and ``..._fraction_after_fault``
  (from the first fault on): the Eq. (12) floor.
* ``not_computed``: for each metric that is None, why (a signal not recorded,
  no fault in the recorded window, ...), instead of a silent NaN.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..errors import OutputError
from ..engine.results_io import columns_of, results_in
from .streaming import Edges, Rms, Sample, Steps, chunks

ATTRIBUTION_WINDOW = 20.0  # s after a fault in which a (re-)alarm of its observer is not false
ESTIMATE_SKIP = 2.0        # s after a fault before its estimate window starts
STATIC_TAU_MIN = 0.5       # N m
STATIC_SPEED_MAX = 0.01    # rad/s
STATIC_NAMES = ("scenario.tau_int", "scenario.phi_o_d", "scenario.dphi_o_d", "plant.phi_o", "plant.dphi_o")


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


def _finite(x):
    return None if x is None or not math.isfinite(x) else float(x)


def _deg(x):
    return None if x is None else math.degrees(x)


def compute_metrics(columns, data) -> dict:
    """The metrics of one run from its ``(columns, data)`` (the whole array in memory)."""
    columns = list(columns)

    def source(names):
        idx = [columns.index(n) for n in ["time", *[n for n in names if n != "time"]]]
        yield data[:, 0], {columns[i]: data[:, i] for i in idx}

    return _compute(columns, source)


def metrics_of_file(path) -> dict:
    """The metrics of a results file, read chunk by chunk (bounded memory, twice through the file)."""
    return _compute(columns_of(path), lambda names: chunks(path, names))


def _compute(columns, source) -> dict:
    """Two passes over ``source(names)`` chunks: the events (fault steps, alarm edges), then every window."""
    signals = _truth_signals(columns)
    alarm_cols = [c for c in columns if c.endswith(".fault_alarm")]
    steps = {truth: Steps() for truth, _, _ in signals}
    edges = {c: Edges() for c in alarm_cols}
    start = end = None
    for t, cols in source([*steps, *edges]):
        if not len(t):
            continue
        start = float(t[0]) if start is None else start
        end = float(t[-1])
        for name, s in steps.items():
            s.add(t, cols[name])
        for name, e in edges.items():
            e.add(t, cols[name])
    m: dict = {"start_time": start, "end_time": end}
    notes = m["not_computed"] = {}
    settle = start + min(5.0, 0.5 * (end - start))
    fault_times = sorted({ft for s in steps.values() for ft in s.times})
    # second pass: every window sum and extreme
    tracking = window_rms = None
    out = "plant.phi_o_true" if "plant.phi_o_true" in columns else "plant.phi_o"
    needed = set()
    if "scenario.phi_o_d" in columns and "plant.phi_o" in columns:
        tracking = Rms(settle)
        bounds = [settle, *[ft + ESTIMATE_SKIP for ft in fault_times]]
        ends = [*fault_times, math.inf]
        window_rms = [(a, min(b, end), Rms(a, b)) for a, b in zip(bounds, ends) if a < min(b, end)]
        needed |= {"scenario.phi_o_d", out}
    else:
        notes["tracking_rms_deg"] = "scenario.phi_o_d or plant.phi_o not recorded"
    estimates = {}
    fault_ends = {}
    for truth, estimate, observer in signals:
        times = steps[truth].times
        starts, stops = [start + ESTIMATE_SKIP, *[s + ESTIMATE_SKIP for s in times]], [*times, end]
        estimates[estimate] = (truth, [(a, b, Rms(a, b)) for a, b in zip(starts, stops) if a < b])
        severity = f"{observer}.fault_severity"
        if severity in columns:
            fault_ends[truth] = (severity, [[ts, (times[i + 1] if i + 1 < len(times) else math.inf), None]
                                            for i, ts in enumerate(times)])
            needed.add(severity)
        needed |= {truth, estimate}
    tau_i = "controller.tau_i" if "controller.tau_i" in columns else None
    currents = [c for c in columns if c.startswith("plant.I_") and c[len("plant.I_"):].isdigit()]
    static = all(n in columns for n in STATIC_NAMES)
    sat = "controller.adaptation_saturated" if "controller.adaptation_saturated" in columns else None
    needed |= {*(n for n in (tau_i, sat) if n), *currents, *(STATIC_NAMES if static else ())}
    peaks = {c: 0.0 for c in ([tau_i] if tau_i else []) + currents}
    ratios = Sample()
    sat_n = sat_on = sat_after_n = sat_after_on = 0
    sat_first = None
    first_fault = fault_times[0] if fault_times else None
    for t, cols in source(sorted(needed)):
        if tracking is not None:
            err = cols["scenario.phi_o_d"] - cols[out]
            tracking.add(t, err)
            for _, _, w in window_rms:
                w.add(t, err)
        for estimate, (truth, windows) in estimates.items():
            x = cols[truth]
            rel = (cols[estimate] - x) / x
            for _, _, w in windows:
                w.add(t, rel)
        for truth, (severity, wins) in fault_ends.items():
            for win in wins:
                inside = np.nonzero((t >= win[0]) & (t < win[1]))[0]
                if inside.size:
                    win[2] = float(cols[severity][inside[-1]])
        for c in peaks:
            if len(t):
                peaks[c] = max(peaks[c], float(np.max(np.abs(cols[c]))))
        if static:
            tau, ref, dref, phi, dphi = (cols[n] for n in STATIC_NAMES)
            dev = ref - phi
            rest = (np.abs(tau) > STATIC_TAU_MIN) & (np.abs(dphi) < STATIC_SPEED_MAX) \
                & (np.abs(dref) < STATIC_SPEED_MAX) & (np.abs(dev) > 1e-6)
            ratios.add(tau[rest] / dev[rest])
        if sat is not None:
            on = cols[sat] > 0.5
            sat_n += on.size
            sat_on += int(on.sum())
            if sat_first is None and on.any():
                sat_first = float(t[np.argmax(on)])
            if first_fault is not None:
                after = t >= first_fault
                sat_after_n += int(after.sum())
                sat_after_on += int((on & after).sum())
    if tracking is not None:
        m["tracking_rms_deg"] = _finite(_deg(tracking.value))
        m["tracking_rms_deg_windows"] = [{"start": a, "end": b, "rms_deg": _finite(_deg(w.value))}
                                         for a, b, w in window_rms]
        if tracking.value is None:
            notes["tracking_rms_deg"] = f"the run ends at {end:g} s, before the tracking window starts"
    m["estimate_rms"] = {est: [{"start": a, "end": b, "relative_rms": _finite(w.value)} for a, b, w in windows]
                         for est, (_, windows) in estimates.items()}
    m["faults"] = []
    for truth, estimate, observer in signals:
        alarm = edges.get(f"{observer}.fault_alarm")
        times = steps[truth].times
        severity_at_end = {w[0]: w[2] for w in fault_ends.get(truth, (None, []))[1]}
        x0 = steps[truth].first
        for i, (ts, before, after) in enumerate(steps[truth].events):
            nxt = times[i + 1] if i + 1 < len(times) else math.inf
            hits = [e for e in alarm.times if ts <= e < nxt] if alarm is not None else []
            m["faults"].append({
                "component": observer, "signal": truth, "time": ts, "before": before, "after": after,
                "true_severity": 1.0 - after / before if before else None,
                "true_loss": 1.0 - after / x0 if x0 else None,
                "detected": bool(hits) if alarm is not None else None,
                "detection_time": hits[0] if hits else None,
                "detection_delay": hits[0] - ts if hits else None,
                "estimated_severity_at_end": severity_at_end.get(ts),
            })
    if signals and not m["faults"]:
        notes["faults"] = (f"no step of {', '.join(t for t, _, _ in signals)} between {start:g} and {end:g} s: "
                           "the run ends before the scheduled faults, or none is scheduled")
    false = []
    attributed = {observer: steps[truth].times for truth, _, observer in signals}
    for c in alarm_cols:
        observer = c.rsplit(".", 1)[0]
        faults_of = attributed.get(observer, [])
        false += [{"component": observer, "time": e} for e in edges[c].times
                  if not any(s <= e <= s + ATTRIBUTION_WINDOW for s in faults_of)]
    m["alarm_columns"] = alarm_cols
    m["false_alarms"] = len(false)
    m["false_alarm_times"] = sorted(false, key=lambda f: f["time"])
    delays = [f["detection_delay"] for f in m["faults"] if f["detection_delay"] is not None]
    m["max_detection_delay"] = max(delays) if delays else None
    if m["faults"] and not delays:
        notes["max_detection_delay"] = "no fault was detected"
    m["missed_faults"] = sum(1 for f in m["faults"] if f["detected"] is False)
    m["peak_motor_torque"] = peaks[tau_i] if tau_i else None
    if currents:
        m["peak_elastic_current"] = max(peaks[c] for c in currents)
    m["static_interaction_stiffness"] = ratios.median() if static else None
    if m["static_interaction_stiffness"] is None:
        notes["static_interaction_stiffness"] = (
            f"no sample at rest under a load (|tau_int| > {STATIC_TAU_MIN:g} N m, speeds < {STATIC_SPEED_MAX:g} rad/s)"
            if static else "tau_int, the reference or the output angle and speed not recorded")
    if sat is not None:
        m["adaptation_saturated_fraction"] = sat_on / sat_n if sat_n else None
        m["adaptation_saturated_first_time"] = sat_first
        m["adaptation_saturated_fraction_after_fault"] = sat_after_on / sat_after_n if sat_after_n else None
        if sat_after_n == 0:
            notes["adaptation_saturated_fraction_after_fault"] = "no fault in the recorded window"
    return m


def paper_system(master) -> bool:
    """Does ``master``'s system have the signals the paper's metrics read (``scenario.phi_o_d`` and
    ``plant.phi_o``, outputs of its FMUs)? Only then does ``run`` compute them: another tool's system gets no
    "not computed" line."""
    wanted = (("scenario", "phi_o_d"), ("plant", "phi_o"))
    return all(c in master.fmus and getattr(master.fmus[c].variables.get(n), "causality", None) == "output"
               for c, n in wanted)


def write_metrics(out_dir) -> Path:
    """Compute the metrics of the run in ``out_dir`` and write ``out_dir/metrics.json``; return its path."""
    out_dir = Path(out_dir)
    metrics = metrics_of_file(results_in(out_dir, purpose="no metrics"))  # in SI: streaming.si_chunks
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
    notes = m.get("not_computed", {})
    for key in ("tracking_rms_deg", "faults"):
        if key in notes and (key != "tracking_rms_deg" or m.get(key) is None):
            parts.append(f"{key.replace('_', ' ')}: not computed ({notes[key]})")
    return ", ".join(parts) or "no tracking or fault signals recorded"
