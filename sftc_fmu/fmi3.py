"""The FMI 3.0 adapter: :class:`Fmi3BlockSlave`, a pythonfmu3 ``Fmi3Slave`` driving a block (:mod:`.driver`).

The same block, ports and timing as the FMI 2.0 adapter (:mod:`.slave`), so the
2.0 and 3.0 FMUs of a component connect port to port:

* each port a scalar ``Float64`` (Real), ``Int32`` (Integer), ``Boolean`` or
  ``String`` with the 2.0 FMU's name, value reference (pythonfmu and pythonfmu3
  both number the variables in the order of registration, from 0), causality,
  variability and start value; plus FMI 3.0's independent variable ``time``
  [s] at value reference N (the number of ports), as the native FMI 3.0 FMUs
  have it (the start time, then ``t + h`` after each ``fmi3DoStep``);
* what pythonfmu3 leaves out of the model description: ``UnitDefinitions``
  with display units, ``unit``/``min``/``max`` on the Float64 ports, the
  outputs' ``dependencies`` (value references in FMI 3.0) that tell a master
  whether the FMU has direct feedthrough, the FMU-state capability flags, the
  list parameters' element units and ranges (``Annotations``, type
  ``sftc-cosim``), and ``canHandleVariableCommunicationStepSize="true"``
  (pythonfmu3 0.3.4 writes the value of another option there);
* a failed ``fmi3DoStep`` returns ``fmi3Error`` (pythonfmu3's
  ``Fmi3StepResult``) after the reason was logged;
* pythonfmu3 0.3.4's binary does not pass ``fmi3EnterInitializationMode``'s
  ``startTime`` on (it never calls ``setup_experiment``): the block starts at
  0 s, so a first ``fmi3DoStep`` at another time is refused with that reason
  instead of running from the wrong start. The project's FMI 3.0 binary
  (``fmus/python_host/fmi3_python.c``, installed by ``build_fmus.py`` where a
  C compiler is present) calls ``setup_experiment(startTime)`` first, as
  pythonfmu3's ``Fmi3Slave`` protocol allows: its FMUs start anywhere.

pythonfmu3's binary calls ``_fmu_state_to_bytes`` and ``_fmu_state_from_bytes``
on the class, not on an instance (as pythonfmu3's own ``Fmi3Slave`` has them:
static methods); here they are class methods that serialize through a live
instance of the class -- one class per FMU, so any instance has the FMU's model
name and configuration.

This module imports pythonfmu3, never pythonfmu (the FMI 2.0 FMUs do not bundle it).
"""
from __future__ import annotations

import weakref

from pythonfmu3 import (Boolean, DefaultExperiment, Fmi3Causality, Fmi3Slave, Fmi3SlaveBase, Fmi3Status,
                        Fmi3StepResult, Fmi3Variability, Float64, Int32, String)

from .driver import STEP_SIZE, BlockDriver, range_attributes
from .state import StateError
from .units import list_parameters_annotations, unit_definitions_element

__all__ = ["Fmi3BlockSlave", "TIME"]

TIME = "time"  # FMI 3.0's independent variable [s]
_VARIABLE_TYPES = {"Real": Float64, "Integer": Int32, "Boolean": Boolean, "String": String}
_CAUSALITY = {"parameter": Fmi3Causality.parameter, "input": Fmi3Causality.input, "output": Fmi3Causality.output}
#: model-description attributes the FMU's class states and Fmi3SlaveBase.__init__ sets to None on the instance
_CLASS_ATTRIBUTES = ("description", "author", "version", "license")


class Fmi3BlockSlave(BlockDriver, Fmi3Slave):
    """FMI 3.0 co-simulation slave driving a :class:`sftc_core.ports.Block` (timing: :mod:`sftc_fmu.driver`).

    Subclasses set ``model_name`` and ``description`` and implement :meth:`make_block`, as for
    :class:`sftc_fmu.slave.BlockSlave`: one FMU script serves both (``build_fmus.py --fmi 3`` picks this class).
    """

    type_names = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}

    def __init__(self, **kwargs) -> None:
        Fmi3Slave.__init__(self, **kwargs)
        for key in _CLASS_ATTRIBUTES:
            setattr(self, key, getattr(type(self), key))
        self.default_experiment = DefaultExperiment(start_time=0.0, step_size=STEP_SIZE)
        self._time = 0.0  # [s] the communication point
        self._first_step = False  # the next doStep is the first after initialisation: check its time
        self._start_driving()
        time = Float64(TIME, causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous,
                       description="simulation time", unit="s", getter=lambda: self._time)
        self.register_variable(time)
        self._time_vr = time.value_reference
        type(self)._live_instances().add(self)

    def _register_port(self, port) -> int:
        kind = _VARIABLE_TYPES[port.type]
        if port.causality == "parameter":
            variability = Fmi3Variability.fixed
        elif port.type == "Real":
            variability = Fmi3Variability.continuous
        else:
            variability = Fmi3Variability.discrete
        if port.causality == "output":
            getter, setter = self._output_getter(port.name), None
        else:
            getter, setter = self._port_getter(port.name), self._input_setter(port.name)
        extra = {"unit": port.unit} if port.type == "Real" and port.unit else {}
        variable = kind(port.name, causality=_CAUSALITY[port.causality], variability=variability,
                        description=port.description or None, getter=getter, setter=setter, **extra)
        self.register_variable(variable)
        return variable.value_reference

    def _log_error(self, message: str) -> None:
        self.log(message, Fmi3Status.error)

    # calling sequence ------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        super().setup_experiment(start_time)
        self._time = self._start_time

    def exit_initialization_mode(self):
        super().exit_initialization_mode()
        self._first_step = True

    def do_step(self, current_time, step_size):
        if self._first_step:
            self._first_step = False
            if abs(current_time - self._start_time) > 1e-9 * max(1.0, abs(current_time)):
                self._log_error(
                    f"{self.modelName}: the first fmi3DoStep is at t = {current_time:.6g} s, but the FMU started at "
                    f"t = {self._start_time:.6g} s: pythonfmu3's binary does not pass fmi3EnterInitializationMode's "
                    "startTime on. Start the simulation at 0 s, or use the FMI 2.0 build of this FMU")
                return Fmi3StepResult(status=Fmi3Status.error)
        if self._step(current_time, step_size):
            self._time = current_time + step_size
            return Fmi3StepResult()
        return Fmi3StepResult(status=Fmi3Status.error)  # the reason is logged

    # FMU state: the driver's, with the communication point -------------------------------
    def _get_fmu_state(self):
        return {**super()._get_fmu_state(), "time": self._time}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        self._time = state.get("time", self._start_time)
        self._first_step = False

    @classmethod
    def _live_instances(cls):
        if "_instances" not in cls.__dict__:  # one set per FMU class, not shared through the base class
            cls._instances = weakref.WeakSet()
        return cls._instances

    @classmethod
    def _instance(cls):
        for instance in cls._live_instances():
            return instance
        raise StateError(f"{cls.__name__}: no instance of this FMU to serialize a state with")

    @classmethod
    def _fmu_state_to_bytes(cls, state) -> bytes:
        return cls._instance()._encode_state(state)

    @classmethod
    def _fmu_state_from_bytes(cls, data):
        return cls._instance()._decode_state(data)

    # batched value transfer (time, not a port, goes through pythonfmu3's per-variable path) --------
    def get_float64(self, vrs):
        if self._time_vr in vrs:
            return Fmi3SlaveBase.get_float64(self, vrs)
        return self._get("Real", vrs)

    def get_int32(self, vrs):
        return self._get("Integer", vrs)

    def get_boolean(self, vrs):
        return self._get("Boolean", vrs)

    def set_float64(self, vrs, values):
        self._set("set Real", vrs, values)

    def set_int32(self, vrs, values):
        self._set("set Integer", vrs, values)

    def set_boolean(self, vrs, values):
        self._set("set Boolean", vrs, values)

    # model description -------------------------------------------------------------------
    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {})
        cosim = root.find("CoSimulation")
        cosim.set("canHandleVariableCommunicationStepSize", "true")
        cosim.set("canGetAndSetFMUState", "true")
        cosim.set("canSerializeFMUState", "true")
        ports = {p.name: p for p in self.block.ports}
        units = {p.unit for p in self.block.ports if p.unit and p.type == "Real"} | {"s"}  # s: time
        # FMI 3.0 order: CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories, DefaultExperiment,
        # ModelVariables, ModelStructure, Annotations
        root.insert(list(root).index(cosim) + 1, unit_definitions_element(units))
        inputs = []
        for variable in root.find("ModelVariables"):
            port = ports.get(variable.get("name"))
            if port is None:  # time
                continue
            for key, value in range_attributes(port).items():
                variable.set(key, value)
            if port.causality == "input":
                inputs.append(variable.get("valueReference"))
        deps = " ".join(inputs) if self.block.direct_feedthrough else ""
        for output in root.find("ModelStructure").iterfind("Output"):
            output.set("dependencies", deps)
        lists = list_parameters_annotations(self.block.ports)
        if lists is not None:
            root.append(lists)
        return root
