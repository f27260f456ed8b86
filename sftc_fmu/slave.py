"""The FMI 2.0 adapter: :class:`BlockSlave`, a pythonfmu ``Fmi2Slave`` driving a block (:mod:`.driver`)."""
from __future__ import annotations

from xml.etree.ElementTree import SubElement

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from .driver import CONFIG_FILE, STEP_SIZE, BlockDriver, range_attributes, read_fmu_config
from .units import list_parameters_element, unit_definitions_element

__all__ = ["BlockSlave", "CONFIG_FILE", "STEP_SIZE", "read_fmu_config"]

_VARIABLE_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_CAUSALITY = {
    "parameter": Fmi2Causality.parameter,
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
}


class BlockSlave(BlockDriver, Fmi2Slave):
    """FMI 2.0 co-simulation slave driving a :class:`sftc_core.ports.Block` (timing: :mod:`sftc_fmu.driver`).

    Subclasses set ``model_name`` and ``description`` and implement
    :meth:`make_block` (which receives the build-time configuration dict).
    """

    default_experiment = DefaultExperiment(start_time=0.0, step_size=STEP_SIZE)

    def __init__(self, **kwargs) -> None:
        Fmi2Slave.__init__(self, **kwargs)
        self._start_driving()

    def _register_port(self, port) -> int:
        name = port.name
        kind = _VARIABLE_TYPES[port.type]
        causality = _CAUSALITY[port.causality]
        if port.causality == "parameter":
            variability = Fmi2Variability.fixed
        elif port.type == "Real":
            variability = Fmi2Variability.continuous
        else:
            variability = Fmi2Variability.discrete
        if port.causality == "output":
            setter = None
            getter = self._output_getter(name)
        else:
            getter = self._port_getter(name)
            setter = self._input_setter(name)
        variable = kind(name, causality=causality, variability=variability, description=port.description or None,
                        getter=getter, setter=setter)
        self.register_variable(variable)
        return variable.value_reference

    def _log_error(self, message: str) -> None:
        self.log(message, Fmi2Status.error)

    def do_step(self, current_time, step_size):
        return self._step(current_time, step_size)  # False: fmi2Discard, after the reason was logged as fmi2Error

    # fmi2SerializeFMUstate / fmi2DeSerializeFMUstate (sftc_fmu.state)
    def _fmu_state_to_bytes(self, state) -> bytes:
        return self._encode_state(state)

    def _fmu_state_from_bytes(self, data):
        return self._decode_state(data)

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
            if port.type == "Real" and port.unit:
                typed.set("unit", port.unit)
            for key, value in range_attributes(port).items():
                typed.set(key, value)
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
