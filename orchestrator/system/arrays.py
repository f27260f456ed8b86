"""FMI 3.0 array parameters, structural parameters and the integer types FMI 2.0 lacks, from a scenario.

An FMI 3.0 FMU may declare a parameter as an array, ``<Float64 name="gains">
<Dimension .../></Float64>``, whose size is fixed (``<Dimension start="2"/>``)
or given by a structural parameter (``<Dimension valueReference="3"/>``, a
variable of ``causality="structuralParameter"``, set in Configuration Mode).

* A scenario gives an array parameter as a TOML list of numbers, each element
  in the variable's unit (or the unit given with the value) and range; the
  master sets it with one ``fmi3Set<Type>`` of all its elements (FMI 3.0 serialises
  arrays in row-major order); an array of two or more fixed dimensions takes nested
  lists of its shape, ``[[1.0, 0.0], [0.0, 1.0]]``, flattened row-major.
* A structural parameter that sizes a given array takes the list's length; given
  in the scenario as well, it must equal that length. The master sets
  structural parameters between ``fmi3EnterConfigurationMode`` and
  ``fmi3ExitConfigurationMode``, right after instantiation, before the other
  parameters (:meth:`orchestrator.engine.fmu.Fmu.configure`).
* Scalar parameters of FMI 3.0's other integer types (Int8 ... UInt64) take
  integers in their declared range.

The project's own FMI 3.0 FMUs keep FMI 2.0's String-encoded lists (docs/guides/fmi3.md): an SSP 1.0
parameter set, which the ``.ssp`` export writes for libcosim and Ecos, holds scalar values only.
"""
from __future__ import annotations

import math

from ..engine.fmi3 import ELEMENT_TYPES
from ..errors import WiringError
from .values import check_range, from_unit

#: FMI 3.0 scalar integer types the master's FMI 2.0 view does not rename (Int32 is its Integer)
INTEGER_TYPES = tuple(t for t, kind in ELEMENT_TYPES.items() if kind is int and t != "Int32")
STRUCTURAL = "structuralParameter"


def is_array(v) -> bool:
    """Is the model variable ``v`` an FMI 3.0 array (it has ``<Dimension>`` elements)?"""
    return bool(getattr(v, "dimensions", None))


def _unit(v) -> str:
    declared = getattr(v, "declaredType", None)
    return getattr(v, "unit", None) or (getattr(declared, "unit", None) if declared is not None else None) or ""


def array_value(fmu, v, value, given_unit: str, where: str, port: str, from_command_line: bool) -> list:
    """The list ``value`` for the array parameter ``v`` of ``fmu``: its elements checked and in ``v``'s unit."""
    if len(v.dimensions) > 1:  # nested TOML lists, row-major as FMI 3.0 stores the elements
        value = _row_major(fmu, v, value, where, port)
    kind = ELEMENT_TYPES.get(v.type)  # scalar_view renames no array: its type keeps the FMI 3.0 name
    if kind is None:
        raise WiringError(f"{where}: {port} ({fmu.path.name}) is an array of {v.type}; the master sets arrays of "
                          "numbers (Float64, Float32, Int8 ... UInt64)")
    example = "[1.0, 2.0]" if kind is float else "[1, 2]"
    if not isinstance(value, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
        raise WiringError(f"{where}: {port} ({fmu.path.name}) is an FMI 3.0 array of {v.type}; give a list of "
                          f"numbers, e.g. {example}")
    size = v.dimensions[0].start if len(v.dimensions) == 1 else len(value)
    if size is not None and len(value) != int(size):
        raise WiringError(f"{where}: {port} ({fmu.path.name}) holds {int(size)} elements (Dimension start = "
                          f"{int(size)}); give a list of {int(size)} numbers, not {len(value)}")
    unit = _unit(v) if kind is float else ""
    if from_command_line and unit and not given_unit and value:
        from .values import refuse_bare_number

        refuse_bare_number(fmu.md, unit, value, where, port)
    out = []
    for i, x in enumerate(value):
        if kind is int:
            if not isinstance(x, int):
                raise WiringError(f"{where}: element {i} of {port} is {x!r}; {port} is an array of {v.type}: give "
                                  "integers")
        else:
            x = from_unit(fmu.md, unit, given_unit, float(x), where, port) if unit or given_unit else float(x)
            if not math.isfinite(x):
                raise WiringError(f"{where}: element {i} of {port} is {x!r}; give finite numbers")
        check_range(x, getattr(v, "min", None), getattr(v, "max", None), where, f"{port}[{i}]", unit)
        out.append(x)
    if isinstance(value, ArrayValue):  # its shape sizes the structural parameters (complete_structural_parameters)
        out = ArrayValue(out)
        out.shape = value.shape
    return out


class ArrayValue(list):
    """An array parameter's elements in row-major order, with the ``shape`` the scenario gave (nested lists)."""

    shape: tuple = ()


def _row_major(fmu, v, value, where: str, port: str) -> list:
    """The elements of the nested lists ``value`` in row-major order (an :class:`ArrayValue` with its shape),
    checked to be regular and to fit ``v``'s fixed dimensions; a dimension sized by a structural parameter takes
    the length given (:func:`complete_structural_parameters`)."""
    fixed = [int(d.start) if d.start is not None and d.valueReference is None else None for d in v.dimensions]
    shape, probe = [], value
    for _ in fixed:
        shape.append(len(probe) if isinstance(probe, list) else -1)
        probe = probe[0] if isinstance(probe, list) and probe else None
    shape = [f if f is not None else n for f, n in zip(fixed, shape)]
    said = " x ".join(str(n) if f is not None else f"{n} (sized by a structural parameter)" for n, f in zip(shape, fixed))
    example = "[" + ", ".join(["[" + ", ".join(["1.0"] * shape[-1]) + "]"] * shape[-2]) + "]" if (
        len(shape) == 2 and min(shape) > 0) else ""
    out = ArrayValue()

    def walk(x, depth: int) -> None:
        if depth == len(shape):
            out.append(x)
            return
        if not isinstance(x, list) or len(x) != shape[depth]:
            raise WiringError(f"{where}: {port} ({fmu.path.name}) is an array of shape {said}; give nested lists of "
                              f"that shape (row-major){', e.g. ' + example if example else ''}")
        for item in x:
            walk(item, depth + 1)
    walk(value, 0)
    out.shape = tuple(shape)
    return out


def integer_value(v, value, where: str, port: str) -> int:
    """A scalar parameter of one of FMI 3.0's :data:`INTEGER_TYPES`: an integer in its declared range."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise WiringError(f"{where}: {port} is {v.type}; give an integer, not {value!r}")
    check_range(value, getattr(v, "min", None), getattr(v, "max", None), where, port, "")
    if v.type.startswith("UInt") and value < 0:
        raise WiringError(f"{where}: {port} is {v.type}; give an integer >= 0, not {value}")
    return value


def complete_structural_parameters(component: str, fmu, values: dict, origins: dict) -> None:
    """Add to ``values`` each structural parameter that sizes an array given in it (the list's length); refuse
    one given too with another value. ``origins`` names where each value came from, for the messages."""
    by_vr = {v.valueReference: v for v in fmu.md.modelVariables}
    chosen = {}
    for name, value in list(values.items()):
        v = fmu.variables[name]
        if not is_array(v):
            continue
        for dim, n in zip(v.dimensions, getattr(value, "shape", None) or (len(value),)):
            if dim.valueReference is not None:
                _size_by(component, fmu, name, by_vr[dim.valueReference], n, values, origins, chosen)


def _size_by(component: str, fmu, name: str, sizing, n: int, values: dict, origins: dict, chosen: dict) -> None:
    """The structural parameter ``sizing`` sizes a dimension of ``name`` given with ``n`` elements there; it is
    set (Configuration Mode) only if that is not its start value (``chosen``: the sizes taken so far)."""
    where = origins.get(name, f"[parameters.{component}] {name}")
    size = values.get(sizing.name, chosen.get(sizing.name))
    if size is not None:
        if size != n:
            raise WiringError(
                f"{where}: {component}.{name} holds {n} elements, but {component}.{sizing.name} = "
                f"{size} sizes it ({fmu.path.name}: <Dimension valueReference="
                f"\"{sizing.valueReference}\"/>); give {size} elements, set {sizing.name} = {n}, "
                f"or leave {sizing.name} out (it takes the list's length)")
        return
    if sizing.causality != STRUCTURAL:
        raise WiringError(f"{where}: {component}.{name} is sized by {sizing.name}, which {fmu.path.name} declares "
                          f"{sizing.causality}, not structuralParameter; its size cannot be changed: give "
                          f"{sizing.start} elements")
    check_range(n, getattr(sizing, "min", None), getattr(sizing, "max", None), where,
                f"{component}.{sizing.name} (the length of {name})", "")
    chosen[sizing.name] = n
    if sizing.start is None or int(sizing.start) != n:
        values[sizing.name] = n
