"""FMI 3.0 co-simulation FMUs in the master: the scalar view of their model description and fmpy's fmi3 calls.

The master works on FMI 2.0's scalar types; an FMI 3.0 FMU's scalar ``Float64``
and ``Int32`` variables are its ``Real`` and ``Integer`` (the same IEEE doubles
and 32-bit integers), ``Boolean`` and ``String`` keep their names.
:func:`scalar_view` renames the types in our parsed copy of the model
description once, at reading, so that wiring, units, ranges, batching and
recording treat 2.0 and 3.0 FMUs alike and connect them port to port. Other
FMI 3.0 types (Float32, Int8 ... UInt64, Binary) keep their FMI 3.0 type names:
they are exchanged and recorded through fmpy's public methods, a Float32 connects
to a Float64 and integer types to each other (range-checked, :mod:`.transfer`).
Arrays are set as parameters from a scenario (:mod:`orchestrator.system.arrays`),
never connected; clocks are refused (:func:`refuse_clocks`).
The independent variable (``time``) is not a port.

The calls go through fmpy's public :class:`fmpy.fmi3.FMU3Slave`
(``getFloat64``/``setFloat64`` ..., ``doStep``): :data:`CALL_NAMES` maps the
master's type names to its method suffixes and :data:`FUNCTION_NAMES` to the
FMI 3.0 function names its messages give.
"""
from __future__ import annotations

#: FMI 3.0 scalar types the master exchanges, by their FMI 2.0 names
SCALAR_TYPES = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean", "String": "String"}
#: the master's type name -> fmpy's FMU3Slave method suffix (getFloat64, setInt32, ...; FMI 3.0 enumerations are
#: Int64); the other FMI 3.0 types keep their names (getFloat32, getUInt64, getBinary)
CALL_NAMES = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Int64", "Boolean": "Boolean", "String": "String"}
#: the range of each FMI integer type (the master's Integer is Int32)
INTEGER_RANGES = {"Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1), "Int16": (-2**15, 2**15 - 1),
                  "UInt16": (0, 2**16 - 1), "Integer": (-2**31, 2**31 - 1), "Int32": (-2**31, 2**31 - 1),
                  "UInt32": (0, 2**32 - 1), "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1),
                  "Enumeration": (-2**63, 2**63 - 1)}
#: the largest finite Float32
FLOAT32_MAX = 3.4028234663852886e38
#: SSP 1.0's connector type of each variable type (ssc:Real, ssc:Integer ...: SSP 1.0 knows no FMI 3.0 types)
SSC_TYPES = {"Real": "Real", "Float32": "Real", **{t: "Integer" for t in INTEGER_RANGES if t != "Enumeration"},
             "Boolean": "Boolean", "String": "String", "Enumeration": "Enumeration", "Binary": "Binary"}
#: FMI 3.0 number types the master sets as parameters (arrays, structural parameters) -> the Python type
ELEMENT_TYPES = {"Float64": float, "Float32": float, "Int8": int, "UInt8": int, "Int16": int, "UInt16": int,
                 "Int32": int, "UInt32": int, "Int64": int, "UInt64": int}
#: FMI 2.0 function names the master's messages use -> the FMI 3.0 ones
FUNCTION_NAMES = {
    "fmi2GetReal": "fmi3GetFloat64", "fmi2SetReal": "fmi3SetFloat64", "fmi2GetInteger": "fmi3GetInt32",
    "fmi2SetInteger": "fmi3SetInt32", "fmi2GetBoolean": "fmi3GetBoolean", "fmi2SetBoolean": "fmi3SetBoolean",
    "fmi2DoStep": "fmi3DoStep", "fmi2SetupExperiment": "fmi3EnterInitializationMode",
    "fmi2EnterInitializationMode": "fmi3EnterInitializationMode",
    "fmi2ExitInitializationMode": "fmi3ExitInitializationMode",
}


def to_float32(x) -> float:
    """The Float32 nearest to ``x`` (as a Python float): what an FMU's Float32 variable holds after a set."""
    import struct

    return struct.unpack("f", struct.pack("f", float(x)))[0]


class StepEndedEarly(Exception):
    """``fmi3DoStep`` returned (ok, warning or discard) with ``terminateSimulation`` or ``earlyReturn`` set.

    The master instantiates with ``eventModeUsed = false`` and ``earlyReturnAllowed = false``, so
    ``eventHandlingNeeded`` is the FMU's own business (it handles its events inside the step), while either
    of these two ends the run: the FMU asks to stop, or it broke the standard by returning early.
    """

    def __init__(self, status: int, terminate: bool, early_return: bool, last_successful_time: float) -> None:
        super().__init__(status, terminate, early_return, last_successful_time)
        self.status, self.terminate = status, bool(terminate)
        self.early_return, self.last_successful_time = bool(early_return), float(last_successful_time)

    def describe(self) -> str:
        """What the FMU reported when it returned early, for a message: the flag and where it stopped."""
        return (f"returned early at lastSuccessfulTime = {self.last_successful_time:.6g} s (earlyReturn = true) "
                "although the master instantiated it with earlyReturnAllowed = false")


def check_step_flags(status: int, terminate: bool, early_return: bool, last_successful_time: float) -> int:
    """``status`` of an ``fmi3DoStep``; raises :class:`StepEndedEarly` when it did not end the step as asked
    (an error status is returned as it is: the status says more than the flags)."""
    if (terminate or early_return) and status <= 2:
        raise StepEndedEarly(status, terminate, early_return, last_successful_time)
    return status


def refuse_clocks(md, path, component: str) -> None:
    """:class:`~orchestrator.errors.FmuError` for an FMI 3.0 FMU that needs clocks or scheduled execution, with the
    reason: the master runs co-simulation without event mode (``eventModeUsed = false``), so no clock would tick."""
    from ..errors import FmuError

    clocks = [v.name for v in md.modelVariables if v.type == "Clock"]
    if md.coSimulation is None and getattr(md, "scheduledExecution", None) is not None:
        raise FmuError(f"component {component!r}: {path} supports only FMI 3.0 Scheduled Execution, which the master "
                       "does not run (it drives co-simulation FMUs with fmi3DoStep); use a co-simulation build of "
                       "this model", component=component)
    if clocks:
        raise FmuError(f"component {component!r}: {path} declares the clock{'s' if len(clocks) > 1 else ''} "
                       f"{', '.join(clocks)}; the master runs co-simulation without event mode (eventModeUsed = "
                       "false), so no clock would tick and the clocked partitions would never run; use a build "
                       "of this model without clocks, or a master with event mode (fmpy's simulate_fmu with "
                       "use_event_mode=True)", component=component)


def is_fmi3(md) -> bool:
    """Is ``md`` (fmpy's model description) that of an FMI 3.0 FMU?"""
    return str(md.fmiVersion).startswith("3.")


def scalar_view(md):
    """``md`` with its FMI 3.0 scalar types renamed to FMI 2.0's (in place, idempotent); returned."""
    for v in md.modelVariables:
        if v.type in SCALAR_TYPES and not getattr(v, "dimensions", None):
            v.type = SCALAR_TYPES[v.type]
    return md


def function_name(name: str, fmi3: bool) -> str:
    """The FMI function ``name`` (given by its FMI 2.0 name) as the FMU's standard calls it."""
    if not fmi3:
        return name
    for old, new in FUNCTION_NAMES.items():
        if name.startswith(old):
            return new + name[len(old):]
    return name


def instantiate(md, unzip_dir, instance_name: str, logger):
    """An instantiated :class:`fmpy.fmi3.FMU3Slave`; ``logger(status, text)`` receives its messages."""
    from fmpy.fmi3 import FMU3Slave

    def log_message(env, status, category, message):
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        logger(int(status), text)

    fmu = FMU3Slave(guid=md.guid, unzipDirectory=str(unzip_dir), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=instance_name)
    try:
        fmu.instantiate(loggingOn=True, logMessage=log_message)
    except Exception:
        try:
            fmu.freeLibrary()
        except Exception:
            pass
        raise
    return fmu


class PublicCalls3:
    """The per-step calls of an instantiated FMU3Slave through its public methods (fmpy raises on a status
    above warning, so a call that returns gives 0)."""

    kind = "public"

    def __init__(self, fmu) -> None:
        self._fmu = fmu

    def do_step(self, time: float, step: float, no_set_fmu_state_prior: int) -> int:
        _, terminate, early_return, last_time = self._fmu.doStep(time, step, bool(no_set_fmu_state_prior))
        return check_step_flags(0, terminate, early_return, last_time)

    def getter(self, batch):
        get = getattr(self._fmu, "get" + CALL_NAMES[batch.type])
        vrs = list(batch.vrs)
        values = batch.values

        def call() -> int:
            values[:] = get(vrs)
            return 0
        return call

    def setter(self, batch):
        set_ = getattr(self._fmu, "set" + CALL_NAMES[batch.type])
        vrs = list(batch.vrs)
        values = batch.values

        def call() -> int:
            set_(vrs, list(values))
            return 0
        return call
