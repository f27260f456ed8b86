"""Serialized FMU state without pickle: the numbers of a block, in versioned, typed JSON, checked on load.

``fmi2SerializeFMUstate`` used to pickle the block, and
``fmi2DeSerializeFMUstate`` unpickled whatever bytes it was given, so a state
blob from anywhere could run code in the importer's process. Now:

* :func:`encode` walks the block's object graph -- its ports (the registered
  variables) and the objects :meth:`initialize` built: filter matrices, the
  plant integrator's state, the noise generators' state (``random.Random``),
  extrapolation memory -- and writes only numbers, strings, booleans and
  their lists, tuples, dicts and numpy arrays (floats as exact hex strings),
  with each object's class name. Functions and methods are not state; they
  are marked and left to the code.
* :func:`decode` parses the JSON (nothing else), checks the format name, the
  version, the model name and the fingerprint of its ports, rebuilds the block
  with the FMU's own code (``make_block``, the saved parameters,
  ``initialize`` when the saved block was initialised) and writes the saved
  numbers into it, refusing anything that does not fit: another class at a
  place, a missing or extra attribute, an array of another shape or type.
  The bytes can only set numbers in objects the FMU built itself.

Any problem raises :class:`StateError` with the reason; the FMU reports it as
``fmi2Error``.
"""
from __future__ import annotations

import json
import random
import sys
import types

FORMAT = "sftc-fmu-state"
VERSION = 1
_CODE = (types.FunctionType, types.MethodType, types.BuiltinFunctionType, types.BuiltinMethodType,
         types.MethodWrapperType, types.WrapperDescriptorType)


class _NoNumpy:
    """Stands for numpy where the block uses none (the plants need no numpy: it is not imported for them)."""

    class ndarray:  # noqa: N801  (isinstance never matches)
        pass

    class generic:  # noqa: N801
        pass

    class ufunc:  # noqa: N801
        pass


def _np():
    return sys.modules.get("numpy") or _NoNumpy


class StateError(ValueError):
    """Bytes that are not a state of this FMU, or a state that does not fit it."""


def fingerprint(block) -> str:
    """The block's ports (name, causality, type): a state fits only an FMU with the same ones."""
    return ";".join(f"{p.name}:{p.causality}:{p.type}" for p in block.ports)


def _float(x) -> str:
    return float(x).hex()


def _enc(obj, path: str, seen: dict):
    np = _np()
    if obj is None:
        return {"t": "none"}
    if isinstance(obj, bool):
        return {"t": "bool", "v": obj}
    if isinstance(obj, int):
        return {"t": "int", "v": obj}
    if isinstance(obj, float):
        return {"t": "float", "v": _float(obj)}
    if isinstance(obj, str):
        return {"t": "str", "v": obj}
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind == "O":  # filterpy's placeholders (arrays of None before the first update)
            items = [_enc(x, f"{path}[...]", seen) for x in obj.ravel()]
            if not all(_is_data(e) for e in items):
                raise StateError(f"{path}: an object array that holds objects is not state this FMU can serialize")
            return {"t": "objarray", "shape": list(obj.shape), "v": items}
        if obj.dtype.kind not in "fiub":
            raise StateError(f"{path}: an array of {obj.dtype} is not state this FMU can serialize")
        values = [_float(x) for x in obj.ravel()] if obj.dtype.kind == "f" else obj.ravel().tolist()
        return {"t": "ndarray", "dtype": obj.dtype.str, "shape": list(obj.shape), "v": values}
    if isinstance(obj, np.generic):
        if obj.dtype.kind not in "fiub":
            raise StateError(f"{path}: a {obj.dtype} scalar is not state this FMU can serialize")
        return {"t": "npscalar", "dtype": obj.dtype.str, "v": _float(obj) if obj.dtype.kind == "f" else obj.item()}
    if isinstance(obj, _CODE) or isinstance(obj, (type, np.ufunc)):
        return {"t": "code"}
    if id(obj) in seen:
        return {"t": "ref", "v": seen[id(obj)]}
    seen[id(obj)] = path
    if isinstance(obj, random.Random):
        version, internal, gauss = obj.getstate()
        return {"t": "random", "v": [version, list(internal), None if gauss is None else _float(gauss)]}
    if isinstance(obj, (list, tuple)):
        return {"t": type(obj).__name__ if type(obj) in (list, tuple) else "tuple",
                "v": [_enc(x, f"{path}[{i}]", seen) for i, x in enumerate(obj)]}
    if isinstance(obj, dict):
        if not all(isinstance(k, str) for k in obj):
            raise StateError(f"{path}: a dict with keys other than strings is not state this FMU can serialize")
        return {"t": "dict", "v": {k: _enc(v, f"{path}[{k!r}]", seen) for k, v in obj.items()}}
    attrs = _attributes(obj, path)
    return {"t": "object", "class": _class(obj), "v": {k: _enc(v, f"{path}.{k}", seen) for k, v in attrs.items()}}


def _class(obj) -> str:
    return f"{type(obj).__module__}.{type(obj).__qualname__}"


def _attributes(obj, path: str) -> dict:
    out = dict(vars(obj)) if hasattr(obj, "__dict__") else {}
    for cls in type(obj).__mro__:
        for name in getattr(cls, "__slots__", ()):
            if name not in ("__dict__", "__weakref__") and hasattr(obj, name):
                out[name] = getattr(obj, name)
    if not out and not hasattr(obj, "__dict__"):
        raise StateError(f"{path}: a {_class(obj)} is not state this FMU can serialize")
    return out


def encode(block, model: str, flags: dict) -> bytes:
    """The state bytes of ``block`` of FMU ``model``; ``flags`` are the slave's own numbers (start time, mode)."""
    for k, v in flags.items():
        if not isinstance(v, (bool, int, float, str, type(None))):
            raise StateError(f"flag {k} = {v!r} is not a number")
    doc = {"format": FORMAT, "version": VERSION, "model": model, "ports": fingerprint(block),
           "flags": {k: _enc(v, k, {}) for k, v in flags.items()}, "block": _enc(block, "block", {})}
    return json.dumps(doc, separators=(",", ":"), allow_nan=False).encode("utf-8")


def _leaf(enc, path: str):
    t, v = enc.get("t"), enc.get("v")
    if t == "none":
        return None
    if t == "bool" and isinstance(v, bool):
        return v
    if t == "int" and isinstance(v, int) and not isinstance(v, bool):
        return v
    if t == "float" and isinstance(v, str):
        return float.fromhex(v)
    if t == "str" and isinstance(v, str):
        return v
    raise StateError(f"{path}: not a value of this state format ({t!r})")


def _array(enc, path: str):
    import numpy as np  # a saved array: the block uses numpy

    dtype, shape, values = np.dtype(enc["dtype"]), enc["shape"], enc["v"]
    if dtype.kind not in "fiub" or not all(isinstance(n, int) and n >= 0 for n in shape):
        raise StateError(f"{path}: array of {dtype} and shape {shape} is not state of this FMU")
    if dtype.kind == "f":
        values = [float.fromhex(x) for x in values]
    arr = np.array(values, dtype=dtype)
    if arr.size != int(np.prod(shape)):
        raise StateError(f"{path}: {arr.size} values for an array of shape {shape}")
    return arr.reshape(shape)


_DATA = ("none", "bool", "int", "float", "str", "ndarray", "npscalar", "objarray", "random")


def _is_data(enc) -> bool:
    """Only numbers, strings and their containers (and a random generator's state): safe to build from bytes."""
    if not isinstance(enc, dict):
        return False
    t = enc.get("t")
    if t in ("list", "tuple"):
        return isinstance(enc.get("v"), list) and all(_is_data(e) for e in enc["v"])
    if t == "dict":
        return isinstance(enc.get("v"), dict) and all(_is_data(e) for e in enc["v"].values())
    return t in _DATA


def _build(enc, path: str):
    """A new value of a data encoding (:func:`_is_data`)."""
    t = enc["t"]
    if t == "ndarray":
        return _array(enc, path)
    if t == "objarray":
        import numpy as np

        arr = np.empty(len(enc["v"]), dtype=object)
        arr[:] = [_build(e, f"{path}[...]") for e in enc["v"]]
        return arr.reshape(enc["shape"])
    if t == "random":
        return _put(random.Random(), enc, path)
    if t in ("list", "tuple"):
        values = [_build(e, f"{path}[{i}]") for i, e in enumerate(enc["v"])]
        return values if t == "list" else tuple(values)
    if t == "dict":
        return {k: _build(e, f"{path}[{k!r}]") for k, e in enc["v"].items()}
    return _put(None, enc, path)


def _put(target, enc, path: str):
    """``target`` with the saved ``enc`` written into it (in place where mutable); the value to store back.

    Data (numbers, strings, arrays and their containers) is built anew, whatever the slot held before (a
    filter's measurement is None until the first update); an object of a class is never built from the
    bytes: the FMU's own object of the same class must be there, and gets the saved numbers.
    """
    if not isinstance(enc, dict) or "t" not in enc:
        raise StateError(f"{path}: not a value of this state format")
    t = enc["t"]
    np = _np()
    if t in ("code", "ref"):
        return target  # code is the FMU's own; a shared object was restored where it was first met
    if t == "ndarray":
        arr = _array(enc, path)
        if isinstance(target, np.ndarray) and target.shape == arr.shape and target.dtype == arr.dtype:
            target[...] = arr  # in place: an array shared by two objects stays shared
            return target
        return arr
    if t in ("objarray", "list", "tuple", "dict") and _is_data(enc) and not (
            isinstance(target, (list, tuple, dict)) and not _is_data(_enc(target, path, {}))):
        return _build(enc, path)
    if t == "npscalar":
        import numpy as np

        dtype = np.dtype(enc["dtype"])
        if dtype.kind not in "fiub":
            raise StateError(f"{path}: a {dtype} scalar is not state of this FMU")
        return dtype.type(float.fromhex(enc["v"]) if dtype.kind == "f" else enc["v"])
    if t == "random":
        if not isinstance(target, random.Random):
            target = random.Random()
        version, internal, gauss = enc["v"]
        if not (isinstance(version, int) and isinstance(internal, list) and all(isinstance(i, int) for i in internal)):
            raise StateError(f"{path}: not a random generator's state")
        try:
            target.setstate((version, tuple(internal), None if gauss is None else float.fromhex(gauss)))
        except (TypeError, ValueError) as exc:
            raise StateError(f"{path}: not a random generator's state ({exc})") from None
        return target
    if t in ("list", "tuple"):
        items = enc["v"]
        if not isinstance(target, (list, tuple)) or len(target) != len(items):
            raise StateError(f"{path}: the state holds a {t} of {len(items)} where this FMU has {_describe(target)}")
        values = [_put(x, e, f"{path}[{i}]") for i, (x, e) in enumerate(zip(target, items))]
        if isinstance(target, list):
            target[:] = values
            return target
        return type(target)(values) if type(target) is tuple else type(target)(*values)
    if t == "dict":
        items = enc["v"]
        if not isinstance(target, dict) or set(target) != set(items):
            raise StateError(f"{path}: the state's dict keys do not fit this FMU's {_describe(target)}")
        for k, e in items.items():
            target[k] = _put(target[k], e, f"{path}[{k!r}]")
        return target
    if t == "object":
        if _class(target) != enc.get("class"):
            raise StateError(f"{path}: the state holds a {enc.get('class')} where this FMU has {_describe(target)}")
        saved, have = enc["v"], _attributes(target, path)
        if set(saved) != set(have):
            extra, missing = sorted(set(saved) - set(have)), sorted(set(have) - set(saved))
            raise StateError(f"{path}: the state's attributes do not fit this FMU ({_class(target)}: "
                             f"{'unknown ' + ', '.join(extra) if extra else ''}"
                             f"{'; ' if extra and missing else ''}{'missing ' + ', '.join(missing) if missing else ''})")
        for name, e in saved.items():
            value = _put(have[name], e, f"{path}.{name}")
            if value is not have[name]:
                object.__setattr__(target, name, value)  # frozen dataclasses too: they were built by this code
        return target
    value = _leaf(enc, path)
    if _is_object(target):  # a number where the FMU keeps an object (a filter, a schedule): not this FMU's state
        raise StateError(f"{path}: the state holds a {type(value).__name__} where this FMU has {_describe(target)}")
    return value


def _is_object(x) -> bool:
    np = _np()
    return not isinstance(x, (type(None), bool, int, float, str, list, tuple, dict, np.ndarray, np.generic,
                              random.Random)) and not isinstance(x, _CODE)


def _describe(x) -> str:
    if isinstance(x, _np().ndarray):
        return f"an array of shape {list(x.shape)} ({x.dtype})"
    return f"a {_class(x)}" if not isinstance(x, (int, float, str, bool, type(None))) else f"a {type(x).__name__}"


def read_header(data, model: str, ports: str) -> dict:
    """The parsed state document after the checks of format, version, model and ports (:class:`StateError`)."""
    if not isinstance(data, (bytes, bytearray)) or not data[:1] == b"{":
        raise StateError(f"these {len(data)} bytes are not a serialized state of {model} (not the JSON state format "
                         f"{FORMAT!r}); only states serialized by this FMU can be restored")
    try:
        doc = json.loads(bytes(data).decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise StateError(f"corrupt state of {model}: not valid JSON ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise StateError(f"these bytes are not a serialized state of {model} (format {doc.get('format')!r} "
                         f"instead of {FORMAT!r})" if isinstance(doc, dict) else f"corrupt state of {model}")
    if doc.get("version") != VERSION:
        raise StateError(f"a state of format version {doc.get('version')!r}; this FMU reads version {VERSION}")
    if doc.get("model") != model:
        raise StateError(f"a state of the FMU {doc.get('model')!r}, not of {model!r}")
    if doc.get("ports") != ports:
        raise StateError(f"a state of another version of {model}: its ports differ from this FMU's")
    if not isinstance(doc.get("block"), dict) or not isinstance(doc.get("flags"), dict):
        raise StateError(f"corrupt state of {model}: no block or flags")
    return doc


def decode(data, model: str, make_block, initialize) -> tuple:
    """``(block, flags)`` from state bytes: the block rebuilt by ``make_block()`` (its ports set from the state, then
    ``initialize(block, flags)`` if the saved block had been initialised) with every saved number written in."""
    fresh = make_block()
    doc = read_header(data, model, fingerprint(fresh))
    flags = {k: _leaf(v, f"flag {k}") for k, v in doc["flags"].items()}
    saved = doc["block"]
    if saved.get("t") != "object" or not isinstance(saved.get("v"), dict):
        raise StateError(f"corrupt state of {model}: the block is not an object")
    try:
        for port in fresh.ports:  # parameters first: initialize builds the filters and the integrator from them
            if port.causality != "output" and port.name in saved["v"]:
                object.__setattr__(fresh, port.name, _put(getattr(fresh, port.name), saved["v"][port.name],
                                                          f"block.{port.name}"))
        if set(saved["v"]) - set(_attributes(fresh, "block")):  # saved after initialisation: build what it built
            initialize(fresh, flags)
        _put(fresh, saved, "block")
    except StateError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, RecursionError) as exc:
        raise StateError(f"corrupt state of {model}: {type(exc).__name__}: {exc}") from None
    return fresh, flags
