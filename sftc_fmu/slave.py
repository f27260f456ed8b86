"""Generic pythonfmu slave around a plain-Python block."""
from __future__ import annotations

import copy
import json
import operator
import os
import traceback
from xml.etree.ElementTree import SubElement

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from . import state as state_format
from .units import list_parameters_element, unit_definitions_element

CONFIG_FILE = "fmu_config.json"
STEP_SIZE = 1e-3  # [s] the communication step every FMU is designed and tested at (DefaultExperiment)

_VARIABLE_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_CAUSALITY = {
    "parameter": Fmi2Causality.parameter,
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
}


def read_fmu_config(resources) -> dict:
    """Build-time configuration that ``build_fmus.py`` writes into ``resources/`` (empty if absent)."""
    if resources:
        path = os.path.join(str(resources), CONFIG_FILE)
        if os.path.isfile(path):
            with open(path, encoding="utf-8") as f:
                return json.load(f)
    return {}


def _format_number(value) -> str:
    return repr(float(value))


class BlockSlave(Fmi2Slave):
    """FMI 2.0 co-simulation slave driving a :class:`sftc_core.ports.Block`.

    Subclasses set ``model_name`` and ``description`` and implement
    :meth:`make_block` (which receives the build-time configuration dict).

    Timing (FMI 2.0): ``fmi2SetReal`` of an input tells the block its inputs
    changed; ``fmi2GetReal`` of an output of a block with direct feedthrough
    first evaluates the outputs from the block's committed state and the inputs
    just set (nothing advances; repeated set/get at one instant gives the same
    values); ``fmi2DoStep(t, h)`` commits that evaluation (or makes it, when no
    get came between) and advances the state to ``t + h``. In initialisation
    mode a get computes the outputs at the start time on a copy of the block.
    """

    model_name = "block"
    description = "sftc block"
    author = "sftc-cosim"
    version = "0.1.0"
    license = "MIT"
    default_experiment = DefaultExperiment(start_time=0.0, step_size=STEP_SIZE)

    def make_block(self, config: dict):  # pragma: no cover - overridden
        raise NotImplementedError

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.config = read_fmu_config(self.resources)
        self.modelName = self.config.get("model_name", self.model_name)
        self.block = self.make_block(self.config)
        self._start_time = 0.0
        # between fmi2EnterInitializationMode and fmi2ExitInitializationMode outputs are computed on demand
        # from the current parameters and inputs (FMI 2.0 initial unknowns), so an importer that propagates
        # connected values in initialisation mode (fmpy's container FMU, libcosim) reads the initial outputs
        self._in_initialization = False
        self._initial_outputs_stale = True
        self._started = False  # fmi2ExitInitializationMode has started the block: outputs follow the inputs
        for port in self.block.ports:
            self._register(port)
        # value reference -> block attribute per type, for the batched get/set below
        kinds = (("Real", Real), ("Integer", Integer), ("Boolean", Boolean))
        self._names = {kind: {vr: v.name for vr, v in self.vars.items() if isinstance(v, cls)} for kind, cls in kinds}
        self._names.update({"set " + kind: {vr: v.name for vr, v in self.vars.items()
                                            if isinstance(v, cls) and v.setter is not None} for kind, cls in kinds})
        self._batches = {}
        self._last = {k: [None, None] for k in ("Real", "Integer", "Boolean", "set Real", "set Integer", "set Boolean")}

    def _register(self, port) -> None:
        name = port.name
        kind = _VARIABLE_TYPES[port.type]
        causality = _CAUSALITY[port.causality]
        if port.causality == "parameter":
            variability = Fmi2Variability.fixed
        elif port.type == "Real":
            variability = Fmi2Variability.continuous
        else:
            variability = Fmi2Variability.discrete
        # getters and setters look the block up at call time: fmi2SetFMUstate replaces it
        if port.causality == "output":
            setter = None
            getter = self._output_getter(name)
        else:
            getter = lambda _name=name: getattr(self.block, _name)
            setter = self._input_setter(name)
        self.register_variable(
            kind(
                name,
                causality=causality,
                variability=variability,
                description=port.description or None,
                getter=getter,
                setter=setter,
            )
        )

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
        except Exception:  # an invalid parameter or input is reported by fmi2ExitInitializationMode
            return
        for port in self.block.ports:
            if port.causality == "output":
                setattr(self.block, port.name, getattr(trial, port.name))

    # FMI calling sequence ----------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = float(start_time or 0.0)

    def enter_initialization_mode(self):
        self._in_initialization = True
        self._initial_outputs_stale = True

    def exit_initialization_mode(self):
        self._in_initialization = False
        try:
            self.block.start(self._start_time)  # outputs at t_0 from the parameters and the inputs set
        except Exception as exc:  # reported to the importer as fmi2Error with the reason
            self.log(f"{self.modelName}: initialisation failed: {exc}", Fmi2Status.error)
            raise
        self._started = True

    def do_step(self, current_time, step_size):
        try:
            self.block.do_step(current_time, step_size)
        except Exception as exc:
            detail = "" if getattr(exc, "__module__", "").split(".")[0].startswith("sftc_core") else (
                "\n" + "".join(traceback.format_exception(exc)))
            self.log(f"{self.modelName}: doStep at t = {current_time:.6g} s failed: {exc}{detail}", Fmi2Status.error)
            return False
        return True

    # FMU state (fmi2GetFMUstate / fmi2SetFMUstate / fmi2SerializeFMUstate) --------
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

    # fmi2SerializeFMUstate / fmi2DeSerializeFMUstate: the block's numbers in typed, versioned JSON, never pickle
    # (sftc_fmu.state); bytes that are not a state of this FMU raise StateError, reported as fmi2Error
    def _fmu_state_to_bytes(self, state) -> bytes:
        return state_format.encode(state["block"], self.modelName, {k: v for k, v in state.items() if k != "block"})

    def _fmu_state_from_bytes(self, data):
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

    # Batched value transfer ----------------------------------------------------
    # pythonfmu's get_real/set_real look every reference up and call a getter or
    # setter closure per variable; the master asks for the same reference lists
    # every step, so each list is resolved once, per type, to a function that
    # moves the values between the block's attributes and a list in one go.
    def _resolve(self, kind: str, vrs) -> tuple:
        known = self._names[kind]
        bad = [vr for vr in vrs if vr not in known]
        if bad:
            raise TypeError(f"Variable with valueReference={bad[0]} is not of type {kind.split()[-1]}!")
        return tuple(known[vr] for vr in vrs)

    def _getter(self, kind: str, vrs):
        key = tuple(vrs)
        fn = self._batches.get((kind, key))
        if fn is None:
            names = self._resolve(kind, key)
            values = operator.attrgetter(*names) if names else (lambda block: ())
            if kind == "Real":  # pythonfmu's wrapper reads each item with PyFloat_AsDouble (any real number)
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
        return last[1](self.block)  # self.block looked up per call: fmi2SetFMUstate replaces it

    def _set(self, kind: str, vrs, values) -> None:
        last = self._last[kind]
        if vrs != last[0]:
            last[0], last[1] = list(vrs), self._setter(kind, vrs)
        last[1](self.block, values)
        self._inputs_changed()

    def get_real(self, vrs):
        return self._get("Real", vrs)

    def get_integer(self, vrs):
        return self._get("Integer", vrs)

    def get_boolean(self, vrs):
        return self._get("Boolean", vrs)

    def set_real(self, vrs, values):
        self._set("set Real", vrs, values)

    def set_integer(self, vrs, values):
        self._set("set Integer", vrs, values)

    def set_boolean(self, vrs, values):
        self._set("set Boolean", vrs, values)

    # Model description ---------------------------------------------------------
    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {})
        cosim = root.find("CoSimulation")
        cosim.set("canGetAndSetFMUstate", "true")
        cosim.set("canSerializeFMUstate", "true")
        ports = {p.name: p for p in self.block.ports}
        units = {p.unit for p in self.block.ports if p.unit and p.type == "Real"}
        children = list(root)
        cosim_index = next(i for i, c in enumerate(children) if c.tag == "CoSimulation")
        if units:
            root.insert(cosim_index + 1, unit_definitions_element(units))
        lists = list_parameters_element(self.block.ports)
        if lists is not None:  # FMI 2.0 order: ... DefaultExperiment, VendorAnnotations, ModelVariables
            root.insert(list(root).index(root.find("ModelVariables")), lists)
        inputs, outputs = [], []
        for index, sv in enumerate(root.find("ModelVariables"), start=1):
            port = ports[sv.get("name")]
            typed = sv[0]
            if port.type == "Real":
                if port.unit:
                    typed.set("unit", port.unit)
                if port.min is not None:
                    typed.set("min", _format_number(port.min))
                if port.max is not None:
                    typed.set("max", _format_number(port.max))
            if port.causality == "input":
                inputs.append(index)
            elif port.causality == "output":
                outputs.append(index)
        structure = root.find("ModelStructure")
        deps = " ".join(str(i) for i in inputs) if self.block.direct_feedthrough else ""
        out_node = structure.find("Outputs")
        if out_node is not None:
            for unknown in out_node:
                unknown.set("dependencies", deps)
            initial = SubElement(structure, "InitialUnknowns")
            for index in outputs:
                SubElement(initial, "Unknown", {"index": str(index)})
        return root
