"""``[expect]`` in a scenario (and per case in a campaign): what a run must show, read and checked.

A scenario states bounds on the metrics the project computes and on any recorded signal::

    [expect]
    tracking = { metric = "tracking_rms", from = 5.0, bound = "<= 0.5 deg" }
    torque = { max_abs = "controller.tau_i", bound = "<= 12 N.m" }
    end_angle = { final = "plant.phi_o", bound = "-1 .. 1 deg" }
    at_12s = { value = "plant.phi_o", at = 12.0, bound = ">= 5 deg" }
    holds = { settles = "plant.phi_o", target = "0 deg", within = "2 deg", by = 8.0 }

Each key is the expectation's name (``scenario::name`` in JUnit). A bound is ``<= X``, ``< X``, ``>= X``,
``> X``, ``== X`` or ``A .. B``, followed by a unit of the quantity's dimension (the signal's display unit,
SI, or any other of the same dimension: ``deg`` or ``rad``, ``ms`` or ``s``, ``%`` for a fraction); a
quantity with a dimension needs its unit, a count or a fraction takes a plain number. Times (``from``,
``to``, ``at``, ``by``, ``last``) are seconds, as numbers or ``"500 ms"``. :data:`CHECKS` and :data:`METRICS`
list what can be bounded; :mod:`.expectations_eval` evaluates them from the streamed results.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

from ..errors import ScenarioError
from ..system.units import UnitParseError, parse_unit

#: checks of one recorded signal (the key names the signal): the value checked
CHECKS = {"max": "maximum", "min": "minimum", "max_abs": "maximum of |x|", "final": "final value",
          "value": "value at `at` (linear between samples)", "rms": "RMS over [from, to)",
          "settles": "max |x - target| from `by` to the end, against `within`"}
#: metrics the project computes (``metric = NAME``): their SI dimension
METRICS = {"tracking_rms": "rad", "detection_delay": "s", "false_alarms": "1", "estimate_rms": "1",
           "recovery_time": "s", "convergence_time": "s"}
OPTIONS = ("bound", "from", "to", "last", "at", "target", "within", "by", "estimate", "windows", "exclude_pushes",
           "paper")
_BOUND = re.compile(r"^\s*(<=|<|>=|>|==)?\s*([-+0-9.eE]+)\s*(?:\.\.\s*([-+0-9.eE]+))?\s*(.*?)\s*$")


@dataclass(frozen=True)
class Quantity:
    """A number with its unit as written: ``value`` in SI, ``text`` as the user wrote it."""

    si: float
    unit: str
    factor: float
    text: str


@dataclass(frozen=True)
class Bound:
    """``lo <= x <= hi`` (strict where said) in SI; ``unit`` and ``factor`` (SI per unit) show values as written."""

    lo: float | None
    hi: float | None
    lo_strict: bool
    hi_strict: bool
    unit: str
    factor: float
    text: str

    def holds(self, si: float) -> bool:
        if si is None or not math.isfinite(si):
            return False
        ok_lo = self.lo is None or (si > self.lo if self.lo_strict else si >= self.lo - 1e-12 * abs(self.lo))
        ok_hi = self.hi is None or (si < self.hi if self.hi_strict else si <= self.hi + 1e-12 * abs(self.hi))
        return ok_lo and ok_hi

    def show(self, si) -> str:
        """``si`` in the bound's unit (``0.312 deg``); ``-`` for none."""
        if si is None or not math.isfinite(si):
            return "-"
        return f"{si / self.factor:.4g}" + (f" {self.unit}" if self.unit else "")

    def worst(self, values):
        """The value of ``values`` (SI, None: missing) furthest on the wrong side: the one the line shows."""
        vals = [v for v in values if v is not None]
        if len(vals) < len(values) or not vals:
            return None
        return max(vals) if self.hi is not None else min(vals)


@dataclass(frozen=True)
class Expectation:
    """One ``[expect]`` entry: ``kind`` (a :data:`CHECKS` key or ``metric``), ``what`` (the signal or the metric)."""

    name: str
    kind: str
    what: str
    bound: Bound
    where: str
    start: float | None = None
    end: float | None = None
    last: float | None = None
    at: float | None = None
    target: Quantity | None = None
    by: float | None = None
    within: Quantity | None = None
    estimate: str | None = None
    windows: tuple | None = None
    exclude_pushes: float | None = None
    paper: str = ""

    @property
    def label(self) -> str:
        """``tracking_rms`` or ``max_abs(controller.tau_i)``, for lines and reports."""
        return self.what if self.kind == "metric" else f"{self.kind}({self.what})"

    def signals(self) -> list:
        """The recorded signals this expectation reads (a metric's come from the run's columns)."""
        return [] if self.kind == "metric" else [self.what]


@dataclass(frozen=True)
class Outcome:
    """An evaluated expectation: ``met`` True, False, or None (not evaluated: ``text`` says why)."""

    name: str
    met: bool | None
    value: float | None
    text: str
    bound: str
    paper: str = ""
    label: str = ""

    def record(self) -> dict:
        """Its entry in ``summary.json``."""
        return {"name": self.name, "check": self.label, "met": self.met, "value": self.value, "bound": self.bound,
                "text": self.text, "paper": self.paper}

    def line(self, scenario: str = "") -> str:
        """``NOT MET maccepa_fig5::tracking: 0.59 deg (bound <= 0.5 deg)``."""
        mark = "n/a    " if self.met is None else ("met    " if self.met else "NOT MET")
        return f"{mark} {scenario + '::' if scenario else ''}{self.name}: {self.text}"


def _number(text: str, where: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ScenarioError(f"{where}: {text!r} is not a number") from None


def unit_factor(unit: str, dimension: str, where: str) -> float:
    """SI per ``unit`` (``%``: 0.01); :class:`ScenarioError` if the unit is unknown or of another dimension."""
    if unit == "%":
        info_dim, factor = "1", 0.01
    else:
        try:
            info = parse_unit(unit or "1")
        except UnitParseError:
            raise ScenarioError(f"{where}: unit {unit!r} is not a unit expression (deg, rad, mm, N.m, s, ms, %)") from None
        if info.offset:
            raise ScenarioError(f"{where}: unit {unit!r} has an offset; give the bound in an absolute unit (K)")
        info_dim, factor = info.dimension(), info.factor
    if info_dim != dimension:
        need = "a plain number (or %)" if dimension == "1" else f"a unit of {dimension} in SI base units"
        got = "no unit" if not unit else f"{unit!r} ({info_dim})"
        raise ScenarioError(f"{where}: {got} for a quantity of {dimension}; give {need}, e.g. "
                            + ("\"<= 0.5 deg\"" if dimension == "rad" else "\"<= 0.5 s\"" if dimension == "s"
                               else "\"<= 3 %\"" if dimension == "1" else f"the signal's own unit"))
    return factor


def parse_bound(text, dimension: str, where: str) -> Bound:
    """``"<= 0.5 deg"``, ``"> 2"``, ``"5.6 .. 6.0 N.m/rad"`` against a quantity of SI ``dimension``."""
    if isinstance(text, bool) or not isinstance(text, str):
        raise ScenarioError(f"{where}: bound = {text!r}: write it as a string, e.g. \"<= 0.5 deg\" or \"1 .. 2 s\"")
    m = _BOUND.match(text)
    if m is None or (m.group(1) and m.group(3)):
        raise ScenarioError(f"{where}: bound = {text!r}: write \"<= X unit\", \"< X\", \">= X\", \"> X\", \"== X\" "
                            "or \"A .. B unit\"")
    op, a, b, unit = m.group(1), _number(m.group(2), where), m.group(3), m.group(4)
    factor = unit_factor(unit, dimension, where)
    x = a * factor
    if b is not None:
        hi = _number(b, where) * factor
        if hi < x:
            raise ScenarioError(f"{where}: bound = {text!r}: the lower end exceeds the upper")
        return Bound(x, hi, False, False, unit, factor, text.strip())
    if op is None:
        raise ScenarioError(f"{where}: bound = {text!r}: say how it compares: \"<= {text.strip()}\" or \">= ...\"")
    lo = x if op in (">=", ">", "==") else None
    hi = x if op in ("<=", "<", "==") else None
    return Bound(lo, hi, op == ">", op == "<", unit, factor, text.strip())


def parse_quantity(text, dimension: str, where: str) -> Quantity:
    """``"0.5 deg"`` or a plain number (dimensionless quantities) in SI."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return Quantity(float(text) * unit_factor("", dimension, where), "", 1.0, f"{text:g}")
    m = re.match(r"^\s*([-+0-9.eE]+)\s*(.*?)\s*$", text) if isinstance(text, str) else None
    if m is None:
        raise ScenarioError(f"{where}: {text!r}: write a number with its unit, e.g. \"0.5 deg\"")
    factor = unit_factor(m.group(2), dimension, where)
    return Quantity(_number(m.group(1), where) * factor, m.group(2), factor, text.strip())


def parse_time(value, where: str) -> float:
    """Seconds from ``12.5`` or ``"500 ms"``."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if not math.isfinite(value) or value < 0:
            raise ScenarioError(f"{where}: {value!r}: give a time >= 0 s")
        return float(value)
    return parse_quantity(value, "s", where).si


def parse_expectations(table, where: str, units=None) -> list:
    """The :class:`Expectation` list of an ``[expect]`` table; ``where`` names it (``FILE: [expect]``).

    ``units``: ``{signal: SI dimension}`` of the recorded signals (:func:`signal_dimensions`), to check each
    signal's name and bound unit before the run; None checks the syntax only (a campaign file before its runs)."""
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}: write [expect] as a table of name = {{ ... }} entries")
    return [_one(name, spec, f"{where} {name}", units) for name, spec in table.items()]


def _one(name: str, spec, where: str, units) -> Expectation:
    if not isinstance(spec, dict):
        raise ScenarioError(f"{where}: write {name} = {{ max = \"component.port\", bound = \"<= 1 unit\" }} or "
                            f"{{ metric = \"tracking_rms\", bound = \"<= 0.5 deg\" }}")
    kinds = [k for k in ("metric", *CHECKS) if k in spec]
    unknown = sorted(set(spec) - set(OPTIONS) - {"metric", *CHECKS})
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {', '.join(unknown)}; a check is one of metric, "
                            f"{', '.join(CHECKS)}; options: {', '.join(OPTIONS)}")
    if len(kinds) != 1:
        raise ScenarioError(f"{where}: give exactly one of metric = NAME or {', '.join(CHECKS)} = \"component.port\""
                            + (f" (found {', '.join(kinds)})" if kinds else ""))
    kind = kinds[0]
    what = spec[kind]
    if not isinstance(what, str):
        raise ScenarioError(f"{where}: {kind} = {what!r}: give a name as a string")
    if kind == "metric":
        if what not in METRICS:
            raise ScenarioError(f"{where}: metric = {what!r} is not computed; metrics: {', '.join(METRICS)}")
        dimension = METRICS[what]
    else:
        if "." not in what:
            raise ScenarioError(f"{where}: {kind} = {what!r}: name the signal as component.port, e.g. plant.phi_o")
        if units is not None and what not in units:
            raise ScenarioError(f"{where}: {kind} = {what!r} is not recorded; recorded: {', '.join(sorted(units))}")
        dimension = units.get(what, "1") if units is not None else None
    times = {k: parse_time(spec[k], f"{where} {k}") for k in ("from", "to", "last", "at", "by") if k in spec}
    if kind == "value" and "at" not in times:
        raise ScenarioError(f"{where}: value = {what!r} needs at = TIME [s]")
    if kind == "settles" and not {"target", "within", "by"} <= set(spec):
        raise ScenarioError(f"{where}: settles = {what!r} needs target = \"X unit\", within = \"X unit\" and by = TIME")
    if kind != "settles" and "bound" not in spec:
        raise ScenarioError(f"{where}: missing bound = \"<= X unit\" (or \">= X\", \"A .. B unit\")")
    if dimension is None:  # the signal's unit is not known yet: taken from the bound as written
        dimension = _dimension_of(spec.get("bound") or spec.get("within"), where)
    within = None
    if kind == "settles":
        within = parse_quantity(spec["within"], dimension, f"{where} within")
        bound = Bound(None, abs(within.si), False, False, within.unit, within.factor, f"within {within.text}")
    else:
        bound = parse_bound(spec["bound"], dimension, f"{where} bound")
    target = parse_quantity(spec["target"], dimension, f"{where} target") if "target" in spec else None
    if kind == "metric" and what == "convergence_time":
        if "within" not in spec:
            raise ScenarioError(f"{where}: metric = \"convergence_time\" needs within = \"3 %\" (relative error)")
        within = parse_quantity(spec["within"], "1", f"{where} within")
    windows = spec.get("windows")
    if windows is not None and (not isinstance(windows, list) or not all(isinstance(w, int) and not isinstance(w, bool)
                                                                          and w >= 0 for w in windows)):
        raise ScenarioError(f"{where}: windows = {windows!r}: a list of window numbers (0: before the first fault, "
                            "n: after the n-th)")
    exclude = spec.get("exclude_pushes")
    for key, value in (("estimate", spec.get("estimate")), ("paper", spec.get("paper"))):
        if value is not None and not isinstance(value, str):
            raise ScenarioError(f"{where}: {key} = {value!r}: give a string")
    return Expectation(name, kind, what, bound, where,
                       start=times.get("from"), end=times.get("to"), last=times.get("last"), at=times.get("at"),
                       target=target, by=times.get("by"), within=within, estimate=spec.get("estimate"),
                       windows=tuple(windows) if windows is not None else None,
                       exclude_pushes=parse_time(exclude, f"{where} exclude_pushes") if exclude is not None else None,
                       paper=spec.get("paper", ""))


def _dimension_of(text, where: str) -> str:
    """The SI dimension of the unit at the end of a bound or quantity as written (``1`` for none)."""
    m = _BOUND.match(text) if isinstance(text, str) else None
    unit = m.group(4) if m else ""
    if not unit or unit == "%":
        return "1"
    try:
        return parse_unit(unit).dimension()
    except UnitParseError:
        raise ScenarioError(f"{where}: unit {unit!r} is not a unit expression (deg, rad, mm, N.m, s, ms, %)") from None


def signal_dimensions(master) -> dict:
    """``{signal: SI dimension}`` of every column ``master`` records (``1`` for a signal without a unit)."""
    from ..system.units import column_units, resolve

    units, _ = column_units(master.recorded, master.fmus)
    out = {}
    for c, v in master.recorded:
        column = f"{c}.{v.name}"
        info = resolve(units[column], master.fmus[c].md) if column in units else None
        out[column] = info.dimension() if info is not None else "1"
    return out


def expectations_of(scenario, extra=None, where_extra: str = "", master=None) -> list:
    """The expectations of a loaded scenario (its ``[expect]``), then ``extra`` (a campaign case's ``expect``, same
    names replace the scenario's); with ``master``, each signal is checked against what it records."""
    units = signal_dimensions(master) if master is not None else None
    out = {e.name: e for e in parse_expectations(getattr(scenario, "expect", None) or {},
                                                 f"{scenario.path}: [expect]", units)}
    if extra:
        out.update({e.name: e for e in parse_expectations(extra, where_extra, units)})
    return list(out.values())
