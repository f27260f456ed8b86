"""Checks made before a run: connections, parameters, recorded signals, all against the model descriptions.

Every error names the file (scenario or ``.ssd``), the component, the port or
parameter, and what to do.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

from ..errors import WiringError
from . import arrays
from .units import IncompatibleUnits, conversion, describe
from .values import check_range, from_unit, list_parameters, list_value, refuse_bare_number
from ..engine.fmi3 import INTEGER_RANGES, SSC_TYPES
from ..engine.transfer import SIGNAL_TYPES


def _suggest(name: str, candidates) -> str:
    close = difflib.get_close_matches(name, list(candidates), n=3, cutoff=0.5)
    return f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""


def _unit(v) -> str:
    return (v.unit or (v.declaredType.unit if getattr(v, "declaredType", None) is not None else None) or "") if v.type == "Real" else ""


@dataclass(frozen=True)
class Link:
    """A checked connection: source (component, variable) to destination (component, variable), one type."""

    src: str
    src_var: object
    dst: str
    dst_var: object
    type: str
    #: unit conversion on the connection, ``dst value = scale * src value + offset`` (:mod:`.units`)
    scale: float = 1.0
    offset: float = 0.0


def check_connections(system, fmus: dict, notes: list | None = None) -> list:
    """Check every SSD connection against the FMUs; return :class:`Link` objects in file order.

    What the master accepts but the user should know (a connector nothing uses and the FMU lacks, a unit
    assumed or converted) is appended to ``notes`` as ``(kind, text)``, kind ``"warning"`` or ``"conversion"``.
    """
    path = system.path
    notes = [] if notes is None else notes
    links = []
    driven = {}
    used = {(c.start_element, c.start_connector) for c in system.connections} | {
        (c.end_element, c.end_connector) for c in system.connections}
    for comp in system.components.values():
        md_vars = fmus[comp.name].variables
        for conn in comp.connectors.values():
            v = md_vars.get(conn.name)
            where = f"{path}: line {conn.line}: component {comp.name!r} connector {conn.name!r}"
            if v is None and (comp.name, conn.name) not in used:
                notes.append(("warning", f"{where}: the FMU {fmus[comp.name].path.name} has no variable of that name; "
                                         "nothing is connected to it, so it is ignored"))
                continue
            if v is None:
                raise WiringError(f"{where}: the FMU {fmus[comp.name].path.name} has no variable of that name"
                                  f"{_suggest(conn.name, md_vars)}; fix the connector name in the .ssd")
            if conn.kind in ("input", "output") and v.causality != conn.kind:
                raise WiringError(f"{where}: declared kind {conn.kind!r} but the FMU variable is {v.causality!r}; "
                                  "make the .ssd connector kind match the FMU")
            if arrays.is_array(v):
                raise WiringError(f"{where}: the FMU variable is an FMI 3.0 array of {v.type}; SSP 1.0 connectors "
                                  "have no dimensions, so the master connects scalar ports only; remove the connector")
            if conn.type is not None and conn.type not in (v.type, SSC_TYPES.get(v.type)):
                raise WiringError(f"{where}: declared type {conn.type} but the FMU variable is {v.type}"
                                  f"{' (ssc:' + SSC_TYPES[v.type] + ' in SSP 1.0)' if v.type in SSC_TYPES else ''}; "
                                  "fix the .ssd")
            if conn.unit is not None and v.type == "Real":
                connector_unit(where, conn.unit, v, fmus[comp.name], notes)
    for c in system.connections:
        where = f"{path}: line {c.line}: connection {c}"
        a = fmus[c.start_element].variables[c.start_connector]
        b = fmus[c.end_element].variables[c.end_connector]
        if a.causality != "output":
            raise WiringError(f"{where}: the start {c.start_element}.{c.start_connector} is {a.causality!r}, not an "
                              "output; a connection runs from an output to an input")
        if b.causality != "input":
            raise WiringError(f"{where}: the end {c.end_element}.{c.end_connector} is {b.causality!r}, not an input; "
                              "a connection runs from an output to an input")
        if a.type != b.type and not _compatible(a.type, b.type):
            raise WiringError(f"{where}: type mismatch, {a.type} -> {b.type}; connect ports of the same type (a "
                              "Float32 and a Float64, or two integer types, also connect)")
        scale, offset = connection_units(where, c, a, fmus[c.start_element], b, fmus[c.end_element], notes)
        key = (c.end_element, c.end_connector)
        if key in driven:
            raise WiringError(f"{where}: input {c.end_element}.{c.end_connector} is already driven by {driven[key]}; "
                              "an input takes exactly one connection")
        driven[key] = f"{c.start_element}.{c.start_connector}"
        if a.type not in SIGNAL_TYPES or arrays.is_array(a) or arrays.is_array(b):
            raise WiringError(f"{where}: {a.type}{' array' if arrays.is_array(a) or arrays.is_array(b) else ''} signals "
                              "cannot be exchanged at every step; connect scalar ports (not clocks or arrays)")
        links.append(Link(c.start_element, a, c.end_element, b, a.type, scale, offset))
    return links


def _compatible(a: str, b: str) -> bool:
    """May an output of type ``a`` drive an input of type ``b``: both floating (Float32 or Float64, both ssc:Real in
    SSP 1.0; a Float64 rounded to the nearest Float32) or both integers (range-checked into a narrower type)?"""
    floats, integers = ("Real", "Float32"), tuple(t for t in INTEGER_RANGES if t != "Enumeration")
    return (a in floats and b in floats) or (a in integers and b in integers)


def connector_unit(where: str, declared: str, v, fmu, notes: list) -> None:
    """The .ssd declares ``declared`` for the FMU variable ``v``: the FMU's own unit is the one its values have.

    Same unit or none in the FMU: nothing to say. Another unit of the same quantity (an .ssd written for
    another FMU, as after ``--fmu``): a note, the connections convert. Another quantity: :class:`WiringError`.
    """
    unit = _unit(v)
    if not unit or unit == declared:
        return
    try:
        conversion(declared, None, unit, fmu.md)
    except IncompatibleUnits as exc:
        raise WiringError(f"{where}: declared unit {declared!r} but the FMU variable has unit {unit!r} ({exc}); fix "
                          "the unit of the .ssd connector or use the FMU that belongs there") from None
    notes.append(("note", f"{where}: declared unit {declared!r} but {fmu.path.name} declares {unit!r}; the master "
                             f"goes by the FMU's unit and converts on the connections"))


def connection_units(where: str, c, a, fa, b, fb, notes: list) -> tuple:
    """``(scale, offset)`` of the connection ``c`` from variable ``a`` of FMU ``fa`` to ``b`` of ``fb`` (Real).

    A unit undeclared on one end is assumed to be the other end's (a warning naming both); two units of one
    quantity are converted (a ``conversion`` note); two quantities are a :class:`WiringError` naming both.
    """
    ua, ub = _unit(a), _unit(b)
    if ua == ub:
        return 1.0, 0.0
    if not ua or not ub:
        start, end = f"{c.start_element}.{c.start_connector}", f"{c.end_element}.{c.end_connector}"
        bare, fmu, other, unit = (start, fa, end, ub) if not ua else (end, fb, start, ua)
        notes.append(("warning", f"{where}: {bare} ({fmu.path.name}) declares no unit; assumed {unit!r}, the unit "
                                 f"of {other}"))
        return 1.0, 0.0
    try:
        scale, offset = conversion(ua, fa.md, ub, fb.md)
    except IncompatibleUnits as exc:
        raise WiringError(f"{where}: unit mismatch, {ua!r} -> {ub!r}: {exc}; connect ports of the same quantity"
                          ) from None
    notes.append(("conversion", f"connection {c}: {ua} -> {ub}, converted on the connection ({describe(scale, offset)})"
                  if (scale, offset) != (1.0, 0.0) else f"connection {c}: {ua!r} and {ub!r} are the same unit"))
    return scale, offset


def convert_parameter(component: str, fmu, name: str, pv, scenario_path) -> object:
    """Check a scenario parameter against the FMU and return the value to set (in the variable's unit)."""
    v = fmu.variables.get(name)
    origin = pv.origin or f"{scenario_path}: [parameters.{component}] {name}"
    if v is None:
        params = [n for n, x in fmu.variables.items() if x.causality in ("parameter", "input")]
        raise WiringError(f"{origin}: component {component!r} ({fmu.path.name}) has no parameter {name!r}"
                          f"{_suggest(name, params)}")
    if v.causality not in ("parameter", "input", arrays.STRUCTURAL) or v.variability == "constant":
        raise WiringError(f"{origin}: {component}.{name} is {v.causality} ({v.variability}); only parameters and "
                          "inputs take values from a scenario")
    value = pv.value
    cli = getattr(pv, "command_line", False)
    if arrays.is_array(v):
        return arrays.array_value(fmu, v, value, pv.unit, origin, f"{component}.{name}", cli)
    if v.type in arrays.INTEGER_TYPES:
        return arrays.integer_value(v, value, origin, f"{component}.{name}")
    if v.type == "String":
        if isinstance(value, list) or (name in list_parameters(fmu.path) and isinstance(value, str)):
            return list_value(fmu, name, value, pv.unit, origin, f"{component}.{name}", cli)
        if not isinstance(value, str):
            raise WiringError(f"{origin}: {component}.{name} is a String parameter; give a string or a list of numbers")
        return value
    if v.type == "Binary":  # hex, as FMI 3.0's start values
        try:
            return bytes.fromhex(value) if isinstance(value, str) else bytes.fromhex(str(value))
        except ValueError:
            raise WiringError(f"{origin}: {component}.{name} is Binary; give its bytes as hex, e.g. \"666f6f\", not "
                              f"{value!r}") from None
    if v.type == "Boolean":
        if not isinstance(value, bool):
            raise WiringError(f"{origin}: {component}.{name} is Boolean; write true or false")
        return value
    if v.type in ("Integer", "Enumeration"):
        if isinstance(value, bool) or not isinstance(value, int):
            raise WiringError(f"{origin}: {component}.{name} is {v.type}; give an integer, not {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise WiringError(f"{origin}: {component}.{name} is Real [{_unit(v) or '1'}]; give a number, not {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise WiringError(f"{origin}: {component}.{name} = {value!r} is not finite; give a finite number")
    unit = _unit(v)
    if cli and not pv.unit:
        refuse_bare_number(fmu.md, unit, value, origin, f"{component}.{name}")
    value = from_unit(fmu.md, unit, pv.unit, value, origin, f"{component}.{name}", fmu.path.name)
    check_range(value, getattr(v, "min", None), getattr(v, "max", None), origin, f"{component}.{name}", unit)
    return value


def _swapped(scenario) -> dict:
    """``{component: "--fmu ..."}``: the components the command line gave another FMU."""
    return {c: o for c, o in getattr(scenario, "fmu_origins", {}).items() if o.startswith("--fmu ")}


def _drop_undeclared(scenario, component: str, fmu, table: dict, notes) -> dict:
    """The scenario file's parameters of a component swapped with ``--fmu`` that its FMU does not declare are
    meant for the FMU it replaced: dropped with one note listing them (``--strict-parameters``: an error).
    ``--set`` values are kept, so a name typed on the command line is still checked."""
    origin = _swapped(scenario).get(component)
    if origin is None:
        return table
    dropped = [n for n, pv in table.items() if n not in fmu.variables and not pv.origin.startswith("--set")]
    if not dropped:
        return table
    listed = ", ".join(dropped)
    if getattr(scenario, "strict_parameters", False):
        raise WiringError(f"{origin}: {fmu.path.name} does not declare the scenario's parameter(s) {listed} of "
                          f"[parameters.{component}] in {scenario.path}; remove them from the scenario (or a copy), "
                          "or run without --strict-parameters to leave them out with a note")
    if notes is not None:
        notes.append(("note", f"{origin}: {fmu.path.name} does not declare {len(dropped)} of the scenario's "
                              f"[parameters.{component}]: {listed}; left out (--strict-parameters makes this an error)"))
    return {n: pv for n, pv in table.items() if n not in dropped}


def check_parameters(scenario, system, fmus: dict, connected_inputs: set, notes=None) -> dict:
    """Return ``{component: {name: value}}`` ready to set; unknown components, names, types and units are errors
    (except the file's parameters of a ``--fmu`` swap, :func:`_drop_undeclared`, noted into ``notes``)."""
    out = {}
    for component, table in scenario.parameters.items():
        if component not in system.components:
            typed = [pv.origin for pv in table.values() if pv.origin.startswith("--set")]
            where = typed[0] if typed and len(typed) == len(table) else f"{scenario.path}: [parameters.{component}]"
            raise WiringError(f"{where}: the system {system.path.name} has no "
                              f"component {component!r}{_suggest(component, system.components)}; components are "
                              f"{', '.join(system.components)}")
        fmu = fmus[component]
        table = _drop_undeclared(scenario, component, fmu, table, notes)
        values = {}
        for name, pv in table.items():
            if (component, name) in connected_inputs:
                raise WiringError(f"{pv.origin}: {component}.{name} is a connected input; its value comes from the "
                                  "connection, so remove it from the scenario")
            values[name] = convert_parameter(component, fmu, name, pv, scenario.path)
        check_aliases(component, fmu, values, table)
        arrays.complete_structural_parameters(component, fmu, values, {n: pv.origin or f"{scenario.path}: [parameters.{component}] {n}"
                                                                      for n, pv in table.items()})
        out[component] = values
    if scenario.seed is not None:
        for component, fmu in fmus.items():
            v = fmu.variables.get("seed")
            if v is not None and v.causality == "parameter" and "seed" not in out.get(component, {}):
                out.setdefault(component, {})["seed"] = int(scenario.seed)
    return out


def check_aliases(component: str, fmu, values: dict, table: dict) -> None:
    """FMI 2.0 aliases (variables of one type sharing a valueReference) are one value: two of them set to different
    values is a :class:`WiringError` naming both; set to one value, the master sets it once."""
    seen = {}
    for name in list(values):
        v = fmu.variables[name]
        key = (v.type, v.valueReference)
        if key not in seen:
            seen[key] = name
            continue
        first = seen[key]
        if values[first] != values[name]:
            raise WiringError(f"{table[name].origin or component}: {component}.{name} and {component}.{first} are aliases in "
                              f"{fmu.path.name} (valueReference {v.valueReference}, one value), set to "
                              f"{values[name]!r} and {values[first]!r}; give only one of them")
        del values[name]


def check_inputs_driven(scenario, system, fmus: dict, connected_inputs: set, notes: list | None = None) -> None:
    """The inputs nothing drives (no connection, no value in the scenario): with ``[experiment]
    unconnected_inputs = "start"`` (the default) they keep their start values, as FMI intends, listed in
    ``notes`` once per component; an input without a start value is refused by name. With ``"error"`` (the
    project's own scenarios) any of them is refused: a forgotten or misspelt connection is caught here."""
    refuse = getattr(scenario, "unconnected_inputs", "start") == "error"
    for component, fmu in fmus.items():
        given = scenario.parameters.get(component, {})
        kept = []
        for v in fmu.md.modelVariables:
            if v.causality != "input" or (component, v.name) in connected_inputs or v.name in given:
                continue
            fix = (f"connect it in the .ssd (<ssd:Connection ... endElement=\"{component}\" "
                   f"endConnector=\"{v.name}\"/>) or set it in [parameters.{component}]")
            if refuse:
                raise WiringError(
                    f"{system.path}: input {component}.{v.name} ({fmu.path.name}) is not connected and the scenario "
                    f"{scenario.path.name} gives it no value (it says unconnected_inputs = \"error\"); {fix}")
            if v.start is None:
                raise WiringError(
                    f"{system.path}: input {component}.{v.name} ({fmu.path.name}) is not connected and has no start "
                    f"value, so it has no value at all; {fix}")
            kept.append(f"{v.name} = {v.start}")
        if kept and notes is not None:
            notes.append(("note", f"component {component!r} ({fmu.path.name}): unconnected inputs keep their start "
                                  f"values: {', '.join(kept)}"))


def recorded_outputs(scenario, fmus: dict, notes: list | None = None) -> list:
    """``[(component, variable), ...]`` to record: every Real/Integer/Boolean output by default. An empty list is
    refused; an entry given twice is recorded once, with a warning in ``notes``."""
    if scenario.record == "all":  # every scalar output (arrays and clocks are not recorded)
        return [(c, v) for c, f in fmus.items() for v in f.md.modelVariables
                if v.causality == "output" and v.type in SIGNAL_TYPES and not arrays.is_array(v)]
    if not scenario.record:
        raise WiringError(f"{scenario.path}: [experiment] record = []: nothing would be recorded; give the outputs "
                          "to record, e.g. record = [\"plant.phi_o\"], or remove the key to record every output")
    result = []
    for item in dict.fromkeys(scenario.record):
        if scenario.record.count(item) > 1 and notes is not None:
            notes.append(("warning", f"{scenario.path}: [experiment] record lists {item!r} "
                                     f"{scenario.record.count(item)} times; it is recorded once"))
        if "." not in item:
            raise WiringError(f"{scenario.path}: [experiment] record entry {item!r}: write \"component.port\"")
        c, name = item.split(".", 1)
        if c not in fmus:
            raise WiringError(f"{scenario.path}: [experiment] record entry {item!r}: no component {c!r}{_suggest(c, fmus)}")
        v = fmus[c].variables.get(name)
        if v is None or v.causality != "output":
            outs = [n for n, x in fmus[c].variables.items() if x.causality == "output"]
            raise WiringError(f"{scenario.path}: [experiment] record entry {item!r}: {c} has no output {name!r}"
                              f"{_suggest(name, outs)}")
        result.append((c, v))
    return result
