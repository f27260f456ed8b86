"""Parameter values with units: what a bare number means, lists of numbers, and their ranges.

* In scenario and campaign files a number without a unit is in the port's
  own (SI) unit, as documented. On the command line (``--set``) a bare number
  for a port that has display units (``m`` with ``mm``, ``rad`` with ``deg``,
  ``s`` with ``ms``) is refused with the port's units and an example, because
  a user who reads ``3.8 mm`` in a scenario file types ``3.8``.
* A list parameter (FMI 2.0 has no arrays: a String of numbers) states the
  unit and range of its elements in the FMU's model description
  (``VendorAnnotations``, tool ``sftc-cosim``; FMI 3.0: ``Annotations``, type ``sftc-cosim``; written by
  :mod:`sftc_fmu.units`); each element is converted
  and range-checked like a scalar.
"""
from __future__ import annotations

import functools
import math
import zipfile
from pathlib import Path

from ..errors import WiringError
from .units import IncompatibleUnits, conversion

LIST_TOOL = "sftc-cosim"  # = sftc_fmu.units.LIST_TOOL (tests/system/test_units_on_the_command_line.py checks)
LIST_NS = "urn:sftc-cosim:list-parameters"  # = sftc_fmu.units.LIST_NS


@functools.lru_cache(maxsize=64)
def _list_parameters(path: str, mtime_ns: int) -> dict:
    from lxml import etree

    try:
        with zipfile.ZipFile(path) as zf:
            root = etree.fromstring(zf.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, etree.XMLSyntaxError):
        return {}
    out = {}
    # FMI 2.0: <VendorAnnotations><Tool name=...>; FMI 3.0: <Annotations><Annotation type=...>
    tools = [t for t in root.iterfind("VendorAnnotations/Tool") if t.get("name") == LIST_TOOL]
    tools += [t for t in root.iterfind("Annotations/Annotation") if t.get("type") == LIST_TOOL]
    for tool in tools:
        for el in tool.iter(f"{{{LIST_NS}}}ListParameter"):
            lo, hi = el.get("min"), el.get("max")
            out[el.get("name")] = (el.get("unit") or "", float(lo) if lo is not None else None,
                                   float(hi) if hi is not None else None)
    return out


def list_parameters(fmu_path) -> dict:
    """``{name: (element unit, min, max)}`` of the list parameters an FMU declares ({} if none)."""
    path = Path(fmu_path)
    try:
        return _list_parameters(str(path.resolve()), path.stat().st_mtime_ns)
    except OSError:
        return {}


def display_units(md, unit: str) -> dict:
    """``{display unit: (factor, offset)}`` of ``unit`` in a model description (``display = factor * value + offset``)."""
    for u in md.unitDefinitions:
        if u.name == unit:
            return {d.name: (d.factor, d.offset) for d in u.displayUnits}
    return {}


def from_unit(md, unit: str, given: str, value: float, where: str, port: str, fmu_name: str = ""):
    """``value`` given in ``given`` converted to ``unit`` (the port's); :class:`WiringError` naming the allowed units.

    The port's display units first (``mm`` for ``m``), then SSP unit conversion through the FMU's
    ``UnitDefinitions`` or a unit expression (:func:`.units.conversion`: ``rad`` into a third-party FMU's ``deg``).
    """
    if not given or given == unit:
        return value
    conv = display_units(md, unit).get(given)
    if conv is not None:
        factor, offset = conv
        return (value - offset) / factor
    if unit:
        try:
            scale, offset = conversion(given, md, unit, md)
            return scale * value + offset
        except IncompatibleUnits:
            pass
    if not unit:
        raise WiringError(f"{where}: unit {given!r} does not fit {port}: {fmu_name or 'the FMU'} declares no unit for "
                          "it; give the value in the FMU's own unit, without a unit")
    allowed = ", ".join([repr(unit)] + [repr(d) for d in display_units(md, unit)])
    raise WiringError(f"{where}: unit {given!r} does not fit {port} [{unit}]; allowed units: {allowed} or any unit of "
                      "the same quantity")


def refuse_bare_number(md, unit: str, value, where: str, port: str) -> None:
    """A ``--set`` number without a unit for a port with display units: :class:`WiringError` with an example."""
    displays = display_units(md, unit)
    if not displays:
        return
    name, (factor, offset) = next(iter(displays.items()))
    example = value[0] if isinstance(value, list) and value else value
    shown = f"[{example:g}, ...]" if isinstance(value, list) else f"{example:g}"
    si = f"[{(example - offset) / factor:g}, ...]" if isinstance(value, list) else f"{(example - offset) / factor:g}"
    raise WiringError(f"{where}: {port} is in {unit} (display unit{'s' if len(displays) > 1 else ''} "
                      f"{', '.join(displays)}); on the command line a bare number is ambiguous: give "
                      f"{shown} {name} or {si} {unit}, e.g. --set '{where.split('=', 1)[0][6:]}={shown} {name}'")


def check_range(value: float, lo, hi, where: str, port: str, unit: str) -> None:
    if (lo is not None and value < float(lo)) or (hi is not None and value > float(hi)):
        raise WiringError(f"{where}: {port} = {value!r} {unit} is outside its range "
                          f"[{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}] {unit}")


def list_value(fmu, name: str, value, given_unit: str, where: str, port: str, from_command_line: bool) -> str:
    """A list of numbers for the list parameter ``name`` as the FMU's String, each element in its unit and range."""
    if isinstance(value, str):
        try:
            value = [float(x) for x in value.replace(",", " ").split()]
        except ValueError:
            return value  # not numbers: the FMU's own check reports it
    if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
        raise WiringError(f"{where}: a list for the String parameter {port} must hold numbers")
    unit, lo, hi = list_parameters(fmu.path).get(name, ("", None, None))
    if from_command_line and not given_unit and value:
        refuse_bare_number(fmu.md, unit, value, where, port)
    out = []
    for i, x in enumerate(value):
        x = from_unit(fmu.md, unit, given_unit, float(x), where, port) if unit or given_unit else float(x)
        if not math.isfinite(x):
            raise WiringError(f"{where}: element {i} of {port} is {x!r}; give finite numbers")
        check_range(x, lo, hi, where, f"{port}[{i}]", unit)
        out.append(x)
    return " ".join(repr(x) for x in out)
