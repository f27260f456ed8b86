"""One co-simulation FMU for a whole closed loop: ``python -m orchestrator export-fmu SCENARIO --out loop.fmu``.

Built on fmpy's container FMU (``fmpy.container_fmu``, FMPy >= 0.3.32): a
compiled FMI 2.0 co-simulation FMU (the ``container_fmu`` shared library fmpy
ships) that loads the nested FMUs from its ``resources/`` and steps them
itself, so ``fmpy.simulate_fmu(loop.fmu)``, a C/C++ FMI tool or any FMI 2.0
importer runs the loop with no master of ours.

What the container (FMPy 0.3.32) does at every fixed step (``fixedStepSize`` =
the scenario's step): ``fmi2DoStep`` on every nested FMU, then for each
connection in the order of its configuration ``fmi2Get`` of the output and
``fmi2Set`` of the input. By the standard a feedthrough output read after its
inputs were set is computed from them, so the order of the connections is the
algorithm: :func:`container_configuration` lists them by the Gauss-Seidel rank
of their source (the components without feedthrough first, then each
feedthrough component in the topological order of
:mod:`orchestrator.engine.schedule`), and the container steps the loop as our
Gauss-Seidel master does, with no delay on the feedthrough paths. The
connections are transferred the same way in initialisation mode, so the first
step starts from consistent values.

The container's variables: ``time``; every scenario parameter as a fixed
parameter ``component.parameter`` whose start value the container applies at
instantiation (seeds included); an input the scenario gives a value instead of
a connection as an input ``component.port`` with that start value; every Real,
Integer and Boolean output of every component as an output ``component.port``
(Real ones with the FMU's unit; an Enumeration is carried as an Integer).

What is fmpy's and what is ours. fmpy's ``create_container_fmu`` writes
``resources/container.json`` (the configuration its binary reads, a format of
fmpy's own), extracts the nested FMUs to ``resources/<file stem>/`` and copies
its binary; we keep that. Its archive (FMPy 0.3.32) is not a valid FMU as it
stands, so :func:`export_container` post-processes it and writes the model
description itself (:mod:`.container_md`):

* fmpy's ``modelDescription.xml`` has an empty ``<ModelStructure/>``
  (``validate_fmu`` reports 2 problems), marks every variable
  ``canHandleMultipleSetPerTimeInstant`` (Model Exchange only) and leaves out
  ``needsExecutionTool``; its configuration also takes only the variables we
  list, so Boolean and Integer outputs had to be listed too. Ours replaces it;
* ``shutil.make_archive`` writes the archive inside the folder it zips, which
  leaves a stray, truncated ``Container.zip`` at the root: dropped;
* fmpy copies its binary for darwin64, linux64 and win64 whatever the nested
  FMUs have: only the platforms for which every nested FMU has a binary stay;
* fmpy names each extraction folder after the FMU's file stem, so two
  different files of one name (an observer built in another folder swapped in
  for one of two units) would collide: each distinct file is staged under a
  unique name first.
"""
from __future__ import annotations

import os
import shutil
import tempfile
import uuid
import zipfile
from pathlib import Path

from ..errors import OutputError
from .container_md import model_description_xml

#: the container configuration's type of a nested variable (an Enumeration is set and got as an Integer)
_CONTAINER_TYPE = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Int32", "Boolean": "Boolean",
                   "String": "String"}
_EXPORTED_OUTPUT_TYPES = ("Real", "Integer", "Boolean", "Enumeration")
#: shared library suffix of each FMI 2.0 platform folder
_LIBRARY_SUFFIX = {"linux": ".so", "win": ".dll", "darwin": ".dylib"}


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


def _unit(v):
    return v.unit or (v.declaredType.unit if v.declaredType is not None else None)


def _exposed(component: str, v, md, units, **attrs):
    """The container's variable ``component.<v.name>`` for the nested variable ``v`` (of the FMU ``md``)."""
    from fmpy.model_description import ModelVariable

    type_ = "Integer" if v.type == "Enumeration" else v.type
    cv = ModelVariable(type=type_, name=f"{component}.{v.name}", description=v.description, **attrs)
    unit = _unit(v)
    if type_ == "Real" and unit:
        cv.unit = unit
        units.setdefault(unit, _unit_definition(md, unit))
    return cv


def container_configuration(master, fmu_files=None):
    """fmpy's :class:`~fmpy.container_fmu.config.Configuration` for ``master``'s checked system.

    ``fmu_files``: {component: FMU file to pack} (default: the component's own file).
    """
    from fmpy.container_fmu.config import Component, Configuration, Connection
    from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable

    sc = master.scenario
    converted = [l for l in master.links if (l.scale, l.offset) != (1.0, 0.0)]
    if converted:  # fmpy's container moves values unchanged
        l = converted[0]
        raise OutputError(f"{sc.path}: the connection {l.src}.{l.src_var.name} -> {l.dst}.{l.dst_var.name} converts "
                          f"{l.src_var.unit} into {l.dst_var.unit}, and the container FMU moves values unchanged; "
                          "export with FMUs of matching units, or use export-ssp (SSP carries the units)")
    files = fmu_files or {c: Path(master.fmus[c].path) for c in master.components}
    components = {c: Component(name=c, filename=Path(files[c]), modelDescription=master.fmus[c].md)
                  for c in master.components}
    # the container's value reference of a variable is its position: time 0, then the mappings in order
    variables = [ModelVariable(type="Real", variability="continuous", causality="independent", name="time")]
    mappings = {}
    units = {}
    for c, values in master.parameters.items():
        md = master.fmus[c].md
        for name, value in values.items():
            v = master.fmus[c].variables[name]
            start = _literal(value, v.type)
            if v.causality == "input":
                cv = _exposed(c, v, md, units, causality="input", start=start,
                              variability="continuous" if v.type == "Real" else "discrete")
            else:
                cv = _exposed(c, v, md, units, causality="parameter", variability="fixed", initial="exact",
                              start=start)
            variables.append(cv)
            mappings[cv] = [(components[c], v)]
    for c in master.components:
        md = master.fmus[c].md
        for v in md.modelVariables:
            if v.causality != "output" or v.type not in _EXPORTED_OUTPUT_TYPES:
                continue
            if v.variability == "constant":
                cv = _exposed(c, v, md, units, causality="output", variability="constant", initial="exact",
                              start=v.start)
            else:
                variability = v.variability if v.type == "Real" else "discrete"
                cv = _exposed(c, v, md, units, causality="output", variability=variability, initial="calculated")
            variables.append(cv)
            mappings[cv] = [(components[c], v)]
    rank = {c: 0 for c in master.others}
    rank.update({c: i for i, c in enumerate(master.samplers, start=1)})
    connections = [Connection(components[l.src], [_connector(l.src_var)], components[l.dst], [_connector(l.dst_var)])
                   for l in sorted(master.links, key=lambda l: rank[l.src])]  # Gauss-Seidel order (stable sort)
    md = ModelDescription(
        fmiVersion="2.0", modelName=f"{sc.path.stem}_loop", instantiationToken=f"{{{uuid.uuid4()}}}",
        description=f"closed loop of {sc.path.name} ({', '.join(master.components)}), Gauss-Seidel steps of {sc.step:g} s",
        generationTool="sftc-cosim export-fmu (fmpy container FMU)",
        unitDefinitions=[units[u] for u in sorted(units)],
        defaultExperiment=DefaultExperiment(startTime=repr(sc.start_time), stopTime=repr(sc.stop_time),
                                            stepSize=repr(sc.step)),
        coSimulation=CoSimulation(modelIdentifier="container_fmu", fixedInternalStepSize=sc.step),
        modelVariables=variables,
    )
    return Configuration(parallelDoStep=False, modelDescription=md, components=list(components.values()),
                         connections=connections, variableMappings=mappings)


def _stage(master, folder: Path) -> dict:
    """Copy each distinct FMU file of ``master`` into ``folder`` under a unique name; {component: copy}.

    Components that use one file share one copy (the +SPEA's observers), so the container extracts it once.
    """
    by_file, taken, staged = {}, set(), {}
    for c in master.components:
        src = Path(master.fmus[c].path).resolve()
        if src not in by_file:
            stem, k = src.stem, 1
            while stem in taken:
                k += 1
                stem = f"{src.stem}_{k}"
            taken.add(stem)
            by_file[src] = folder / f"{stem}.fmu"
            shutil.copyfile(src, by_file[src])
        staged[c] = by_file[src]
    return staged


def fmu_platforms(path: Path, model_identifier: str) -> set:
    """The FMI 2.0 platforms (``linux64``, ``win64``, ...) for which the FMU ``path`` has its binary."""
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
    found = set()
    for name in names:
        parts = name.split("/")
        if len(parts) == 3 and parts[0] == "binaries" and parts[2]:
            platform = parts[1]
            suffix = next((s for p, s in _LIBRARY_SUFFIX.items() if platform.startswith(p)), None)
            if suffix is not None and parts[2] == model_identifier + suffix:
                found.add(platform)
    return found


def _platforms(master, offered: set, out: Path) -> set:
    """The platforms every nested FMU and the container binary (``offered``) have; OutputError if none."""
    have = {}
    fmi3 = [f"{c} ({Path(master.fmus[c].path).name})" for c in master.components if master.fmus[c].fmi3]
    if fmi3:
        raise OutputError(f"{out}: the container FMU (FMI 2.0) nests FMI 2.0 FMUs only; {', '.join(fmi3)} "
                          f"{'is an FMI 3.0 FMU' if len(fmi3) == 1 else 'are FMI 3.0 FMUs'}: export the loop with "
                          "their FMI 2.0 builds (build/fmus/), or run it with the master")
    for c in master.components:
        inst = master.fmus[c]
        have.setdefault(Path(inst.path).name, fmu_platforms(inst.path, inst.md.coSimulation.modelIdentifier))
    common = set(offered)
    for platforms in have.values():
        common &= platforms
    if not common:
        listing = "; ".join(f"{name}: {', '.join(sorted(p)) or 'none'}" for name, p in sorted(have.items()))
        raise OutputError(f"{out}: no platform has a binary in every FMU of the loop and in fmpy's container "
                          f"({', '.join(sorted(offered))}): {listing}; rebuild the FMUs for a common platform")
    return common


def _repack(fmpy_archive: Path, out: Path, model_description: bytes, master) -> None:
    """Write ``out`` from fmpy's archive: our model description, no stray archive, the common platforms only.

    The new archive is written next to fmpy's (in the work folder beside ``out``) and then renamed into place.
    """
    with zipfile.ZipFile(fmpy_archive) as src:
        names = src.namelist()
        offered = {n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") == 2
                   and n.split("/")[2].startswith("container_fmu.")}
        keep = _platforms(master, offered, out)
        tmp = fmpy_archive.with_name("container.fmu")
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
            dst.writestr("modelDescription.xml", model_description)
            for info in src.infolist():
                parts = info.filename.split("/")
                if parts[0] == "resources" or (parts[0] == "binaries" and len(parts) > 2 and parts[1] in keep):
                    if not info.is_dir():
                        dst.writestr(info, src.read(info))
    os.replace(tmp, out)


def export_container(master, out) -> Path:
    """Write ``master``'s closed loop as one container FMU at ``out``; return the path."""
    from fmpy.container_fmu.cli import create_container_fmu

    out = Path(out).resolve()
    if out.suffix != ".fmu":
        raise OutputError(f"{out}: the container must be written to a .fmu file; use --out loop.fmu")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix=".sftc_container_", dir=out.parent))
    except OSError as exc:
        raise OutputError(f"cannot write {out}: {exc.strerror or exc}; choose a writable path with --out") from None
    try:
        (work / "fmus").mkdir()
        (work / "unzipped").mkdir()
        config = container_configuration(master, _stage(master, work / "fmus"))
        create_container_fmu(config, work / "unzipped", work / "fmpy.fmu")
        md = model_description_xml(config.modelDescription, {cv: [(comp.name, v) for comp, v in targets]
                                                             for cv, targets in config.variableMappings.items()},
                                   master.links, {c: master.fmus[c].md for c in master.components})
        _repack(work / "fmpy.fmu", out, md, master)
    except OSError as exc:
        raise OutputError(f"cannot write {out}: {exc.strerror or exc}; choose a writable path with --out") from None
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return out
