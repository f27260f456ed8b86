"""pythonfmu plumbing shared by the project's FMU scripts.

:class:`BlockSlave` turns a :class:`sftc_core.ports.Block` into an FMI 2.0
co-simulation slave: it registers every declared port with pythonfmu, forwards
``exitInitializationMode`` and ``doStep`` to the block, reports the block's
errors as ``fmi2Error`` with a log message, and completes the model
description with what pythonfmu leaves out: ``UnitDefinitions`` (with display
units), ``unit``/``min``/``max`` on each variable, ``InitialUnknowns`` and the
output ``dependencies`` that tell a master whether the FMU has direct
feedthrough.

This package imports pythonfmu but never the project's core, so
``build_fmus.py`` can bundle both under per-FMU names.
"""
from .slave import BlockSlave, read_fmu_config
from .units import UNITS, unit_definitions_element

__all__ = ["BlockSlave", "read_fmu_config", "UNITS", "unit_definitions_element"]
