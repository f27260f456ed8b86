"""Generic pythonfmu slave around a plain-Python block."""
from __future__ import annotations

import json
import os
import traceback
from xml.etree.ElementTree import SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from .units import unit_definitions_element

CONFIG_FILE = "fmu_config.json"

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
    """

    model_name = "block"
    description = "sftc block"
    author = "sftc-cosim"
    version = "0.1.0"
    license = "MIT"

    def make_block(self, config: dict):  # pragma: no cover - overridden
        raise NotImplementedError

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.config = read_fmu_config(self.resources)
        self.modelName = self.config.get("model_name", self.model_name)
        self.block = self.make_block(self.config)
        self._start_time = 0.0
        block = self.block
        for port in block.ports:
            self._register(block, port)

    def _register(self, block, port) -> None:
        name = port.name
        kind = _VARIABLE_TYPES[port.type]
        causality = _CAUSALITY[port.causality]
        if port.causality == "parameter":
            variability = Fmi2Variability.fixed
        elif port.type == "Real":
            variability = Fmi2Variability.continuous
        else:
            variability = Fmi2Variability.discrete
        setter = None if port.causality == "output" else (lambda value, _name=name: setattr(block, _name, value))
        self.register_variable(
            kind(
                name,
                causality=causality,
                variability=variability,
                description=port.description or None,
                getter=lambda _name=name: getattr(block, _name),
                setter=setter,
            )
        )

    # FMI calling sequence ----------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = float(start_time or 0.0)

    def exit_initialization_mode(self):
        try:
            self.block.check_parameters()
            self.block.initialize(self._start_time)
        except Exception as exc:  # reported to the importer as fmi2Error with the reason
            self.log(f"{self.modelName}: initialisation failed: {exc}", Fmi2Status.error)
            raise

    def do_step(self, current_time, step_size):
        try:
            self.block.do_step(current_time, step_size)
        except Exception as exc:
            detail = "" if getattr(exc, "__module__", "").split(".")[0].startswith("sftc_core") else (
                "\n" + "".join(traceback.format_exception(exc)))
            self.log(f"{self.modelName}: doStep at t = {current_time:.6g} s failed: {exc}{detail}", Fmi2Status.error)
            return False
        return True

    # Model description ---------------------------------------------------------
    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {})
        ports = {p.name: p for p in self.block.ports}
        units = {p.unit for p in self.block.ports if p.unit and p.type == "Real"}
        children = list(root)
        cosim_index = next(i for i, c in enumerate(children) if c.tag == "CoSimulation")
        if units:
            root.insert(cosim_index + 1, unit_definitions_element(units))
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
