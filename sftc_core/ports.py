"""Typed port declarations shared by the FMU wrappers, the master and the tests.

A :class:`Port` says everything an FMI model description needs about one
variable (name, causality, type, unit, description, start, physical range), so
each FMU script only registers the ports its block declares, and the in-process
reference loop sets and reads the very same attributes without FMI.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .errors import ParameterError

CAUSALITIES = ("parameter", "input", "output")
TYPES = ("Real", "Integer", "Boolean", "String")


@dataclass(frozen=True)
class Port:
    """One variable of a block.

    name : FMI variable name, after the paper's symbol (``phi_o``, ``P_hat``)
    causality : "parameter", "input" or "output"
    type : "Real", "Integer", "Boolean" or "String"
    start : start value (parameters and inputs; outputs get theirs at initialisation)
    unit : FMI unit name (``N.m``, ``rad``, ``m``...) or "" for dimensionless
    description : meaning, sign convention and equation number
    min, max : physical range, or None
    """

    name: str
    causality: str
    type: str = "Real"
    start: Any = 0.0
    unit: str = ""
    description: str = ""
    min: float | None = None
    max: float | None = None

    def __post_init__(self) -> None:
        if self.causality not in CAUSALITIES:
            raise ValueError(f"port {self.name}: causality {self.causality!r} not in {CAUSALITIES}")
        if self.type not in TYPES:
            raise ValueError(f"port {self.name}: type {self.type!r} not in {TYPES}")


def real(name: str, causality: str, start: float = 0.0, unit: str = "", description: str = "",
         min: float | None = None, max: float | None = None) -> Port:
    """Shorthand for a Real port."""
    return Port(name, causality, "Real", float(start), unit, description, min, max)


def parameter(name: str, start: Any, unit: str = "", description: str = "",
              min: float | None = None, max: float | None = None) -> Port:
    """A parameter port; its type follows the Python type of ``start``."""
    if isinstance(start, bool):
        kind = "Boolean"
    elif isinstance(start, int):
        kind = "Integer"
    elif isinstance(start, str):
        kind = "String"
    else:
        kind, start = "Real", float(start)
    return Port(name, "parameter", kind, start, unit, description, min, max)


class Block:
    """A co-simulation component in plain Python.

    Subclasses declare ``ports`` (a tuple of :class:`Port`) and
    ``direct_feedthrough`` (whether outputs after ``do_step(t, h)`` are computed
    from the inputs at ``t``: samplers such as observer and controller), and
    implement :meth:`initialize` (build the core objects from the parameter
    attributes, set the outputs at the start time) and :meth:`do_step`.
    Every port is an attribute of the block named like the port.
    """

    ports: tuple = ()
    direct_feedthrough: bool = False

    def __init__(self) -> None:
        for p in self.ports:
            setattr(self, p.name, p.start)

    def initialize(self, start_time: float) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def do_step(self, t: float, h: float) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def check_parameters(self) -> None:
        """Raise :class:`ParameterError` unless every Real parameter is finite and inside its declared range.

        The FMU wrapper calls this before :meth:`initialize`, so the FMUs refuse
        bad values in any importer, not only behind the project's master.
        """
        for p in self.ports:
            if p.causality != "parameter" or p.type != "Real":
                continue
            v = getattr(self, p.name)
            unit = f" {p.unit}" if p.unit else ""
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"parameter {p.name} = {v!r}{unit} is not finite; give a finite value ({p.description})")
            if (p.min is not None and v < p.min) or (p.max is not None and v > p.max):
                lo = "-inf" if p.min is None else repr(p.min)
                hi = "inf" if p.max is None else repr(p.max)
                raise ParameterError(f"parameter {p.name} = {v!r}{unit} is outside its range [{lo}, {hi}]{unit} "
                                     f"({p.description})")

    def port(self, name: str) -> Port:
        for p in self.ports:
            if p.name == name:
                return p
        raise KeyError(name)
