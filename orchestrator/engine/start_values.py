"""When the master sets a start value, and whether the FMU kept it.

The order is fmpy's and libcosim's (``fmpy.simulation.simulateCS``): after
``fmi2SetupExperiment`` every value FMI 2.0 lets an importer set in the
*instantiated* state -- an input, or a variable with ``initial="exact"`` or
``"approx"`` -- and, after ``fmi2EnterInitializationMode``, the others (a
non-parameter tunable variable, say), which FMI allows only there. FMI 3.0
has no setup call; its values go before ``fmi3EnterInitializationMode`` all the same.

After ``fmi2ExitInitializationMode`` the master reads back every parameter and
``initial="exact"`` value it set. An FMU may legally change an
``initial="approx"`` value (an iteration start), so those are not read; any
other change (an FMU resetting its parameters in ``fmi2SetupExperiment``, say)
gets one warning per variable with the value asked and the value read, and
both go into ``summary.json`` (``parameters_changed``).
"""
from __future__ import annotations

import math


def settable_before_init(v) -> bool:
    """May the variable ``v`` be set before ``fmi2EnterInitializationMode`` (fmpy's ``settable_in_instantiated``)?"""
    return v.causality == "input" or (v.variability != "constant" and v.initial in ("approx", "exact"))


def checked_after_init(v) -> bool:
    """Is a value set to ``v`` one the FMU must keep: a parameter, or ``initial="exact"``?"""
    return v.initial != "approx" and (v.causality in ("parameter", "structuralParameter") or v.initial == "exact")


def _same(asked, read) -> bool:
    if isinstance(asked, list):
        return isinstance(read, list) and len(asked) == len(read) and all(map(_same, asked, read))
    if isinstance(asked, float) and isinstance(read, float) and math.isnan(asked) and math.isnan(read):
        return True
    return asked == read


def read_back(fmus: dict, parameters: dict, show) -> dict:
    """Read back the values ``parameters`` ({component: {name: value}}) the master set in ``fmus``
    ({component: :class:`~orchestrator.engine.fmu.FmuInstance`}); ``show(line)`` once per changed variable.
    Returns ``{component: {name: {"asked": value, "read": value}}}`` of those changed."""
    changed = {}
    for component, values in parameters.items():
        inst = fmus[component]
        for name, asked in values.items():
            if not checked_after_init(inst.variables[name]):
                continue
            read = inst.get_start_value(name, asked)
            if read is None or _same(inst.converted(name, asked), read):
                continue
            changed.setdefault(component, {})[name] = {"asked": asked, "read": read}
            show(f"warning: component {component!r} ({inst.path.name}) changed {name}: the master set {asked!r}, "
                 f"the FMU reads back {read!r} after initialization; the run goes on with the FMU's value")
    return changed
