"""The transfer plan of a run: where every exchanged or recorded value lives and how it moves.

Every output a connection reads or the run records gets a slot in one flat
signal buffer (a Python list). Per component, :func:`plan` builds

* output batches: one ``fmi2Get<Type>`` per type into consecutive slots (FMI 2.0
  aliases, outputs sharing a valueReference, are read once into one slot);
* input batches: one ``fmi2Set<Type>`` per type, its values gathered from the
  buffer by a precomputed getter; a connection whose two ends have different
  units of one quantity (checked and resolved in :mod:`orchestrator.system.wiring`)
  applies its ``scale * x + offset`` there, and only the batches holding such a
  connection pay for it;
* the declared ranges of its Real outputs, checked after every get, and of
  its Real inputs whose source's declared range does not lie inside them
  (``input_ranges``), checked before every set.
"""
from __future__ import annotations

import math
import operator

from .fmi3 import FLOAT32_MAX, INTEGER_RANGES

#: the scalar types a run exchanges and records: FMI 2.0's (FMI 3.0's Float64 and Int32 as Real and Integer) and
#: FMI 3.0's others
SIGNAL_TYPES = ("Real", "Integer", "Boolean", "Float32", "Int8", "UInt8", "Int16", "UInt16", "UInt32", "Int64",
                "UInt64", "Enumeration", "String", "Binary")


class Port:
    """Transfer plan of one component: output batches into the signal buffer, input batches from it."""

    def __init__(self, inst) -> None:
        self.inst = inst
        self.outputs = []  # (batch, first buffer index)
        self.inputs = []  # (batch, getter of source buffer values)
        self.ranges = []  # (buffer index, lo, hi) of each output with a declared range
        self.range_names = {}  # buffer index -> (variable name, unit), for the error message
        self.slots = {}  # output name -> buffer index
        #: (buffer index, lo, hi, link) of each input whose range its source may leave; lo, hi in the source's
        #: unit (the connection's conversion undone), so the check reads the buffer as it is
        self.input_ranges = []


def input_range(link) -> tuple:
    """``(lo, hi)`` the destination input of ``link`` declares (a Real; infinite where it declares none), within
    the range its type holds (a Float32, an Int8 ... fed from a wider type)."""
    return _range(link.dst_var)


def _range(v) -> tuple:
    """The declared range of a Real (or Float32) ``v`` within the range of its type (a Real when it names none)."""
    t = getattr(v, "type", "Real")
    tlo, thi = (-FLOAT32_MAX, FLOAT32_MAX) if t == "Float32" else INTEGER_RANGES.get(t, (-math.inf, math.inf))
    if t not in ("Real", "Float32"):
        return tlo, thi
    lo = float(v.min) if getattr(v, "min", None) is not None else -math.inf
    hi = float(v.max) if getattr(v, "max", None) is not None else math.inf
    return max(lo, tlo), min(hi, thi)


def _narrower_range(link):
    """``(lo, hi)``, the destination input's range in the source's unit, if the source output's range does not
    lie inside it (None: nothing to check)."""
    if link.type in ("Boolean", "String", "Binary"):
        return None
    lo, hi = input_range(link)
    if not (math.isfinite(lo) or math.isfinite(hi)):
        return None
    scale, offset = link.scale, link.offset
    if (scale, offset) != (1.0, 0.0):  # dst = scale * src + offset
        lo, hi = sorted(((lo - offset) / scale, (hi - offset) / scale))
    src_lo, src_hi = _range(link.src_var)
    return None if lo <= src_lo and src_hi <= hi else (lo, hi)


def _gather(idx: list, links: list):
    """``getter(buf)`` -> the values of the buffer slots ``idx``, converted where a link has a unit conversion."""
    plain = operator.itemgetter(*idx) if len(idx) > 1 else (lambda buf, _i=idx[0]: (buf[_i],))
    conversions = tuple((j, l.scale, l.offset) for j, l in enumerate(links) if (l.scale, l.offset) != (1.0, 0.0))
    if not conversions:
        return plain

    def converted(buf):
        values = list(plain(buf))
        for j, scale, offset in conversions:
            values[j] = scale * values[j] + offset
        return values
    return converted


def plan(components, fmus: dict, links, recorded) -> tuple:
    """``(ports, n_signals, columns, record_idx)``: the :class:`Port` of every component, the buffer size, the
    results columns and the buffer slots of the recorded values."""
    needed = {c: {t: [] for t in SIGNAL_TYPES} for c in components}
    for link in links:
        lst = needed[link.src][link.type]
        if link.src_var.name not in lst:
            lst.append(link.src_var.name)
    for c, v in recorded:
        lst = needed[c][v.type]
        if v.name not in lst:
            lst.append(v.name)
    slot = {}
    ports = {}
    n = 0
    for c in components:
        inst = fmus[c]
        port = Port(inst)
        for t in SIGNAL_TYPES:
            names, by_vr = [], {}
            for name in needed[c][t]:  # FMI 2.0 aliases (one valueReference): read once, one slot for all
                vr = inst.variables[name].valueReference
                if vr in by_vr:
                    slot[(c, name)] = port.slots[name] = by_vr[vr]
                else:
                    by_vr[vr] = n + len(names)
                    names.append(name)
            if names:
                port.outputs.append((inst.batch(t, names), n))
                for name in names:
                    slot[(c, name)] = port.slots[name] = n
                    v = inst.variables[name]
                    if t in ("Real", "Float32"):
                        lo = float(v.min) if v.min is not None else -math.inf
                        hi = float(v.max) if v.max is not None else math.inf
                        if math.isfinite(lo) or math.isfinite(hi):
                            port.ranges.append((n, lo, hi))
                            port.range_names[n] = (name, v.unit or "")
                    n += 1
        ports[c] = port
    for c in components:
        for t in SIGNAL_TYPES:  # by the destination's type: a Float32 input may take a Real output, and so on
            into = [l for l in links if l.dst == c and l.dst_var.type == t]
            if into:
                batch = fmus[c].batch(t, [l.dst_var.name for l in into])
                idx = [slot[(l.src, l.src_var.name)] for l in into]
                ports[c].inputs.append((batch, _gather(idx, into)))
                ports[c].input_ranges += [(i, *r, l) for i, l in zip(idx, into) if (r := _narrower_range(l))]
    columns = ["time"] + [f"{c}.{v.name}" for c, v in recorded]
    record_idx = [slot[(c, v.name)] for c, v in recorded]
    return ports, n, columns, record_idx
