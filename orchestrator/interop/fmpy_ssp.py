"""Adapter: run an exported ``.ssp`` in fmpy's own ``fmpy.ssp.simulation.simulate_ssp``.

What fmpy.ssp (0.3.32) needs in its own form, and what this module gives it:

* **Parameters.** ``read_ssd`` parses the components' parameter bindings but
  ``simulate_ssp`` does not apply them; it takes one ``parameter_set`` whose
  names are ``component.parameter``. :func:`fmpy_parameter_set` builds it from
  the archive's bindings, with typed values (fmpy keeps the XML text, and its
  Boolean branch ``value != 0.0`` would turn the text ``"false"`` into true).
* **String parameters** (``scenario.reference = "sine"``, the fault and push
  lists): fmpy.ssp's ``set_value`` handles Real, Integer and Boolean only and
  raises for String. :func:`simulate` adds the String branch
  (``fmu.setString``) to ``fmpy.ssp.simulation.set_value`` for the duration of
  the call and restores it after; nothing else of fmpy is changed.
* **Step and stop time.** fmpy.ssp does not read ``ssd:DefaultExperiment`` or
  the OSP step annotation (its defaults are a 1 s run at 10 ms); :func:`simulate`
  passes the archive's step. fmpy advances time by ``time += step_size`` and
  runs while ``time < stop_time``; the stop time passed is half a step before
  the ``n``-th step, so exactly ``n`` steps run whatever the rounding.

The archive itself is used unmodified.
"""
from __future__ import annotations

import contextlib
from pathlib import Path


def _typed(parameter):
    kind, raw = parameter.type, parameter.value
    if kind == "Real":
        return float(raw)
    if kind in ("Integer", "Enumeration"):
        return int(raw)
    if kind == "Boolean":
        return raw in ("true", "1")
    return "" if raw is None else str(raw)


def fmpy_parameter_set(ssp_path):
    """One fmpy ``ParameterSet`` holding every component's bound parameters as ``component.name``."""
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd

    ssd = read_ssd(str(ssp_path))
    merged = ParameterSet(name=f"{Path(ssp_path).stem} (all components)")
    for component in ssd.system.elements:
        for binding in getattr(component, "parameterBindings", []):
            for pset in binding.parameterValues[:1]:
                for p in pset.parameters:
                    merged.parameters.append(Parameter(name=f"{component.name}.{p.name}", type=p.type, value=_typed(p)))
            break  # the first binding, as libcosim and our master apply it
    return merged


@contextlib.contextmanager
def string_parameters():
    """Let ``fmpy.ssp.simulation.set_value`` set String variables while the block runs."""
    import fmpy.ssp.simulation as sim

    original = sim.set_value

    def set_value(component, name, value):
        variable = component.variables[name]
        if variable.type == "String":
            component.fmu.setString([variable.valueReference], [str(value)])
        else:
            original(component, name, value)

    sim.set_value = set_value
    try:
        yield
    finally:
        sim.set_value = original


def simulate(ssp_path, start_time: float, n_steps: int, step: float):
    """``fmpy.ssp.simulation.simulate_ssp`` over ``n_steps`` of ``step`` with the archive's parameters.

    Returns fmpy's structured array: row ``k`` is time ``t_k`` as fmpy counts it
    and every connector's value after the step from ``t_k`` (at ``t_{k+1}``).
    """
    from fmpy.ssp.simulation import simulate_ssp

    parameters = fmpy_parameter_set(ssp_path)
    with string_parameters():
        return simulate_ssp(str(ssp_path), start_time=start_time, stop_time=start_time + (n_steps - 0.5) * step,
                            step_size=step, parameter_set=parameters)
