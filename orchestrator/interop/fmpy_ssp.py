"""Adapter: run an exported ``.ssp`` in fmpy's own ``fmpy.ssp.simulation.simulate_ssp``.

What fmpy.ssp (0.3.32) needs in its own form, and what this module gives it:

* **Parameters.** ``read_ssd`` parses the components' parameter bindings but
  ``simulate_ssp`` does not apply them; it takes one ``parameter_set`` whose
  names are ``component.parameter``. :func:`fmpy_parameter_set` builds it from
  the archive's bindings, with typed values (fmpy keeps the XML text, and its
  Boolean branch ``value != 0.0`` would turn the text ``"false"`` into true).
* **String parameters** (``scenario.reference = "sine"``, the fault and push
  lists, the +SPEA's ``controller.allocation``): fmpy.ssp's ``set_value``
  handles Real, Integer, Enumeration and Boolean only and raises for String;
  fmpy.ssp has no public way to set one. This is fmpy.ssp's limitation and is
  not worked around: :func:`fmpy_parameter_set` leaves the String bindings out,
  so the FMUs keep their String defaults (:func:`unsupported_bindings` lists
  what fmpy.ssp does not apply), and a cross-check compares fmpy.ssp with a run
  of the archive without them. With the shipped scenarios those defaults are
  the scenarios' own values (``sine``, ``least-squares``) except the fault
  lists, which are empty: fmpy.ssp runs the archives fault-free.
* **Step and stop time.** fmpy.ssp does not read ``ssd:DefaultExperiment`` or
  the OSP step annotation (its defaults are a 1 s run at 10 ms); :func:`simulate`
  passes the archive's step. fmpy advances time by ``time += step_size`` and
  runs while ``time < stop_time``; the stop time passed is half a step before
  the ``n``-th step, so exactly ``n`` steps run whatever the rounding.

The archive itself is used unmodified.
"""
from __future__ import annotations

from pathlib import Path

#: the variable types fmpy.ssp.simulation.set_value (0.3.32) sets
FMPY_SSP_TYPES = ("Real", "Integer", "Enumeration", "Boolean")


def _typed(parameter):
    kind, raw = parameter.type, parameter.value
    if kind == "Real":
        return float(raw)
    if kind in ("Integer", "Enumeration"):
        return int(raw)
    if kind == "Boolean":
        return raw in ("true", "1")
    return "" if raw is None else str(raw)


def _bindings(ssp_path):
    """``(component, Parameter)`` of every component's first parameter binding (as libcosim and our master apply it)."""
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(ssp_path))
    for component in ssd.system.elements:
        for binding in getattr(component, "parameterBindings", [])[:1]:
            for pset in binding.parameterValues[:1]:
                for p in pset.parameters:
                    yield component.name, p


def fmpy_parameter_set(ssp_path):
    """One fmpy ``ParameterSet`` holding every component's bound parameters that fmpy.ssp can set, as
    ``component.name`` (String bindings left out: :func:`unsupported_bindings`)."""
    from fmpy.ssp.ssd import Parameter, ParameterSet

    merged = ParameterSet(name=f"{Path(ssp_path).stem} (all components)")
    for component, p in _bindings(ssp_path):
        if p.type in FMPY_SSP_TYPES:
            merged.parameters.append(Parameter(name=f"{component}.{p.name}", type=p.type, value=_typed(p)))
    return merged


def unsupported_bindings(ssp_path) -> list:
    """``[(component, name, type)]`` of the archive's parameter bindings fmpy.ssp cannot set (String)."""
    return [(component, p.name, p.type) for component, p in _bindings(ssp_path) if p.type not in FMPY_SSP_TYPES]


def simulate(ssp_path, start_time: float, n_steps: int, step: float):
    """``fmpy.ssp.simulation.simulate_ssp`` over ``n_steps`` of ``step`` with the archive's parameters
    that fmpy.ssp can set (not the String ones).

    Returns fmpy's structured array: row ``k`` is time ``t_k`` as fmpy counts it
    and every connector's value after the step from ``t_k`` (at ``t_{k+1}``).
    """
    from fmpy.ssp.simulation import simulate_ssp

    return simulate_ssp(str(ssp_path), start_time=start_time, stop_time=start_time + (n_steps - 0.5) * step,
                        step_size=step, parameter_set=fmpy_parameter_set(ssp_path))
