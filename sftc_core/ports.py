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

    Subclasses declare ``ports`` (a tuple of :class:`Port`) and implement
    :meth:`initialize` (build the core objects from the parameter attributes,
    set the outputs at the start time) and :meth:`do_step` (advance from ``t``
    to ``t + h`` with the inputs held). Every port is an attribute of the block
    named like the port. A block without direct feedthrough (plant, scenario)
    computes its outputs from its state alone: after ``do_step(t, h)`` they
    belong to ``t + h``, and setting an input does not change them. Blocks whose
    outputs depend on their current inputs derive from :class:`FeedthroughBlock`.

    The wrappers (the FMU slave, the in-process loop) drive every block the same
    way: :meth:`start` once, then per step :meth:`inputs_changed` after
    assigning inputs, :meth:`update_outputs` before reading outputs, and
    :meth:`do_step`.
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

    def start(self, start_time: float) -> None:
        """Check the parameters, initialise, and compute the outputs at ``start_time`` [s] from the inputs assigned."""
        self.check_parameters()
        self.initialize(start_time)

    def inputs_changed(self) -> None:
        """Inputs were assigned. Without feedthrough the outputs do not depend on them: nothing to do."""

    def update_outputs(self) -> None:
        """Make the outputs those of the inputs assigned. Without feedthrough they already are."""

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


class FeedthroughBlock(Block):
    """A sampler (observer, controller): its outputs at ``t`` follow from its committed state and its inputs at ``t``.

    FMI 2.0 semantics for an output that depends on an input:

    * :meth:`evaluate` (``t``) computes the outputs from the committed state and
      the inputs as they are now, without committing anything; called again (an
      iterative master setting other inputs at the same instant) it starts over
      from the same committed state, so repeated evaluations are idempotent;
    * :meth:`do_step` (``t, h``) commits the evaluation at ``t`` (the one already
      made when no input was assigned since, else a new one), then
      :meth:`advance` moves the state to ``t + h``. Until inputs are assigned
      again, the outputs stay those of the committed evaluation;
    * :meth:`update_outputs` evaluates at the block's time (the start time, then
      ``t + h`` after each step) only if :meth:`inputs_changed` was called since the
      outputs were last computed.

    Subclasses implement :meth:`sample` (``t``): compute the outputs from the
    inputs, updating their core objects (filter, detector, solver memory) in
    place, exactly as one step of the sampler does; :meth:`save_state` /
    :meth:`restore_state`: a cheap token of whatever :meth:`sample` changes
    (references to arrays the core objects replace rather than modify, scalars),
    taken before the first evaluation of a step and put back before a repeated
    one; and, if the state moves between samples, :meth:`advance`.
    """

    direct_feedthrough = True

    def __init__(self) -> None:
        super().__init__()
        self._reset_evaluation(0.0)

    def _reset_evaluation(self, time: float) -> None:
        self.time = time  # [s] the instant the next evaluation belongs to
        self._committed = None  # save_state() token of the committed state ...
        self._uncommitted = False  # ... while the core objects hold an evaluation not yet committed
        self._evaluated = False  # the outputs and core objects hold the evaluation of the current inputs
        self._stale = True  # an input was assigned since the outputs were computed

    # hooks ----------------------------------------------------------------------
    def sample(self, t: float) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def save_state(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def restore_state(self, token) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def advance(self, t: float, h: float) -> None:
        """Move the committed state from ``t`` to ``t + h`` [s]. A sampler whose state is its last sample: nothing."""

    # protocol -------------------------------------------------------------------
    def start(self, start_time: float) -> None:
        super().start(start_time)
        self._reset_evaluation(start_time)
        self.update_outputs()  # no placeholders: the outputs at t_0 follow from the inputs assigned

    def evaluate(self, t: float) -> None:
        """Outputs at ``t`` [s] from the committed state and the current inputs; commits nothing."""
        if self._uncommitted:  # an evaluation since the last commit: start over from the committed state
            self.restore_state(self._committed)
        else:
            self._committed = self.save_state()
            self._uncommitted = True
        self._evaluated = False
        self.sample(t)
        self._evaluated = True
        self._stale = False

    def inputs_changed(self) -> None:
        self._evaluated = False
        self._stale = True

    def update_outputs(self) -> None:
        if self._stale:
            self.evaluate(self.time)

    def do_step(self, t: float, h: float) -> None:
        if not self._evaluated:
            self.evaluate(t)
        self._committed = None  # commit: the core objects' state is the evaluation's
        self._uncommitted = False
        self._evaluated = False
        self._stale = False  # the outputs stay the committed evaluation's until inputs are assigned
        self.advance(t, h)
        self.time = t + h
