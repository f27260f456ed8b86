"""Write SSP 1.0 system structure descriptions from FMU model descriptions.

``python -m orchestrator write-ssd`` regenerates the shipped ``systems/*.ssd``
from the built FMUs and the connection lists in :mod:`orchestrator.system.systems`,
so every connector carries the FMU's own type and unit.
"""
from __future__ import annotations

import os
from pathlib import Path

from lxml import etree

from .ssd import NS

_SSD = "{%s}" % NS["ssd"]
_SSC = "{%s}" % NS["ssc"]


def _connector_type(variable) -> str:
    """SSP 1.0's type of the variable (an FMI 3.0 Float32 is ssc:Real, its integer types ssc:Integer)."""
    from ..engine.fmi3 import SSC_TYPES

    return SSC_TYPES.get(variable.type, variable.type)


def system_element(name: str, components: dict, model_descriptions: dict, connections, sources: dict):
    """Build the ``<ssd:SystemStructureDescription>`` tree.

    components : component name -> FMU path (only for ordering)
    model_descriptions : component name -> fmpy ModelDescription
    connections : iterable of (start_component, start_port, end_component, end_port)
    sources : component name -> source URI written in the file
    """
    root = etree.Element(_SSD + "SystemStructureDescription", nsmap={"ssd": NS["ssd"], "ssc": NS["ssc"]},
                         version="1.0", name=name)
    system = etree.SubElement(root, _SSD + "System", name=name)
    elements = etree.SubElement(system, _SSD + "Elements")
    used_units = {}
    for comp in components:
        md = model_descriptions[comp]
        el = etree.SubElement(elements, _SSD + "Component", name=comp, source=sources[comp],
                              type="application/x-fmu-sharedlibrary")
        conns = etree.SubElement(el, _SSD + "Connectors")
        for v in md.modelVariables:
            if v.causality not in ("input", "output"):
                continue
            c = etree.SubElement(conns, _SSD + "Connector", name=v.name, kind=v.causality)
            typed = etree.SubElement(c, _SSC + _connector_type(v))
            if v.type == "Real" and v.unit:
                typed.set("unit", v.unit)
                used_units[v.unit] = next((u for u in md.unitDefinitions if u.name == v.unit), None)
    connections = list(connections)
    conn_el = etree.SubElement(system, _SSD + "Connections") if connections else None  # SSP: none, or at least one
    for a, ap, b, bp in connections:
        etree.SubElement(conn_el, _SSD + "Connection", startElement=a, startConnector=ap, endElement=b, endConnector=bp)
    if used_units:
        units = etree.SubElement(root, _SSD + "Units")
        for uname in sorted(used_units):
            u = etree.SubElement(units, _SSC + "Unit", name=uname)
            bu = used_units[uname].baseUnit if used_units[uname] is not None else None
            attrs = {}
            if bu is not None:
                for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
                    val = getattr(bu, k, 0)
                    if val:
                        attrs[k] = str(val)
                if getattr(bu, "factor", 1.0) != 1.0:
                    attrs["factor"] = repr(bu.factor)
            etree.SubElement(u, _SSC + "BaseUnit", attrs)
    return root


def write_ssd(path, name: str, components: dict, connections) -> Path:
    """Write ``path``: ``components`` maps component name -> FMU path; sources are written relative to ``path``."""
    from fmpy import read_model_description

    from ..engine.fmi3 import is_fmi3, scalar_view

    path = Path(path)
    mds = {c: read_model_description(str(p)) for c, p in components.items()}
    # SSP 1.0 connectors are typed Real/Integer/Boolean/String: an FMI 3.0 FMU's Float64/Int32 ports are those
    mds = {c: scalar_view(md) if is_fmi3(md) else md for c, md in mds.items()}
    sources = {c: Path(os.path.relpath(Path(p).resolve(), path.parent.resolve())).as_posix() for c, p in components.items()}
    root = system_element(name, components, mds, connections, sources)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8"))
    return path
