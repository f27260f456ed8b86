"""How an FMU drives a :class:`sftc_core.ports.Block`, whatever the FMI version: the part both adapters share.

:class:`BlockDriver` is a mixin without FMI imports. An adapter
(:class:`sftc_fmu.slave.BlockSlave` on pythonfmu's ``Fmi2Slave``,
:class:`sftc_fmu.fmi3.Fmi3BlockSlave` on pythonfmu3's ``Fmi3Slave``) registers
each port as a variable of its standard (:meth:`_register_port` returns the
value reference), logs errors with its standard's status (:meth:`_log_error`)
and maps its get/set calls to :meth:`_get`/:meth:`_set` by the block's type
names (``Real``, ``Integer``, ``Boolean``).

Timing (both standards): a set of an input tells the block its inputs changed;
a get of an output of a block with direct feedthrough first evaluates the
outputs from the block's committed state and the inputs just set (nothing
advances; repeated set/get at one instant gives the same values); ``doStep(t,
h)`` commits that evaluation (or makes it, when no get came between) and
advances the state to ``t + h``. In initialisation mode a get computes the
outputs at the start time on a copy of the block.
"""
from __future__ import annotations

import copy
import json
import operator
import os
import traceback

from . import state as state_format

CONFIG_FILE = "fmu_config.json"
STEP_SIZE = 1e-3  # [s] the communication step every FMU is designed and tested at (DefaultExperiment)
#: the block's value types that the batched get/set move (String goes through the adapter's own path)
BATCHED_TYPES = ("Real", "Integer", "Boolean")


def read_fmu_config(resources) -> dict:
    """Build-time configuration that ``build_fmus.py`` writes into ``resources/`` (empty if absent)."""
    if resources:
        path = os.path.join(str(resources), CONFIG_FILE)
        if os.path.isfile(path):
            with open(path, encoding="utf-8") as f:
                return json.load(f)
    return {}


def format_number(value) -> str:
    """A float attribute of the model description, exact (``repr``)."""
    return repr(float(value))


def range_attributes(port) -> dict:
    """``min``/``max`` model-description attributes of a Real port's declared range (those it declares)."""
    if port.type != "Real":
        return {}
    return {key: format_number(value) for key, value in (("min", port.min), ("max", port.max)) if value is not None}


class BlockDriver:
    """The version-neutral driving of a block; see the module docstring. Subclasses (the FMU scripts) set
    ``model_name`` and ``description`` and implement :meth:`make_block` (it receives the configuration dict)."""

    model_name = "block"
    description = "sftc block"
    author = "sftc-cosim"
    version = "0.1.0"
    license = "MIT"
    #: the standard's names of the block's types, for messages (FMI 3.0: Float64, Int32)
    type_names = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean"}

    def make_block(self, config: dict):  # pragma: no cover - overridden
        raise NotImplementedError

    # adapter hooks ---------------------------------------------------------------
    def _register_port(self, port) -> int:  # pragma: no cover - overridden
        """Register ``port`` with the FMI library; its value reference."""
        raise NotImplementedError

    def _log_error(self, message: str) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    # set-up ------------------------------------------------------------------------
    def _start_driving(self) -> None:
        """Read the configuration, make the block and register its ports (the adapter's ``__init__`` calls it)."""
        self.config = read_fmu_config(self.resources)
        self.modelName = self.config.get("model_name", self.model_name)
        self.block = self.make_block(self.config)
        self._start_time = 0.0
        # between enterInitializationMode and exitInitializationMode outputs are computed on demand from the
        # current parameters and inputs (initial unknowns), so an importer that propagates connected values in
        # initialisation mode (fmpy's container FMU, libcosim) reads the initial outputs
        self._in_initialization = False
        self._initial_outputs_stale = True
        self._started = False  # exitInitializationMode has started the block: outputs follow the inputs
        # value reference -> block attribute per type, for the batched get/set below
        self._names = {kind: {} for kind in BATCHED_TYPES}
        self._names.update({"set " + kind: {} for kind in BATCHED_TYPES})
        for port in self.block.ports:
            vr = self._register_port(port)
            if port.type in BATCHED_TYPES:
                self._names[port.type][vr] = port.name
                if port.causality != "output":
                    self._names["set " + port.type][vr] = port.name
        self._batches = {}
        self._last = {k: [None, None] for k in self._names}

    # getters and setters look the block up at call time: setFMUState replaces it
    def _port_getter(self, name):
        return lambda: getattr(self.block, name)

    def _input_setter(self, name):
        def setter(value):
            setattr(self.block, name, value)
            self._inputs_changed()
        return setter

    def _inputs_changed(self) -> None:
        self._initial_outputs_stale = True
        self.block.inputs_changed()

    def _output_getter(self, name):
        def getter():
            self._update_outputs()
            return getattr(self.block, name)
        return getter

    def _update_outputs(self) -> None:
        if self._started:
            self.block.update_outputs()  # an exception (a non-finite input...) makes the get fail with its message
        elif self._in_initialization and self._initial_outputs_stale:
            self._compute_initial_outputs()

    def _compute_initial_outputs(self) -> None:
        """Outputs at the start time from the values set so far, on a copy: exitInitializationMode starts for real."""
        self._initial_outputs_stale = False
        trial = copy.deepcopy(self.block)
        try:
            trial.start(self._start_time)
        except Exception:  # an invalid parameter or input is reported by exitInitializationMode
            return
        for port in self.block.ports:
            if port.causality == "output":
                setattr(self.block, port.name, getattr(trial, port.name))

    # calling sequence ----------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = float(start_time or 0.0)

    def enter_initialization_mode(self):
        self._in_initialization = True
        self._initial_outputs_stale = True

    def exit_initialization_mode(self):
        self._in_initialization = False
        try:
            self.block.start(self._start_time)  # outputs at t_0 from the parameters and the inputs set
        except Exception as exc:  # reported to the importer as an error status with the reason
            self._log_error(f"{self.modelName}: initialisation failed: {exc}")
            raise
        self._started = True

    def _step(self, current_time, step_size) -> bool:
        """Advance the block; False (the reason logged, a traceback for an error outside our code) on failure."""
        try:
            self.block.do_step(current_time, step_size)
        except Exception as exc:
            detail = "" if getattr(exc, "__module__", "").split(".")[0].startswith("sftc_core") else (
                "\n" + "".join(traceback.format_exception(exc)))
            self._log_error(f"{self.modelName}: doStep at t = {current_time:.6g} s failed: {exc}{detail}")
            return False
        return True

    # FMU state ----------------------------------------------------------------------
    # pythonfmu's default saves the registered variables only; a block also holds filter objects
    # (filterpy UKF/EKF), the plant integrator state, RNG state and extrapolation memory, and a
    # sampler its evaluation of the current inputs (with the committed state it started from, its
    # time and whether its outputs are stale), so the state is a deep copy of the whole block.
    def _get_fmu_state(self):
        return {"block": copy.deepcopy(self.block), "start_time": self._start_time,
                "in_initialization": self._in_initialization, "started": self._started}

    def _set_fmu_state(self, state):
        self.block = copy.deepcopy(state["block"])
        self._start_time = state["start_time"]
        self._in_initialization = state["in_initialization"]
        self._started = state["started"]
        self._initial_outputs_stale = True

    # serialized: the block's numbers in typed, versioned JSON, never pickle (sftc_fmu.state); bytes that are
    # not a state of this FMU raise StateError, reported as an error status
    def _encode_state(self, state) -> bytes:
        return state_format.encode(state["block"], self.modelName, {k: v for k, v in state.items() if k != "block"})

    def _decode_state(self, data) -> dict:
        block, flags = state_format.decode(bytes(data), self.modelName, lambda: self.make_block(self.config),
                                           self._initialize_restored)
        return {"block": block, **flags}

    @staticmethod
    def _initialize_restored(block, flags) -> None:
        """Build what initialisation builds (filters, integrator) in a block rebuilt from a serialized state."""
        start = getattr(block, "start", None)  # a block that starts itself (parameter check, initialise, outputs)
        if start is not None:
            start(flags.get("start_time", 0.0))
        else:
            block.check_parameters()
            block.initialize(flags.get("start_time", 0.0))

    # batched value transfer -------------------------------------------------------------
    # the libraries' get/set look every reference up and call a getter or setter closure per
    # variable; the master asks for the same reference lists every step, so each list is resolved
    # once, per type, to a function that moves the values between the block's attributes and a
    # list in one go.
    def _resolve(self, kind: str, vrs) -> tuple:
        known = self._names[kind]
        bad = [vr for vr in vrs if vr not in known]
        if bad:
            raise TypeError(f"Variable with valueReference={bad[0]} is not of type "
                            f"{self.type_names[kind.split()[-1]]}!")
        return tuple(known[vr] for vr in vrs)

    def _getter(self, kind: str, vrs):
        key = tuple(vrs)
        fn = self._batches.get((kind, key))
        if fn is None:
            names = self._resolve(kind, key)
            values = operator.attrgetter(*names) if names else (lambda block: ())
            if kind == "Real":  # the C side reads each item with PyFloat_AsDouble (any real number)
                fn = (lambda block: [values(block)]) if len(names) == 1 else (lambda block: list(values(block)))
            else:
                cast = int if kind == "Integer" else bool
                fn = (lambda block: [cast(values(block))]) if len(names) == 1 else (
                    lambda block: [cast(v) for v in values(block)])
            self._batches[(kind, key)] = fn
        return fn

    def _setter(self, kind: str, vrs):
        """``kind`` is "set Real", "set Integer" or "set Boolean"."""
        key = tuple(vrs)
        fn = self._batches.get((kind, key))
        if fn is None:
            names = self._resolve(kind, key)
            cls = type(self.block)
            if any(hasattr(getattr(cls, n, None), "__set__") for n in names):  # a property: go through setattr
                def fn(block, values, _names=names):
                    for name, value in zip(_names, values):
                        setattr(block, name, value)
            else:  # plain instance attributes (every Block port): one dict update
                def fn(block, values, _names=names):
                    block.__dict__.update(zip(_names, values))
            self._batches[(kind, key)] = fn
        return fn

    # the master sends the same reference list every step: the last list per type is compared first
    # (a list comparison of a few ints), the dictionary of resolved lists serves the others
    def _get(self, kind: str, vrs) -> list:
        last = self._last[kind]
        if vrs != last[0]:
            last[0], last[1] = list(vrs), self._getter(kind, vrs)
        self._update_outputs()
        return last[1](self.block)  # self.block looked up per call: setFMUState replaces it

    def _set(self, kind: str, vrs, values) -> None:
        last = self._last[kind]
        if vrs != last[0]:
            last[0], last[1] = list(vrs), self._setter(kind, vrs)
        last[1](self.block, values)
        self._inputs_changed()
