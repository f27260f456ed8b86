"""What a run's scenario says: parameter values, fault and push times, the observers, model mismatch.

The claims (:mod:`.claims`) and the report read fault times, faulted units, push windows and the
true parameter values from here, never from constants, so a claim follows its scenario when the
scenario (or a ``--set``) changes.

:func:`scenario_values` resolves every parameter of every component: the value the scenario sets
(in the port's SI unit) or the FMU's start value. :func:`model_mismatch` compares each model
parameter of the observers and the controller with the plant's value of the same name and lists
the plant effects no model knows (unmodelled friction, a torque-sensor bias).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from sftc_core.stimuli import parse_numbers

#: parameters of a model component that are not a model of the plant (initial estimates, tuning, seeds)
NOT_MODEL = ("seed", "substeps")
#: plant parameters that no observer or controller models, with the value that means "absent"
UNMODELLED = {"unmodelled_friction": False, "tau_meas_bias": 0.0}


def _start(v):
    """The start value of an fmpy ``ScalarVariable`` as a Python value."""
    s = v.start
    if s is None:
        return None
    if v.type == "Real":
        return float(s)
    if v.type in ("Integer", "Enumeration"):
        return int(s)
    if v.type == "Boolean":
        return s in (True, "true", "1", 1)
    return s


def scenario_values(master) -> dict:
    """``{component: {parameter: value}}`` of every parameter: the scenario's (SI) value or the FMU's start."""
    out = {}
    for c in master.components:
        set_values = master.parameters.get(c, {})
        out[c] = {v.name: set_values.get(v.name, _start(v)) for v in master.fmus[c].md.modelVariables
                  if v.causality == "parameter"}
        out[c]["__model__"] = master.fmus[c].md.modelName
    return out


@dataclass(frozen=True)
class Fault:
    """One step of a true parameter: time [s], truth column, observer watching it, value before and after."""

    time: float
    truth: str
    estimate: str
    observer: str
    before: float
    after: float

    @property
    def loss(self) -> float:
        return 1.0 - self.after / self.before


class Run:
    """One finished run: ``columns``, ``data`` (the results), ``metrics`` (``metrics.json``) and ``values``
    (:func:`scenario_values` of its scenario; empty if unknown)."""

    def __init__(self, columns, data, metrics: dict, values: dict | None = None, stop_time: float | None = None) -> None:
        self.columns, self.data, self.metrics = columns, data, metrics
        self.values = values or {}
        self.t = data[:, 0]
        self.stop_time = stop_time if stop_time is not None else (float(self.t[-1]) if len(self.t) else 0.0)  # the last row is t_stop

    @classmethod
    def of(cls, master, columns, data, metrics: dict | None = None):
        """The run of ``master``'s scenario with these results (metrics computed if not given)."""
        if metrics is None:
            from .run_metrics import compute_metrics

            metrics = compute_metrics(columns, data)
        return cls(columns, data, metrics, scenario_values(master), master.scenario.stop_time)

    @property
    def step(self) -> float:
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def end(self) -> float:
        return float(self.t[-1])

    def col(self, name):
        return self.data[:, self.columns.index(name)]

    def value(self, component: str, name: str, default=None):
        return self.values.get(component, {}).get(name, default)

    def numbers(self, component: str, name: str) -> tuple:
        raw = self.value(component, name, "")
        return parse_numbers(f"{component}.{name}", raw if raw is not None else "")

    @property
    def units(self) -> list:
        """+SPEA elastic units with an observer (``observer_j``); empty for the MACCEPA."""
        return sorted(int(c.split("_", 1)[1]) for c in self.values if c.startswith("observer_") and c[9:].isdigit())

    def faults(self) -> list:
        """Every fault the scenario schedules, in time order (MACCEPA pretension, +SPEA spring stiffnesses)."""
        out = []
        if "observer" in self.values:
            out += self._steps("P", "observer.P_hat", "observer")
        for j in self.units:
            out += self._steps(f"k_{j}", f"observer_{j}.k_hat", f"observer_{j}")
        return sorted(out, key=lambda f: f.time)

    def _steps(self, name, estimate, observer) -> list:
        value = self.value("scenario", f"{name}_initial")
        times, values = self.numbers("scenario", f"{name}_step_times"), self.numbers("scenario", f"{name}_step_values")
        out = []
        for ts, v in zip(times, values):
            if v != value:
                out.append(Fault(float(ts), f"scenario.{name}", estimate, observer, float(value), float(v)))
            value = v
        return out

    def pushes(self) -> list:
        """``(start, end)`` [s] of every push (sin^2 pulse) the scenario applies."""
        duration = float(self.value("scenario", "push_duration", 0.0) or 0.0)
        return [(float(s), float(s) + duration) for s in self.numbers("scenario", "push_times")]

    def events(self) -> list:
        """Fault and push start times [s], sorted."""
        return sorted([f.time for f in self.faults()] + [s for s, _ in self.pushes()])

    def output(self) -> str:
        return "plant.phi_o_true" if "plant.phi_o_true" in self.columns else "plant.phi_o"


def model_mismatch(values: dict) -> list:
    """``["controller.m +10 %", "plant.unmodelled_friction", ...]``: every model parameter of an observer or
    the controller that differs from the plant's value of the same name, and every unmodelled plant effect."""
    plant = values.get("plant", {})
    out = []
    for c, table in values.items():
        if c in ("plant", "scenario"):
            continue
        for name, v in table.items():
            if name.startswith("__") or name in NOT_MODEL or name.endswith("_0") or name not in plant:
                continue
            p = plant[name]
            if v == p:
                continue
            if isinstance(v, (int, float)) and isinstance(p, (int, float)) and not isinstance(v, bool) and p:
                out.append(f"{c}.{name} {100 * (v / p - 1):+.3g} %")
            else:
                out.append(f"{c}.{name} = {v!r} (plant {p!r})")
    for name, absent in UNMODELLED.items():
        if name in plant and plant[name] != absent:
            out.append(f"plant.{name} = {plant[name]!r} (not modelled)")
    return out


def initial_estimate_offsets(values: dict) -> list:
    """``["observer_1.k_hat_0 +10 %"]``: initial estimates that differ from the true initial value."""
    sc = values.get("scenario", {})
    out = []
    pairs = [("observer", "P_hat_0", "P_initial")]
    pairs += [(c, "k_hat_0", f"k_{c.split('_', 1)[1]}_initial") for c in values if c.startswith("observer_")]
    for c, est, truth in pairs:
        if c in values and truth in sc and est in values[c]:
            v, p = values[c][est], sc[truth]
            if p and isinstance(v, (int, float)) and not math.isclose(v, p, rel_tol=1e-12):
                out.append(f"{c}.{est} {100 * (v / p - 1):+.3g} %")
    return out


def match_label(values: dict) -> str:
    """``matched`` or ``mismatched (...)`` for the report."""
    diff = model_mismatch(values)
    return "matched" if not diff else "mismatched (" + ", ".join(diff) + ")"
