"""FMI plumbing shared by the project's FMU scripts: one block driving, two standards.

:mod:`sftc_fmu.driver` drives a :class:`sftc_core.ports.Block` the same way in
both standards (feedthrough: outputs evaluated on get after set from the
committed state, committed in ``doStep``; initialisation-mode outputs; error
reporting; the FMU state of :mod:`sftc_fmu.state`). Two thin adapters register
the block's ports and complete the model description with what the libraries
leave out (``UnitDefinitions`` with display units, ``unit``/``min``/``max``,
initial unknowns, the outputs' ``dependencies`` that tell a master whether the
FMU has direct feedthrough):

* :class:`BlockSlave` (:mod:`sftc_fmu.slave`): FMI 2.0, on pythonfmu's ``Fmi2Slave``;
* :class:`Fmi3BlockSlave` (:mod:`sftc_fmu.fmi3`): FMI 3.0, on pythonfmu3's ``Fmi3Slave``.

This package never imports the project's core, so ``build_fmus.py`` can bundle
both under per-FMU names; an FMI 2.0 FMU bundles no :mod:`sftc_fmu.fmi3` and an
FMI 3.0 FMU no :mod:`sftc_fmu.slave`. Names are loaded on first use, so
``requirements`` (the check that runs before anything else in an FMU,
:mod:`sftc_fmu.requirements`) can be imported without pythonfmu or pythonfmu3.
"""
__all__ = ["BlockSlave", "Fmi3BlockSlave", "read_fmu_config", "UNITS", "unit_definitions_element"]

_SOURCES = {"BlockSlave": "slave", "Fmi3BlockSlave": "fmi3", "read_fmu_config": "driver", "UNITS": "units",
            "unit_definitions_element": "units"}


def __getattr__(name):
    if name in _SOURCES:
        import importlib

        return getattr(importlib.import_module(f".{_SOURCES[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
