"""Export a scenario as a standard SSP 1.0 archive (``.ssp``).

``python -m orchestrator export-ssp SCENARIO --out FILE.ssp`` writes a ZIP with

* ``SystemStructure.ssd`` at the root: the scenario's system (components with
  ``source="resources/<fmu>.fmu"``, typed connectors, connections, units), each
  component's scenario parameters (converted to the FMU's SI unit, seeds
  included) as an inline ``ssd:ParameterBindings`` / ``ssv:ParameterSet``, every
  component's set named after the scenario (one system-wide set: Ecos applies
  the sets of one name together, ``init(parameter_set=...)``), and
  ``ssd:DefaultExperiment`` with the start and stop time and the fixed step as
  the Open Simulation Platform annotation libcosim reads
  (``<osp:FixedStepAlgorithm baseStepSize="0.001"/>``); the master's step
  order goes in an annotation of its own (``org.sftc-cosim``) that other tools
  ignore;
* ``resources/<fmu>.fmu``: every FMU the system uses, once (the +SPEA's two
  observers share one file).

The archive runs in libcosim (``libcosimpy``), in ``fmpy.ssp`` (through
:mod:`orchestrator.interop.fmpy_ssp`), in Ecos (``ecospy``, :mod:`orchestrator.interop.ecos`) and in this master (``run FILE.ssp``,
:mod:`orchestrator.system.ssp_archive`).
"""
from __future__ import annotations

import zipfile
from pathlib import Path

from lxml import etree

from ..errors import OutputError
from ..system.ssd import NS, _schema
from ..system.ssd_writer import system_element

OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_TYPE = "com.opensimulationplatform"
SFTC_NS = "https://github.com/sftc-cosim/ssp-annotations"
SFTC_TYPE = "org.sftc-cosim"
SSD_NAME = "SystemStructure.ssd"

_SSD = "{%s}" % NS["ssd"]
_SSC = "{%s}" % NS["ssc"]
_SSV = "{%s}" % NS["ssv"]


def _number(x: float) -> str:
    return repr(float(x))


#: the model variable types an SSP 1.0 parameter set carries
_SSV_TYPES = ("Real", "Integer", "Enumeration", "Boolean", "String")


def parameter_set_element(name: str, values: dict, variables: dict, component: str = ""):
    """``<ssv:ParameterSet>`` of one component: ``values`` {parameter: value in the FMU's unit}; ``component``
    names it in messages."""
    ps = etree.Element(_SSV + "ParameterSet", version="1.0", name=name)
    params = etree.SubElement(ps, _SSV + "Parameters")
    for pname, value in values.items():
        v = variables[pname]
        if isinstance(value, list) or v.causality == "structuralParameter" or v.type not in _SSV_TYPES:
            what = ("an FMI 3.0 array" if isinstance(value, list) else
                    "an FMI 3.0 structural parameter" if v.causality == "structuralParameter" else f"of type {v.type}")
            raise OutputError(f"{name}: {component or 'a component'}.{pname} is {what}: an SSP 1.0 parameter set holds scalar Real, Integer, "
                              "Boolean and String values only; run the scenario with `python -m orchestrator run` "
                              "instead, or leave the parameter at its start value")
        p = etree.SubElement(params, _SSV + "Parameter", name=pname)
        if v.type == "Real":
            # in the FMU's own (SI) unit; no unit attribute, which would have to name an ssv:Unit of this set
            etree.SubElement(p, _SSV + "Real", value=_number(value))
        elif v.type in ("Integer", "Enumeration"):
            etree.SubElement(p, _SSV + "Integer", value=str(int(value)))
        elif v.type == "Boolean":
            etree.SubElement(p, _SSV + "Boolean", value="true" if value else "false")
        else:
            etree.SubElement(p, _SSV + "String", value=str(value))
    return ps


def _default_experiment(scenario):
    exp = etree.Element(_SSD + "DefaultExperiment", startTime=_number(scenario.start_time),
                        stopTime=_number(scenario.stop_time))
    annotations = etree.SubElement(exp, _SSD + "Annotations")
    osp = etree.SubElement(annotations, _SSC + "Annotation", type=OSP_TYPE)
    algorithm = etree.SubElement(osp, "{%s}Algorithm" % OSP_NS)
    etree.SubElement(algorithm, "{%s}FixedStepAlgorithm" % OSP_NS, baseStepSize=_number(scenario.step))
    ours = etree.SubElement(annotations, _SSC + "Annotation", type=SFTC_TYPE)
    etree.SubElement(ours, "{%s}Master" % SFTC_NS, algorithm=scenario.algorithm,
                     step=_number(scenario.step))
    return exp


def ssd_tree(master):
    """The ``SystemStructure.ssd`` tree of a checked :class:`~orchestrator.engine.master.Master`."""
    system = master.system
    sc = master.scenario
    components = {c: system.components[c].source for c in master.components}
    mds = {c: master.fmus[c].md for c in master.components}
    sources = {c: f"resources/{Path(p).name}" for c, p in components.items()}
    connections = [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in system.connections]
    generated = system_element(system.name or sc.path.stem, components, mds, connections, sources)
    # every namespace declared on the root: libcosim's parser (boost property_tree) reads xmlns
    # attributes on inner elements as children and would take them for an algorithm or a parameter
    root = etree.Element(generated.tag, nsmap={**generated.nsmap, "ssv": NS["ssv"], "osp": OSP_NS, "sftc": SFTC_NS},
                         attrib=dict(generated.attrib, name=sc.path.stem))
    root.extend(list(generated))
    for el in root.find(_SSD + "System").find(_SSD + "Elements"):
        values = master.parameters.get(el.get("name"), {})
        if not values:
            continue
        bindings = etree.Element(_SSD + "ParameterBindings")
        binding = etree.SubElement(bindings, _SSD + "ParameterBinding")
        pv = etree.SubElement(binding, _SSD + "ParameterValues")
        pv.append(parameter_set_element(sc.path.stem, values, master.fmus[el.get("name")].variables, el.get("name")))
        el.find(_SSD + "Connectors").addnext(bindings)
    experiment = _default_experiment(sc)
    units = root.find(_SSD + "Units")
    (units if units is not None else root.find(_SSD + "System")).addnext(experiment)
    return root


def export_ssp(master, out) -> Path:
    """Write the ``.ssp`` archive of ``master``'s scenario to ``out``; return the path."""
    out = Path(out)
    root = ssd_tree(master)
    schema = _schema()
    if not schema.validate(root):  # a bug here, not a user error: report it in full
        raise OutputError(f"{out}: the generated {SSD_NAME} is not valid SSP 1.0: {schema.error_log[0].message}")
    fmus = {}
    for c in master.components:
        src = Path(master.system.components[c].source)
        other = fmus.get(src.name)
        if other is not None and other != src:
            raise OutputError(f"{out}: components use two different FMU files named {src.name} ({other} and {src}); "
                              "rename one of them so each file in resources/ is unique")
        fmus[src.name] = src
    text = etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr(SSD_NAME, text)
            for name, src in sorted(fmus.items()):
                zf.write(src, f"resources/{name}")
    except OSError as exc:
        raise OutputError(f"cannot write {out}: {exc.strerror or exc}; choose a writable path with --out") from None
    return out
