"""Units as FMI 2.0 and SSP mean them: what a unit name is in SI base units, and how to convert between two.

FMI 2.0 (section 2.2.2) defines a unit by ``<BaseUnit>``: exponents of the SI
base units ``kg m s A K mol cd rad`` and ``factor``, ``offset`` with

    value in base units = factor * value + offset.

Two units with the same exponents convert into each other (SSP unit
conversion): ``y = (f_a x + o_a - o_b) / f_b``. A unit name is resolved
through the ``UnitDefinitions`` of the FMU that uses it; a name the FMU does not
define is parsed as a unit expression (``N.m/rad``, ``kg.m2``, ``rad/s2``,
``deg``, ``rpm``, ``mm``: symbols joined by ``.``, one ``/`` for the
denominator, integer exponents, SI prefixes) from the table below.

Only the system layer parses units; the engine receives a scale and an offset
per converted connection (:mod:`orchestrator.engine.transfer`).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class UnitInfo:
    """A unit in base units: ``exponents`` (per :data:`BASE`), ``factor``, ``offset`` (base = factor * value + offset)."""

    exponents: tuple
    factor: float = 1.0
    offset: float = 0.0

    def dimension(self) -> str:
        """The base-unit exponents as text, e.g. ``kg.m2.s-2``, ``1`` if dimensionless."""
        parts = [f"{b}{e if e != 1 else ''}" for b, e in zip(BASE, self.exponents) if e]
        return ".".join(parts) or "1"


def _u(factor: float = 1.0, offset: float = 0.0, **exps) -> UnitInfo:
    return UnitInfo(tuple(exps.get(b, 0) for b in BASE), factor, offset)


#: symbols of unit expressions (SI base and derived units and the common non-SI ones)
SYMBOLS = {
    "1": _u(), "kg": _u(kg=1), "g": _u(1e-3, kg=1), "m": _u(m=1), "s": _u(s=1), "A": _u(A=1), "K": _u(K=1),
    "mol": _u(mol=1), "cd": _u(cd=1), "rad": _u(rad=1),
    "deg": _u(math.pi / 180.0, rad=1), "rev": _u(2.0 * math.pi, rad=1),
    "rpm": _u(2.0 * math.pi / 60.0, rad=1, s=-1),
    "min": _u(60.0, s=1), "h": _u(3600.0, s=1), "Hz": _u(s=-1),
    "N": _u(kg=1, m=1, s=-2), "J": _u(kg=1, m=2, s=-2), "W": _u(kg=1, m=2, s=-3), "Pa": _u(kg=1, m=-1, s=-2),
    "V": _u(kg=1, m=2, s=-3, A=-1), "Ohm": _u(kg=1, m=2, s=-3, A=-2), "C": _u(A=1, s=1),
    "bar": _u(1e5, kg=1, m=-1, s=-2), "l": _u(1e-3, m=3), "L": _u(1e-3, m=3),
    "degC": _u(1.0, 273.15, K=1), "degF": _u(5.0 / 9.0, 273.15 - 32.0 * 5.0 / 9.0, K=1),
}
PREFIXES = {"n": 1e-9, "u": 1e-6, "m": 1e-3, "c": 1e-2, "d": 1e-1, "k": 1e3, "M": 1e6, "G": 1e9}
_FACTOR = re.compile(r"^([A-Za-z]+|1)(-?\d+)?$")


class UnitParseError(ValueError):
    """A unit name that is neither defined by its FMU nor a unit expression of :data:`SYMBOLS`."""


def _symbol(name: str) -> UnitInfo:
    if name in SYMBOLS:
        return SYMBOLS[name]
    if len(name) > 1 and name[0] in PREFIXES and name[1:] in SYMBOLS and SYMBOLS[name[1:]].offset == 0.0:
        base = SYMBOLS[name[1:]]
        # the prefix scales the symbol; kg is already prefixed, so "g" takes prefixes and "kg" is exact
        return UnitInfo(base.exponents, base.factor * PREFIXES[name[0]])
    raise UnitParseError(name)


def parse_unit(text: str) -> UnitInfo:
    """``text`` (``N.m/rad``, ``kg.m2``, ``rad/s2``, ``mm``, ``degC``) in base units; :class:`UnitParseError` if unknown."""
    text = text.strip()
    parts = text.split("/")
    if not text or any(not p for p in parts):
        raise UnitParseError(text)
    exps = [0] * len(BASE)
    factor = 1.0
    offset = 0.0
    for i, part in enumerate(parts):
        sign = 1 if i == 0 else -1
        for item in part.split("."):
            m = _FACTOR.match(item)
            if m is None:
                raise UnitParseError(text)
            info = _symbol(m.group(1))
            power = sign * int(m.group(2) or 1)
            factor *= info.factor ** power
            exps = [a + power * b for a, b in zip(exps, info.exponents)]
            if info.offset:
                if power != 1 or len(parts) > 1 or "." in part:
                    raise UnitParseError(text)  # an offset unit (degC) only on its own
                offset = info.offset
    return UnitInfo(tuple(exps), factor, offset)


def resolve(name: str, md=None) -> UnitInfo | None:
    """The unit ``name`` as the FMU with model description ``md`` defines it, else parsed; None if unknown."""
    if md is not None:
        for unit in md.unitDefinitions:
            if unit.name == name and unit.baseUnit is not None:
                b = unit.baseUnit
                return UnitInfo(tuple(int(getattr(b, k)) for k in BASE), float(b.factor), float(b.offset))
    try:
        return parse_unit(name)
    except UnitParseError:
        return None


class IncompatibleUnits(ValueError):
    """Two units of different dimension, or a unit that cannot be resolved (the message says which)."""


def conversion(src: str, src_md, dst: str, dst_md) -> tuple:
    """``(scale, offset)`` with ``value in dst = scale * value in src + offset``; ``(1.0, 0.0)`` for equal names.

    Raises :class:`IncompatibleUnits` (message: why) when the two are of different
    dimension or one cannot be resolved.
    """
    if src == dst:
        return 1.0, 0.0
    a, b = resolve(src, src_md), resolve(dst, dst_md)
    unknown = [n for n, info in ((src, a), (dst, b)) if info is None]
    if unknown:
        raise IncompatibleUnits(f"unit {unknown[0]!r} is neither defined in its FMU's UnitDefinitions nor a known unit "
                                "expression")
    if a.exponents != b.exponents:
        raise IncompatibleUnits(f"{src!r} is {a.dimension()} and {dst!r} is {b.dimension()} in SI base units")
    scale = a.factor / b.factor
    offset = (a.offset - b.offset) / b.factor
    if abs(scale - 1.0) <= 1e-15 and offset == 0.0:
        return 1.0, 0.0
    return scale, offset


def describe(scale: float, offset: float) -> str:
    """``x 57.2958`` or ``x 1 + 273.15`` for a message."""
    return f"x {scale:.6g}" + (f" {'+' if offset >= 0 else '-'} {abs(offset):.6g}" if offset else "")


def column_units(recorded, fmus: dict) -> tuple:
    """``(units, to_si)`` of recorded ``[(component, variable)]``: the unit of every Real column, and
    ``{column: (factor, offset)}`` for the columns not in SI base units (the analyses work in SI)."""
    units, to_si = {}, {}
    for c, v in recorded:
        unit = v.unit or (v.declaredType.unit if getattr(v, "declaredType", None) is not None else None) or ""
        if v.type != "Real" or not unit:
            continue
        column = f"{c}.{v.name}"
        units[column] = unit
        info = resolve(unit, fmus[c].md)
        if info is not None and (info.factor, info.offset) != (1.0, 0.0):
            to_si[column] = (info.factor, info.offset)
    return units, to_si


def to_si_of(run_dir) -> dict:
    """``{column: (factor, offset)}`` of the run in ``run_dir`` (its ``summary.json``'s ``to_si``; {} if none)."""
    import json
    from pathlib import Path

    try:
        return json.loads((Path(run_dir) / "summary.json").read_text(encoding="utf-8")).get("to_si", {}) or {}
    except (OSError, ValueError, AttributeError):
        return {}


def block_in_si(block, names, to_si: dict):
    """``block`` (rows x ``names``) with the columns of ``to_si`` in SI base units (a copy if any is scaled)."""
    scaled = [(j, to_si[n]) for j, n in enumerate(names) if n in to_si]
    if not scaled:
        return block
    block = block.copy()
    for j, (factor, offset) in scaled:
        block[:, j] = factor * block[:, j] + offset
    return block


def results_in_si(run_dir, columns, data):
    """``data`` with every column the run's ``summary.json`` lists under ``to_si`` converted to SI base units."""
    return block_in_si(data, list(columns), to_si_of(run_dir))
