"""Read an SSP 1.0 system structure description (``.ssd``).

Only what the master needs: the components (name and FMU source), their
connectors (kind, type, unit) and the connections. The file is validated
against the SSP 1.0 schema that fmpy ships, so a malformed file is reported
with its line number before anything is loaded.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from ..errors import SystemStructureError

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")


@dataclass(frozen=True)
class Connector:
    """A typed connector of a component: ``kind`` input/output/parameter..., ``type`` Real/Integer/..., ``unit``."""

    name: str
    kind: str
    type: str | None
    unit: str | None
    line: int


@dataclass
class Component:
    """An SSD component: ``name``, FMU ``source`` (resolved path) and its connectors by name."""

    name: str
    source: Path
    connectors: dict = field(default_factory=dict)
    line: int = 0


@dataclass(frozen=True)
class Connection:
    """``start_element.start_connector -> end_element.end_connector`` (line in the SSD for messages)."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    line: int

    def __str__(self) -> str:
        return f"{self.start_element}.{self.start_connector} -> {self.end_element}.{self.end_connector}"


@dataclass
class SystemStructure:
    """The parsed system: ``path``, ``name``, components by name, connections in file order, and the system's own
    input connectors: ``inputs`` {connector name: [(component, connector), ...]} (connections starting at the
    system, driven from an input file: :mod:`.input_file`)."""

    path: Path
    name: str
    components: dict
    connections: list
    inputs: dict = field(default_factory=dict)


def _schema():
    import fmpy.ssp

    xsd = Path(fmpy.ssp.__file__).parent / "schema" / "SystemStructureDescription.xsd"
    return etree.XMLSchema(etree.parse(str(xsd)))


def read_system(path, text: bytes | None = None, base_dir: Path | None = None) -> SystemStructure:
    """Parse and validate ``path`` (or ``text``, naming ``path`` in messages); sources resolve against ``base_dir``."""
    path = Path(path)
    if text is None and path.suffix.lower() == ".fmu":  # `run model.fmu`: the FMU alone
        from .single import one_fmu_system

        return one_fmu_system(path)
    if text is None:
        if not path.is_file():
            raise SystemStructureError(f"{path}: system structure file not found; check 'system =' in the scenario")
        text = path.read_bytes()
    base_dir = Path(base_dir) if base_dir is not None else path.parent
    try:
        root = etree.fromstring(text)
    except etree.XMLSyntaxError as exc:
        raise SystemStructureError(f"{path}: line {exc.lineno}: not well-formed XML: {exc.msg}; fix the XML there") from None
    schema = _schema()
    if not schema.validate(root):
        err = schema.error_log[0]
        raise SystemStructureError(f"{path}: line {err.line}: not a valid SSP 1.0 SystemStructureDescription: {err.message}")
    system = root.find("ssd:System", NS)
    components = {}
    for el in system.findall("ssd:Elements/ssd:Component", NS):
        name = el.get("name")
        source = el.get("source")
        if name in components:
            raise SystemStructureError(f"{path}: line {el.sourceline}: component {name!r} is defined twice; give each component a unique name")
        bad = next((ch for ch in (",", '"', "\n", "\r") if ch in name), None)
        if bad is not None:  # it heads the results' columns <component>.<port>, which CSV readers split on them
            raise SystemStructureError(f"{path}: line {el.sourceline}: component name {name!r} contains {bad!r}, which "
                                       "cannot be part of a results column (component.port); rename the component "
                                       "(letters, digits, _ and - are safe)")
        if source.startswith("file:"):
            source = source[5:]
        comp = Component(name, (base_dir / source).resolve() if not os.path.isabs(source) else Path(source), {}, el.sourceline)
        for c in el.findall("ssd:Connectors/ssd:Connector", NS):
            typed = next((ch for ch in c if isinstance(ch.tag, str) and etree.QName(ch).localname in _TYPES), None)
            ctype = etree.QName(typed).localname if typed is not None else None
            unit = typed.get("unit") if typed is not None else None
            comp.connectors[c.get("name")] = Connector(c.get("name"), c.get("kind"), ctype, unit, c.sourceline)
        components[name] = comp
    connections, inputs = [], {}
    for c in system.findall("ssd:Connections/ssd:Connection", NS):
        conn = Connection(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"), c.sourceline)
        boundary = conn.start_element is None and conn.end_element is not None  # a system input connector
        for element, connector in ((conn.start_element, conn.start_connector), (conn.end_element, conn.end_connector)):
            if element is None and boundary:
                continue
            if element is None:
                raise SystemStructureError(
                    f"{path}: line {conn.line}: connection {conn} ends at the system boundary (a system output); the "
                    "master records the components' outputs: remove it and record the output itself (--record)")
            if element not in components:
                raise SystemStructureError(
                    f"{path}: line {conn.line}: connection {conn} names component {element!r}, which the system "
                    f"does not define; components are {', '.join(components)}")
            if connector not in components[element].connectors:
                raise SystemStructureError(
                    f"{path}: line {conn.line}: connection {conn}: component {element!r} has no connector "
                    f"{connector!r} in the .ssd; declare it under <ssd:Connectors> or fix the name")
        if boundary:
            inputs.setdefault(conn.start_connector, []).append((conn.end_element, conn.end_connector))
        else:
            connections.append(conn)
    return SystemStructure(path, system.get("name"), components, connections, inputs)
