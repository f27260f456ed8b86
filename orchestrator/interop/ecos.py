"""Run an exported ``.ssp`` in Ecos (``ecospy``, the Python interface of the Ecos co-simulation engine).

What ecospy 0.7.2 does with our archive (read from its sources and checked by tests/interop/test_ecos.py):

* **SSP 1.0 import**: ``EcosSimulation(step_size, ssp_path=...)`` reads the
  ``SystemStructure.ssd`` (components, connectors, connections, linear
  transformations) and loads each FMU, FMI 1.0, 2.0 or 3.0 co-simulation
  (FMI 3.0 through fmi4c: scalar Float32/64, integer, Boolean, String and
  Binary variables; no clocks, no event mode, no arrays). FMI 2.0 and 3.0
  FMUs mix in one system.
* **Parameters** from the archive's ``ssv:ParameterSet`` bindings (inline or
  ``.ssv``), Real, Integer, Boolean and String: Ecos merges the sets of one
  name across components and applies one name per run, at
  ``init(start, parameter_set=name)``, in initialisation mode. Our export names
  every component's set after the scenario, so one name carries them all
  (:func:`parameter_set_name`).
* **The step**: a fixed step given by the caller (the archive's
  ``osp:FixedStepAlgorithm`` is not read); :func:`run_ecos` passes the
  archive's. Ecos's fixed-step algorithm is Jacobi (set the inputs, step,
  read the outputs, per FMU, the FMUs in parallel threads; then every
  connection), on an accumulated clock starting at 0
  (:data:`~orchestrator.interop.cross_tools.ecos_clock`).
* **What it shows**: after the transfer it sets every input and reads every
  output once more, so a feedthrough output read from it is computed from the
  inputs of the same time (``ToolClockMaster(..., outputs_after_set=True)``).
* **No error status**: the fixed-step algorithm ignores the status that
  ``doStep`` returns, so an FMU failing in Ecos does not stop the run; the
  values tell (our master stops with :class:`~orchestrator.errors.FmuStepError`).

Ecos's own CSV writer prints 6 significant digits; :func:`run_ecos` reads every
output through ``get_real`` / ``get_integer`` / ``get_bool`` after each step
(doubles, exact).
"""
from __future__ import annotations

import numpy as np
from lxml import etree

from ..errors import FmuError, ScenarioError, SimulationError

ECOSPY = "ecospy"


def unavailable() -> str | None:
    """Why ecospy cannot run here (None when it can): not installed, or its library does not load."""
    try:
        import ecospy  # noqa: F401  (loads libecosc.so, which needs libtbb.so.12)
    except ImportError:
        return "ecospy is not installed (pip install ecospy, or pip install -e \".[test]\")"
    except OSError as exc:
        return (f"ecospy's engine library does not load ({exc}); it needs Intel TBB's libtbb.so.12: on Debian or "
                "Ubuntu `apt-get install libtbb12` (.ci/run installs it)")
    return None


def _ecospy():
    reason = unavailable()
    if reason:
        raise FmuError(f"cannot run the archive in Ecos: {reason}")
    import ecospy

    return ecospy


def parameter_set_name(ssp_path) -> str | None:
    """The one name of the archive's parameter sets (None if it binds none).

    Ecos applies one set name per run; an archive whose components bind sets of different names (not one of
    ours) is refused with the fix."""
    import zipfile

    from ..system.ssd import NS
    from .ssp_export import SSD_NAME

    with zipfile.ZipFile(ssp_path) as zf:
        root = etree.fromstring(zf.read(SSD_NAME))
    names = {ps.get("name") for ps in root.iter("{%s}ParameterSet" % NS["ssv"])}
    if len(names) > 1:
        raise ScenarioError(f"{ssp_path}: the components bind parameter sets of {len(names)} names "
                            f"({', '.join(sorted(map(str, names)))}); Ecos applies one name per run: export the "
                            "archive again with `python -m orchestrator export-ssp` (one set per scenario)")
    return next(iter(names), None)


def _outputs(scenario) -> list:
    """``[(component, name, type), ...]``: every Real, Integer and Boolean output of the archive's FMUs, in the
    order our ``results.csv`` records them."""
    from fmpy import read_model_description

    from ..engine.fmi3 import scalar_view
    from ..system.ssd import read_system

    system = read_system(scenario.system)
    out = []
    for name, component in system.components.items():
        md = scalar_view(read_model_description(str(component.source)))
        out += [(name, v.name, v.type) for v in md.modelVariables
                if v.causality == "output" and v.type in ("Real", "Integer", "Boolean")]
    return out


def run_ecos(ssp_path, stop_time: float | None = None) -> tuple:
    """Run ``ssp_path`` in Ecos; return ``(columns, array)`` shaped like our ``results.csv``: row ``k`` holds
    Ecos's time after ``k`` steps (``sim.get_time()``) and every output as Ecos shows it then, rows 0 .. n."""
    from ..system.ssp_archive import load_ssp

    ecospy = _ecospy()
    sc = load_ssp(ssp_path)
    if sc.start_time != 0.0:
        raise ScenarioError(f"{ssp_path}: the archive starts at {sc.start_time:g} s; Ecos's clock starts at 0 "
                            "whatever the FMUs' start time: export the scenario with start_time = 0")
    stop = sc.stop_time if stop_time is None else float(stop_time)
    n = int(round((stop - sc.start_time) / sc.step))
    signals = _outputs(sc)
    sim = ecospy.EcosSimulation(step_size=sc.step, ssp_path=str(ssp_path))
    try:
        if not sim.init(sc.start_time, parameter_set_name(ssp_path)):
            raise FmuError(f"{ssp_path}: Ecos could not initialise the system: {ecospy.EcosLib.get_last_error()}")
        getters = {"Real": sim.get_real, "Integer": sim.get_integer, "Boolean": sim.get_bool}
        reads = [(getters[kind], f"{c}::{name}") for c, name, kind in signals]
        data = np.empty((n + 1, len(reads) + 1))
        for k in range(n + 1):
            if k:
                sim.step(1)
            data[k, 0] = sim.get_time()
            try:
                data[k, 1:] = [get(ident) for get, ident in reads]
            except Exception as exc:  # ecospy raises Exception(last error) when a get fails
                raise SimulationError(f"{ssp_path}: Ecos could not read the outputs at {data[k, 0]:g} s: {exc}",
                                      time=float(data[k, 0])) from None
        sim.terminate()
    finally:
        sim.free()
    return ["time", *(f"{c}.{name}" for c, name, _ in signals)], data
