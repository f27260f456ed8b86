"""Units used by the project's FMUs, as FMI 2.0 and 3.0 ``UnitDefinitions`` (the same elements in both).

Each unit lists its SI base-unit exponents (FMI 2.0 section 2.2.2; FMI 3.0 keeps the elements) and display
units with ``factor`` so that ``display = factor * value + offset``. The master
uses the display units to accept scenario values such as ``3.8 mm`` or ``30 deg``.
"""
from __future__ import annotations

import math
from xml.etree.ElementTree import Element, SubElement, register_namespace

#: the ``VendorAnnotations`` tool (FMI 2.0; FMI 3.0: the ``Annotation`` type) under which an FMU states the element
#: unit and range of its list parameters, and the XML namespace of that annotation (one element of another
#: namespace per tool)
LIST_TOOL = "sftc-cosim"
LIST_NS = "urn:sftc-cosim:list-parameters"
register_namespace("sftc", LIST_NS)

#: name -> (base-unit exponents, {display unit: (factor, offset)})
UNITS: dict = {
    "rad": ({"rad": 1}, {"deg": (180.0 / math.pi, 0.0)}),
    "rad/s": ({"rad": 1, "s": -1}, {"deg/s": (180.0 / math.pi, 0.0), "rpm": (30.0 / math.pi, 0.0)}),
    "rad/s2": ({"rad": 1, "s": -2}, {"deg/s2": (180.0 / math.pi, 0.0)}),
    "rad/s3": ({"rad": 1, "s": -3}, {}),
    "rad/s4": ({"rad": 1, "s": -4}, {}),
    "rad2": ({"rad": 2}, {}),
    "rad2/s2": ({"rad": 2, "s": -2}, {}),
    "m": ({"m": 1}, {"mm": (1000.0, 0.0)}),
    "m2": ({"m": 2}, {"mm2": (1.0e6, 0.0)}),
    "m/s2": ({"m": 1, "s": -2}, {}),
    "s": ({"s": 1}, {"ms": (1000.0, 0.0)}),
    "s/rad": ({"s": 1, "rad": -1}, {}),
    "Hz": ({"s": -1}, {}),
    "kg": ({"kg": 1}, {"g": (1000.0, 0.0)}),
    "kg.m2": ({"kg": 1, "m": 2}, {}),
    "N/m": ({"kg": 1, "s": -2}, {"N/mm": (1.0e-3, 0.0)}),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, {}),
    "N2.m2": ({"kg": 2, "m": 4, "s": -4}, {}),
    "N.m/rad": ({"kg": 1, "m": 2, "s": -2, "rad": -1}, {}),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, {}),
    "N2.m2/rad2": ({"kg": 2, "m": 4, "s": -4, "rad": -2}, {}),
    "A": ({"A": 1}, {}),
    "A/rad": ({"A": 1, "rad": -1}, {}),
    "A.s/rad": ({"A": 1, "s": 1, "rad": -1}, {}),
    "N.m/A": ({"kg": 1, "m": 2, "s": -2, "A": -1}, {}),
}

_BASE_ORDER = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def unit_definitions_element(names) -> Element:
    """``<UnitDefinitions>`` for the given unit names (sorted, each defined once)."""
    root = Element("UnitDefinitions")
    for name in sorted(set(names)):
        if name not in UNITS:
            raise KeyError(f"unit {name!r} is not in sftc_fmu.units.UNITS; add its base-unit exponents there")
        exps, displays = UNITS[name]
        unit = SubElement(root, "Unit", {"name": name})
        SubElement(unit, "BaseUnit", {k: str(exps[k]) for k in _BASE_ORDER if k in exps})
        for dname, (factor, offset) in displays.items():
            attrs = {"name": dname, "factor": repr(factor)}
            if offset:
                attrs["offset"] = repr(offset)
            SubElement(unit, "DisplayUnit", attrs)
    return root


def _list_parameters(ports):
    """``<Lists xmlns="urn:..."><ListParameter name= unit= min= max=/>...`` for the String parameters that hold
    lists of numbers with a unit or a range (the FMUs' scalar ports carry no arrays), or None."""
    lists = [p for p in ports if p.type == "String" and p.causality == "parameter"
             and (p.unit or p.min is not None or p.max is not None)]
    if not lists:
        return None
    root = Element(f"{{{LIST_NS}}}Lists")
    for p in lists:
        attrs = {"name": p.name, "unit": p.unit or ""}
        if p.min is not None:
            attrs["min"] = repr(float(p.min))
        if p.max is not None:
            attrs["max"] = repr(float(p.max))
        SubElement(root, f"{{{LIST_NS}}}ListParameter", attrs)
    return root


def list_parameters_element(ports):
    """FMI 2.0: ``<VendorAnnotations><Tool name="sftc-cosim"><Lists ...>`` (:func:`_list_parameters`), or None."""
    lists = _list_parameters(ports)
    if lists is None:
        return None
    root = Element("VendorAnnotations")
    SubElement(root, "Tool", {"name": LIST_TOOL}).append(lists)
    return root


def list_parameters_annotations(ports):
    """FMI 3.0: ``<Annotations><Annotation type="sftc-cosim"><Lists ...>`` (:func:`_list_parameters`), or None."""
    lists = _list_parameters(ports)
    if lists is None:
        return None
    root = Element("Annotations")
    SubElement(root, "Annotation", {"type": LIST_TOOL}).append(lists)
    return root
