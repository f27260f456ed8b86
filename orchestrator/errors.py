"""Errors of the co-simulation master.

Before a run, errors name the file, the component, the port or parameter and
the fix. During a run they also carry the simulated time and the signal.
"""
from __future__ import annotations

from sftc_core.errors import SftcError


class OrchestratorError(SftcError):
    """Base class of the master's errors."""


class ScenarioError(OrchestratorError):
    """The scenario file (TOML) is malformed or asks for something that does not exist."""


class SystemStructureError(OrchestratorError):
    """The system structure (``.ssd``) is malformed or inconsistent."""


class WiringError(OrchestratorError):
    """A connection or parameter does not match the FMUs' model descriptions."""


class _Located(OrchestratorError):
    """An error that can say where it happened: ``time`` [s], ``component`` and ``signal`` (None when unknown)."""

    def __init__(self, message: str, time: float | None = None, component: str | None = None,
                 signal: str | None = None) -> None:
        super().__init__(message)
        self.time = time
        self.component = component
        self.signal = signal


class FmuError(_Located):
    """An FMU is missing, corrupt, or failed to load or initialise.

    ``time``, ``component`` and ``signal`` as for :class:`SimulationError` (None when unknown).
    """


class OutputError(OrchestratorError):
    """The results folder cannot be written."""


class SimulationError(_Located):
    """A failure during the run.

    Attributes: ``time`` [s] of the failure, ``component`` and ``signal``
    (either may be None), and ``results`` (path of the CSV that holds every
    step completed before the failure, set by the master).
    """

    def __init__(self, message: str, time: float | None = None, component: str | None = None,
                 signal: str | None = None) -> None:
        super().__init__(message, time, component, signal)
        self.results = None


class FmuStepError(SimulationError):
    """An FMU's doStep (or get/set) returned an error status."""


class FmuTerminated(SimulationError):
    """An FMI 3.0 FMU's ``fmi3DoStep`` returned early although the master allows no early return (its
    ``terminateSimulation`` ends the run normally: :class:`FmuEnded`)."""


class FmuEnded(OrchestratorError):
    """Not a failure: an FMU ended the simulation itself (FMI 2.0 ``fmi2Discard`` with ``fmi2Terminated`` true,
    FMI 3.0 ``terminateSimulation``) in the step from ``time``; the master ends the run normally there.

    ``message``: the FMU's last log message ('' if none); ``last_successful_time``: the FMU's
    ``fmi2LastSuccessfulTime`` / ``lastSuccessfulTime`` (None when it gives none).
    """

    def __init__(self, component: str, time: float, message: str = "", last_successful_time: float | None = None):
        super().__init__(f"component {component!r} ended the simulation in the step from t = {time:.6g} s")
        self.component, self.time, self.message = component, time, message
        self.last_successful_time = last_successful_time


class DivergenceError(SimulationError):
    """A signal became non-finite or left its declared physical range."""


class Interrupted(SimulationError):
    """The run was interrupted by the user (Ctrl-C)."""


class RealtimeOverrun(SimulationError):
    """``run --realtime --realtime-policy stop``: a step finished after its wall-clock deadline."""


class LoopNotConverged(SimulationError):
    """The fixed-point iteration of an algebraic loop did not converge within its iteration limit."""
