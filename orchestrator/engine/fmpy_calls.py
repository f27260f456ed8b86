"""fmpy's FMI 2.0 entry points for the step loop, in one place: the only module that reads fmpy internals.

The step loop calls ``fmi2Get*``/``fmi2Set*`` once per component and direction
and ``fmi2DoStep`` once per component. :func:`bind` gives those calls for one
instantiated :class:`fmpy.fmi2.FMU2Slave`, each returning the FMI status
(``0`` ok, ``1`` warning; a worse status is raised by :func:`raise_for_status`
or, on the public path, by fmpy itself):

* :class:`DirectCalls`, the fast path: fmpy keeps the functions it loaded from
  the FMU's binary in the private dict ``FMU2Slave._functions`` (fmpy 0.3.32).
  Their addresses are called as ``PYFUNCTYPE`` entry points with the arguments
  converted once (instance pointer, value-reference array, ``size_t`` count,
  value array), bypassing fmpy's two Python wrapper layers and ctypes'
  per-call conversion of the array pointers, which cost more than the call.
  Used only when that dict has the expected shape (every function present as
  a ctypes function pointer) and no FMI call logger is set.
* :class:`PublicCalls`, the fallback through fmpy's public API
  (``getReal``/``setReal``/``doStep`` ...), selected in every other case; the
  same values, slower (``tests/engine/test_value_transfer.py`` runs Fig. 5 both ways).

An FMI 3.0 FMU (:class:`fmpy.fmi3.FMU3Slave`, whose base class keeps the same
dict) gets :class:`DirectCalls3` on the same conditions (``fmi3GetFloat64`` ...
with their ``nValues`` argument, ``fmi3DoStep`` with its four out-arguments),
else :class:`orchestrator.engine.fmi3.PublicCalls3`.
"""
from __future__ import annotations

import ctypes
import functools

from .fmi3 import check_step_flags

#: the master's types these calls move (the others go through fmpy's public methods: FmuInstance._public_calls)
CORE_TYPES = ("Real", "Integer", "Boolean")
#: the per-step FMI functions the fast path needs
NAMES = ("fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean",
         "fmi2DoStep")
#: the same for FMI 3.0, in the same order
NAMES3 = ("fmi3GetFloat64", "fmi3GetInt32", "fmi3GetBoolean", "fmi3SetFloat64", "fmi3SetInt32", "fmi3SetBoolean",
          "fmi3DoStep")


def private_functions(fmu, names=NAMES):
    """The entry-point addresses by FMI name from fmpy's loaded functions; None when the dict is absent, of
    another shape (a name missing, a value that is no ctypes function pointer) or fmpy logs every call."""
    raw = getattr(fmu, "_functions", None)
    if not isinstance(raw, dict) or getattr(fmu, "fmiCallLogger", None) is not None:
        return None
    addresses = {}
    for name in names:
        function = raw.get(name)
        if not (callable(function) and hasattr(function, "argtypes") and hasattr(function, "restype")):
            return None  # a ctypes function pointer has both; a string, an address or a Python function not
        try:
            addresses[name] = ctypes.cast(function, ctypes.c_void_p).value
        except (TypeError, ctypes.ArgumentError):
            return None
        if not addresses[name]:
            return None
    return addresses


def bind(fmu, fmi3: bool = False):
    """The per-step calls of the instantiated ``fmu``: :class:`DirectCalls` (:class:`DirectCalls3`) if fmpy's dict
    allows, else :class:`PublicCalls` (:class:`~orchestrator.engine.fmi3.PublicCalls3`)."""
    if fmi3:
        from .fmi3 import PublicCalls3

        addresses = private_functions(fmu, NAMES3)
        return DirectCalls3(fmu, addresses) if addresses is not None else PublicCalls3(fmu)
    addresses = private_functions(fmu)
    return DirectCalls(fmu, addresses) if addresses is not None else PublicCalls(fmu)


def core_functions(fmu, fmi3: bool = False):
    """For the stepping core (:mod:`.core`): ``(instance address, {FMI name: address})`` of the per-step functions
    (:data:`NAMES` or :data:`NAMES3`) from fmpy's loaded entry points, on the same conditions as the fast path;
    None where only the public path can call the FMU (the core then hands the run to the Python loop)."""
    addresses = private_functions(fmu, NAMES3 if fmi3 else NAMES)
    component = getattr(fmu, "component", None)
    if addresses is None or not component:
        return None
    return component, addresses


def raise_for_status(function: str, status: int) -> None:
    """Raise fmpy's FMICallException for a status above warning, as fmpy's own wrapper does."""
    if status > 1:
        from fmpy.fmi1 import FMICallException

        raise FMICallException(function=function, status=status)


class DirectCalls:
    """The FMU's entry points from fmpy's loaded functions, called with ready ctypes arguments.

    Called with the interpreter lock held (``PYFUNCTYPE``): a pythonfmu FMU takes
    the lock for every call anyway, so releasing it first only adds a hand-over;
    and a Python error an FMU leaves set surfaces at the call that caused it.
    """

    kind = "direct"

    def __init__(self, fmu, addresses: dict) -> None:
        untyped = ctypes.PYFUNCTYPE(ctypes.c_int)
        self._calls = {n: untyped(addresses[n]) for n in NAMES[:6]}
        step = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)
        #: ``do_step(t, h, no_set_fmu_state_prior)`` -> status
        self.do_step = functools.partial(step(addresses["fmi2DoStep"]), fmu.component)
        self._component = ctypes.c_void_p(fmu.component)

    def getter(self, batch):
        """``call()`` -> status, reading the FMU's values of ``batch`` into ``batch.values``."""
        return functools.partial(self._calls["fmi2Get" + batch.type], self._component, batch.vr_array,
                                 ctypes.c_size_t(batch.n), batch.values)

    def setter(self, batch):
        """``call()`` -> status, writing ``batch.values`` to the FMU."""
        return functools.partial(self._calls["fmi2Set" + batch.type], self._component, batch.vr_array,
                                 ctypes.c_size_t(batch.n), batch.values)


class DirectCalls3:
    """:class:`DirectCalls` for an FMI 3.0 FMU: ``fmi3Get/Set{Float64,Int32}`` on the batch's arrays (the C types of
    ``fmi2Real``/``fmi2Integer``), ``fmi3Get/SetBoolean`` through a C ``bool`` array of the batch's size, and
    ``fmi3DoStep`` with its out-arguments in variables kept for the instance: ``terminateSimulation`` or
    ``earlyReturn`` set raises :class:`~orchestrator.engine.fmi3.StepEndedEarly` (the master runs no event
    mode, so ``eventHandlingNeeded`` is not read)."""

    kind = "direct"
    TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}

    def __init__(self, fmu, addresses: dict) -> None:
        untyped = ctypes.PYFUNCTYPE(ctypes.c_int)
        self._calls = {n: untyped(addresses[n]) for n in NAMES3[:6]}
        flag = ctypes.POINTER(ctypes.c_bool)
        step = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                                 flag, flag, flag, ctypes.POINTER(ctypes.c_double))
        raw_step = step(addresses["fmi3DoStep"])
        component = fmu.component
        self._out = out = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double())
        pointers = tuple(ctypes.pointer(v) for v in out)
        _, terminate, early_return, last_time = out

        def do_step(time: float, step_size: float, no_set_fmu_state_prior: int) -> int:
            status = raw_step(component, time, step_size, bool(no_set_fmu_state_prior), *pointers)
            if terminate.value or early_return.value:
                return check_step_flags(status, terminate.value, early_return.value, last_time.value)
            return status
        #: ``do_step(t, h, no_set_fmu_state_prior)`` -> status
        self.do_step = do_step
        self._component = ctypes.c_void_p(component)

    def _call(self, direction: str, batch):
        n = ctypes.c_size_t(batch.n)
        function = self._calls[f"fmi3{direction}{self.TYPES[batch.type]}"]
        if batch.type != "Boolean":
            return functools.partial(function, self._component, batch.vr_array, n, batch.values, n)
        flags = (ctypes.c_bool * batch.n)()
        call = functools.partial(function, self._component, batch.vr_array, n, flags, n)
        values = batch.values
        if direction == "Get":
            def get() -> int:
                status = call()
                values[:] = flags[:]
                return status
            return get

        def set_() -> int:
            flags[:] = [bool(v) for v in values]
            return call()
        return set_

    def getter(self, batch):
        """``call()`` -> status, reading the FMU's values of ``batch`` into ``batch.values``."""
        return self._call("Get", batch)

    def setter(self, batch):
        """``call()`` -> status, writing ``batch.values`` to the FMU."""
        return self._call("Set", batch)


class PublicCalls:
    """The same calls through fmpy's public :class:`~fmpy.fmi2.FMU2Slave` methods (fmpy raises on a status
    above warning, so a call that returns gives 0)."""

    kind = "public"

    def __init__(self, fmu) -> None:
        self._fmu = fmu

    def do_step(self, time: float, step: float, no_set_fmu_state_prior: int) -> int:
        self._fmu.doStep(time, step, no_set_fmu_state_prior)
        return 0

    def getter(self, batch):
        get = getattr(self._fmu, "get" + batch.type)
        vrs = list(batch.vrs)
        values = batch.values

        def call() -> int:
            values[:] = get(vrs)
            return 0
        return call

    def setter(self, batch):
        set_ = getattr(self._fmu, "set" + batch.type)
        vrs = list(batch.vrs)
        values = batch.values

        def call() -> int:
            set_(vrs, values)
            return 0
        return call


def public_calls(fmu, batch, suffix: str, decode: bool = False) -> tuple:
    """``(get, set)`` of ``batch`` through fmpy's ``get<suffix>``/``set<suffix>``, each returning 0 (fmpy raises on
    a worse status): the types the direct calls do not move (FMI 3.0's Float32 ... UInt64, Binary as bytes,
    String; ``decode``: FMI 2.0's String, which fmpy gives and takes as UTF-8 bytes)."""
    get, set_ = getattr(fmu, "get" + suffix), getattr(fmu, "set" + suffix)
    vrs, values = list(batch.vrs), batch.values

    def get_call() -> int:
        read = get(vrs)
        values[:] = [x.decode("utf-8", "replace") for x in read] if decode else read
        return 0

    def set_call() -> int:
        set_(vrs, [x.encode("utf-8") for x in values] if decode else list(values))
        return 0
    return get_call, set_call
