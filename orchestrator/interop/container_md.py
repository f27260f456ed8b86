"""The container FMU's ``modelDescription.xml``, written here rather than by fmpy (see :mod:`.container`).

What it states, each true of the container and the FMUs inside it:

* ``<CoSimulation>``: ``needsExecutionTool`` and
  ``canBeInstantiatedOnlyOncePerProcess`` if any nested FMU declares them (our
  Python FMUs need a Python); ``canNotUseMemoryManagementFunctions`` (fmpy's
  container allocates with its own allocator); no FMU state, directional
  derivatives, input interpolation or variable step: ``fmi2DoStep`` takes a
  constant communication step that is a multiple of the scenario's step
  (``DefaultExperiment/@stepSize``); anything else is refused with an error.
* ``<ModelVariables>``: no ``canHandleMultipleSetPerTimeInstant`` (Model
  Exchange only); Integer and Boolean outputs ``discrete``.
* ``<ModelStructure>``: every output in ``<Outputs>`` and, unless it is a
  constant, in ``<InitialUnknowns>``, each with its ``dependencies``:

  - at a communication point (``Outputs``) the knowns are the container's
    inputs: an output depends on an input of its own component when that FMU
    declares the dependency (or declares none, which means all). The
    container moves values between its FMUs only inside ``fmi2DoStep`` (and
    ``fmi2ExitInitializationMode``), so an input set from outside reaches
    another component's output only after a step: no dependency. With no
    container input (the scenarios here connect every input), the lists are
    empty;
  - in initialisation mode (``InitialUnknowns``) the knowns are the inputs,
    the parameters (``initial="exact"``) and ``time``: an output depends on
    what its FMU declares for it in its own ``InitialUnknowns`` (all of its
    knowns where it declares nothing: its parameters exposed here, its start
    time, its inputs), and, through each connection into such an input, on
    everything the connected output depends on. The container copies the
    connections before ``fmi2ExitInitializationMode``, so this closure is what
    the values at ``t_0`` may depend on.
"""
from __future__ import annotations

from lxml import etree

_FLAGS_FROM_CONTENTS = ("needsExecutionTool", "canBeInstantiatedOnlyOncePerProcess")


def _bool(x: bool) -> str:
    return "true" if x else "false"


def _output_dependencies(md, var) -> list | None:
    """The nested FMU's declared ``Outputs`` dependencies of ``var`` (None: not declared, i.e. all knowns)."""
    for u in md.outputs:
        if u.variable.name == var.name:
            return u.dependencies
    return None


def _initial_dependencies(md, var) -> list | None:
    """Declared ``InitialUnknowns`` dependencies of ``var``; [] for an output with a start value (initial exact)."""
    for u in md.initialUnknowns:
        if u.variable.name == var.name:
            return u.dependencies
    return [] if var.initial == "exact" or var.variability == "constant" else None


class Structure:
    """Indices (1-based, the order of ``<ModelVariables>``) of the container's variables and their dependencies.

    ``variables``: the container's variables (fmpy ModelVariable, ``time`` first); ``mappings``:
    {container variable: [(component name, nested variable)]}; ``links``: the connections (``src``,
    ``src_var``, ``dst``, ``dst_var``); ``mds``: {component: nested model description}.
    """

    def __init__(self, variables, mappings, links, mds):
        self.index = {id(v): i for i, v in enumerate(variables, start=1)}
        self.time = next(i for i, v in enumerate(variables, start=1) if v.causality == "independent")
        self.known = {}  # (component, nested variable name) -> index of the container parameter or input
        self.exported = {}  # container output index -> (component, nested variable)
        for cv, targets in mappings.items():
            for component, nv in targets:
                if cv.causality in ("parameter", "input"):
                    self.known[(component, nv.name)] = self.index[id(cv)]
                elif cv.causality == "output":
                    self.exported[self.index[id(cv)]] = (component, nv)
        self.inputs = {i for i, v in enumerate(variables, start=1) if v.causality == "input"}
        self.source = {(l.dst, l.dst_var.name): (l.src, l.src_var) for l in links}
        self.mds = mds

    def _own_knowns(self, component: str, deps) -> tuple:
        """(container knowns, connected nested inputs) among ``deps`` of ``component`` (None: all of them)."""
        md = self.mds[component]
        if deps is None:
            deps = [v for v in md.modelVariables
                    if v.causality in ("input", "parameter", "independent") or v.initial == "exact"]
            knowns = {self.time}
        else:
            knowns = {self.time for v in deps if v.causality == "independent"}
        knowns |= {self.known[(component, v.name)] for v in deps if (component, v.name) in self.known}
        upstream = [self.source[(component, v.name)] for v in deps
                    if v.causality == "input" and (component, v.name) in self.source]
        return knowns, upstream

    def output_dependencies(self, index: int) -> list:
        """The container inputs output ``index`` depends on at a communication point."""
        component, nv = self.exported[index]
        knowns, _ = self._own_knowns(component, _output_dependencies(self.mds[component], nv))
        return sorted(knowns & self.inputs)

    def initial_dependencies(self, index: int) -> list:
        """The container knowns (inputs, parameters, time) output ``index`` depends on at ``t_0``."""
        start = self.exported[index]
        seen, todo, knowns = set(), [start], set()
        while todo:
            component, nv = todo.pop()
            if (component, nv.name) in seen:
                continue
            seen.add((component, nv.name))
            own, upstream = self._own_knowns(component, _initial_dependencies(self.mds[component], nv))
            knowns |= own
            todo.extend(upstream)
        return sorted(knowns)


def _unit_element(parent, unit) -> None:
    u = etree.SubElement(parent, "Unit", name=unit.name)
    b = unit.baseUnit
    if b is not None:
        attrs = {k: str(getattr(b, k)) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad") if getattr(b, k)}
        if b.factor != 1.0:
            attrs["factor"] = repr(float(b.factor))
        if b.offset != 0.0:
            attrs["offset"] = repr(float(b.offset))
        etree.SubElement(u, "BaseUnit", attrs)
    for d in unit.displayUnits:
        attrs = {"name": d.name}
        if d.factor != 1.0:
            attrs["factor"] = repr(float(d.factor))
        if d.offset != 0.0:
            attrs["offset"] = repr(float(d.offset))
        etree.SubElement(u, "DisplayUnit", attrs)


def _variable_element(parent, v) -> None:
    attrs = {"name": v.name, "valueReference": str(v.valueReference)}
    if v.description:
        attrs["description"] = v.description
    attrs["causality"] = v.causality
    attrs["variability"] = v.variability
    if v.initial is not None:
        attrs["initial"] = v.initial
    sv = etree.SubElement(parent, "ScalarVariable", attrs)
    type_attrs = {}
    if v.type == "Real" and v.unit:
        type_attrs["unit"] = v.unit
    if v.start is not None:
        type_attrs["start"] = v.start
    etree.SubElement(sv, v.type, type_attrs)


def _unknowns(parent, tag: str, indices, dependencies) -> None:
    group = etree.SubElement(parent, tag)
    for i in indices:
        etree.SubElement(group, "Unknown", index=str(i), dependencies=" ".join(map(str, dependencies(i))))


def model_description_xml(md, mappings, links, mds) -> bytes:
    """The container's modelDescription.xml for fmpy's ``md`` (variables, units, experiment) and its contents.

    ``md.modelVariables`` carry the value references fmpy's configuration gives them (their position, ``time``
    0); ``mappings``, ``links`` and ``mds`` as for :class:`Structure`.
    """
    nested = [m.coSimulation for m in mds.values()]
    root = etree.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": md.modelName, "guid": md.guid, "description": md.description,
        "generationTool": md.generationTool, "numberOfEventIndicators": "0"})
    cs = {"modelIdentifier": md.coSimulation.modelIdentifier}
    for flag in _FLAGS_FROM_CONTENTS:
        cs[flag] = _bool(any(getattr(n, flag) for n in nested))
    cs.update({"canHandleVariableCommunicationStepSize": "false", "canInterpolateInputs": "false",
               "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
               "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "false",
               "canSerializeFMUstate": "false", "providesDirectionalDerivative": "false"})
    etree.SubElement(root, "CoSimulation", cs)
    if md.unitDefinitions:
        units = etree.SubElement(root, "UnitDefinitions")
        for unit in md.unitDefinitions:
            _unit_element(units, unit)
    de = md.defaultExperiment
    etree.SubElement(root, "DefaultExperiment", startTime=de.startTime, stopTime=de.stopTime, stepSize=de.stepSize)
    variables = etree.SubElement(root, "ModelVariables")
    for v in md.modelVariables:
        _variable_element(variables, v)
    structure = Structure(md.modelVariables, mappings, links, mds)
    outputs = [i for i, v in enumerate(md.modelVariables, start=1) if v.causality == "output"]
    initial = [i for i in outputs if md.modelVariables[i - 1].initial == "calculated"]
    ms = etree.SubElement(root, "ModelStructure")
    _unknowns(ms, "Outputs", outputs, structure.output_dependencies)
    _unknowns(ms, "InitialUnknowns", initial, structure.initial_dependencies)
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
