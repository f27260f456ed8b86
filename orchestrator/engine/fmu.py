"""One FMU instance in the co-simulation: loading, the FMI calling sequence, batched value transfer.

A thin layer over fmpy's :class:`fmpy.fmi2.FMU2Slave` (and :class:`fmpy.fmi3.FMU3Slave` for an FMI 3.0
co-simulation FMU, whose scalar Float64/Int32 variables are the master's Real/Integer: :mod:`.fmi3`). Value references are
resolved once; the step loop moves values through pre-allocated ctypes arrays
(one ``fmi2GetReal``/``fmi2SetReal`` call per component and direction), through
the entry points of :mod:`.fmpy_calls`. Every
failing call raises :class:`FmuStepError` naming the component, the FMU file,
the simulated time and the FMU's own log message.
"""
from __future__ import annotations

import collections
import shutil
from pathlib import Path

from ..errors import FmuEnded, FmuError, FmuStepError, FmuTerminated
from . import breadcrumb, fmi3, fmpy_calls
from .fmu_files import FmuCache, load_model_description, safe_extract  # noqa: F401 (the engine's FMU API)

_STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}
_MEANING = {2: ": the FMU refused the step", 3: ": the FMU instance failed",
            4: ": the FMU is corrupted and was not called again"}
_FIX = {None: "check the FMU's inputs and parameters at that time (the results file holds every step before)",
        2: "the master does not retry a refused step with a shorter one; check the FMU's inputs and parameters at "
           "that time (the results file holds every step before)",
        4: "the FMU's own code failed: see its message above, fix the FMU or its parameters and rerun"}


def _unload(fmu) -> None:
    """Unload the shared library of an FMU whose ``fmi2Instantiate`` failed (never raises)."""
    if fmu is None:
        return
    try:
        fmu.freeLibrary()
    except Exception:
        pass


class Batch:
    """Pre-resolved value references of one type and a reusable ctypes value array."""

    __slots__ = ("vrs", "n", "vr_array", "values", "type", "get_call", "set_call", "get_code", "set_code")

    def __init__(self, type_: str, vrs) -> None:
        import ctypes

        from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real, fmi2ValueReference

        # FMI 3.0's Float64 and Int32 are these C types too; its Boolean (C bool) is passed by fmpy's methods, and so
        # are its other types (Float32, Int8 ... UInt64, Enumeration as Int64); String and Binary: a Python list
        ctype = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean, "Float32": ctypes.c_float,
                 "Int8": ctypes.c_int8, "UInt8": ctypes.c_uint8, "Int16": ctypes.c_int16, "UInt16": ctypes.c_uint16,
                 "UInt32": ctypes.c_uint32, "Int64": ctypes.c_int64, "UInt64": ctypes.c_uint64,
                 "Enumeration": ctypes.c_int64}.get(type_)
        self.type = type_
        self.vrs = list(vrs)
        self.n = len(self.vrs)
        self.vr_array = (fmi2ValueReference * self.n)(*self.vrs)
        self.values = (ctype * self.n)() if ctype is not None else [None] * self.n
        # bound by FmuInstance once instantiated: the fmi2Get/fmi2Set call with every argument fixed
        self.get_call = self.set_call = None
        #: the breadcrumb codes of those calls (:mod:`.breadcrumb`)
        self.get_code = self.set_code = breadcrumb.OUTSIDE


class FmuInstance:
    """A loaded, extracted and (after :meth:`instantiate`) instantiated FMU."""

    def __init__(self, component: str, path: Path, model_description=None, cache: FmuCache | None = None) -> None:
        self.component = component
        self.path = Path(path)
        self.cache = cache
        self.md = model_description or load_model_description(self.path, component, cache)
        self.variables = {v.name: v for v in self.md.modelVariables}
        for v in self.md.modelVariables:  # FMI 3.0 <Alias> names: wherever the variable's name is accepted
            for alias in getattr(v, "aliases", None) or ():
                self.variables.setdefault(alias.name, v)
        #: an FMI 3.0 FMU (run through fmpy's FMU3Slave)
        self.fmi3 = fmi3.is_fmi3(self.md)
        self._experiment = (0.0, None)  # FMI 3.0: start and stop time, passed on entering initialization mode
        self.unzip_dir = None
        self.fmu = None
        self.log = collections.deque(maxlen=50)
        #: where fmi2Warning goes (:class:`.messages.FmuMessages`, set by the master); None: only into ``log``
        self.messages = None
        self._logger = None
        self.time = 0.0
        #: worst FMI status a call returned (0 ok ... 4 fatal); decides what :meth:`close` may still call
        self.worst_status = 0
        self._batches = []
        self._calls = None
        self._do_step = None
        #: where every FMI call leaves its breadcrumb (:mod:`.breadcrumb`): the view and this component's codes
        self.breadcrumb = breadcrumb.current()
        self._crumb = self.breadcrumb.view
        self._step_code = self.breadcrumb.code(component, fmi3.function_name("fmi2DoStep", self.fmi3))

    # --- loading ----------------------------------------------------------------
    def instantiate(self) -> None:
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            fmi2StepFinishedTYPE,
        )
        import fmpy.fmi2 as fmi2

        self.unzip_dir = self._extracted()
        log = self.log
        messages, component, name = self.messages, self.component, self.path.name

        def logger(env, instance, status, category, message):
            text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
            log.append((int(status), text))
            if status == 1 and messages is not None:
                messages.warning(component, name, text.strip())

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmi2.free)
        callbacks.stepFinished = fmi2StepFinishedTYPE()
        self._callbacks = callbacks
        fmu = None
        self._enter("fmi2Instantiate")
        if self.fmi3:
            try:
                self.fmu = fmi3.instantiate(self.md, self.unzip_dir, self.component,
                                            lambda status, text: logger(None, None, status, None, text))
            except Exception as exc:
                raise FmuError(f"component {self.component!r}: could not instantiate {self.path}: {exc}"
                               f"{self.last_log()}", component=self.component) from None
            self._bind_calls()
            return
        try:
            fmu = FMU2Slave(
                guid=self.md.guid,
                unzipDirectory=str(self.unzip_dir),
                modelIdentifier=self.md.coSimulation.modelIdentifier,
                instanceName=self.component,
            )
            fmu.instantiate(callbacks=callbacks, loggingOn=True)
        except Exception as exc:
            _unload(fmu)  # fmi2Instantiate returned NULL: no instance to terminate or free, only the library
            raise FmuError(f"component {self.component!r}: could not instantiate {self.path}: {exc}{self.last_log()}",
                           component=self.component) from None
        self.fmu = fmu  # only an instance fmi2Instantiate returned: close() never passes NULL to the FMU
        self._bind_calls()

    def _bind_calls(self) -> None:
        """The per-step FMI functions (:mod:`.fmpy_calls`): fmpy's loaded entry points with the arguments of every
        :class:`Batch` converted once, or fmpy's public methods where its internals are not as expected."""
        self._calls = fmpy_calls.bind(self.fmu, self.fmi3)
        self._do_step = self._calls.do_step
        for batch in self._batches:
            self._bind(batch)

    @property
    def call_path(self) -> str | None:
        """``'direct'`` (fmpy's loaded entry points) or ``'public'`` (fmpy's methods) once instantiated, else None."""
        return self._calls.kind if self._calls is not None else None

    def _bind(self, batch: Batch) -> None:
        if batch.n and self.fmu is not None:
            if batch.type in fmpy_calls.CORE_TYPES:
                batch.get_call = self._calls.getter(batch)
                batch.set_call = self._calls.setter(batch)
            else:  # the other types through fmpy's public methods, on either path
                batch.get_call, batch.set_call = self._public_calls(batch)
            batch.get_code = self.breadcrumb.code(self.component, self._function_name("Get", batch.type))
            batch.set_code = self.breadcrumb.code(self.component, self._function_name("Set", batch.type))

    def _public_calls(self, batch: Batch) -> tuple:
        """``(get, set)`` of ``batch`` through fmpy's public methods (:func:`.fmpy_calls.public_calls`)."""
        return fmpy_calls.public_calls(self.fmu, batch, self._type_suffix(batch.type),
                                       decode=batch.type == "String" and not self.fmi3)

    def _function_name(self, verb: str, type_: str) -> str:
        """The FMI function that gets or sets (``verb``) the master's type ``type_`` (fmi2GetReal, fmi3SetUInt8 ...)."""
        return f"{'fmi3' if self.fmi3 else 'fmi2'}{verb}{self._type_suffix(type_)}"

    def _enter(self, call: str, time: float = float("nan")) -> None:
        """The breadcrumb of a call outside the step loop (``call`` by its FMI 2.0 name; nan: before the start)."""
        self.breadcrumb.enter(self.component, fmi3.function_name(call, self.fmi3), time)

    def _extracted(self) -> Path:
        if self.cache is None:
            return safe_extract(self.path, self.component)
        return self.cache.extracted(self.path, self.component)

    def last_log(self, min_status: int = 1) -> str:
        """The FMU's most recent error/warning log message (any message with ``min_status=0``), formatted for an
        error message ('' if none)."""
        # the last two: pythonfmu follows the FMU's own message with a generic "Fatal py exception ..."
        recent = [text.strip() for status, text in self.log if status >= min_status][-2:]
        return f"; the FMU reports: {' | '.join(recent)}" if recent else ""

    def _fail(self, what: str, exc: Exception, time: float | None, signal: str | None = None, cls=FmuStepError):
        what = fmi3.function_name(what, self.fmi3)
        when = f" at t = {time:.6g} s" if time is not None else ""
        status = getattr(exc, "status", None)
        if isinstance(status, int):
            self.worst_status = max(self.worst_status, status)
        else:
            self.worst_status = max(self.worst_status, 3)  # not an FMI status: treat the instance as failed
        st = f" ({_STATUS.get(status, status)}{_MEANING.get(status, '')})" if status is not None else f" ({exc})"
        said = self.last_log(min_status=0 if status == 2 else 1)  # a refused step's reason may be logged as info
        raise cls(f"component {self.component!r} ({self.path.name}): {what} failed{when}{st}{said}; "
                  f"{_FIX.get(status, _FIX[None])}", time=time, component=self.component, signal=signal) from None

    # --- FMI calling sequence ------------------------------------------------------
    def setup(self, start_time: float, stop_time: float) -> None:
        self._experiment = (start_time, stop_time)
        if self.fmi3:  # FMI 3.0 has no setup call: the times go with fmi3EnterInitializationMode
            return
        self._enter("fmi2SetupExperiment", start_time)
        try:
            self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
        except Exception as exc:
            self._fail("fmi2SetupExperiment", exc, start_time, cls=FmuError)

    def enter_initialization(self) -> None:
        self._enter("fmi2EnterInitializationMode", self._experiment[0])
        try:
            if self.fmi3:
                start, stop = self._experiment
                self.fmu.enterInitializationMode(startTime=start, stopTime=stop)
            else:
                self.fmu.enterInitializationMode()
        except Exception as exc:
            self._fail("fmi2EnterInitializationMode", exc, None, cls=FmuError)

    def exit_initialization(self) -> None:
        self._enter("fmi2ExitInitializationMode", self._experiment[0])
        try:
            self.fmu.exitInitializationMode()
        except Exception as exc:
            self._fail("fmi2ExitInitializationMode (parameter check and initialisation)", exc, None, cls=FmuError)

    def _type_suffix(self, type_: str) -> str:
        """fmpy's method suffix for the master's type ``type_`` (``getReal``, ``setFloat64``, ``getUInt8`` ...)."""
        if self.fmi3:
            return fmi3.CALL_NAMES.get(type_, type_)
        return "Integer" if type_ == "Enumeration" else type_

    def _call_suffix(self, v) -> str:
        """fmpy's method suffix for the variable ``v``."""
        return self._type_suffix(v.type)

    def converted(self, name: str, value):
        """``value`` as the FMU stores the variable ``name``: the Python type of its elements (a Float32 rounded)."""
        v = self.variables[name]
        kind = "Integer" if v.type == "Enumeration" else v.type
        convert = {"Real": float, "Integer": int, "Boolean": bool, "String": str}.get(kind)
        convert = convert or fmi3.ELEMENT_TYPES.get(kind, str)
        if kind == "Float32":
            convert = fmi3.to_float32
        elif kind == "Binary":
            convert = bytes
        return [convert(x) for x in value] if isinstance(value, list) else convert(value)

    def set_start_value(self, name: str, value) -> None:
        """Set the parameter (or unconnected input) ``name``; a list is an FMI 3.0 array's elements, set at once."""
        v = self.variables[name]
        setter = getattr(self.fmu, "set" + self._call_suffix(v), None)
        values = self.converted(name, value)
        values = values if isinstance(values, list) else [values]
        self.breadcrumb.enter(self.component, self._function_name("Set", v.type))
        try:
            if setter is None:
                raise FmuError(f"variable {name} is of type {v.type}, which the master does not set")
            setter([v.valueReference], values)
        except Exception as exc:
            self._fail(f"setting parameter {name} = {value!r}", exc, None, signal=name, cls=FmuError)

    def get_start_value(self, name: str, like):
        """The FMU's value of ``name`` (a list of as many elements as ``like`` has, for an array), or None when it
        cannot be read (the master then does not compare it)."""
        v = self.variables[name]
        getter = getattr(self.fmu, "get" + self._call_suffix(v), None)
        if getter is None:
            return None
        try:
            read = getter([v.valueReference], len(like)) if isinstance(like, list) else getter([v.valueReference])
        except Exception as exc:
            status = getattr(exc, "status", None)
            self.worst_status = max(self.worst_status, status if isinstance(status, int) else 0)
            return None
        if v.type == "String":
            read = [x.decode("utf-8", "replace") if isinstance(x, bytes) else x for x in read]
        if v.type == "Boolean":
            read = [bool(x) for x in read]
        return list(read) if isinstance(like, list) else read[0]

    def configure(self, values: dict) -> None:
        """FMI 3.0 Configuration Mode: set the structural parameters ``values`` {name: value} (sizes of arrays)."""
        self._enter("fmi3EnterConfigurationMode")
        try:
            self.fmu.enterConfigurationMode()
        except Exception as exc:
            self._fail("fmi3EnterConfigurationMode", exc, None, cls=FmuError)
        for name, value in values.items():
            self.set_start_value(name, value)
        try:
            self.fmu.exitConfigurationMode()
        except Exception as exc:
            self._fail("fmi3ExitConfigurationMode", exc, None, cls=FmuError)

    def batch(self, type_: str, names) -> Batch:
        """A :class:`Batch` of the named variables (all of ``type_``), bound to this instance once instantiated."""
        batch = Batch(type_, [self.variables[n].valueReference for n in names])
        self._batches.append(batch)
        if self.fmu is not None:
            self._bind(batch)
        return batch

    def get(self, batch: Batch, time: float):
        """Read the batch into ``batch.values`` (returned)."""
        if batch.n:
            self._crumb[0] = batch.get_code  # its time: the last step's + h (:mod:`.breadcrumb`)
            try:
                status = batch.get_call()
                if status:
                    self._status(fmi3.function_name("fmi2Get" + batch.type, self.fmi3), status)
            except Exception as exc:
                self._fail(f"fmi2Get{batch.type}", exc, time)
        return batch.values

    def set(self, batch: Batch, time: float) -> None:
        """Write ``batch.values`` to the FMU."""
        if batch.n:
            self._crumb[0] = batch.set_code
            try:
                status = batch.set_call()
                if status:
                    self._status(fmi3.function_name("fmi2Set" + batch.type, self.fmi3), status)
            except Exception as exc:
                self._fail(f"fmi2Set{batch.type}", exc, time)

    def do_step(self, time: float, step: float, outcome=None) -> None:
        """``fmi2DoStep(time, step)``; ``outcome``: instead, the status (or :class:`~.fmi3.StepEndedEarly`) of the
        call the stepping core made (:mod:`.core`, which wrote its breadcrumb), reported as this call reports its
        own."""
        if outcome is None:
            crumb = self._crumb
            crumb[1] = time
            crumb[0] = self._step_code
        try:
            if outcome is None:
                status = self._do_step(time, step, 1)
            elif isinstance(outcome, fmi3.StepEndedEarly):
                raise outcome
            else:
                status = outcome
            if status:
                self._status(fmi3.function_name("fmi2DoStep", self.fmi3), status)
        except fmi3.StepEndedEarly as stop:
            if stop.terminate:
                raise FmuEnded(self.component, time, self._last_message(), stop.last_successful_time) from None
            self._ended_early(stop, time, step)
        except Exception as exc:
            if getattr(exc, "status", None) == 2 and not self.fmi3:
                self._discarded(time)
            self._fail(f"fmi2DoStep from t = {time:.6g} s over {step:.6g} s", exc, time)

    def _discarded(self, time: float) -> None:
        """``fmi2DoStep`` returned ``fmi2Discard``: :class:`FmuEnded` if the FMU says ``fmi2Terminated`` (the
        simulation's own end, as fmpy takes it), else nothing (the caller reports a refused step). An FMU whose
        last message before it has error status failed (pythonfmu's binaries and ours set fmi2Terminated after
        any refused step): that stays a refused step."""
        from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

        if self.log and self.log[-1][0] >= 3:
            return
        try:
            terminated = bool(self.fmu.getBooleanStatus(fmi2Terminated))
        except Exception:  # an FMU without the status functions: a refused step
            return
        if not terminated:
            return
        try:
            last = float(self.fmu.getRealStatus(fmi2LastSuccessfulTime))
        except Exception:
            last = None
        raise FmuEnded(self.component, time, self._last_message(), last) from None

    def _last_message(self) -> str:
        """The FMU's last log message of any status ('' if none): why it ended the simulation."""
        return self.log[-1][1].strip() if self.log else ""

    def _ended_early(self, stop, time: float, step: float) -> None:
        """An FMI 3.0 ``fmi3DoStep`` with ``earlyReturn`` set although not allowed: the run stops at ``time``.
        The FMU's last messages of any status are quoted (the reason is usually logged as information)."""
        raise FmuTerminated(
            f"component {self.component!r} ({self.path.name}): fmi3DoStep from t = {time:.6g} s over {step:.6g} s "
            f"{stop.describe()}{self.last_log(min_status=0)}; the run stops at t = {time:.6g} s, its results up to then are "
            "kept; the FMU does not follow the FMI 3.0 standard here (fmi3DoStep); report it to its author",
            time=time, component=self.component) from None

    def _status(self, function: str, status: int) -> None:
        """A call returned ``status`` > 0: a warning is counted (:attr:`messages`), a worse one raised."""
        if status > 1:
            fmpy_calls.raise_for_status(function, status)
        if self.messages is not None:
            self.messages.warning(self.component, self.path.name,
                                  f"{function} returned {'fmi3' if self.fmi3 else 'fmi2'}Warning")

    def close(self) -> None:
        """Terminate and free the instance, remove the extracted files; never raises.

        FMI 2.0 forbids ``fmi2Terminate`` after ``fmi2Error`` and every call after
        ``fmi2Fatal`` (pythonfmu crashes the process on either), so an instance that
        failed that way is only freed (error) or left alone (fatal).
        """
        fmu, self.fmu = self.fmu, None
        self._do_step = None  # a call after this fails as "not callable", never into freed memory
        for batch in self._batches:
            batch.get_call = batch.set_call = None
        if fmu is not None:
            if self.worst_status < 3:
                self._enter("fmi2Terminate", self._crumb[1] + self._crumb[3])
                try:
                    fmu.terminate()
                except Exception:
                    pass
            if self.worst_status < 4:
                self._enter("fmi2FreeInstance", self._crumb[1] + self._crumb[3])
                try:
                    fmu.freeInstance()
                except Exception:
                    pass
        if self.unzip_dir is not None:
            if self.cache is None or not self.cache.holds(self.unzip_dir):
                shutil.rmtree(self.unzip_dir, ignore_errors=True)
            self.unzip_dir = None
        self.breadcrumb.leave()
