"""One co-simulation FMU for a whole closed loop: ``python -m orchestrator export-fmu SCENARIO --out loop.fmu``.

Built with fmpy's container FMU (``fmpy.container_fmu``, FMPy >= 0.3.32): a
compiled FMI 2.0 co-simulation FMU (``container_fmu`` shared library shipped
with fmpy for Linux, Windows and macOS) that loads the nested FMUs from its
``resources/`` and steps them itself, so ``fmpy.simulate_fmu(loop.fmu)`` (or
any FMI 2.0 importer) runs the loop with no master of ours.

What the container does at every fixed step (``fixedStepSize`` = the
scenario's step): ``fmi2DoStep`` on every nested FMU from the same inputs, then
every connection output -> input. That is Jacobi stepping: compare it with
``--algorithm jacobi``. Before ``fmi2ExitInitializationMode`` it transfers the
connections once, reading the nested FMUs' initial outputs (our FMUs compute
them in initialisation mode), so the first step sees the initial values as in
our master.

The container's variables: ``time``, every scenario parameter as a fixed
parameter ``component.parameter`` whose start value the container applies at
instantiation (seeds included), and every Real output of every component as an
output ``component.port`` (with the FMU's unit).
"""
from __future__ import annotations

import shutil
import tempfile
import uuid
from pathlib import Path

from ..errors import OutputError

_CONTAINER_TYPE = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


def _literal(value, type_: str) -> str:
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ == "Real":
        return repr(float(value))
    return str(value)


def _connector(variable):
    """A copy of a nested FMU's variable typed as the container's configuration file expects (Float64, Int32)."""
    from fmpy.model_description import ModelVariable

    return ModelVariable(name=variable.name, valueReference=variable.valueReference,
                         type=_CONTAINER_TYPE[variable.type], causality=variable.causality)


def _unit_definition(md, name: str):
    """The nested FMU's definition of unit ``name`` (base unit and display units), or a bare one."""
    from fmpy.model_description import Unit

    return next((u for u in md.unitDefinitions if u.name == name), None) or Unit(name=name)


def container_configuration(master):
    """fmpy's :class:`~fmpy.container_fmu.config.Configuration` for ``master``'s checked system."""
    from fmpy.container_fmu.config import Component, Configuration, Connection
    from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable

    sc = master.scenario
    components = {}
    for c in master.components:
        inst = master.fmus[c]
        components[c] = Component(name=c, filename=Path(inst.path), modelDescription=inst.md)
    variables = [ModelVariable(type="Real", variability="continuous", causality="independent", name="time")]
    mappings = {}
    units = {}
    for c, values in master.parameters.items():
        for name, value in values.items():
            v = master.fmus[c].variables[name]
            cv = ModelVariable(type=v.type, variability="fixed", causality="parameter", initial="exact",
                               name=f"{c}.{name}", start=_literal(value, v.type), description=v.description)
            if v.type == "Real" and v.unit:
                cv.unit = v.unit
                units.setdefault(v.unit, _unit_definition(master.fmus[c].md, v.unit))
            variables.append(cv)
            mappings[cv] = [(components[c], v)]
    for c in master.components:
        for v in master.fmus[c].md.modelVariables:
            if v.causality == "output" and v.type == "Real":
                cv = ModelVariable(type="Real", variability="continuous", causality="output", initial="calculated",
                                   name=f"{c}.{v.name}", description=v.description)
                if v.unit:
                    cv.unit = v.unit
                    units.setdefault(v.unit, _unit_definition(master.fmus[c].md, v.unit))
                variables.append(cv)
                mappings[cv] = [(components[c], v)]
    connections = [Connection(components[l.src], [_connector(l.src_var)], components[l.dst], [_connector(l.dst_var)])
                   for l in master.links]
    md = ModelDescription(
        fmiVersion="2.0", modelName=f"{sc.path.stem}_loop", instantiationToken=f"{{{uuid.uuid4()}}}",
        description=f"closed loop of {sc.path.name} ({', '.join(master.components)}), Jacobi steps of {sc.step:g} s",
        generationTool="sftc-cosim export-fmu (fmpy container FMU)",
        unitDefinitions=[units[u] for u in sorted(units)],
        defaultExperiment=DefaultExperiment(startTime=repr(sc.start_time), stopTime=repr(sc.stop_time),
                                            stepSize=repr(sc.step)),
        coSimulation=CoSimulation(modelIdentifier="container_fmu", fixedInternalStepSize=sc.step,
                                  canHandleVariableCommunicationStepSize=True),
        modelVariables=variables,
    )
    return Configuration(parallelDoStep=False, modelDescription=md, components=list(components.values()),
                         connections=connections, variableMappings=mappings)


def export_container(master, out) -> Path:
    """Write ``master``'s closed loop as one container FMU at ``out``; return the path."""
    from fmpy.container_fmu.cli import create_container_fmu

    out = Path(out).resolve()
    if out.suffix != ".fmu":
        raise OutputError(f"{out}: the container must be written to a .fmu file; use --out loop.fmu")
    config = container_configuration(master)
    stems = {}
    for comp in config.components:
        other = stems.setdefault(comp.filename.stem, comp.filename)
        if other != comp.filename:
            raise OutputError(f"{out}: components use two different FMU files named {comp.filename.name}; the "
                              "container extracts each FMU to resources/<file stem>, so rename one of them")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        # next to the target: fmpy renames the finished archive into place
        work = Path(tempfile.mkdtemp(prefix=".sftc_container_", dir=out.parent))
    except OSError as exc:
        raise OutputError(f"cannot write {out}: {exc.strerror or exc}; choose a writable path with --out") from None
    try:
        if out.exists():
            out.unlink()
        (work / "unzipped").mkdir()
        create_container_fmu(config, work / "unzipped", out)
    except OSError as exc:
        raise OutputError(f"cannot write {out}: {exc.strerror or exc}; choose a writable path with --out") from None
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return out
