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
``build_fmus.py`` can bundle both under per-FMU names. Its names are loaded on
first use, so ``requirements`` (the check that runs before anything else in
an FMU, :mod:`sftc_fmu.requirements`) can be imported without pythonfmu.
"""
__all__ = ["BlockSlave", "read_fmu_config", "UNITS", "unit_definitions_element"]

_SOURCES = {"BlockSlave": "slave", "read_fmu_config": "slave", "UNITS": "units", "unit_definitions_element": "units"}


def __getattr__(name):
    if name in _SOURCES:
        import importlib

        return getattr(importlib.import_module(f".{_SOURCES[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
