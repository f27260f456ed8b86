"""Co-simulation master for the project's FMUs (and anyone else's), driven by fmpy.

Reads an SSP system structure (``.ssd``) and a scenario (TOML), checks every
connection and parameter before anything runs, then steps the FMUs at a fixed
communication step (Gauss-Seidel by default, Jacobi selectable), streaming
results to CSV. Entry points: ``python -m orchestrator`` and the ``sftc`` command.
"""
from .errors import (
    DivergenceError,
    FmuError,
    OrchestratorError,
    ScenarioError,
    SimulationError,
    SystemStructureError,
    WiringError,
)

__all__ = [
    "DivergenceError",
    "FmuError",
    "OrchestratorError",
    "ScenarioError",
    "SimulationError",
    "SystemStructureError",
    "WiringError",
]
